"""Endpoint (Cartesian) control of a manipulator: the four laws of L3 with null-space tasks.

The endpoint pose error is 6-D, ``e = [p_r - p; e_O]`` with ``e_O`` the orientation error
(8.14) of :func:`robolab_ros.rotations.orientation_error`; velocities are twists ``[v; w]``
in the base frame (the rows of the LOCAL_WORLD_ALIGNED Jacobian (4.6)). The laws, by mode and
motor type (3.3):

=====================  ===========================  ===========================================
mode                   position-controlled robot    torque-controlled robot
                       (position/velocity command)  (effort command)
=====================  ===========================  ===========================================
endpoint_position      (3.4): xd_c = xd_r + Kp e,    (3.5): F = K e + D (xd_r - xd),
                       qd = J^+_DLS xd_c (4.15)      tau = J^T F + tau_dyn (6.6), (6.7)
endpoint_force         (3.7) corrected:              (3.6): F = F_r + K_F (F_r - F_m) - D_F xd,
                       xd = K_F (F_r - F_m),         tau = J^T F + tau_dyn
                       qd = J^+_DLS xd
=====================  ===========================  ===========================================

Additions a running robot needs, each documented where it acts:

- the position laws track a moving reference: the reference twist ``xd_r`` feeds forward
  ((3.8) is the constant-reference case xd_r = 0), and the impedance damps the velocity
  error ``xd_r - xd`` ((6.7) is again the case xd_r = 0);
- the force laws act on the *force axes* (a selection S of the six base-frame axes, default
  z only); the other axes follow the reference pose with the position law of the same motor
  type (hybrid force/position control, Raibert & Craig 1981), so the arm stays defined in
  the directions where no force is asked. Selecting all six axes gives the notes' laws;
- ``tau_dyn`` (6.6) is G(q) (``dynamics='gravity'``) or M(q) qdd_r + C(q, qd) qd + G(q) with
  qdd_r = J^+_DLS (xdd_r - Jdot qd) the joint acceleration of the reference
  (``dynamics='full'``, pinocchio's RNEA), or zero (``'none'``);
- singularity robustness (4.3): every J^+ is the damped least-squares inverse (4.13), (4.15)
  with the adaptive damping of :func:`robolab_ros.manipulator.inverses.adaptive_damping`; the
  commanded task velocity is limited in norm (linear and angular), the task force in norm,
  and the joint velocity scaled uniformly (its direction kept) so that no joint exceeds its
  limit;
- the redundant DoF: kinematic null space (5.1) qd += (I - J^+ J) qd_N for the velocity laws,
  dynamic null space (6.12) tau += (I - J^T Jbar^T) tau_N for the torque laws, with
  qd_N = k_N g(q) and tau_N = M (K_N g(q) - D_N qd); g(q) is the selected secondary task
  (posture, joint-limit avoidance, manipulability). The torque laws always damp the null
  space (D_N), since the Cartesian damping D cannot see null-space motion.

Pure numpy / pinocchio: the ``endpoint_controller`` node converts messages and calls
:meth:`EndpointController.update` once per joint state.
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pinocchio as pin

from robolab_ros import rotations
from robolab_ros.errors import DimensionError, InputError, check_finite
from robolab_ros.manipulator.inverses import DLSParams, adaptive_damping
from robolab_ros.manipulator.task_priority import (joint_limit_avoidance_velocity,
                                                   manipulability_gradient)

MODES = ('joint', 'endpoint_position', 'endpoint_force')
INTERFACES = ('position', 'velocity', 'effort')
DYNAMICS = ('none', 'gravity', 'full')
NULL_SPACE_TASKS = ('none', 'posture', 'joint_limits', 'manipulability')


# ------------------------------------------------------------------------------------------
# small pieces: pose error, wrenches, saturation, DLS with null space
# ------------------------------------------------------------------------------------------

def pose_error(T_ref, T):
    """6-D endpoint error e = [p_r - p; e_O] in the base frame, m and dimensionless.

    ``e_O = r sin(theta)`` of ``R_ref R^T`` (8.14), (8.15).

    Parameters
    ----------
    T_ref, T : array_like (4, 4)
        Reference and measured endpoint pose in the base frame.

    Returns
    -------
    e : ndarray (6,)
    orientation : rotations.OrientationError
        Its ``valid`` flag is False for errors of pi/2 or more, where ``r sin(theta)``
        shrinks again (the error still points the right way, with less pull).

    Examples
    --------
    >>> T = np.eye(4); T_ref = np.eye(4); T_ref[:3, :3] = rotations.rot_z(0.5)
    >>> T_ref[:3, 3] = [0.1, 0.0, 0.0]
    >>> np.round(pose_error(T_ref, T)[0], 6).tolist()
    [0.1, 0.0, 0.0, 0.0, 0.0, 0.479426]
    """
    T_ref = _mat('T_ref', T_ref, (4, 4))
    T = _mat('T', T, (4, 4))
    err = rotations.orientation_error(T_ref[:3, :3], T[:3, :3])
    return np.concatenate([T_ref[:3, 3] - T[:3, 3], err.e]), err


def wrench_on_environment(T_base_sensor, p_endpoint, force_sensor, torque_sensor):
    """The wrench the endpoint exerts on the environment, base frame, about the endpoint.

    A wrist force/torque sensor reports the wrench the environment exerts on the tool, in
    its own frame and about its own origin (after gravity compensation and bias removal, as
    a real sensor's driver publishes it). The endpoint laws need its reaction, the wrench
    the robot applies: ``F_m = -[R f_s; R m_s + (p_s - p_e) x R f_s]`` (force N, moment N m
    about the endpoint ``p_e``).

    Parameters
    ----------
    T_base_sensor : array_like (4, 4)
        Sensor frame pose in the base frame.
    p_endpoint : array_like (3,)
        Endpoint position in the base frame, m.
    force_sensor, torque_sensor : array_like (3,)
        The sensor reading in its frame, N and N m.

    Examples
    --------
    The environment pushes the tool up with 10 N, 0.1 m below the sensor's origin (a
    sensor frame aligned with the base frame):

    >>> T = np.eye(4); T[:3, 3] = [0.0, 0.0, 0.5]
    >>> np.round(wrench_on_environment(T, [0.0, 0.0, 0.4], [0, 0, 10], [0, 0, 0]), 9).tolist()
    [-0.0, -0.0, -10.0, -0.0, -0.0, -0.0]
    """
    T = _mat('T_base_sensor', T_base_sensor, (4, 4))
    p_e = _vec('p_endpoint', p_endpoint, 3)
    f = T[:3, :3] @ _vec('force_sensor', force_sensor, 3)
    m = T[:3, :3] @ _vec('torque_sensor', torque_sensor, 3)
    m_e = m + np.cross(T[:3, 3] - p_e, f)
    return -np.concatenate([f, m_e])


def limit_norm(v, limit):
    """``v`` scaled down to norm ``limit`` if longer; returns (v, scaled?)."""
    n = float(np.linalg.norm(v))
    if n > limit:
        return v * (limit / n), True
    return v, False


def limit_twist(twist, max_linear, max_angular):
    """Twist [v; w] with |v| <= max_linear (m/s) and |w| <= max_angular (rad/s), each by
    scaling; returns (twist, limited?)."""
    v, a = limit_norm(twist[:3], max_linear)
    w, b = limit_norm(twist[3:], max_angular)
    return np.concatenate([v, w]), a or b


def scale_to_joint_limits(qdot, limit):
    """qdot scaled uniformly so that |qdot_i| <= limit_i; returns (qdot, scale <= 1).

    Uniform scaling keeps the direction, so the endpoint still moves along the commanded
    twist, only slower (the singularity-robust choice of 4.3; clipping each joint would
    bend the path).
    """
    ratio = float(np.max(np.abs(qdot) / limit))
    if ratio > 1.0:
        return qdot / ratio, 1.0 / ratio
    return qdot, 1.0


def dls_with_null_space(J, xdot, qdot_n=None, dls=DLSParams(), svd=None):
    """qd = J^+_DLS xd + (I - J^+ J) qd_N: (4.15) with the kinematic null space (5.1).

    J^+_DLS = J^T (J J^T + lambda I)^-1 (4.13) with lambda from :func:`adaptive_damping` of
    the smallest singular value; the projector uses the exact pseudo-inverse from the same
    SVD (directions below 1e-10 sigma_max dropped), an orthogonal projector that never moves
    the endpoint to first order, whatever the damping.

    Parameters
    ----------
    J : ndarray (m, n)
        Task Jacobian, m <= n.
    xdot : ndarray (m,)
        Task velocity.
    qdot_n : ndarray (n,), optional
        Secondary joint velocity, rad/s.
    dls : DLSParams
    svd : tuple (U, s, Vt), optional
        ``np.linalg.svd(J, full_matrices=False)`` if already computed.

    Returns
    -------
    qdot : ndarray (n,)
    lam : float
        The damping used, units of J^2.
    sigma_min : float
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False) if svd is None else svd
    lam = adaptive_damping(s[-1], dls)
    if s[-1] <= 1e-12 * s[0] and lam == 0.0:
        raise InputError(f'J is singular (sigma_min {s[-1]:.3e}) and lambda_max is 0: '
                         f'no damped solution; give DLSParams a lambda_max > 0')
    qdot = Vt.T @ ((s / (s * s + lam)) * (U.T @ xdot))       # J^T (J J^T + lam I)^-1 xd
    if qdot_n is not None:
        Vr = Vt[s > 1e-10 * s[0]]
        qdot = qdot + qdot_n - Vr.T @ (Vr @ qdot_n)
    return qdot, lam, float(s[-1])


def dls_acceleration(J, a, dls=DLSParams(), svd=None):
    """qdd = J^+_DLS a (4.13), the joint acceleration that realises task acceleration a."""
    return dls_with_null_space(J, a, None, dls, svd)[0]


def dynamic_null_space_torque(J, M, tau_n, rcond=1e-10):
    """(I - J^T Jbar^T) tau_N (6.12), (6.13), N m: a torque that causes no endpoint
    acceleration.

    The per-tick form of :func:`robolab_ros.manipulator.task_dynamics.dynamic_null_space_projector`
    (the same matrix, applied to one vector): with M = L L^T and Jw = J L^-T,
    I - J^T Jbar^T = L (I - Jw^+ Jw) L^-1, the projector from the SVD of Jw (rank from
    ``rcond``), so that J M^-1 (I - J^T Jbar^T) vanishes to rounding even near a
    singularity.

    Parameters
    ----------
    J : ndarray (m, n)
    M : ndarray (n, n)
        Joint-space inertia, symmetric positive definite, kg m^2.
    tau_n : ndarray (n,)
        Null-space torque before projection, N m.
    """
    L = np.linalg.cholesky(M)
    Jw = np.linalg.solve(L, J.T).T                           # J L^-T
    _, s, Vt = np.linalg.svd(Jw, full_matrices=False)
    Vr = Vt[s > rcond * s[0]]
    x = np.linalg.solve(L, tau_n)                            # L^-1 tau_N
    return L @ (x - Vr.T @ (Vr @ x))


# ------------------------------------------------------------------------------------------
# the reference: timed Cartesian points
# ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CartesianReference:
    """Reference pose T (4x4, base frame), twist [v; w] (m/s, rad/s) and its rate (m/s^2,
    rad/s^2) at one instant."""

    T: np.ndarray
    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(6))

    @classmethod
    def hold(cls, T):
        """Stand still at pose T."""
        return cls(np.array(T, dtype=float), np.zeros(6), np.zeros(6))


class EndpointTrajectory:
    """Timed endpoint points (the content of a MultiDOFJointTrajectory) sampled at any time.

    Between points the position is a cubic Hermite curve through the points' positions and
    linear velocities, the orientation a cubic Hermite of the rotation vector from the
    segment's first orientation with the angular velocities as slopes; without velocities
    both are linear: positions, and orientations by SLERP (8.27). Twist and acceleration are
    linear interpolations (without given twists the twist is the slope of the
    interpolation). Before the first point the
    trajectory holds it; after the last one it holds the last pose at rest.

    Parameters
    ----------
    times : array_like (N,)
        Times from the trajectory start, s, strictly increasing, >= 0.
    poses : array_like (N, 4, 4)
        Endpoint poses in the base frame.
    twists, accels : array_like (N, 6), optional
        [v; w] in the base frame, m/s and rad/s (and their rates).
    """

    def __init__(self, times, poses, twists=None, accels=None):
        t = check_finite('times', times)
        if t.ndim != 1 or t.size == 0:
            raise DimensionError(f'times has shape {t.shape}; expected (N,) with N >= 1')
        if t[0] < 0:
            raise InputError(f'times must be >= 0 s (time from start); times[0] = {t[0]}')
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise InputError(f'times must increase strictly; times[{k}] = {t[k]} s, '
                             f'times[{k + 1}] = {t[k + 1]} s')
        n = t.size
        P = check_finite('poses', poses)
        if P.shape != (n, 4, 4):
            raise DimensionError(f'poses has shape {P.shape}; expected ({n}, 4, 4)')
        for k in range(n):
            rotations.validate_transform(P[k], tol=1e-6, name=f'poses[{k}]')
        self.times = t
        self.p = P[:, :3, 3].copy()
        self.quat = np.array([rotations.quat_from_matrix(P[k, :3, :3]) for k in range(n)])
        self.has_twists = twists is not None
        self.twists = self._rows('twists', twists, n)
        self.accels = self._rows('accels', accels, n)
        if not self.has_twists:
            self.twists = self._slopes()

    @staticmethod
    def _rows(name, value, n):
        if value is None:
            return np.zeros((n, 6))
        arr = check_finite(name, value)
        if arr.shape != (n, 6):
            raise DimensionError(f'{name} has shape {arr.shape}; expected ({n}, 6)')
        return arr.copy()

    def _slopes(self):
        """Piecewise-constant twists of the linear/SLERP interpolation (segment k's slope on
        point k; the last point at rest)."""
        tw = np.zeros((self.times.size, 6))
        for k in range(self.times.size - 1):
            dt = self.times[k + 1] - self.times[k]
            R0 = rotations.quat_to_matrix(self.quat[k])
            R1 = rotations.quat_to_matrix(self.quat[k + 1])
            tw[k, :3] = (self.p[k + 1] - self.p[k]) / dt
            tw[k, 3:] = rotations.rotation_vector(R1 @ R0.T) / dt
        return tw

    @property
    def duration(self):
        return float(self.times[-1])

    def sample(self, t):
        """:class:`CartesianReference` at ``t`` s from the trajectory start."""
        t = float(t)
        ts = self.times
        if t <= ts[0] or ts.size == 1:
            k = 0 if t <= ts[0] else ts.size - 1
            T = rotations.make_transform(rotations.quat_to_matrix(self.quat[k]), self.p[k])
            at_rest = t >= ts[-1] or k == 0 and t < ts[0]
            if at_rest:
                return CartesianReference.hold(T)
            return CartesianReference(T, self.twists[k].copy(), self.accels[k].copy())
        if t >= ts[-1]:
            T = rotations.make_transform(rotations.quat_to_matrix(self.quat[-1]), self.p[-1])
            return CartesianReference.hold(T)
        k = int(np.searchsorted(ts, t, side='right')) - 1
        h = ts[k + 1] - ts[k]
        s = (t - ts[k]) / h
        p0, p1 = self.p[k], self.p[k + 1]
        if self.has_twists:
            v0, v1 = self.twists[k, :3], self.twists[k + 1, :3]
            h00, h10, h01, h11 = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s,
                                  -2 * s**3 + 3 * s**2, s**3 - s**2)
            p = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
        else:
            p = p0 + s * (p1 - p0)
        if self.has_twists:
            # the rotation vector from point k, a cubic Hermite with the angular velocities
            # as end slopes (world-frame w = d(phi)/dt to first order in phi)
            R0 = rotations.quat_to_matrix(self.quat[k])
            R1 = rotations.quat_to_matrix(self.quat[k + 1])
            phi1 = rotations.rotation_vector(R1 @ R0.T)
            w0, w1 = self.twists[k, 3:], self.twists[k + 1, 3:]
            phi = h10 * h * w0 + h01 * phi1 + h11 * h * w1
            R = rotations.rotation_from_vector(phi) @ R0
        else:
            R = rotations.quat_to_matrix(rotations.slerp(self.quat[k], self.quat[k + 1], s))
        T = rotations.make_transform(R, p)
        if self.has_twists:
            twist = (1 - s) * self.twists[k] + s * self.twists[k + 1]
        else:
            twist = self.twists[k].copy()
        accel = (1 - s) * self.accels[k] + s * self.accels[k + 1]
        return CartesianReference(T, twist, accel)


class TimedTrajectory:
    """An :class:`EndpointTrajectory` started at an absolute time ``t_start`` (s, sim time),
    optionally preceded by the pose it starts from (when its first point is later than 0)."""

    def __init__(self, trajectory, t_start, start_reference=None):
        self.t_start = float(t_start)
        if start_reference is not None and trajectory.times[0] > 0:
            trajectory = _prepend(trajectory, start_reference)
        self.trajectory = trajectory

    def sample(self, t):
        return self.trajectory.sample(float(t) - self.t_start)

    def finished(self, t):
        return float(t) - self.t_start >= self.trajectory.duration


def _prepend(traj, ref):
    times = np.concatenate([[0.0], traj.times])
    poses = [ref.T] + [rotations.make_transform(rotations.quat_to_matrix(q), p)
                       for q, p in zip(traj.quat, traj.p)]
    twists = np.vstack([np.zeros(6), traj.twists]) if traj.has_twists else None
    accels = np.vstack([np.zeros(6), traj.accels])
    return EndpointTrajectory(times, np.array(poses), twists, accels)


# ------------------------------------------------------------------------------------------
# parameters and the controller
# ------------------------------------------------------------------------------------------

def _six(name, value):
    arr = check_finite(name, value)
    if arr.ndim == 0:
        arr = np.full(6, float(arr))
    if arr.shape != (6,):
        raise DimensionError(f'{name} has {arr.size} values; expected 6 '
                             f'(x, y, z, rx, ry, rz in the base frame)')
    if np.any(arr < 0):
        raise InputError(f'{name} must be >= 0; got {arr.tolist()}')
    return arr


@dataclass(frozen=True)
class EndpointControlParams:
    """Gains and limits of :class:`EndpointController`; 6-vectors are per base-frame axis
    (x, y, z, rx, ry, rz).

    Attributes
    ----------
    mode : {'joint', 'endpoint_position', 'endpoint_force'}
        'joint': measure only (no command).
    interface : {'position', 'velocity', 'effort'}
        The robot's command interface: position/velocity = position-controlled motors
        (3.3.1), effort = torque-controlled motors (3.3.2).
    kp : (6,)
        Kp of (3.8)/(4.15), 1/s.
    stiffness, damping : (6,)
        K (N/m, N m/rad) and D (N s/m, N m s/rad) of the impedance (6.7).
    force_gain : (6,)
        K_F: dimensionless in (3.13); m/(N s) and rad/(N m s) in (3.16).
    force_damping : (6,)
        D_F of the torque force law on the force axes, N s/m, N m s/rad.
    force_axes : (6,) of bool
        The axes the force laws control (S); the others follow the reference pose.
    dynamics : {'none', 'gravity', 'full'}
        tau_dyn of (6.6).
    null_space_task : {'none', 'posture', 'joint_limits', 'manipulability'}
    null_space_gain : float
        k_N of the kinematic null space (5.1), 1/s.
    null_space_stiffness, null_space_damping : float
        K_N (1/s^2) and D_N (1/s) of the dynamic null space (6.12), times M(q).
    posture : (n,)
        Target of the 'posture' task, rad.
    max_joint_velocity : (n,)
        rad/s; the velocity laws scale qd to stay within it, the torque laws brake every
        joint that exceeds 0.8 of it (``speed_limit_damping``).
    max_joint_acceleration : (n,), optional
        rad/s^2 (default 20 max_joint_velocity): the velocity laws change qd by at most
        this per second (uniform scaling of the change), so a position-controlled motor
        is not asked for a velocity step.
    max_linear_speed, max_angular_speed : float
        Norm limits of the commanded task velocity, m/s and rad/s.
    max_force, max_torque : float
        Norm limits of the commanded task force, N and N m (torque laws).
    max_command_lead : float
        Position interface: the integrated command stays within this of the measured
        position, rad (anti-windup when the arm is blocked).
    max_tick : float
        Position interface: the command integrates qd over at most this many seconds per
        tick, so a late tick (a starved controller) does not jump the command, s.
    speed_limit_damping : float
        Torque laws: tau -= M(q) k (qd - sat(qd)), 1/s, with sat() the band +-0.8
        max_joint_velocity: a joint-speed brake that only acts beyond the band.
    dls : DLSParams
        Damped least-squares schedule (4.13)-(4.15).
    """

    mode: str
    interface: str
    kp: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    force_gain: np.ndarray
    force_damping: np.ndarray
    force_axes: np.ndarray
    posture: np.ndarray
    max_joint_velocity: np.ndarray
    max_joint_acceleration: Optional[np.ndarray] = None
    dynamics: str = 'gravity'
    null_space_task: str = 'posture'
    null_space_gain: float = 1.0
    null_space_stiffness: float = 10.0
    null_space_damping: float = 5.0
    max_linear_speed: float = 0.5
    max_angular_speed: float = 1.0
    max_force: float = 100.0
    max_torque: float = 2.0
    max_command_lead: float = 0.02
    max_tick: float = 0.01
    speed_limit_damping: float = 50.0
    dls: DLSParams = DLSParams()

    def __post_init__(self):
        for name, choices in (('mode', MODES), ('interface', INTERFACES),
                              ('dynamics', DYNAMICS), ('null_space_task', NULL_SPACE_TASKS)):
            if getattr(self, name) not in choices:
                raise InputError(f'{name} = {getattr(self, name)!r}; expected one of {choices}')
        for name in ('kp', 'stiffness', 'damping', 'force_gain', 'force_damping'):
            object.__setattr__(self, name, _six(name, getattr(self, name)))
        axes = np.asarray(self.force_axes)
        if axes.shape != (6,):
            raise DimensionError(f'force_axes has {axes.size} values; expected 6 booleans')
        object.__setattr__(self, 'force_axes', axes.astype(bool))
        posture = check_finite('posture', self.posture)
        vmax = check_finite('max_joint_velocity', self.max_joint_velocity)
        if posture.ndim != 1 or vmax.shape != posture.shape:
            raise DimensionError(f'posture and max_joint_velocity have shapes {posture.shape}, '
                                 f'{vmax.shape}; expected two equal (n,)')
        if np.any(vmax <= 0):
            raise InputError(f'max_joint_velocity must be > 0 rad/s; got {vmax.tolist()}')
        object.__setattr__(self, 'posture', posture)
        object.__setattr__(self, 'max_joint_velocity', vmax)
        amax = vmax * 20.0 if self.max_joint_acceleration is None else \
            check_finite('max_joint_acceleration', self.max_joint_acceleration)
        if amax.shape != vmax.shape or np.any(amax <= 0):
            raise InputError(f'max_joint_acceleration must hold {vmax.size} values > 0 '
                             f'rad/s^2; got {amax.tolist()}')
        object.__setattr__(self, 'max_joint_acceleration', amax)
        for name in ('null_space_gain', 'null_space_stiffness', 'null_space_damping',
                     'speed_limit_damping'):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f'{name} must be finite and >= 0; got {v}')
        for name in ('max_linear_speed', 'max_angular_speed', 'max_force', 'max_torque',
                     'max_command_lead', 'max_tick'):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise InputError(f'{name} must be finite and > 0; got {v}')

    @property
    def law(self):
        """The notes' equation of the active law: '3.4', '3.5', '3.6', '3.7' or None."""
        if self.mode == 'joint':
            return None
        torque = self.interface == 'effort'
        if self.mode == 'endpoint_position':
            return '3.5' if torque else '3.4'
        return '3.6' if torque else '3.7'


@dataclass
class EndpointCommand:
    """One tick of :class:`EndpointController`.

    Attributes
    ----------
    command : ndarray (n,) or None
        rad (position), rad/s (velocity) or N m (effort); None in 'joint' mode.
    T : ndarray (4, 4)
        Measured endpoint pose (FK), base frame.
    twist : ndarray (6,)
        Measured endpoint twist J qd, base frame.
    error : ndarray (6,)
        Pose error e = [p_r - p; e_O].
    damping : float
        DLS damping lambda used this tick (0 away from singularities).
    sigma_min : float
        Smallest singular value of J.
    limited : tuple of str
        What was limited this tick: 'task_velocity', 'joint_velocity',
        'joint_acceleration', 'task_force', 'command_lead'.
    """

    command: Optional[np.ndarray]
    T: np.ndarray
    twist: np.ndarray
    error: np.ndarray
    damping: float = 0.0
    sigma_min: float = float('nan')
    limited: tuple = ()


class EndpointController:
    """The laws (3.4)-(3.7) with DLS, null-space tasks and dynamics compensation.

    Parameters
    ----------
    model : robolab_ros.manipulator.model.RobotModel
        The robot (its endpoint frame is the controlled point).
    params : EndpointControlParams
    """

    def __init__(self, model, params):
        n = model.nq
        if params.posture.shape != (n,):
            raise DimensionError(f'posture has {params.posture.size} values; expected {n} '
                                 f'(joints {list(model.joint_names)})')
        self.model = model
        self.params = params
        self.n = n
        self._S = params.force_axes.astype(float)
        self.reset()

    def reset(self):
        """Forget the integrated position command (re-initialised from the next q)."""
        self.q_command = None
        self.qdot_command = None

    # -- measurement --------------------------------------------------------------------
    def measure(self, q, qd):
        """Measured pose T (FK, (3.7)), Jacobian J and twist J qd at (q, qd)."""
        T = self.model.fk(q)
        J = self.model.jacobian(q)
        return T, J, J @ qd

    # -- secondary task ---------------------------------------------------------------------
    def null_space_direction(self, q):
        """g(q) of the selected null-space task (rad-like joint vector; zeros for 'none')."""
        p = self.params
        task = p.null_space_task
        if task == 'posture':
            return p.posture - q
        if task == 'joint_limits':
            lo, hi = self.model.lower, self.model.upper
            span = hi - lo
            # -dH/dq of joint_limit_cost, scaled so that the joint of the smallest range
            # moves at unit gain: g_i = (qbar_i - q_i) (span_min / span_i)^2
            return joint_limit_avoidance_velocity(q, lo, hi) * self.n * span.min() ** 2
        if task == 'manipulability':
            return manipulability_gradient(self.model.jacobian, q)
        return np.zeros(self.n)

    # -- the tick -----------------------------------------------------------------------
    def update(self, q, qd, dt, reference, wrench_ref=None, wrench_meas=None):
        """One control tick.

        Parameters
        ----------
        q, qd : array_like (n,)
            Measured joint positions (rad) and velocities (rad/s).
        dt : float
            Tick length, s (integrates the position command, limits the acceleration).
        reference : CartesianReference
            Reference pose, twist, acceleration (base frame).
        wrench_ref : array_like (6,), optional
            F_r: the wrench the endpoint should exert on the environment, base frame,
            about the endpoint, N and N m (force modes; default zero).
        wrench_meas : array_like (6,), optional
            F_m: the measured wrench the endpoint exerts (see
            :func:`wrench_on_environment`); default zero (no sensor reading yet).

        Returns
        -------
        EndpointCommand
        """
        q = _vec('q', q, self.n)
        qd = _vec('qd', qd, self.n)
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f'dt must be a finite number > 0 s; got {dt}')
        T, J, twist = self.measure(q, qd)
        e, _ = pose_error(reference.T, T)
        p = self.params
        law = p.law
        if law is None:
            return EndpointCommand(None, T, twist, e)
        F_r = np.zeros(6) if wrench_ref is None else _vec('wrench_ref', wrench_ref, 6)
        F_m = np.zeros(6) if wrench_meas is None else _vec('wrench_meas', wrench_meas, 6)
        svd = np.linalg.svd(J, full_matrices=False)
        if law in ('3.4', '3.7'):
            return self._velocity_law(law, q, dt, reference, T, J, svd, twist, e, F_r, F_m)
        return self._torque_law(law, q, qd, reference, T, J, svd, twist, e, F_r, F_m)

    def _velocity_law(self, law, q, dt, ref, T, J, svd, twist, e, F_r, F_m):
        p = self.params
        limited = []
        xdot = ref.twist + p.kp * e                           # (3.8), tracking form
        if law == '3.7':
            S = self._S
            xdot = S * (p.force_gain * (F_r - F_m)) + (1 - S) * xdot   # (3.16) corrected
        xdot, hit = limit_twist(xdot, p.max_linear_speed, p.max_angular_speed)
        if hit:
            limited.append('task_velocity')
        qdot_n = None
        if p.null_space_task != 'none':
            qdot_n = p.null_space_gain * self.null_space_direction(q)
        qdot, lam, smin = dls_with_null_space(J, xdot, qdot_n, p.dls, svd)   # (4.15), (5.1)
        qdot, scale = scale_to_joint_limits(qdot, p.max_joint_velocity)
        if scale < 1.0:
            limited.append('joint_velocity')
        if self.qdot_command is not None:
            step, s_acc = scale_to_joint_limits(qdot - self.qdot_command,
                                                p.max_joint_acceleration * dt)
            if s_acc < 1.0:
                limited.append('joint_acceleration')
            qdot = self.qdot_command + step
        self.qdot_command = qdot
        if p.interface == 'velocity':
            return EndpointCommand(qdot, T, twist, e, lam, smin, tuple(limited))
        if self.q_command is None:
            self.q_command = q.copy()
        qc = self.q_command + qdot * min(dt, p.max_tick)
        lead = p.max_command_lead
        clipped = np.clip(qc, q - lead, q + lead)
        if np.any(clipped != qc):
            limited.append('command_lead')
        qc = np.clip(clipped, self.model.lower, self.model.upper)
        self.q_command = qc
        return EndpointCommand(qc.copy(), T, twist, e, lam, smin, tuple(limited))

    def _torque_law(self, law, q, qd, ref, T, J, svd, twist, e, F_r, F_m):
        p = self.params
        limited = []
        F = p.stiffness * e - p.damping * (twist - ref.twist)            # (6.7), tracking
        if law == '3.6':
            S = self._S
            F_force = F_r + p.force_gain * (F_r - F_m) - p.force_damping * twist   # (3.13)
            F = S * F_force + (1 - S) * F
        f, a = limit_norm(F[:3], p.max_force)
        m, b = limit_norm(F[3:], p.max_torque)
        if a or b:
            limited.append('task_force')
        F = np.concatenate([f, m])
        tau = J.T @ F + self.dynamics_torque(q, qd, J, ref, svd)         # (6.6)
        M = self.model.mass_matrix(q)
        tau_n = M @ (p.null_space_stiffness * self.null_space_direction(q)
                     - p.null_space_damping * qd)
        tau = tau + dynamic_null_space_torque(J, M, tau_n)               # (6.12)
        band = 0.8 * p.max_joint_velocity
        over = qd - np.clip(qd, -band, band)
        if np.any(over):
            tau = tau - M @ (p.speed_limit_damping * over)
            limited.append('joint_velocity')
        smin = float(svd[1][-1])
        return EndpointCommand(tau, T, twist, e, adaptive_damping(smin, p.dls), smin,
                               tuple(limited))

    def dynamics_torque(self, q, qd, J, ref, svd=None):
        """tau_dyn of (6.6) for the configured ``dynamics``, N m."""
        mode = self.params.dynamics
        if mode == 'none':
            return np.zeros(self.n)
        if mode == 'gravity':
            return self.model.gravity(q)
        # Jdot qd of the measured motion, null-space part included (0.05 mm RMS on a 0.2 m/s
        # line against 0.34 mm with the reference's J^+ xd_r alone)
        qdd = dls_acceleration(J, ref.accel - self.jdot_qdot(q, qd), self.params.dls, svd)
        return self.model.rnea(q, qd, qdd)                   # M qdd_r + C qd + G

    def jdot_qdot(self, q, qd):
        """Jdot qd of the endpoint (the twist rate at zero joint acceleration), (6,)."""
        m = self.model
        pin.forwardKinematics(m.model, m.data, q, qd, np.zeros(self.n))
        acc = pin.getFrameClassicalAcceleration(m.model, m.data, m.tip_frame_id,
                                                pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate([acc.linear, acc.angular])


# ------------------------------------------------------------------------------------------

def _mat(name, value, shape):
    arr = check_finite(name, value)
    if arr.shape != shape:
        raise DimensionError(f'{name} has shape {arr.shape}; expected {shape}')
    return arr


def _vec(name, value, n):
    arr = check_finite(name, value)
    if arr.shape != (n,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({n},)')
    return arr
