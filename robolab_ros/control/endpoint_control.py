"""Endpoint (Cartesian) control of a manipulator: the four laws of L3 with null-space tasks.

The endpoint pose error is 6-D, ``e = [p_r - p; e_O]`` with ``e_O`` the orientation error
(8.14) of :func:`robolab_ros.rotations.orientation_error`; velocities are twists ``[v; w]``
in the base frame (the rows of the LOCAL_WORLD_ALIGNED Jacobian (4.6)). The laws, by mode and
motor type (§3.3), each named by a module constant:

=====================  ===========================  ===========================================
mode                   position-controlled robot    torque-controlled robot
                       (position/velocity command)  (effort command)
=====================  ===========================  ===========================================
endpoint_position      RESOLVED_RATE (§3.4):        IMPEDANCE (§3.5):
                       xd_c = xd_r + Kp e (3.8),    F = K e + D (xd_r - xd) (3.10), (6.7),
                       qd = J^+_DLS xd_c (3.9),     tau = J^T F (3.11),
                       (4.15)                       tau_c = tau + tau_dyn (3.12), (6.6)
endpoint_force         FORCE_ADMITTANCE (§3.7),     DIRECT_FORCE (§3.6):
                       (3.16) corrected:            F = F_r + K_F (F_r - F_m) - D_F xd (3.13),
                       xd = K_F (F_r - F_m),        tau = J^T F (3.14),
                       qd = J^+_DLS xd (3.17)       tau_c = tau + tau_dyn (3.15)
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
- singularity robustness (§4.3): every J^+ is the damped least-squares inverse (4.13), (4.15)
  with the adaptive damping of :func:`robolab_ros.manipulator.inverses.adaptive_damping`; the
  commanded task velocity is limited in norm (linear and angular), the task force in norm,
  and the joint velocity scaled uniformly (its direction kept) so that no joint exceeds its
  limit;
- the redundant DoF: kinematic null space (5.1) qd += (I - J^+ J) qd_N for the velocity laws,
  dynamic null space (6.12) tau += (I - J^T Jbar^T) tau_N for the torque laws, with
  qd_N = k_N g(q) and tau_N = M (K_N g(q) - D_N qd); g(q) is the selected secondary task
  (posture, joint-limit avoidance, manipulability). The torque laws always damp the null
  space (D_N), since the Cartesian damping D cannot see null-space motion.

numpy, pinocchio and numba: the ``endpoint_controller`` node converts messages and calls
:meth:`EndpointController.update` once per joint state.

The tick is built for a 500 Hz loop (``bench/bench_endpoint.py``: about 50-75 us for every
law, null-space task and dynamics, the node's trajectory sample and F/T conversion
included). :meth:`EndpointController.update` makes the pinocchio calls (one pass for T, J
and Jdot qd, :meth:`RobotModel.endpoint_state`; M(q); G(q) or C(q, qd) qd + G(q); the
kinematic Hessian for the manipulability task) and hands their arrays to one compiled kernel
of :mod:`robolab_ros.control.endpoint_kernels`, which does the law's arithmetic: one SVD of J
serves the DLS inverse, the kinematic projector, the null space of the dynamic one and the
manipulability gradient. Gains and limits are checked once in
:class:`EndpointControlParams` and references once when they are built; the per-tick inputs
get a cheap screen (shapes here, finiteness in the kernel) with the full check and its
message only when the screen trips. The public functions below (:func:`dls_with_null_space`,
:func:`dynamic_null_space_torque`, ...) are the same equations in numpy, one call each.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack as _lapack

from robolab_ros import rotations
from robolab_ros.errors import DimensionError, InputError, check_finite
from robolab_ros.manipulator.inverses import DLSParams, adaptive_damping, full_svd, thin_svd

MODES = ('joint', 'endpoint_position', 'endpoint_force')
INTERFACES = ('position', 'velocity', 'effort')
DYNAMICS = ('none', 'gravity', 'full')
NULL_SPACE_TASKS = ('none', 'posture', 'joint_limits', 'manipulability')

# the laws (:attr:`EndpointControlParams.law`), named after what they do; the notes' sections
RESOLVED_RATE = 'resolved_rate'          # §3.4 endpoint position, position-controlled
IMPEDANCE = 'impedance'                  # §3.5 endpoint position, torque-controlled
DIRECT_FORCE = 'direct_force'            # §3.6 endpoint force, torque-controlled
FORCE_ADMITTANCE = 'force_admittance'    # §3.7 endpoint force, position-controlled
LAW_SECTIONS = {RESOLVED_RATE: '§3.4', IMPEDANCE: '§3.5', DIRECT_FORCE: '§3.6',
                FORCE_ADMITTANCE: '§3.7'}


_ZERO6 = np.zeros(6)              # a wrench not given; read-only, shared by every tick
_ZERO6.flags.writeable = False
_EMPTY = np.zeros(0)               # 'none' for a kernel's optional array
_EMPTY.flags.writeable = False
_KERNELS = None
_LIMITED = None


def _kernels():
    """The compiled kernels (:mod:`robolab_ros.control.endpoint_kernels`), imported on the
    first controller's construction: numba compiles them then, or loads them from its cache,
    and runs each once, so no tick waits for it (and importing this module needs no numba)."""
    global _KERNELS, _LIMITED
    if _KERNELS is None:
        from robolab_ros.control import endpoint_kernels as k
        # EndpointCommand.limited of each combination of the kernels' ``limited`` bits
        _LIMITED = tuple(tuple(name for bit, name in enumerate(k.LIMITED) if mask >> bit & 1)
                         for mask in range(1 << len(k.LIMITED)))
        _KERNELS = k
    return _KERNELS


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


def _pose_error_vector(T_ref, T):
    """The e of :func:`pose_error` for two trusted (4, 4) float transforms, per tick.

    ``r sin(theta)`` of ``R = R_ref R^T`` is the axial vector of its skew part,
    (R - R^T) / 2 = sin(theta) [r]x (Rodrigues: the (1 - cos) [r]x^2 term is symmetric),
    so only the six off-diagonal entries of R are formed.
    """
    (a00, a01, a02, ax), (a10, a11, a12, ay), (a20, a21, a22, az), _ = T_ref.tolist()
    (b00, b01, b02, bx), (b10, b11, b12, by), (b20, b21, b22, bz), _ = T.tolist()
    r21 = a20 * b10 + a21 * b11 + a22 * b12
    r12 = a10 * b20 + a11 * b21 + a12 * b22
    r02 = a00 * b20 + a01 * b21 + a02 * b22
    r20 = a20 * b00 + a21 * b01 + a22 * b02
    r10 = a10 * b00 + a11 * b01 + a12 * b02
    r01 = a00 * b10 + a01 * b11 + a02 * b12
    return np.array([ax - bx, ay - by, az - bz,
                     0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)])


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
    try:            # the per-tick path: float arrays of the right shapes, in floats
        (r00, r01, r02, sx), (r10, r11, r12, sy), (r20, r21, r22, sz), _ = \
            T_base_sensor.tolist()
        ex, ey, ez = p_endpoint.tolist()
        fx, fy, fz = force_sensor.tolist()
        mx, my, mz = torque_sensor.tolist()
        f0 = r00 * fx + r01 * fy + r02 * fz
        f1 = r10 * fx + r11 * fy + r12 * fz
        f2 = r20 * fx + r21 * fy + r22 * fz
        dx, dy, dz = sx - ex, sy - ey, sz - ez
        w = [-f0, -f1, -f2,
             -(r00 * mx + r01 * my + r02 * mz + (dy * f2 - dz * f1)),
             -(r10 * mx + r11 * my + r12 * mz + (dz * f0 - dx * f2)),
             -(r20 * mx + r21 * my + r22 * mz + (dx * f1 - dy * f0))]
        if math.isfinite(sum(w)):
            return np.array(w)
    except (AttributeError, TypeError, ValueError):
        pass
    T = _mat('T_base_sensor', T_base_sensor, (4, 4))
    p_e = _vec_checked('p_endpoint', p_endpoint, 3)
    f = T[:3, :3] @ _vec_checked('force_sensor', force_sensor, 3)
    m = T[:3, :3] @ _vec_checked('torque_sensor', torque_sensor, 3)
    m_e = m + np.cross(T[:3, 3] - p_e, f)
    return -np.concatenate([f, m_e])


def limit_norm(v, limit):
    """``v`` scaled down to norm ``limit`` if longer; returns (v, scaled?)."""
    n = math.sqrt(float(v @ v))
    if n > limit:
        return v * (limit / n), True
    return v, False


def limit_twist(twist, max_linear, max_angular):
    """Twist [v; w] with |v| <= max_linear (m/s) and |w| <= max_angular (rad/s), each by
    scaling; returns (twist, limited?)."""
    scale = _norm_scales(twist, max_linear, max_angular)
    if scale is None:
        return np.array(twist, dtype=float), False
    return twist * scale, True


def _norm_scales(x, limit_a, limit_b):
    """None if |x[:3]| <= limit_a and |x[3:]| <= limit_b, else the (6,) factors that scale
    each half down to its limit (the direction kept)."""
    x0, x1, x2, x3, x4, x5 = x.tolist()
    na = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    nb = math.sqrt(x3 * x3 + x4 * x4 + x5 * x5)
    if na <= limit_a and nb <= limit_b:
        return None
    a = limit_a / na if na > limit_a else 1.0
    b = limit_b / nb if nb > limit_b else 1.0
    return np.array([a, a, a, b, b, b])


def scale_to_joint_limits(qdot, limit):
    """qdot scaled uniformly so that |qdot_i| <= limit_i; returns (qdot, scale <= 1).

    Uniform scaling keeps the direction, so the endpoint still moves along the commanded
    twist, only slower (the singularity-robust choice of 4.3; clipping each joint would
    bend the path).
    """
    ratio = float((np.abs(qdot) / limit).max())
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
    U, s, Vt = thin_svd(J) if svd is None else svd
    s_max, s_min = float(s[0]), float(s[-1])
    lam = adaptive_damping(s_min, dls)
    if s_min <= 1e-12 * s_max and lam == 0.0:
        raise InputError(f'J is singular (sigma_min {s_min:.3e}) and lambda_max is 0: '
                         f'no damped solution; give DLSParams a lambda_max > 0')
    y = (1.0 / s if lam == 0.0 else s / (s * s + lam)) * np.dot(xdot, U)
    # J^T (J J^T + lam I)^-1 xd = V y; (I - V_r V_r^T) qd_N with V_r the rows of Vt kept
    if qdot_n is None:
        return np.dot(y, Vt), lam, s_min
    if s_min > 1e-10 * s_max:
        return qdot_n + np.dot(y - np.dot(Vt, qdot_n), Vt), lam, s_min
    Vr = Vt[s > 1e-10 * s_max]
    return np.dot(y, Vt) + qdot_n - np.dot(np.dot(Vr, qdot_n), Vr), lam, s_min


def dls_acceleration(J, a, dls=DLSParams(), svd=None):
    """qdd = J^+_DLS a (4.13), the joint acceleration that realises task acceleration a."""
    return dls_with_null_space(J, a, None, dls, svd)[0]


def dynamic_null_space_torque(J, M, tau_n, rcond=1e-10, svd=None):
    """(I - J^T Jbar^T) tau_N (6.12), (6.13), N m: a torque that causes no endpoint
    acceleration.

    The per-tick form of :func:`robolab_ros.manipulator.task_dynamics.dynamic_null_space_projector`
    (the same matrix, applied to one vector). With N (n x k) an orthonormal basis of the null
    space of J (the right singular vectors of singular values below ``rcond`` sigma_max and
    beyond min(m, n)),

        I - J^T Jbar^T = M N (N^T M N)^-1 N^T,

    since both are the identity on M N z (torques that accelerate only the null space) and
    zero on J^T f (task forces), which together span R^n. N^T M N (k x k, one number for a
    7-joint arm and a 6-D task) is as well conditioned as M however close J is to a
    singularity, so J M^-1 (I - J^T Jbar^T) = J N (...) vanishes to rounding there too; no
    factorisation of M is needed.

    Parameters
    ----------
    J : ndarray (m, n)
    M : ndarray (n, n)
        Joint-space inertia, symmetric positive definite, kg m^2.
    tau_n : ndarray (n,)
        Null-space torque before projection, N m.
    rcond : float
        Relative singular-value threshold of J's rank.
    svd : tuple (U, s, Vt), optional
        The full SVD of J (:func:`~robolab_ros.manipulator.inverses.full_svd`) if already
        computed.
    """
    _, s, Vt = full_svd(J) if svd is None else svd
    N = _null_basis(s, Vt, rcond)
    if N.shape[0] == 0:                           # full column rank: no null space
        return np.zeros(M.shape[0])
    MN = np.dot(M, N.T)                                          # (n, k)
    return np.dot(MN, _solve_spd(np.dot(N, MN), np.dot(N, tau_n)))


def _null_basis(s, Vt, rcond=1e-10):
    """Rows of the full ``Vt`` that span the null space of J, (k, n)."""
    sv = s.tolist()
    r = len(sv)
    if r and sv[-1] <= rcond * sv[0]:
        r = sum(1 for x in sv if x > rcond * sv[0])
    return Vt[r:]


def _solve_spd(A, b):
    """A^-1 b for a small symmetric positive definite A (a 1 x 1 A in floats)."""
    if A.shape[0] == 1:
        return b / A[0, 0]
    _, x, info = _lapack.dposv(A, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f'N^T M N is not positive definite (LAPACK info {info})')
    return x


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
        """The active law: RESOLVED_RATE (§3.4), IMPEDANCE (§3.5), DIRECT_FORCE (§3.6),
        FORCE_ADMITTANCE (§3.7), or None in 'joint' mode (its section: LAW_SECTIONS)."""
        if self.mode == 'joint':
            return None
        torque = self.interface == 'effort'
        if self.mode == 'endpoint_position':
            return IMPEDANCE if torque else RESOLVED_RATE
        return DIRECT_FORCE if torque else FORCE_ADMITTANCE


@dataclass(slots=True)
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
    """The laws of §3.4-§3.7 with DLS, null-space tasks and dynamics compensation.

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
        self.n = n
        self._shape = (n,)
        self._zeros = np.zeros(n)
        lo, hi = model.lower, model.upper
        span = hi - lo
        # -dH/dq of joint_limit_cost, scaled so that the joint of the smallest range moves
        # at unit gain: g_i = (qbar_i - q_i) (span_min / span_i)^2
        self._mid = 0.5 * (lo + hi)
        self._limit_weight = (span.min() / span) ** 2
        self._kernels = _kernels()       # compiled or loaded from the cache, once a process
        self._configure(params)
        self.reset()

    def set_params(self, params):
        """New gains and limits between ticks, the command state (the integrated position
        command, the last velocity command) kept, so the next tick goes on from it.

        ``params`` must keep the structure: mode, interface, force axes, dynamics,
        null-space task and the number of joints. The position and velocity laws integrate
        the command, so a gain change alters its rate, never its value; the torque laws
        (impedance, direct force) have no integrator: their command changes by the gain
        change times the present error (nothing at rest on the reference).
        """
        old = self.params
        for name in ('mode', 'interface', 'dynamics', 'null_space_task'):
            if getattr(params, name) != getattr(old, name):
                raise InputError(f'{name} {getattr(params, name)!r}: a running controller '
                                 f'keeps {getattr(old, name)!r}')
        if not np.array_equal(params.force_axes, old.force_axes):
            raise InputError(f'force_axes {params.force_axes.tolist()}: a running controller '
                             f'keeps {old.force_axes.tolist()}')
        if params.posture.shape != (self.n,):
            raise DimensionError(f'posture has {params.posture.size} values; expected '
                                 f'{self.n}')
        self._configure(params)

    def _configure(self, params):
        """What every tick uses, worked out once per set of parameters."""
        self.params = params
        model = self.model
        law = params.law
        self._law = law
        self._force = law in (DIRECT_FORCE, FORCE_ADMITTANCE)
        self._full = law in (IMPEDANCE, DIRECT_FORCE) and params.dynamics == 'full'
        # the kernels' configuration arrays (endpoint_kernels' docstring)
        k = self._kernels
        self._six = np.array([params.kp, params.stiffness, params.damping, params.force_gain,
                              params.force_damping, params.force_axes.astype(float)])
        self._joint = np.array([params.posture, self._mid, self._limit_weight,
                                params.max_joint_velocity, params.max_joint_acceleration,
                                0.8 * params.max_joint_velocity, model.lower, model.upper])
        self._scal = np.array([params.null_space_gain, params.null_space_stiffness,
                               params.null_space_damping, params.max_linear_speed,
                               params.max_angular_speed, params.max_force, params.max_torque,
                               params.max_command_lead, params.max_tick,
                               params.speed_limit_damping, params.dls.epsilon,
                               params.dls.lambda_max], dtype=float)
        self._task = NULL_SPACE_TASKS.index(params.null_space_task)
        self._dyn = DYNAMICS.index(params.dynamics) if law in (IMPEDANCE, DIRECT_FORCE) \
            else k.DYN_NONE
        self._position = params.interface == 'position'
        self._manip = params.null_space_task == 'manipulability'
        if self._manip and model._hessian_layout is None:     # probed now, not on a tick
            model._hessian_layout = model._probe_hessian_layout()

    def reset(self):
        """Forget the integrated position command (re-initialised from the next q)."""
        self.q_command = None
        self.qdot_command = None

    # -- measurement --------------------------------------------------------------------
    def measure(self, q, qd):
        """Measured pose T (FK, (3.7)), Jacobian J and twist J qd at (q, qd)."""
        T, J = self.model.endpoint_state(q)
        return T, J, J @ qd

    # -- secondary task ---------------------------------------------------------------------
    def null_space_direction(self, q):
        """g(q) of the selected null-space task (rad-like joint vector; zeros for 'none')."""
        q = _vec('q', q, self.n)
        J = self.model.endpoint_state(q)[1] if \
            self.params.null_space_task == 'manipulability' else None
        return self._null_space_direction(q, J, None)

    def _null_space_direction(self, q, J, svd):
        task = self.params.null_space_task
        if task == 'posture':
            return self.params.posture - q
        if task == 'joint_limits':
            return (self._mid - q) * self._limit_weight
        if task == 'manipulability':                      # dw/dq, pinocchio's dJ/dq
            if svd is None:
                svd = thin_svd(J)
            return self.model._manipulability_gradient(q, J, svd)
        return np.zeros(self.n)

    # -- the tick -----------------------------------------------------------------------
    def update(self, q, qd, dt, reference, wrench_ref=None, wrench_meas=None,
               kinematics=None):
        """One control tick.

        Parameters
        ----------
        q, qd : array_like (n,)
            Measured joint positions (rad) and velocities (rad/s).
        dt : float
            Tick length, s (integrates the position command, limits the acceleration).
        reference : robolab_ros.trajectories.endpoint.CartesianReference
            Reference pose, twist, acceleration (base frame).
        wrench_ref : array_like (6,), optional
            F_r: the wrench the endpoint should exert on the environment, base frame,
            about the endpoint, N and N m (force modes; default zero).
        wrench_meas : array_like (6,), optional
            F_m: the measured wrench the endpoint exerts (see
            :func:`wrench_on_environment`); default zero (no sensor reading yet).
        kinematics : tuple (T, J, (U, s, Vt)) or (T, J, (U, s, Vt), jdot_qd), optional
            The endpoint pose, Jacobian and its thin SVD at ``q``, when the caller has them
            already (the loop's joint-torque wrench estimate (4.9) needs the same), so the
            tick does not compute them twice (the SVD may be None; the kernel makes its own,
            the full one). The torque laws with ``dynamics='full'`` use it only with the
            fourth item, Jdot qd at (q, qd) (:meth:`RobotModel.endpoint_state` with qd), and
            otherwise make their own kinematics pass.

        Returns
        -------
        EndpointCommand
        """
        n = self.n
        law = self._law
        if law is None:                               # joint mode: measure only
            q, qd, dt = self._checked_state(q, qd, dt)
            T, J = kinematics[:2] if kinematics is not None else \
                self.model._endpoint_state(q, None)
            return EndpointCommand(None, T, np.dot(J, qd), _pose_error_vector(reference.T, T))
        # the shapes here; the finiteness of q, qd and the wrenches in the kernel (its status)
        q, qd, dt = np.asarray(q, dtype=float), np.asarray(qd, dtype=float), float(dt)
        if q.shape != self._shape or qd.shape != self._shape or not (0.0 < dt < math.inf):
            q, qd, dt = self._checked_state(q, qd, dt)
        F_r = _ZERO6 if wrench_ref is None else np.asarray(wrench_ref, dtype=float)
        F_m = _ZERO6 if wrench_meas is None else np.asarray(wrench_meas, dtype=float)
        if F_r.shape != (6,) or F_m.shape != (6,):
            _wrenches(wrench_ref, wrench_meas)                   # raises, naming the wrench
        m = self.model
        if kinematics is not None and (not self._full or len(kinematics) > 3):
            T, J, jdq = kinematics[0], kinematics[1], \
                (kinematics[3] if self._full else _ZERO6)
        elif self._full:
            T, J, jdq = m._endpoint_state(q, qd)
        else:
            (T, J), jdq = m._endpoint_state(q, None), _ZERO6
        hess = m._kinematic_hessian_flat(q) if self._manip else _EMPTY
        k = self._kernels
        if law == RESOLVED_RATE or law == FORCE_ADMITTANCE:
            out = k.velocity_tick(J, T, reference.T, q, qd, reference.twist, F_r, F_m, hess,
                                  self._six, self._joint, self._scal, self._task, self._force,
                                  self._position,
                                  _EMPTY if self.qdot_command is None else self.qdot_command,
                                  _EMPTY if self.q_command is None else self.q_command, dt)
            o_qc, o_copy, o_end = 12 + n, 12 + 2 * n, 12 + 3 * n
        else:
            M = m._mass_matrix(q)
            dyn = self._dyn                     # tau_dyn (6.6): C qd + G, G or nothing
            tau_dyn = pin.nonLinearEffects(m.model, m.data, q, qd) if dyn == k.DYN_FULL \
                else (pin.computeGeneralizedGravity(m.model, m.data, q)
                      if dyn == k.DYN_GRAVITY else self._zeros)
            out = k.torque_tick(J, T, reference.T, q, qd, reference.twist, reference.accel,
                                jdq, F_r, F_m, M, tau_dyn, hess, self._six, self._joint,
                                self._scal, self._task, self._force, dyn)
            o_end = 12 + n
        lam, smin, limited, status = out[o_end:].tolist()
        if status:
            self._raise(status, q, qd, wrench_ref, wrench_meas, smin)
        if o_end == 12 + n:                                      # a torque law
            return EndpointCommand(out[12:o_end], T, out[:6], out[6:12], lam, smin,
                                   _LIMITED[int(limited)])
        qdot = self.qdot_command = out[12:o_qc]
        if not self._position:
            return EndpointCommand(qdot, T, out[:6], out[6:12], lam, smin,
                                   _LIMITED[int(limited)])
        self.q_command = out[o_qc:o_copy]
        return EndpointCommand(out[o_copy:o_end], T, out[:6], out[6:12], lam, smin,
                               _LIMITED[int(limited)])

    def _checked_state(self, q, qd, dt):
        """q, qd, dt checked, with the message of the first that is wrong."""
        q, qd, dt = _vec('q', q, self.n), _vec('qd', qd, self.n), float(dt)
        if not (0.0 < dt < math.inf):
            raise InputError(f'dt must be a finite number > 0 s; got {dt}')
        return q, qd, dt

    def _raise(self, status, q, qd, wrench_ref, wrench_meas, smin):
        """The error of a kernel's status (endpoint_kernels.SINGULAR, BAD_STATE,
        BAD_WRENCH)."""
        k = self._kernels
        if status == k.BAD_STATE:
            _vec_checked('q', q, self.n)
            _vec_checked('qd', qd, self.n)
        elif status == k.BAD_WRENCH:
            _wrenches(wrench_ref, wrench_meas)
        elif status == k.SINGULAR:
            raise InputError(f'J is singular (sigma_min {smin:.3e}) and lambda_max is 0: '
                             f'no damped solution; give DLSParams a lambda_max > 0')
        raise RuntimeError(f'endpoint kernel status {status}')     # not reached

    def dynamics_torque(self, q, qd, J, ref, svd=None):
        """tau_dyn of (6.6) for the configured ``dynamics``, N m."""
        q, qd = _vec('q', q, self.n), _vec('qd', qd, self.n)
        if self.params.dynamics == 'none':
            return np.zeros(self.n)
        jdq = self.jdot_qdot(q, qd) if self.params.dynamics == 'full' else None
        return self._dynamics_torque(q, qd, J, ref, svd, jdq)

    def _dynamics_torque(self, q, qd, J, ref, svd, jdq):
        m = self.model                              # q, qd checked: pinocchio directly
        if self.params.dynamics == 'gravity':
            return pin.computeGeneralizedGravity(m.model, m.data, q).copy()
        # Jdot qd of the measured motion, null-space part included (0.05 mm RMS on a 0.2 m/s
        # line against 0.34 mm with the reference's J^+ xd_r alone)
        qdd = dls_acceleration(J, ref.accel - jdq, self.params.dls, svd)
        return pin.rnea(m.model, m.data, q, qd, qdd).copy()        # M qdd_r + C qd + G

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


def _vec_checked(name, value, n):
    arr = check_finite(name, value)
    if arr.shape != (n,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({n},)')
    return arr


def _wrenches(F_r, F_m):
    """F_r, F_m as finite float (6,) arrays or None: one screen for both, the full check and
    its message when it trips."""
    if F_r is not None and F_m is not None:
        a, b = np.asarray(F_r, dtype=float), np.asarray(F_m, dtype=float)
        if a.shape == b.shape == (6,) and math.isfinite(sum(a.tolist()) + sum(b.tolist())):
            return a, b
    return (None if F_r is None else _vec('wrench_ref', F_r, 6),
            None if F_m is None else _vec('wrench_meas', F_m, 6))


def _vec(name, value, n):
    """``value`` as a finite float (n,) array: the per-tick screen (shape and a finite sum:
    NaN and inf propagate into it), the full check and its message when it trips."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == (n,) and math.isfinite(sum(arr.tolist())):
        return arr
    return _vec_checked(name, value, n)
