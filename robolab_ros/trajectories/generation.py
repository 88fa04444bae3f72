"""Trajectory generation of the ``trajectory_generator`` node (L8): paths in, timed motion out.

A :class:`TrajectoryGenerator` keeps the motion it has commanded (a :class:`Plan` on the
graph clock) and times every new path from the commanded state at that instant, so the
commanded motion never jumps:

- **joint path** (waypoints in joint space): from rest, each waypoint is reached by a
  rest-to-rest profile of the configured kind (cubic (8.2)-(8.10), quintic, trapezoidal or
  seven-segment S-curve), every joint synchronised, the slowest setting the time, within
  the joint velocity / acceleration (/ jerk) limits. From a moving state the first waypoint
  is reached by the shortest quintic that starts with the commanded position, velocity and
  acceleration (:meth:`QuinticProfile.from_limits` with ``v0, a0``): no step in position,
  velocity or acceleration;
- **via path** (joint waypoints passed without stopping): from rest, the quintic spline
  through every waypoint (:func:`robolab_ros.trajectories.via.timed_via_spline`), velocity
  and acceleration matched at each (L8), at rest at the last, time-scaled until the
  tightest velocity, acceleration or jerk limit is just met and checked against the
  position limits; from a moving state the motion first comes to rest at its stopping
  point (as for a Cartesian path);
- **Cartesian path** (poses): straight lines (8) from the commanded endpoint pose through
  each pose, the path parameter timed by the configured profile within the linear and
  angular limits, the orientation by SLERP (8.27), IK at every sample seeded with the previous
  one (:func:`robolab_ros.trajectories.cartesian.ik_along_path`); the joint samples become a
  quintic spline with zero velocity and acceleration at both ends of each line, and the line
  is slowed down until the joint velocity and acceleration limits hold. From a moving state
  the motion first comes to rest by a quintic in joint space (the shortest one within the
  limits that starts with the commanded state and ends at rest near where a constant
  deceleration would stop), then the lines start there.

:meth:`Plan.joint_points` gives the points of a ``trajectory_msgs/JointTrajectory``
(positions, velocities, accelerations every ``period``) and :meth:`Plan.endpoint_points`
those of the ``MultiDOFJointTrajectory`` for the endpoint controller (the endpoint pose,
twist and its rate in the base frame: from the line itself on Cartesian pieces, from
pinocchio's forward kinematics, T = fk(q), twist = J qd, twist rate = J qdd + Jdot qd, on
joint pieces).
"""

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
import pinocchio as pin
from scipy.interpolate import make_interp_spline

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.cartesian import CartesianLine, ik_along_path
from robolab_ros.trajectories.planning import PlanRejected
from robolab_ros.trajectories.profiles import (CubicProfile, QuinticProfile,
                                               TrapezoidalProfile)
from robolab_ros.trajectories.scurve import SCurveProfile
from robolab_ros.trajectories.via import timed_via_spline

PROFILES = ('scurve', 'quintic', 'cubic', 'trapezoidal')
REST_TOL = 1e-9      # |qd| (rad/s) and |qdd| (rad/s^2) below this count as rest


@dataclass(frozen=True)
class GeneratorLimits:
    """Limits the generator plans within.

    Attributes
    ----------
    velocity, acceleration, jerk : ndarray (n,)
        Joint limits, rad/s, rad/s^2, rad/s^3.
    linear : tuple (v, a, j)
        Endpoint speed (m/s), acceleration (m/s^2) and jerk (m/s^3) along a line.
    angular : tuple (w, dw, ddw)
        Endpoint angular speed (rad/s), acceleration and jerk of the orientation change.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    linear: Tuple[float, float, float] = (0.2, 0.5, 5.0)
    angular: Tuple[float, float, float] = (0.5, 1.0, 10.0)

    def __post_init__(self):
        n = np.asarray(self.velocity).size
        for name in ('velocity', 'acceleration', 'jerk'):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise InputError(f'GeneratorLimits.{name} must hold {n} finite values > 0; '
                                 f'got {v.tolist()}')
            object.__setattr__(self, name, v)
        for name in ('linear', 'angular'):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(x) and x > 0 for x in v):
                raise InputError(f'GeneratorLimits.{name} must be 3 finite values > 0 '
                                 f'(speed, acceleration, jerk); got {list(v)}')
            object.__setattr__(self, name, v)


def rest_to_rest(kind, q0, q1, limits):
    """The profile ``kind`` from q0 to q1 (rad, (n,)) at rest at both ends, minimum time for
    the limits, all joints synchronised."""
    v, a, j = limits.velocity, limits.acceleration, limits.jerk
    if kind == 'scurve':
        return SCurveProfile(q0, q1, v, a, j)
    if kind == 'quintic':
        return QuinticProfile.from_limits(q0, q1, v, a, j_max=j)
    if kind == 'cubic':
        return CubicProfile.from_limits(q0, q1, v, a)
    if kind == 'trapezoidal':
        return TrapezoidalProfile(q0, q1, v_max=v, a_max=a)
    raise InputError(f'profile {kind!r}; expected one of {PROFILES}')


def from_moving_state(q0, qd0, qdd0, q1, limits):
    """Shortest quintic from the moving state (q0, qd0, qdd0) to rest at q1 within the
    limits (velocity, acceleration, jerk). The state is clipped into the limits first (by at
    most the rounding of the profile it was sampled from).

    A start on the acceleration limit (the ramps of a trapezoid, the constant-acceleration
    phases of an S-curve) may leave no quintic inside the limits; then the start
    acceleration is halved, then zero: the acceleration steps, the position and the
    velocity stay continuous."""
    v, a = limits.velocity, limits.acceleration
    qd0 = np.clip(qd0, -v * (1 - 1e-12), v * (1 - 1e-12))
    qdd0 = np.clip(qdd0, -a * (1 - 1e-12), a * (1 - 1e-12))
    for scale in (1.0, 0.5, 0.0):
        try:
            return QuinticProfile.from_limits(q0, q1, v, a, v0=qd0, a0=scale * qdd0,
                                              j_max=limits.jerk)
        except InputError:
            if scale == 0.0:
                raise


def stopping_point(q0, qd0, limits):
    """Where a constant deceleration at half the acceleration limit stops each joint (rad)."""
    return q0 + qd0 * np.abs(qd0) / limits.acceleration


# ---------------------------------------------------------------------------------------------
# pieces of a plan
# ---------------------------------------------------------------------------------------------

class _JointPiece:
    """A joint-space profile on [t0, t0 + duration] of the plan's local time."""

    cartesian = False

    def __init__(self, profile, t0):
        self.profile, self.t0, self.duration = profile, float(t0), profile.duration

    def sample(self, tau):
        return self.profile.sample(tau)


class _CartesianPiece:
    """A straight line and the joint spline through its IK samples."""

    cartesian = True

    def __init__(self, line, spline, t0):
        self.line, self.spline, self.t0, self.duration = line, spline, float(t0), line.duration

    def sample(self, tau):
        tau = min(max(tau, 0.0), self.duration)
        return self.spline(tau), self.spline(tau, 1), self.spline(tau, 2)


def endpoint_motion(model, q, qd, qdd):
    """Endpoint pose (4, 4), twist [v; w] (6,) and its rate (6,) in the base frame from the
    joint state, by pinocchio (LOCAL_WORLD_ALIGNED; the rate is the classical acceleration of
    the endpoint point: J qdd + Jdot qd)."""
    m, d = model.model, model.data
    pin.forwardKinematics(m, d, q, qd, qdd)
    fid = model.tip_frame_id
    T = pin.updateFramePlacement(m, d, fid).homogeneous.copy()
    v = pin.getFrameVelocity(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
    acc = pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
    return T, np.concatenate([v.linear, v.angular]), np.concatenate([acc.linear, acc.angular])


class Plan:
    """Timed motion: pieces one after another from ``t_start`` (s, graph clock).

    Attributes
    ----------
    t_start : float
    duration : float
    pieces : list
    description : str
    """

    def __init__(self, t_start, pieces, description=''):
        self.t_start = float(t_start)
        self.pieces = list(pieces)
        self.duration = self.pieces[-1].t0 + self.pieces[-1].duration
        self.description = description
        self._t0s = np.array([p.t0 for p in self.pieces])

    @property
    def t_end(self):
        return self.t_start + self.duration

    def _piece(self, tau):
        i = int(np.searchsorted(self._t0s, tau, side='right')) - 1
        return self.pieces[min(max(i, 0), len(self.pieces) - 1)]

    def sample(self, t):
        """Commanded (q, qd, qdd) at time ``t`` (s, graph clock); held outside the plan."""
        tau = min(max(float(t) - self.t_start, 0.0), self.duration)
        p = self._piece(tau)
        return tuple(np.asarray(x, dtype=float) for x in p.sample(tau - p.t0))

    def times(self, period):
        """0, period, 2 period, ..., the end, and every breakpoint of the joint profiles
        (s, local; points closer than 1 us merged): between two such points each joint
        moves along one polynomial piece, which the controller's interpolation reproduces."""
        k = int(math.floor(self.duration / period + 1e-9))
        t = np.arange(k + 1) * period
        extra = [self.duration] + [p.t0 + b for p in self.pieces if not p.cartesian
                                   for b in p.profile.breakpoints]
        t = np.unique(np.concatenate([t, np.clip(extra, 0.0, self.duration)]))
        keep = np.concatenate([[True], np.diff(t) > 1e-6])
        t = t[keep]
        if t.size > 1:       # a plan shorter than 1 us is its point at 0 (never moved off 0:
            t[-1] = self.duration   # a lone point at 50 ns made the controller's first
        return t                    # segment 50 ns long, its acceleration ~1e8 rad/s^2)

    @property
    def continuous_acceleration(self):
        """False when a piece has acceleration steps inside (the trapezoidal profile)."""
        return not any(isinstance(getattr(p, 'profile', None), TrapezoidalProfile)
                       for p in self.pieces)

    def joint_points(self, period):
        """(t (N,), q, qd (N, n), qdd (N, n) or None) every ``period`` s of local time, and
        the end.

        ``qdd`` is None when the acceleration has steps inside the plan (the trapezoidal
        profile): a controller that interpolates points with accelerations by quintics
        (joint_trajectory_controller) would overshoot every acceleration step (by 30 % for a
        trapezoid sampled every 10 ms); with positions and velocities alone, and a point at
        every breakpoint (:meth:`times`), its cubics reproduce the constant accelerations
        exactly.
        """
        t = self.times(period)
        rows = [self.sample(self.t_start + x) for x in t]
        q, qd, qdd = (np.array([r[k] for r in rows]) for k in range(3))
        qd[-1] = 0.0
        qdd[-1] = 0.0
        return t, q, qd, (qdd if self.continuous_acceleration else None)

    def endpoint_points(self, model, period):
        """(t (N,), T (N, 4, 4), twist (N, 6), twist rate (N, 6)) every ``period`` s."""
        t = self.times(period)
        Ts, tw, twd = np.zeros((t.size, 4, 4)), np.zeros((t.size, 6)), np.zeros((t.size, 6))
        idx = np.clip(np.searchsorted(self._t0s, t, side='right') - 1, 0, len(self.pieces) - 1)
        for i, p in enumerate(self.pieces):
            rows = np.flatnonzero(idx == i)
            if not rows.size:
                continue
            if p.cartesian:
                Ts[rows], tw[rows], twd[rows] = p.line.sample(t[rows] - p.t0)
            else:
                for r in rows:
                    Ts[r], tw[r], twd[r] = endpoint_motion(model, *p.sample(t[r] - p.t0))
        tw[-1] = 0.0
        twd[-1] = 0.0
        return t, Ts, tw, twd


# ---------------------------------------------------------------------------------------------
# the generator
# ---------------------------------------------------------------------------------------------

class TrajectoryGenerator:
    """Times joint and Cartesian paths from the commanded state (see the module docstring).

    Parameters
    ----------
    model : RobotModel
        Kinematics for the Cartesian paths (IK) and the endpoint trajectory (FK).
    limits : GeneratorLimits
    profile : str
        One of :data:`PROFILES`, for rest-to-rest joint moves and the path parameter of the
        lines.
    ik_period : float
        Spacing of the IK samples along a line (s).
    max_jump : float
        Largest joint change between IK samples (rad).
    ik_tol : float
        IK tolerance (m and rad).
    resync_tolerance : float
        When the measured position is farther than this (rad, any joint) from the commanded
        one, the controller is not following the plan (it aborted on a tolerance, or another
        controller commands the arm): the next plan starts from the measured position at
        rest.
    """

    def __init__(self, model, limits, profile='scurve', ik_period=0.01, max_jump=0.2,
                 ik_tol=1e-6, resync_tolerance=0.1):
        if profile not in PROFILES:
            raise InputError(f'profile {profile!r}; expected one of {PROFILES}')
        n = model.nq
        if limits.velocity.shape != (n,):
            raise DimensionError(f'limits have {limits.velocity.size} joints; the model has {n}')
        self.model, self.limits, self.profile = model, limits, profile
        self.ik_period, self.max_jump, self.ik_tol = float(ik_period), float(max_jump), \
            float(ik_tol)
        self.resync_tolerance = float(resync_tolerance)
        self.n = n
        self.plan = None
        self._rest = None   # position held without a plan

    def reset(self):
        self.plan = None
        self._rest = None

    def commanded(self, t):
        """Commanded (q, qd, qdd) at ``t`` (s), or None before the first plan or measurement."""
        if self.plan is not None:
            return self.plan.sample(t)
        if self._rest is None:
            return None
        return self._rest.copy(), np.zeros(self.n), np.zeros(self.n)

    def start_state(self, t, q_measured, t_measured=None):
        """The state the next plan starts from at ``t`` (s) given the q (rad) measured at
        ``t_measured`` (s, default ``t``): the commanded state at ``t``, unless the measured
        position is farther than ``resync_tolerance`` from the commanded one at
        ``t_measured`` (then the measured position, at rest)."""
        q_measured = np.asarray(q_measured, dtype=float)
        if self._rest is None and self.plan is None:
            self._rest = q_measured.copy()
        t_measured = t if t_measured is None else t_measured
        if np.max(np.abs(self.commanded(t_measured)[0] - q_measured)) > self.resync_tolerance:
            return q_measured.copy(), np.zeros(self.n), np.zeros(self.n)
        return self.commanded(t)

    @staticmethod
    def _moving(qd, qdd):
        return bool(np.any(np.abs(qd) > REST_TOL) or np.any(np.abs(qdd) > REST_TOL))

    def _come_to_rest(self, q, qd, qdd):
        """[] at rest; else the quintic to the stopping point as a first piece."""
        if not self._moving(qd, qdd):
            return [], q
        stop = from_moving_state(q, qd, qdd, stopping_point(q, qd, self.limits), self.limits)
        return [_JointPiece(stop, 0.0)], stop.sample(stop.duration)[0]

    def plan_joints(self, t, q_measured, waypoints, t_measured=None, through=False):
        """Plan through joint ``waypoints`` (k, n) rad from the commanded state at ``t`` (s);
        ``q_measured`` at ``t_measured`` (see :meth:`start_state`).

        ``through``: pass the waypoints without stopping (a via path): from rest (a moving
        start first comes to rest at its stopping point) the quintic spline of
        :func:`~robolab_ros.trajectories.via.timed_via_spline` through every waypoint, at
        rest at the last, within the velocity, acceleration, jerk and position limits
        (``PlanRejected`` when it would leave the position limits between two waypoints).
        Otherwise each waypoint is reached at rest.

        Returns the :class:`Plan` (not yet active: :meth:`accept` it)."""
        w = np.atleast_2d(np.asarray(waypoints, dtype=float))
        if w.shape[1] != self.n or not np.all(np.isfinite(w)):
            raise PlanRejected(f'joint path has shape {w.shape} or non-finite values; expected '
                               f'finite (k, {self.n}) rad')
        q, qd, qdd = self.start_state(t, q_measured, t_measured)
        if through:
            pieces, q = self._come_to_rest(q, qd, qdd)
            return self._via_plan(t, pieces, np.vstack([q, w]), f'via path through {len(w)} '
                                  'waypoint(s)')
        pieces, t0 = [], 0.0
        for i, goal in enumerate(w):
            if i == 0 and self._moving(qd, qdd):
                prof = from_moving_state(q, qd, qdd, goal, self.limits)
            else:
                prof = rest_to_rest(self.profile, q, goal, self.limits)
            pieces.append(_JointPiece(prof, t0))
            t0 += prof.duration
            q, qd, qdd = goal, np.zeros(self.n), np.zeros(self.n)
        return Plan(t, pieces, f'joint path through {len(w)} waypoint(s), {t0:.3f} s')

    def _via_plan(self, t, pieces, vias, what):
        """A plan of ``pieces`` (a stop, or nothing) then the via spline through ``vias``."""
        lim, m = self.limits, self.model
        try:
            spline = timed_via_spline(vias, lim.velocity, lim.acceleration, lim.jerk,
                                      lower=m.lower, upper=m.upper, joint_names=m.joint_names)
        except InputError as exc:      # LimitViolation included
            raise PlanRejected(f'{what}: {exc}') from exc
        t0 = pieces[-1].duration if pieces else 0.0
        pieces.append(_JointPiece(spline, t0))
        return Plan(t, pieces, f'{what}, {t0 + spline.duration:.3f} s')

    def _line(self, T_a, T_b, duration=None):
        (v, a, j), (w, dw, ddw) = self.limits.linear, self.limits.angular
        return CartesianLine(T_a, T_b, profile=self.profile, duration=duration, v_max=v,
                             a_max=a, j_max=j, w_max=w, dw_max=dw, ddw_max=ddw)

    def _line_piece(self, T_a, T_b, q_seed, t0):
        """A line with its joint spline, slowed down until the joint limits hold."""
        line = self._line(T_a, T_b)
        lim = self.limits
        for _ in range(6):
            tk = line.sample_times(self.ik_period)
            path = ik_along_path(self.model, line, q_seed, self.ik_period,
                                 max_jump=self.max_jump, tol=self.ik_tol, max_iter=100)
            if not path.success:
                f = path.first_failure()
                raise PlanRejected(f'the line to {np.round(T_b[:3, 3], 4).tolist()} m fails '
                                   f'IK: {f.message}')
            if len(tk) < 6:    # too short to spline: a hold of the end configuration
                tk = np.linspace(0.0, line.duration, 6)
                qk = np.array([path.q[0] + (path.q[-1] - path.q[0]) * x / line.duration
                               for x in tk]) if line.duration > 0 else np.tile(path.q[-1],
                                                                               (6, 1))
            else:
                qk = path.q
            zero = np.zeros(self.n)
            spline = make_interp_spline(tk, qk, k=5, axis=0,
                                        bc_type=([(1, zero), (2, zero)], [(1, zero), (2, zero)]))
            tt = np.linspace(0.0, line.duration, 4 * len(tk))
            k_v = float(np.max(np.abs(spline(tt, 1)) / lim.velocity))
            k_a = float(np.sqrt(np.max(np.abs(spline(tt, 2)) / lim.acceleration)))
            k = max(k_v, k_a)
            if k <= 1.0:
                return _CartesianPiece(line, spline, t0), qk[-1]
            line = self._line(T_a, T_b, duration=line.duration * k * 1.05)
        raise PlanRejected(f'the line to {np.round(T_b[:3, 3], 4).tolist()} m needs joint '
                           f'speeds beyond the limits even when slowed down {k:.3g} times more')

    def plan_poses(self, t, q_measured, poses, t_measured=None):
        """Plan straight lines from the commanded endpoint pose through ``poses`` (each 4x4,
        base frame) at ``t`` (s). Returns the :class:`Plan` (not yet active)."""
        q, qd, qdd = self.start_state(t, q_measured, t_measured)
        pieces, q = self._come_to_rest(q, qd, qdd)
        t0 = pieces[0].duration if pieces else 0.0
        T_a = self.model.fk(q)
        for T_b in poses:
            piece, q = self._line_piece(T_a, np.asarray(T_b, dtype=float), q, t0)
            pieces.append(piece)
            t0 += piece.duration
            T_a = np.asarray(T_b, dtype=float)
        return Plan(t, pieces, f'{len(poses)} straight line(s), {t0:.3f} s')

    def accept(self, plan):
        """Make ``plan`` the commanded motion."""
        self.plan = plan
