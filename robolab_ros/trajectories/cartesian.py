"""Cartesian straight-line trajectories (L8, 8.1) and IK at every sample.

The endpoint moves on the straight segment from ``p_start`` to ``p_end``; the orientation
turns from ``R_start`` to ``R_end`` about one fixed axis, by SLERP (8.27) or by the
axis-angle orientation error (8.14)-(8.21). One scalar path parameter ``s(t)`` in [0, 1],
timed by any joint-space profile (cubic, quintic, trapezoidal, S-curve), drives both, so
position and orientation start and finish together.

"IK is needed at every point along a path [...] Joint or workspace violations are possible
and the IK solutions should be checked" (L8): :func:`ik_along_path` solves IK at every
sample, seeded with the previous solution, and reports unreachable samples, joint-limit
violations and joint jumps larger than a threshold, each with its sample index.

Example
-------
>>> import numpy as np
>>> T0, T1 = np.eye(4), np.eye(4)
>>> T1[:3, 3] = [0.3, 0.0, 0.4]
>>> line = CartesianLine(T0, T1, profile='quintic', duration=2.0)
>>> pose, twist, _ = line.sample(1.0)
>>> pose[:3, 3].round(6).tolist(), twist[:3].round(6).tolist()   # halfway, 15/8 * 0.5 m/s
([0.15, 0.0, 0.2], [0.28125, 0.0, 0.375])
"""

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from robolab_ros import rotations
from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.profiles import (HOLD_DURATION, CubicProfile,
                                               PiecewisePolynomial, QuinticProfile,
                                               TrapezoidalProfile, Trajectory,
                                               positive_duration)
from robolab_ros.trajectories.scurve import SCurveProfile

PROFILES = ('cubic', 'quintic', 'trapezoidal', 'scurve')
ORIENTATIONS = ('slerp', 'axis_angle', 'cross')


class CartesianPathError(InputError):
    """IK along a Cartesian path failed; ``failures`` holds every :class:`PathFailure`."""

    def __init__(self, message, failures=()):
        super().__init__(message)
        self.failures = tuple(failures)


def _limit_ratio(limit, amount, name):
    """Limit on s of a quantity that covers ``amount`` over s in [0, 1]."""
    if limit is None:
        return np.inf
    lim = float(limit)
    if not np.isfinite(lim) or lim <= 0:
        raise InputError(f'{name} must be a positive number; got {limit}')
    return lim / amount if amount > 0 else np.inf


class CartesianLine:
    """Straight-line position and single-axis orientation change between two poses.

    Parameters
    ----------
    T_start, T_end : array (4, 4)
        Start and end pose of the endpoint in the base frame (m, rotation matrix).
    profile : {'cubic', 'quintic', 'trapezoidal', 'scurve'} or PiecewisePolynomial
        How the path parameter s goes from 0 to 1 (rest to rest); or a ready 1-DoF profile
        of s from 0 to 1.
    duration : float, optional
        T (s). Without limits the profile is stretched to it; with limits it must be at least
        the minimum time (cubic and quintic are then built for the minimum).
    v_max, a_max, j_max : float, optional
        Linear speed (m/s), acceleration (m/s^2), jerk (m/s^3) limits along the line.
    w_max, dw_max, ddw_max : float, optional
        Angular speed (rad/s), acceleration, jerk limits of the orientation change.
    orientation : {'slerp', 'axis_angle', 'cross'}
        ``'slerp'``: R(s) from SLERP (8.27) of the end quaternions (any pair of
        orientations). ``'axis_angle'``: R(s) = R(r, s theta) R_start with r, theta from the
        error (8.14), (8.15) ``R_end R_start^T``; valid only for theta < pi/2.
        ``'cross'``: the same rotation, the error from (8.18), valid under (8.19)-(8.21).
        An invalid orientation error raises :class:`InputError` with the reason.

    Attributes
    ----------
    s_profile : PiecewisePolynomial
        s(t), 1-DoF.
    duration : float
    length : float
        |p_end - p_start| (m).
    angle : float
        Rotation angle from R_start to R_end (rad, in [0, pi]).
    axis : ndarray (3,)
        Rotation axis in the base frame (unit; (1, 0, 0) when the angle is 0).
    orientation_check : rotations.OrientationError
        The error between the end orientations with the chosen method ((8.14) for slerp).
    """

    def __init__(self, T_start, T_end, *, profile='quintic', duration=None, v_max=None,
                 a_max=None, j_max=None, w_max=None, dw_max=None, ddw_max=None,
                 orientation='slerp'):
        T0 = rotations.validate_transform(T_start, name='T_start')
        T1 = rotations.validate_transform(T_end, name='T_end')
        if orientation not in ORIENTATIONS:
            raise InputError(f'orientation must be one of {ORIENTATIONS}; got {orientation!r}')
        self.p_start, self.p_end = T0[:3, 3].copy(), T1[:3, 3].copy()
        self.R_start, self.R_end = T0[:3, :3].copy(), T1[:3, :3].copy()
        self.orientation = orientation
        self.length = float(np.linalg.norm(self.p_end - self.p_start))
        method = 'cross' if orientation == 'cross' else 'axis_angle'
        err = rotations.orientation_error(self.R_end, self.R_start, method=method)
        self.orientation_check = err
        if orientation != 'slerp' and not err.valid:
            raise InputError(f'orientation {orientation!r}: the error between R_start and '
                             f'R_end is not valid: {err.reason}; use orientation=\'slerp\'')
        axis, angle = rotations.matrix_to_axis_angle(self.R_end @ self.R_start.T)
        self.axis, self.angle = np.asarray(axis, dtype=float), float(angle)
        self._q0 = rotations.quat_from_matrix(self.R_start)
        self._q1 = rotations.quat_from_matrix(self.R_end)
        self.s_profile = self._make_s(profile, duration, (v_max, a_max, j_max),
                                      (w_max, dw_max, ddw_max))
        self.duration = self.s_profile.duration

    def _make_s(self, profile, duration, lin, ang):
        if isinstance(profile, PiecewisePolynomial):
            if profile.n_joints != 1:
                raise DimensionError(f'profile has {profile.n_joints} joints; expected a 1-DoF '
                                     'profile of s from 0 to 1')
            ends = [profile.sample(0.0)[0], profile.sample(profile.duration)[0]]
            if not np.allclose(np.ravel(ends), [0.0, 1.0], atol=1e-9):
                s0, s1 = (float(x) for x in np.ravel(ends))
                raise InputError(f'profile must take s from 0 to 1; it goes from {s0:.6g} '
                                 f'to {s1:.6g}')
            return profile
        if profile not in PROFILES:
            raise InputError(f'profile must be one of {PROFILES} or a PiecewisePolynomial; '
                             f'got {profile!r}')
        names = (('v_max', 'a_max', 'j_max'), ('w_max', 'dw_max', 'ddw_max'))
        s_lim = [min(_limit_ratio(lin[k], self.length, names[0][k]),
                     _limit_ratio(ang[k], self.angle, names[1][k])) for k in range(3)]
        given = [any(x is not None for x in (lin[k], ang[k])) for k in range(3)]
        if self.length == 0.0 and self.angle == 0.0:   # no motion: hold for the duration
            return QuinticProfile(0.0, 1.0, positive_duration(duration)
                                  if duration is not None else HOLD_DURATION)
        sv, sa, sj = (x if np.isfinite(x) else None for x in s_lim)
        if profile == 'scurve':
            if sv is None or sa is None or sj is None:
                if duration is None or any(given):
                    raise InputError('the S-curve needs linear or angular velocity, '
                                     'acceleration and jerk limits (v_max, a_max, j_max or '
                                     'w_max, dw_max, ddw_max), or a duration alone')
                # a duration alone: seven segments of equal length (v, a, j = 2, 8, 64 for
                # a unit move take 0.875 s, 0.125 s each), stretched to the duration
                base = SCurveProfile(0.0, 1.0, 2.0, 8.0, 64.0)
                return base.time_scaled(positive_duration(duration) / base.duration)
            return SCurveProfile(0.0, 1.0, sv, sa, sj, duration=duration)
        if profile == 'trapezoidal':
            if sv is not None and sa is not None:
                return TrapezoidalProfile(0.0, 1.0, duration=duration, v_max=sv, a_max=sa)
            if duration is None:
                raise InputError('the trapezoidal profile needs velocity and acceleration '
                                 'limits or a duration')
            return TrapezoidalProfile(0.0, 1.0, duration=duration, a_max=sa)
        cls = CubicProfile if profile == 'cubic' else QuinticProfile
        if sv is None and sa is None and sj is None and duration is not None:
            return cls(0.0, 1.0, positive_duration(duration))
        if sv is None or sa is None:
            raise InputError(f'the {profile} profile needs a duration alone, or velocity and '
                             'acceleration limits (v_max and a_max, or w_max and dw_max)')
        p = cls.from_limits(0.0, 1.0, sv, sa, j_max=sj)
        if duration is not None:
            T = positive_duration(duration)
            if T < p.duration * (1 - 1e-9):
                raise InputError(f'duration {T:.6g} s is shorter than the minimum '
                                 f'{p.duration:.6g} s of the {profile} profile for these limits')
            p = cls(0.0, 1.0, T)
        return p

    def path_parameter(self, t):
        """s, ds/dt, d2s/dt2 at ``t`` (s), clamped to [0, duration]."""
        return self.s_profile.sample(t)

    def pose_at_s(self, s):
        """Pose(s) (4, 4) or (N, 4, 4) on the path at parameter ``s`` in [0, 1]."""
        s = np.asarray(s, dtype=float)
        sa = np.atleast_1d(s)
        p = self.p_start + sa[:, None] * (self.p_end - self.p_start)
        if self.orientation == 'slerp':
            R = rotations.quat_to_matrix(rotations.slerp(self._q0, self._q1, np.clip(sa, 0, 1)))
            R = R.reshape(-1, 3, 3)
        else:
            R = rotations.axis_angle_to_matrix(self.axis, sa * self.angle) @ self.R_start
            R = R.reshape(-1, 3, 3)
        T = np.zeros((sa.size, 4, 4))
        T[:, :3, :3] = R
        T[:, :3, 3] = p
        T[:, 3, 3] = 1.0
        return T[0] if s.ndim == 0 else T

    def sample(self, t):
        """Pose, twist and twist rate at ``t`` (s).

        Returns
        -------
        T : ndarray (4, 4) or (N, 4, 4)
            Endpoint pose in the base frame.
        twist : ndarray (6,) or (N, 6)
            [v; w]: linear (m/s) and angular (rad/s) velocity in the base frame (the rows of
            the Jacobian (4.6)); w = axis * angle * ds/dt for both orientation methods.
        twist_dot : ndarray (6,) or (N, 6)
            Its time derivative (m/s^2, rad/s^2).
        """
        s, sd, sdd = self.s_profile.sample(t)
        T = self.pose_at_s(s)
        rate = np.concatenate([self.p_end - self.p_start, self.axis * self.angle])
        sd = np.asarray(sd)
        sdd = np.asarray(sdd)
        return T, sd[..., None] * rate, sdd[..., None] * rate

    def sample_times(self, dt):
        """0, dt, 2 dt, ... and the end (s)."""
        dt = float(dt)
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f'dt must be a positive number of seconds; got {dt}')
        k = int(np.floor(self.duration / dt + 1e-9))
        t = np.arange(k + 1) * dt
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        return t


# ---------------------------------------------------------------------------------------------
# IK at every sample
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PathFailure:
    """One problem at one sample of a Cartesian path.

    Attributes
    ----------
    index : int
        Sample index.
    time : float
        Sample time (s).
    kind : str
        ``'unreachable'`` (IK did not converge; ``value`` is the residual), ``'joint_limit'``
        (``value`` the joint position, rad) or ``'jump'`` (``value`` the change of the joint
        from the previous sample, or from the seed at index 0, rad).
    joint : str or None
        The joint concerned (None for unreachable).
    value : float
    message : str
    """

    index: int
    time: float
    kind: str
    joint: Optional[str]
    value: float
    message: str


@dataclass(frozen=True)
class JointPath:
    """IK solutions along a Cartesian path.

    Attributes
    ----------
    t : ndarray (N,)
        Sample times (s).
    q : ndarray (N, n)
        Joint positions (rad); rows after a stop (``stop_at_first``) are NaN.
    residual : ndarray (N,)
        IK residual of each sample.
    failures : tuple of PathFailure
        Every problem found, in sample order.
    """

    t: np.ndarray
    q: np.ndarray
    residual: np.ndarray
    failures: Tuple[PathFailure, ...]

    @property
    def success(self):
        """True when every sample was reachable, inside the limits and without a jump."""
        return not self.failures

    def first_failure(self, kind=None):
        """The first failure (of ``kind`` if given), or None."""
        for f in self.failures:
            if kind is None or f.kind == kind:
                return f
        return None

    def raise_for_failure(self):
        """Raise :class:`CartesianPathError` with the first failure's message if any."""
        if self.failures:
            more = len(self.failures) - 1
            extra = f' (and {more} more problems)' if more else ''
            raise CartesianPathError(self.failures[0].message + extra, self.failures)
        return self

    def trajectory(self):
        """The joint path as a :class:`Trajectory`, qd and qdd by finite differences."""
        if not self.success:
            self.raise_for_failure()
        qd = np.gradient(self.q, self.t, axis=0) if len(self.t) > 1 else np.zeros_like(self.q)
        qdd = np.gradient(qd, self.t, axis=0) if len(self.t) > 1 else np.zeros_like(self.q)
        return Trajectory(self.t, self.q, qd, qdd)


def ik_along_path(model, path, q_seed, dt, *, max_jump=0.2, position_only=False,
                  stop_at_first=False, limit_tol=1e-9, ik_solver=None, **ik_options):
    """Solve IK at every sample of ``path`` and check the solutions (L8).

    Each sample is seeded with the previous solution (the first with ``q_seed``), so a
    continuous path gives a continuous joint path unless the IK has to change branch.

    Parameters
    ----------
    model : RobotModel
        The robot (``joint_names``, ``lower``, ``upper``, ``fk``, ``jacobian``).
    path : CartesianLine
        Anything with ``sample_times(dt)`` and ``pose_at_s`` / ``sample(t)`` giving poses.
    q_seed : array (n,)
        Current joint positions (rad); the first sample's jump is measured from it.
    dt : float
        Sample period (s).
    max_jump : float
        Largest allowed change of any joint between consecutive samples (rad).
    position_only : bool
        Solve for the position of the endpoint only.
    stop_at_first : bool
        Stop at the first failure (a quick reachability check); later rows are NaN.
    limit_tol : float
        Tolerance on the joint limits (rad).
    ik_solver : callable, optional
        ``solve_ik(model, T_target, q_seed, position_only=..., **ik_options)`` returning an
        object with ``q``, ``success``, ``residual``, ``iterations``; default
        :func:`robolab_ros.manipulator.ik.solve_ik`, called with ``seeds=0`` (only the
        previous solution as the initial guess, so the IK does not hop to another branch)
        unless ``seeds`` is given in ``ik_options``.
    **ik_options
        Passed to the solver (``max_iter``, ``tol``, ``seeds``, ``lower``, ``upper``, ...).

    Returns
    -------
    JointPath
    """
    if ik_solver is None:
        from robolab_ros.manipulator.ik import solve_ik as ik_solver
        ik_options.setdefault('seeds', 0)
    names = tuple(model.joint_names)
    n = len(names)
    seed = np.asarray(q_seed, dtype=float)
    if seed.shape != (n,):
        raise DimensionError(f'q_seed has shape {seed.shape}; expected ({n},) for joints '
                             f'{list(names)}')
    if not np.all(np.isfinite(seed)):
        raise InputError(f'q_seed must be finite; got {seed.tolist()} rad')
    max_jump = float(max_jump)
    if not np.isfinite(max_jump) or max_jump <= 0:
        raise InputError(f'max_jump must be a positive angle in rad; got {max_jump}')
    t = path.sample_times(dt)
    poses = path.sample(t)[0]
    q = np.full((t.size, n), np.nan)
    residual = np.full(t.size, np.nan)
    failures = []
    lower, upper = np.asarray(model.lower, float), np.asarray(model.upper, float)
    prev = seed
    for k, T_k in enumerate(poses):
        res = ik_solver(model, T_k, prev, position_only=position_only, **ik_options)
        qk = np.asarray(res.q, dtype=float)
        q[k], residual[k] = qk, float(res.residual)
        found = []
        if not bool(res.success):
            found.append(PathFailure(
                k, float(t[k]), 'unreachable', None, float(res.residual),
                f'sample {k} (t = {t[k]:.4g} s, p = {np.round(T_k[:3, 3], 4).tolist()} m) is '
                f'unreachable: IK residual {float(res.residual):.3g} after {res.iterations} '
                'iterations'))
        else:
            below, above = qk < lower - limit_tol, qk > upper + limit_tol
            for j in np.flatnonzero(below | above):
                bound = lower[j] if below[j] else upper[j]
                found.append(PathFailure(
                    k, float(t[k]), 'joint_limit', names[j], float(qk[j]),
                    f'sample {k} (t = {t[k]:.4g} s): joint {names[j]} = {qk[j]:.4g} rad is '
                    f'{"below" if below[j] else "above"} its limit {bound:.4g} rad'))
            step = np.abs(qk - prev)
            j = int(np.argmax(step))
            if step[j] > max_jump:
                found.append(PathFailure(
                    k, float(t[k]), 'jump', names[j], float(qk[j] - prev[j]),
                    f'sample {k} (t = {t[k]:.4g} s): joint {names[j]} jumps by '
                    f'{qk[j] - prev[j]:.4g} rad from the previous '
                    f'{"sample" if k else "seed"} (threshold {max_jump:.4g} rad)'))
            prev = qk
        failures.extend(found)
        if found and stop_at_first:
            q[k + 1:] = np.nan
            break
    return JointPath(t, q, residual, tuple(failures))
