"""Executing a joint trajectory as ros2_controllers' joint_trajectory_controller (JTC) does.

Pure core of the ``joint_controller`` node: a ``trajectory_msgs/JointTrajectory`` arrives as
plain arrays, :func:`validate_trajectory` accepts or rejects it with JTC's rules, and a
:class:`TrajectoryExecutor` samples it every control tick and checks the tolerances. The
feedback law that turns the desired state into a motor command is
:mod:`robolab_ros.control.joint_control`.

What matches JTC (Jazzy, topic interface ``~/joint_trajectory``):

- **Rejection** (the message is dropped, the current motion continues): empty joint names;
  a joint name unknown to the controller; missing joints unless ``allow_partial_joints_goal``
  (then the missing joints hold their current desired position); no points; a non-zero
  ``header.stamp`` with the end (stamp + last ``time_from_start``) already in the past;
  ``time_from_start`` not strictly increasing; ``positions`` not one per joint, or
  ``velocities`` / ``accelerations`` neither empty nor one per joint; non-empty ``effort``
  (no effort feed-forward here); a velocity above float epsilon at the last point unless
  ``allow_nonzero_velocity_at_trajectory_end``. Added here: NaN/inf anywhere, duplicate
  names, a negative ``time_from_start`` and (when limits are given) positions outside the
  joint limits.
- **Interpolation** between consecutive points, by what both points carry: positions only ->
  linear; positions and velocities -> cubic (8.2)-(8.10); positions, velocities and
  accelerations -> quintic. Before the first point the controller interpolates from the
  state at the first sample (measured, or the last desired with ``open_loop_control``; it has
  no acceleration, so that segment is at most cubic) to the first point; a first point at
  ``time_from_start = 0`` is taken at once. After the last point its state is held.
- **Start time**: ``header.stamp = 0`` starts at the first sample after arrival; a non-zero
  stamp is the trajectory's time origin (in the past: the elapsed part is skipped). A stamp
  in the future waits (``defer_future_start``, JTC's newer ``allow_trajectory_replacement``
  behaviour): the active trajectory, or the hold, goes on until the stamp, then the new one
  takes over; only the latest waiting trajectory is kept. Without it (Jazzy's JTC) the new
  trajectory replaces the old at once and is interpolated from the state at arrival to its
  first point. A generator that plans from its commanded state at a time slightly ahead
  and stamps the trajectory with it gets a seamless hand-over this way.
- **Tolerances**: while before the last point (and on the first sample), a position error
  above the path tolerance of a joint (``constraints.<joint>.trajectory``; 0 = not enforced)
  aborts the trajectory and holds the measured position. After the last point, the goal is
  reached when every joint is inside its goal tolerance (``constraints.<joint>.goal``; 0 =
  not enforced) and its velocity error is below ``stopped_velocity_tolerance``; when
  ``goal_time`` > 0 and the goal is not reached ``goal_time`` seconds after the last point's
  time, the trajectory is aborted and the measured position held.

Times are float seconds of the graph's clock (sim time), never wall time.

Example
-------
>>> raw = RawTrajectory(('a', 'b'), 0.0, [(1.0, (1.0, 2.0), (0.0, 0.0), ())])
>>> traj = validate_trajectory(raw, joints=('a', 'b'), now=5.0, hold=[0.0, 0.0])
>>> ex = TrajectoryExecutor(2)
>>> ex.set_trajectory(traj)
>>> s = ex.update(5.0, [0.0, 0.0], [0.0, 0.0])        # first sample: the start, t = 5 s
>>> s = ex.update(5.5, [0.0, 0.0], [0.0, 0.0])        # halfway of a rest-to-rest cubic
>>> s.q.tolist(), s.qd.tolist()
([0.5, 1.0], [1.5, 3.0])
"""

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence, Tuple

import numpy as np

from robolab_ros.errors import DimensionError, InputError

# events reported by TrajectoryExecutor.update (once each, in ExecutionSample.event)
ACCEPTED = 'accepted'
SUCCEEDED = 'succeeded'
PATH_TOLERANCE_VIOLATED = 'path_tolerance_violated'
GOAL_TIME_EXCEEDED = 'goal_time_exceeded'


FLOAT_EPS = float(np.finfo(np.float32).eps)   # JTC's "non-zero" for the last velocity


class TrajectoryRejected(InputError):
    """A joint trajectory message breaks one of the JTC rules; the message says which."""


# ---------------------------------------------------------------------------------------------
# messages as arrays
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RawTrajectory:
    """A ``trajectory_msgs/JointTrajectory`` as plain Python data (no ROS types).

    Attributes
    ----------
    joint_names : tuple of str
    start_time : float
        ``header.stamp`` in s of the graph clock; 0 means "start now".
    points : sequence of tuples
        ``(time_from_start, positions, velocities, accelerations)`` or with a fifth item
        ``effort``; s, rad, rad/s, rad/s^2 (sequences, each empty or one per joint name).
    """

    joint_names: Tuple[str, ...]
    start_time: float
    points: Sequence[tuple]


@dataclass(frozen=True)
class JointTrajectory:
    """A validated trajectory in the controller's joint order.

    Attributes
    ----------
    start_time : float
        Time origin (s); 0 = the first sample after it is handed to the executor.
    t : ndarray (N,)
        ``time_from_start`` of the points (s), strictly increasing, >= 0.
    q : ndarray (N, n)
        Positions (rad).
    qd, qdd : ndarray (N, n) or None per point
        ``has_qd[i]`` / ``has_qdd[i]`` say whether point i carries velocities /
        accelerations (rows of points without them are zero).
    has_qd, has_qdd : ndarray (N,) of bool
    """

    start_time: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    has_qd: np.ndarray
    has_qdd: np.ndarray

    @property
    def duration(self):
        """``time_from_start`` of the last point (s)."""
        return float(self.t[-1])

    @property
    def n_joints(self):
        return self.q.shape[1]


def _seconds(value, what):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TrajectoryRejected(f'{what} must be a number of seconds; got {value!r}') from None
    if not math.isfinite(v):
        raise TrajectoryRejected(f'{what} must be finite; got {v}')
    return v


def validate_trajectory(raw, *, joints, now, hold, allow_partial_joints_goal=False,
                        allow_nonzero_velocity_at_trajectory_end=False, lower=None,
                        upper=None):
    """Accept ``raw`` as JTC would, or raise :class:`TrajectoryRejected` saying why.

    Parameters
    ----------
    raw : RawTrajectory
    joints : sequence of str
        The controller's joints, in command order.
    now : float
        Current time of the graph clock (s), for the "ends in the past" rule.
    hold : array (n,)
        Current desired positions (rad): what a partial goal's missing joints keep.
    allow_partial_joints_goal : bool
        Accept trajectories for a subset of ``joints``.
    allow_nonzero_velocity_at_trajectory_end : bool
        Accept a last point that is still moving.
    lower, upper : array (n,), optional
        Joint position limits (rad); every point must lie inside.

    Returns
    -------
    JointTrajectory
        In ``joints`` order, missing joints filled with ``hold`` and zero velocity and
        acceleration (JTC's ``fill_partial_goal``).
    """
    joints = tuple(joints)
    n = len(joints)
    names = tuple(raw.joint_names)
    hold = np.asarray(hold, dtype=float)
    if hold.shape != (n,):
        raise DimensionError(f'hold has shape {hold.shape}; expected ({n},)')
    if not names:
        raise TrajectoryRejected('Empty joint names on incoming trajectory.')
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise TrajectoryRejected(f'joint names {dup} appear more than once in the trajectory')
    unknown = [x for x in names if x not in joints]
    if unknown:
        raise TrajectoryRejected(f"Incoming joint {unknown[0]} doesn't match the controller's "
                                 f'joints {list(joints)}.')
    if not allow_partial_joints_goal and len(names) != n:
        missing = [x for x in joints if x not in names]
        raise TrajectoryRejected(f"Joints on incoming trajectory don't match the controller "
                                 f'joints: missing {missing} (allow_partial_joints_goal is '
                                 'false).')
    points = list(raw.points)
    if not points:
        raise TrajectoryRejected('Empty trajectory received.')
    start = _seconds(raw.start_time, 'header.stamp')
    now = _seconds(now, 'now')
    times = np.array([_seconds(p[0], f'points[{i}].time_from_start')
                      for i, p in enumerate(points)])
    if times[0] < 0:
        raise TrajectoryRejected(f'points[0].time_from_start is negative ({times[0]:.6g} s)')
    if start != 0.0 and start + times[-1] < now:
        raise TrajectoryRejected(f'Received trajectory with non-zero start time ({start:.6f}) '
                                 f'that ends in the past ({start + times[-1]:.6f} < now '
                                 f'{now:.6f})')
    for i in range(1, len(times)):
        if times[i] <= times[i - 1]:
            raise TrajectoryRejected(
                f'Time between points {i - 1} and {i} is not strictly increasing, it is '
                f'{times[i - 1]:.6f} and {times[i]:.6f} respectively')
    m = len(names)
    col = np.array([joints.index(x) for x in names])
    N = len(points)
    q = np.tile(hold, (N, 1))
    qd = np.zeros((N, n))
    qdd = np.zeros((N, n))
    has_qd = np.zeros(N, dtype=bool)
    has_qdd = np.zeros(N, dtype=bool)
    for i, p in enumerate(points):
        if len(p) not in (4, 5):
            raise InputError(f'points[{i}] must be (time, positions, velocities, '
                             f'accelerations[, effort]); got {len(p)} items')
        if len(p) == 5 and len(p[4]):
            raise TrajectoryRejected(f'point #{i} has {len(p[4])} effort values; effort '
                                     'feed-forward is not supported (leave effort empty)')
    # one array per field (vectorised: a 300-point trajectory is checked in ~1 ms)
    for k, fname, allow_empty, out, has in ((1, 'positions', False, q, None),
                                            (2, 'velocities', True, qd, has_qd),
                                            (3, 'accelerations', True, qdd, has_qdd)):
        sizes = np.array([len(p[k]) for p in points])
        bad = (sizes != m) & ~((sizes == 0) & allow_empty)
        if bad.any():
            i = int(np.argmax(bad))
            raise TrajectoryRejected(f'Mismatch between joint_names ({m}) and {fname} '
                                     f'({sizes[i]}) at point #{i}.')
        rows = np.flatnonzero(sizes == m)
        if not rows.size:
            continue
        values = np.array([points[i][k] for i in rows], dtype=float).reshape(rows.size, m)
        finite = np.isfinite(values)
        if not finite.all():
            r, j = (int(x[0]) for x in np.nonzero(~finite))
            raise TrajectoryRejected(f'point #{rows[r]} {fname}[{j}] ({names[j]}) is '
                                     f'{values[r, j]}; expected a finite number')
        out[np.ix_(rows, col)] = values
        if has is not None:
            has[rows] = True
    if not allow_nonzero_velocity_at_trajectory_end and has_qd[-1]:
        moving = np.flatnonzero(np.abs(qd[-1]) > FLOAT_EPS)
        if moving.size:
            j = int(moving[0])
            raise TrajectoryRejected(f'Velocity of last trajectory point of joint {joints[j]} '
                                     f'is not zero: {qd[-1, j]:.15g} rad/s '
                                     '(allow_nonzero_velocity_at_trajectory_end is false)')
    if lower is not None or upper is not None:
        lo = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        hi = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        out = (q < lo) | (q > hi)
        if out.any():
            i, j = (int(x[0]) for x in np.nonzero(out))
            raise TrajectoryRejected(f'point #{i}: joint {joints[j]} = {q[i, j]:.6g} rad is '
                                     f'outside its limits [{lo[j]:.6g}, {hi[j]:.6g}] rad')
    return JointTrajectory(start, times, q, qd, qdd, has_qd, has_qdd)


# ---------------------------------------------------------------------------------------------
# interpolation
# ---------------------------------------------------------------------------------------------

def interpolation_order(has_qd_a, has_qdd_a, has_qd_b, has_qdd_b):
    """1 (linear), 3 (cubic) or 5 (quintic) for a segment between states a and b (JTC):
    quintic when both carry velocities and accelerations, cubic when both carry velocities,
    else linear."""
    if has_qd_a and has_qd_b:
        return 5 if (has_qdd_a and has_qdd_b) else 3
    return 1


def segment_coefficients(q0, q1, T, v0, v1, a0, a1, order):
    """Ascending polynomial coefficients (n, 6) of one segment of duration ``T`` (s).

    ``order`` 1: q0 -> q1 linearly (velocity (q1 - q0) / T, the end velocities ignored);
    3: the cubic (8.2)-(8.10) with end velocities; 5: the quintic with end velocities and
    accelerations. Closed forms of (8.10) and its quintic counterpart (checked against
    :func:`robolab_ros.trajectories.profiles.cubic_coefficients` in the tests).
    """
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    c = np.zeros((q0.size, 6))
    c[:, 0] = q0
    d = q1 - q0
    if order == 1:
        c[:, 1] = d / T
        return c
    v0, v1 = np.asarray(v0, float), np.asarray(v1, float)
    c[:, 1] = v0
    if order == 3:
        c[:, 2] = (3 * d - (2 * v0 + v1) * T) / T ** 2
        c[:, 3] = (-2 * d + (v0 + v1) * T) / T ** 3
        return c
    a0, a1 = np.asarray(a0, float), np.asarray(a1, float)
    c[:, 2] = 0.5 * a0
    c[:, 3] = (20 * d - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
    c[:, 4] = (-30 * d + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
    c[:, 5] = (12 * d - 6 * (v1 + v0) * T - (a0 - a1) * T ** 2) / (2 * T ** 5)
    return c


_D1 = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
_D2 = np.array([2.0, 6.0, 12.0, 20.0])


def evaluate_segment(c, tau):
    """(q, qd, qdd) of coefficients ``c`` (n, 6) at local time ``tau`` (s)."""
    p = tau ** np.arange(6)
    return c @ p, c[:, 1:] @ (_D1 * p[:5]), c[:, 2:] @ (_D2 * p[:4])


def _evaluate_transposed(cT, tau):
    """:func:`evaluate_segment` of ``cT`` = c.T (6, n): the rows of one (3, 6) @ (6, n)
    product, the powers of ``tau`` in floats."""
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    P = np.fromiter((1.0, tau, t2, t3, t4, t4 * tau,
                     0.0, 1.0, 2.0 * tau, 3.0 * t2, 4.0 * t3, 5.0 * t4,
                     0.0, 0.0, 2.0, 6.0 * tau, 12.0 * t2, 20.0 * t3), float, 18)
    q, qd, qdd = np.dot(P.reshape(3, 6), cT)
    return q, qd, qdd


# ---------------------------------------------------------------------------------------------
# execution
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Tolerances:
    """JTC's ``constraints``: per-joint path and goal tolerances, 0 = not enforced.

    Attributes
    ----------
    path : array (n,)
        Largest position error while moving (rad), ``constraints.<joint>.trajectory``.
    goal : array (n,)
        Largest position error at the goal (rad), ``constraints.<joint>.goal``.
    stopped_velocity : float
        Largest velocity error at the goal (rad/s), 0 = not enforced.
    goal_time : float
        Time after the last point's time by which the goal must be reached (s); 0 = wait
        for ever.
    """

    path: np.ndarray
    goal: np.ndarray
    stopped_velocity: float = 0.01
    goal_time: float = 0.0

    def __post_init__(self):
        for name in ('path', 'goal'):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(v)) or np.any(v < 0):
                raise InputError(f'Tolerances.{name} must be finite and >= 0 rad; got '
                                 f'{v.tolist()}')
            object.__setattr__(self, name, v)
        if self.path.shape != self.goal.shape:
            raise DimensionError(f'Tolerances.path has {self.path.size} values and goal '
                                 f'{self.goal.size}; expected one per joint each')
        for name in ('stopped_velocity', 'goal_time'):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f'Tolerances.{name} must be finite and >= 0; got {v}')
            object.__setattr__(self, name, v)

    @classmethod
    def none(cls, n):
        """No path or goal tolerance (JTC's defaults)."""
        return cls(np.zeros(n), np.zeros(n))


class ExecutionSample(NamedTuple):
    """The desired state of one control tick (immutable; a named tuple, cheap to build at
    the control rate).

    Attributes
    ----------
    q, qd, qdd : ndarray (n,)
        Desired position (rad), velocity (rad/s), acceleration (rad/s^2).
    active : bool
        A trajectory is being executed (False while holding a position).
    before_last_point : bool
        The tick lies before the last point's time.
    error : ndarray (n,)
        Desired minus measured position (rad).
    events : tuple of (str, str)
        What happened on this tick, each reported once, with a message with numbers:
        ``'accepted'`` (first sample of a new trajectory), ``'succeeded'``,
        ``'path_tolerance_violated'`` or ``'goal_time_exceeded'`` (both then hold).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    active: bool
    before_last_point: bool
    error: np.ndarray
    events: Tuple[Tuple[str, str], ...] = ()

    @property
    def event(self):
        """The last event of the tick, or None."""
        return self.events[-1][0] if self.events else None

    @property
    def message(self):
        """The message of :attr:`event`, or ''."""
        return self.events[-1][1] if self.events else ''


@dataclass
class _Active:
    traj: JointTrajectory
    t_before: float
    q_before: np.ndarray
    qd_before: np.ndarray
    start: float
    cache: dict = field(default_factory=dict)
    done: bool = False

    def __post_init__(self):
        # what every sample needs, as Python floats
        t = self.traj.t
        self.times = t.tolist()
        self.t_first, self.t_last = self.times[0], self.times[-1]


class TrajectoryExecutor:
    """Samples the active trajectory every tick and checks the tolerances (JTC's update).

    Parameters
    ----------
    n : int
        Number of joints.
    tolerances : Tolerances, optional
        Default: none enforced.
    joint_names : sequence of str, optional
        For messages.
    open_loop_control : bool
        Interpolate from the last desired state instead of the measured one when a new
        trajectory starts (JTC's ``open_loop_control``).
    defer_future_start : bool
        A trajectory stamped in the future waits for its stamp (see the module docstring).
    """

    def __init__(self, n, tolerances=None, joint_names=None, open_loop_control=False,
                 defer_future_start=True):
        self.n = int(n)
        self.tolerances = tolerances or Tolerances.none(self.n)
        if self.tolerances.path.shape != (self.n,):
            raise DimensionError(f'tolerances have {self.tolerances.path.size} joints; '
                                 f'expected {self.n}')
        self.joint_names = tuple(joint_names) if joint_names is not None else \
            tuple(f'joint {j}' for j in range(self.n))
        self.open_loop_control = bool(open_loop_control)
        self.defer_future_start = bool(defer_future_start)
        self._tol = None
        self.reset()

    def reset(self):
        """Forget every trajectory; the next update holds the measured position."""
        self._pending = None
        self._active = None
        self._hold = None
        self._last = None   # last desired (q, qd, qdd)

    @property
    def active(self):
        """True while a trajectory is executing (not holding)."""
        return self._active is not None and not self._active.done

    @property
    def hold_position(self):
        """The position held when no trajectory is active (rad), or None before the first
        update."""
        return None if self._hold is None else self._hold.copy()

    def desired_position(self):
        """Last desired position (rad), or None before the first update."""
        return None if self._last is None else self._last[0].copy()

    @property
    def waiting(self):
        """True while a trajectory waits for its future start time."""
        return self._pending is not None

    def set_trajectory(self, traj):
        """Replace the current trajectory with ``traj`` (validated) from the next update (or
        from its start time, if in the future and ``defer_future_start``)."""
        if traj.n_joints != self.n:
            raise DimensionError(f'trajectory has {traj.n_joints} joints; expected {self.n}')
        self._pending = traj

    def hold(self, q):
        """Stop the trajectory and hold ``q`` (rad) with zero velocity."""
        self._pending = None
        self._active = None
        self._hold = np.array(q, dtype=float)

    def pause(self, seconds):
        """The inputs stopped for ``seconds`` (a cut link, a stalled driver) while the
        robot held: the active trajectory's clock stops over that time, so the motion
        resumes where it was instead of jumping ahead by the gap. A trajectory still waiting
        for its start keeps its stamp."""
        act = self._active
        if act is not None and not act.done and seconds > 0:
            act.start += seconds
            act.t_before += seconds

    def _segment_t(self, act, i):
        """Coefficients of segment i (i = -1: from the state before to point 0), transposed:
        (6, n), C-contiguous."""
        c = act.cache.get(i)
        if c is None:
            tr = act.traj
            if i < 0:
                T = act.start + tr.t[0] - act.t_before
                order = interpolation_order(True, False, tr.has_qd[0], tr.has_qdd[0])
                c = segment_coefficients(act.q_before, tr.q[0], T, act.qd_before, tr.qd[0],
                                         np.zeros(self.n), tr.qdd[0], order)
            else:
                T = tr.t[i + 1] - tr.t[i]
                order = interpolation_order(tr.has_qd[i], tr.has_qdd[i], tr.has_qd[i + 1],
                                            tr.has_qdd[i + 1])
                c = segment_coefficients(tr.q[i], tr.q[i + 1], T, tr.qd[i], tr.qd[i + 1],
                                         tr.qdd[i], tr.qdd[i + 1], order)
            if len(act.cache) > 8:
                act.cache.clear()
            c = np.ascontiguousarray(c.T)
            act.cache[i] = c
        return c

    def sample(self, t):
        """Desired (q, qd, qdd, before_last_point) of the active trajectory at ``t`` (s)."""
        act = self._active
        tr = act.traj
        t0 = act.start + act.t_first
        if t < t0:
            if t0 - act.t_before <= 0.0:
                return tr.q[0].copy(), tr.qd[0].copy(), tr.qdd[0].copy(), True
            q, qd, qdd = _evaluate_transposed(self._segment_t(act, -1),
                                              max(t - act.t_before, 0.0))
            return q, qd, qdd, True
        tau = t - act.start
        if tau >= act.t_last:
            return tr.q[-1].copy(), tr.qd[-1].copy(), tr.qdd[-1].copy(), False
        i = bisect_right(act.times, tau) - 1
        q, qd, qdd = _evaluate_transposed(self._segment_t(act, i), tau - act.times[i])
        return q, qd, qdd, True

    def update(self, t, q, qd):
        """One control tick at time ``t`` (s) with the measured q (rad), qd (rad/s).

        Returns
        -------
        ExecutionSample
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if q.shape != qd.shape or q.shape != (self.n,):
            raise DimensionError(f'q, qd have shapes {q.shape}, {qd.shape}; expected '
                                 f'({self.n},)')
        t = float(t)
        events = []
        first_sample = False
        pending = self._pending
        if pending is not None and not (self.defer_future_start and
                                        pending.start_time > t and self._hold is not None):
            tr, self._pending = pending, None
            if self.open_loop_control and self._last is not None:
                qb, vb = self._last[0], self._last[1]
            else:
                qb, vb = q, qd
            start = tr.start_time if tr.start_time != 0.0 else t
            self._active = _Active(tr, t, qb.copy(), vb.copy(), start)
            first_sample = True
            events.append((ACCEPTED, f'executing a trajectory of {len(tr.t)} points, '
                                     f'{tr.duration:.3f} s'))
        if self._hold is None:
            self._hold = q.copy()
        act = self._active
        if act is None or act.done:
            hq = self._hold if act is None else act.traj.q[-1]
            out = (hq.copy(), np.zeros(self.n), np.zeros(self.n))
            self._last = out
            return ExecutionSample(*out, False, False, out[0] - q, tuple(events))
        qd_d, vd_d, ad_d, before_last = self.sample(t)
        err = qd_d - q
        tol = self.tolerances
        if tol is not self._tol:                  # enforced tolerances, worked out once
            self._tol = tol
            self._path = np.where(tol.path > 0, tol.path, np.inf) if (tol.path > 0).any() \
                else None
        if (before_last or first_sample) and self._path is not None:
            bad = np.abs(err) > self._path
            if bad.any():
                j = int(np.argmax(np.where(bad, np.abs(err), -1)))
                self.hold(q)
                out = (q.copy(), np.zeros(self.n), np.zeros(self.n))
                self._last = out
                events.append((PATH_TOLERANCE_VIOLATED,
                               f'holding position due to state tolerance violation: '
                               f'{self.joint_names[j]} error {err[j]:.4g} rad exceeds the path '
                               f'tolerance {tol.path[j]:.4g} rad at t = {t - act.start:.3f} s '
                               'of the trajectory'))
                return ExecutionSample(*out, False, False, np.zeros(self.n), tuple(events))
        if not before_last:
            verr = vd_d - qd
            outside = ((tol.goal > 0) & (np.abs(err) > tol.goal)) | \
                ((tol.stopped_velocity > 0) & (np.abs(verr) > tol.stopped_velocity))
            late = t - (act.start + act.traj.t[-1])
            if not outside.any():
                act.done = True
                events.append((SUCCEEDED, f'goal reached {late:.3f} s after the trajectory '
                                          'end, within the goal tolerances'))
            elif tol.goal_time > 0 and late > tol.goal_time:
                j = int(np.flatnonzero(outside)[0])
                self.hold(q)
                out = (q.copy(), np.zeros(self.n), np.zeros(self.n))
                self._last = out
                events.append((GOAL_TIME_EXCEEDED,
                               f'exceeded goal_time tolerance by {late - tol.goal_time:.3f} s: '
                               f'{self.joint_names[j]} error {err[j]:.4g} rad, velocity error '
                               f'{verr[j]:.4g} rad/s; holding position'))
                return ExecutionSample(*out, False, False, np.zeros(self.n), tuple(events))
        self._last = (qd_d, vd_d, ad_d)
        return ExecutionSample(qd_d, vd_d, ad_d, not act.done, before_last, err,
                               tuple(events))
