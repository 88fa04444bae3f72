"""Wheeled mobile robot kinematics from wheel constraints (L9, 9.1-9.4).

Frames and conventions
----------------------
- Inertial frame ``I`` (X_I, Y_I) and robot frame ``R`` (X_R forward, Y_R left) at the
  robot's reference point P; the pose is xi_I = (x, y, theta) (9.1), theta (rad) the angle
  from X_I to X_R, counter-clockwise positive.
- ``R(theta)`` (9.2) maps inertial to robot velocities: xi_dot_R = R(theta) xi_dot_I (9.3).
- A wheel is placed by the notes' polar description: ``l`` (m) the distance from P to the
  wheel centre A, ``alpha`` (rad) the angle of PA from X_R, ``beta`` (rad) the wheel plane's
  orientation relative to PA, ``r`` (m) the wheel radius. Its rolling direction in ``R`` is
  (sin(alpha + beta), -cos(alpha + beta)); the equivalent steering angle measured from X_R is
  ``alpha + beta - pi/2`` (see :func:`wheel_at`, which builds a wheel from its position and
  heading instead).
- phi_dot (rad/s) is a wheel's spin rate, positive when it rolls along its rolling direction.

Constraint rows of one wheel (s = sin, c = cos, a = alpha, b = beta, g = gamma):

- fixed standard (9.4)-(9.8): rolling [s(a+b), -c(a+b), -l c(b)] . xi_dot_R = r phi_dot;
  sliding [c(a+b), s(a+b), l s(b)] . xi_dot_R = 0.
- steered standard: the same with beta = beta_s(t).
- castor (offset d): rolling as standard; sliding [c(a+b), s(a+b), d + l s(b)] . xi_dot_R
  + d beta_dot = 0 (beta free).
- Swedish (roller angle g): rolling [s(a+b+g), -c(a+b+g), -l c(b+g)] . xi_dot_R
  = r cos(g) phi_dot; sliding [c(a+b+g), s(a+b+g), l s(b+g)] . xi_dot_R
  = r s(g) phi_dot + r_sw phi_sw_dot (free roller).
- spherical: as standard with beta free.

Only fixed and steered standard wheels constrain the chassis (castor, Swedish and spherical
wheels satisfy their sliding constraint with a free variable), so C1 (9.13)-(9.14) holds
their sliding rows only. J1 (9.11) here holds the rolling rows of the *driven* wheels: fixed,
steered and Swedish (the notes list standard wheels; adding Swedish rows is what makes an
omnidirectional robot's forward kinematics solvable); J2 (9.12) = diag(c_roll). The
phi_dot vector follows the order of those wheels in the configuration.

Example
-------
The differential drive of 9.3 (wheel A left, wheel B right, r = 0.1 m, l = 0.25 m), both
wheels at 2 rad/s, heading 0: straight ahead at 0.2 m/s.

>>> cfg = diff_drive_configuration(r=0.1, l=0.25)
>>> res = forward_kinematics(cfg, [2.0, 2.0], theta=0.0)
>>> (np.round(res.xi_dot_I, 12) + 0.0).tolist(), res.residual < 1e-12
([0.2, 0.0, 0.0], True)
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite

KINDS = ('fixed', 'steered', 'castor', 'swedish', 'spherical')
_RANK_TOL = 1e-9


# ---------------------------------------------------------------------------------------------
# frames
# ---------------------------------------------------------------------------------------------

def rotation_robot_inertial(theta):
    """R(theta) of (9.2): xi_dot_R = R(theta) @ xi_dot_I (9.3).

    Parameters
    ----------
    theta : float
        Heading of the robot frame in the inertial frame (rad).

    Returns
    -------
    ndarray (3, 3)
        Orthonormal; its inverse is its transpose.
    """
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


# ---------------------------------------------------------------------------------------------
# wheels
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Wheel:
    """One wheel of a mobile robot, in the notes' polar placement (9.4)-(9.8).

    Attributes
    ----------
    kind : str
        'fixed', 'steered' (steerable standard), 'castor', 'swedish' or 'spherical'.
    alpha : float
        Angle of the line P -> wheel centre from X_R (rad).
    beta : float
        Wheel-plane angle relative to that line (rad). For a steered wheel this is only the
        nominal value; the actual beta_s is passed to every function that needs it.
    l : float
        Distance P -> wheel centre (m), >= 0.
    r : float
        Wheel radius (m), > 0.
    d : float
        Castor offset (m), castor wheels only.
    gamma : float
        Swedish roller angle (rad) between the roller axes and the wheel plane's normal;
        0 for an omniwheel ("Swedish 90"), pi/4 for a mecanum wheel.
    steer_group : int or None
        Steered wheels with the same group id are mechanically coupled (Ackermann linkage) and
        count as one steering degree of freedom in :func:`maneuverability`.
    name : str
        Label for messages.
    """

    kind: str
    alpha: float
    beta: float
    l: float
    r: float
    d: float = 0.0
    gamma: float = 0.0
    steer_group: Optional[int] = None
    name: str = ''

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f'Wheel.kind must be one of {KINDS}; got {self.kind!r}')
        for field_name in ('alpha', 'beta', 'l', 'r', 'd', 'gamma'):
            check_finite(f'Wheel.{field_name}', getattr(self, field_name))
        if self.l < 0:
            raise InputError(f'Wheel.l (m) must be >= 0; got {self.l}')
        if self.r <= 0:
            raise InputError(f'Wheel.r (m) must be > 0; got {self.r}')
        if self.kind == 'castor' and self.d <= 0:
            raise InputError(f'Wheel.d (m) of a castor wheel must be > 0; got {self.d}')
        if self.kind == 'swedish' and abs(math.cos(self.gamma)) < 1e-9:
            raise InputError('Wheel.gamma of a Swedish wheel must not be +-pi/2 (the rollers '
                             f'would be parallel to the wheel axle); got {self.gamma} rad')

    @property
    def drives(self):
        """True when the wheel's spin enters J1/J2 (fixed, steered, Swedish)."""
        return self.kind in ('fixed', 'steered', 'swedish')

    @property
    def constrains(self):
        """True when the wheel's sliding row enters C1 (fixed and steered standard wheels)."""
        return self.kind in ('fixed', 'steered')


def wheel_at(x, y, heading, r, kind='fixed', **kw):
    """Build a :class:`Wheel` from its centre (x, y) in ``R`` (m) and rolling heading (rad).

    ``heading`` is the rolling direction's angle from X_R (0: rolls forward; for a steered
    wheel, its steering angle). Returns the notes' (alpha, beta, l):
    l = |(x, y)|, alpha = atan2(y, x), beta = heading + pi/2 - alpha.
    """
    x, y, heading = float(x), float(y), float(heading)
    length = math.hypot(x, y)
    alpha = math.atan2(y, x) if length > 0 else 0.0
    return Wheel(kind=kind, alpha=alpha, beta=heading + math.pi / 2 - alpha, l=length,
                 r=r, **kw)


def wheel_heading(wheel, beta=None):
    """Rolling direction's angle from X_R (rad): alpha + beta - pi/2 (inverse of wheel_at)."""
    b = wheel.beta if beta is None else beta
    return wheel.alpha + b - math.pi / 2


def rolling_row(wheel, beta=None):
    """Rolling constraint (9.4)-(9.6) of one wheel: ``(row, c_roll)``.

    ``row @ xi_dot_R = c_roll * phi_dot`` with row (3,) in (m/s per m/s, m/s per rad/s).
    c_roll = r for standard, castor and spherical wheels and r cos(gamma) for Swedish ones.
    ``beta`` (rad) overrides the wheel's beta (steered, castor and spherical wheels).
    """
    a = wheel.alpha
    b = wheel.beta if beta is None else float(beta)
    if wheel.kind == 'swedish':
        g = wheel.gamma
        row = np.array([math.sin(a + b + g), -math.cos(a + b + g), -wheel.l * math.cos(b + g)])
        return row, wheel.r * math.cos(g)
    row = np.array([math.sin(a + b), -math.cos(a + b), -wheel.l * math.cos(b)])
    return row, wheel.r


def sliding_row(wheel, beta=None):
    """Sliding constraint (9.7)-(9.8) row of one wheel (3,): ``row @ xi_dot_R = extra``.

    For fixed and steered standard wheels ``extra`` = 0. For a castor wheel the row has
    d + l sin(beta) in its last entry and ``extra`` = -d beta_dot; for a Swedish wheel the
    angle is alpha + beta + gamma and ``extra`` = r sin(gamma) phi_dot + r_sw phi_sw_dot; for a
    spherical wheel beta is the (free) direction of motion. Those free terms are why only
    standard wheels enter C1.
    """
    a = wheel.alpha
    b = wheel.beta if beta is None else float(beta)
    if wheel.kind == 'swedish':
        g = wheel.gamma
        return np.array([math.cos(a + b + g), math.sin(a + b + g), wheel.l * math.sin(b + g)])
    last = wheel.l * math.sin(b) + (wheel.d if wheel.kind == 'castor' else 0.0)
    return np.array([math.cos(a + b), math.sin(a + b), last])


# ---------------------------------------------------------------------------------------------
# configuration: J1, J2, C1 and the degrees of freedom
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Maneuverability:
    """Degrees of mobility, steerability and maneuverability (9.21)-(9.23)."""

    delta_m: int
    delta_s: int
    delta_M: int
    rank_C1: int
    rank_C1s: int


class WheelConfiguration:
    """A set of wheels on one rigid chassis and the matrices of (9.9)-(9.14).

    Parameters
    ----------
    wheels : sequence of Wheel
        In any order. Steered wheels' beta_s arrays follow their order here; the phi_dot
        arrays follow the order of the driven (fixed, steered, Swedish) wheels.
    """

    def __init__(self, wheels):
        wheels = tuple(wheels)
        if not wheels:
            raise InputError('WheelConfiguration needs at least one wheel; got none')
        for i, w in enumerate(wheels):
            if not isinstance(w, Wheel):
                raise InputError(f'wheels[{i}] must be a Wheel; got {type(w).__name__}')
        self.wheels = wheels
        self.steered = tuple(i for i, w in enumerate(wheels) if w.kind == 'steered')
        self.driven = tuple(i for i, w in enumerate(wheels) if w.drives)
        self.constraining = tuple(i for i, w in enumerate(wheels) if w.constrains)

    @property
    def n_steered(self):
        """Number of steered standard wheels (length of beta_s)."""
        return len(self.steered)

    @property
    def n_driven(self):
        """Number of driven wheels (length of phi_dot)."""
        return len(self.driven)

    def betas(self, beta_s=None):
        """Per-wheel beta (rad) with the steered wheels' set from ``beta_s`` (n_steered,)."""
        out = np.array([w.beta for w in self.wheels], dtype=float)
        if beta_s is None:
            return out
        beta_s = check_finite('beta_s (rad)', np.atleast_1d(np.asarray(beta_s, dtype=float)))
        if beta_s.shape != (self.n_steered,):
            raise DimensionError(f'beta_s has shape {beta_s.shape}; expected '
                                 f'({self.n_steered},), one angle per steered wheel')
        out[list(self.steered)] = beta_s
        return out

    def J1(self, beta_s=None):
        """Rolling rows of the driven wheels, (n_driven, 3) (9.11)."""
        b = self.betas(beta_s)
        return np.array([rolling_row(self.wheels[i], b[i])[0] for i in self.driven]
                        ).reshape(-1, 3)

    def J2(self):
        """diag(c_roll) of the driven wheels, (n_driven, n_driven) (9.12)."""
        return np.diag([rolling_row(self.wheels[i])[1] for i in self.driven])

    def C1(self, beta_s=None):
        """Sliding rows of the fixed and steered standard wheels, (k, 3) (9.13)-(9.14): the
        C(beta_s) = [C_f; C_s(beta_s)] of the no-slip condition C(beta_s) R xi_dot_I = 0
        (9.20), whose rank gives the degree of mobility (9.21)."""
        b = self.betas(beta_s)
        return np.array([sliding_row(self.wheels[i], b[i]) for i in self.constraining]
                        ).reshape(-1, 3)

    def C1f(self):
        """Sliding rows of the fixed standard wheels (9.14)."""
        return np.array([sliding_row(w) for w in self.wheels if w.kind == 'fixed']
                        ).reshape(-1, 3)

    def C1s(self, beta_s=None):
        """Sliding rows of the steered standard wheels at beta_s (9.14)."""
        b = self.betas(beta_s)
        return np.array([sliding_row(self.wheels[i], b[i]) for i in self.steered]
                        ).reshape(-1, 3)

    def constraint_system(self, beta_s=None):
        """The stacked matrices of (9.18): ``(A, B)`` with A xi_dot_R = B phi_dot.

        A = [J1(beta_s); C1(beta_s)] (n_driven + k, 3), B = [J2; 0] (n_driven + k, n_driven).
        """
        A = np.vstack([self.J1(beta_s), self.C1(beta_s)])
        n, k = self.n_driven, len(self.constraining)
        B = np.vstack([self.J2(), np.zeros((k, n))])
        return A, B


def _rank(M, tol=_RANK_TOL):
    if M.size == 0:
        return 0
    return int(np.linalg.matrix_rank(M, tol=tol))


def maneuverability(config, beta_s=None, tol=_RANK_TOL):
    """Degrees of mobility, steerability and maneuverability (9.21)-(9.23).

    delta_m = 3 - rank C1(beta_s) (9.21); delta_s = rank C1s(beta_s) (9.22), capped at the
    number of independent steering inputs (coupled wheels sharing a ``steer_group`` count
    once, as an Ackermann linkage does); delta_M = delta_m + delta_s (9.23).

    Parameters
    ----------
    config : WheelConfiguration
    beta_s : array_like (n_steered,), optional
        Steering angles (rad) at which to evaluate the ranks; the wheels' nominal betas when
        omitted. The ranks depend on them (e.g. a car whose front wheels are not at the
        Ackermann angles has rank C1 = 3 and cannot move).
    tol : float
        Singular-value tolerance of the ranks.
    """
    rank_c1 = _rank(config.C1(beta_s), tol)
    rank_c1s = _rank(config.C1s(beta_s), tol)
    groups = set()
    for k, i in enumerate(config.steered):
        g = config.wheels[i].steer_group
        groups.add(('group', g) if g is not None else ('wheel', k))
    delta_s = min(rank_c1s, len(groups))
    delta_m = 3 - rank_c1
    return Maneuverability(delta_m=delta_m, delta_s=delta_s, delta_M=delta_m + delta_s,
                           rank_C1=rank_c1, rank_C1s=rank_c1s)


# ---------------------------------------------------------------------------------------------
# forward and inverse kinematics
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ForwardKinematicsResult:
    """Chassis velocity from wheel speeds (9.18)-(9.19, corrected).

    Attributes
    ----------
    xi_dot_I : ndarray (3,)
        (x_dot, y_dot, theta_dot) in the inertial frame (m/s, m/s, rad/s).
    xi_dot_R : ndarray (3,)
        The same in the robot frame.
    residual : float
        ||A xi_dot_R - B phi_dot|| (m/s): zero when the wheel speeds are consistent with
        rolling without slipping; positive when they fight each other (the least-squares
        compromise is returned).
    rank : int
        Rank of A; below 3 the wheels do not determine the motion (``determined`` False)
        and the minimum-norm solution is returned.
    determined : bool
    """

    xi_dot_I: np.ndarray
    xi_dot_R: np.ndarray
    residual: float
    rank: int
    determined: bool


@dataclass(frozen=True)
class InverseKinematicsResult:
    """Wheel speeds for a chassis velocity.

    Attributes
    ----------
    phi_dot : ndarray (n_driven,)
        Spin rates (rad/s) of the driven wheels, in configuration order.
    residual : float
        ||C1(beta_s) xi_dot_R|| (m/s): the sliding-constraint violation of the requested
        motion; positive means the motion is not achievable without lateral slip.
    feasible : bool
        residual <= tol.
    """

    phi_dot: np.ndarray
    residual: float
    feasible: bool


def _vec3(name, value):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected (3,) = (x, y, theta)')
    return check_finite(name, arr)


def forward_kinematics(config, phi_dot, beta_s=None, theta=0.0):
    """Chassis velocity from wheel spin rates by least squares on (9.18).

    Solves [J1(beta_s); C1(beta_s)] xi_dot_R = [J2 phi_dot; 0] in the least-squares sense
    and returns xi_dot_I = R(theta)^T xi_dot_R, the corrected (9.19) (the notes print the
    matrix where its inverse belongs; for a square, invertible system the two agree only
    after inversion).

    Parameters
    ----------
    config : WheelConfiguration
    phi_dot : array_like (n_driven,)
        Wheel spin rates (rad/s) in the order of the driven wheels.
    beta_s : array_like (n_steered,), optional
        Steering angles (rad).
    theta : float
        Heading (rad).
    """
    phi_dot = check_finite('phi_dot (rad/s)', np.atleast_1d(np.asarray(phi_dot, dtype=float)))
    if phi_dot.shape != (config.n_driven,):
        raise DimensionError(f'phi_dot has shape {phi_dot.shape}; expected '
                             f'({config.n_driven},), one rate per driven wheel')
    check_finite('theta (rad)', theta)
    A, B = config.constraint_system(beta_s)
    b = B @ phi_dot
    xi_r, *_ = np.linalg.lstsq(A, b, rcond=None)
    rank = _rank(A)
    residual = float(np.linalg.norm(A @ xi_r - b))
    xi_i = rotation_robot_inertial(theta).T @ xi_r
    return ForwardKinematicsResult(xi_dot_I=xi_i, xi_dot_R=xi_r, residual=residual,
                                   rank=rank, determined=rank == 3)


def inverse_kinematics(config, xi_dot_I, beta_s=None, theta=0.0, tol=1e-9):
    """Wheel spin rates for a chassis velocity, by least squares on (9.18) in phi_dot.

    Solves [J2; 0] phi_dot = [J1; C1] R(theta) xi_dot_I: the rolling rows give each wheel's
    rate exactly, phi_dot = J2^-1 J1 xi_dot_R, and the sliding rows are the residual.

    Parameters
    ----------
    config : WheelConfiguration
    xi_dot_I : array_like (3,)
        Desired (x_dot, y_dot, theta_dot) in the inertial frame (m/s, m/s, rad/s).
    beta_s : array_like (n_steered,), optional
        Steering angles (rad); see :func:`steer_angles_for_motion` to choose them.
    theta : float
        Heading (rad).
    tol : float
        Residual (m/s) below which the motion counts as feasible.
    """
    xi_dot_I = _vec3('xi_dot_I', xi_dot_I)
    check_finite('theta (rad)', theta)
    xi_r = rotation_robot_inertial(theta) @ xi_dot_I
    A, B = config.constraint_system(beta_s)
    rhs = A @ xi_r
    phi_dot, *_ = np.linalg.lstsq(B, rhs, rcond=None)
    residual = float(np.linalg.norm(B @ phi_dot - rhs))
    return InverseKinematicsResult(phi_dot=phi_dot, residual=residual,
                                   feasible=residual <= tol)


def steer_angles_for_motion(config, xi_dot_R, beta_s_prev=None):
    """Steering angles beta_s (rad) that satisfy every steered wheel's sliding row (9.8).

    For wheel i: cos(beta) (cos(alpha) x_dot + sin(alpha) y_dot) + sin(beta)
    (-sin(alpha) x_dot + cos(alpha) y_dot + l theta_dot) = 0, two solutions pi apart; the one
    nearest ``beta_s_prev`` (the wheels' nominal betas by default) is returned. A wheel at
    the instantaneous centre of rotation keeps its previous angle.

    Parameters
    ----------
    config : WheelConfiguration
    xi_dot_R : array_like (3,)
        Chassis velocity in the robot frame (m/s, m/s, rad/s).
    beta_s_prev : array_like (n_steered,), optional
    """
    xi = _vec3('xi_dot_R', xi_dot_R)
    prev = config.betas(beta_s_prev)[list(config.steered)]
    out = prev.copy()
    for k, i in enumerate(config.steered):
        w = config.wheels[i]
        ca, sa = math.cos(w.alpha), math.sin(w.alpha)
        a = ca * xi[0] + sa * xi[1]
        b = -sa * xi[0] + ca * xi[1] + w.l * xi[2]
        if math.hypot(a, b) < 1e-12:
            continue
        beta = math.atan2(-a, b)
        # choose beta or beta + pi, whichever is nearer the previous angle
        d0 = _wrap(beta - prev[k])
        d1 = _wrap(beta + math.pi - prev[k])
        out[k] = prev[k] + (d0 if abs(d0) <= abs(d1) else d1)
    return out


def _wrap(a):
    """Wrap an angle (rad) to (-pi, pi]."""
    w = math.remainder(a, 2 * math.pi)
    return math.pi if w == -math.pi else w


# ---------------------------------------------------------------------------------------------
# standard configurations
# ---------------------------------------------------------------------------------------------

def diff_drive_configuration(r, l, castor=None):
    """The differential drive of 9.3: wheel A (left) alpha = pi/2, beta = 0; wheel B (right)
    alpha = -pi/2, beta = pi; both at distance ``l`` (m, half the track) from P.

    ``castor`` = (x, d) (m) adds a passive castor wheel at (x, 0) with offset d; it changes
    neither the kinematics nor the degrees of freedom.

    Its wheels' rows are the notes' rolling constraints (9.15)-(9.16), [1 0 -l] and
    [1 0 l], and sliding constraints (9.17), [0 1 0] twice (:func:`rolling_row`,
    :func:`sliding_row`).
    """
    wheels = [Wheel('fixed', math.pi / 2, 0.0, l, r, name='A (left)'),
              Wheel('fixed', -math.pi / 2, math.pi, l, r, name='B (right)')]
    if castor is not None:
        x, d = castor
        wheels.append(wheel_at(x, 0.0, 0.0, r, kind='castor', d=d, name='castor'))
    return WheelConfiguration(wheels)


def diff_drive_forward(phi_dot_A, phi_dot_B, r, l, theta=0.0):
    """Textbook differential-drive kinematics, the closed form of the corrected (9.19).

    xi_dot_R = (r (phi_dot_A + phi_dot_B) / 2, 0, r (phi_dot_B - phi_dot_A) / (2 l)) and
    xi_dot_I = R(theta)^T xi_dot_R, with wheel A left and B right (9.3).

    Parameters
    ----------
    phi_dot_A, phi_dot_B : float
        Left and right wheel spin rates (rad/s), positive forward.
    r : float
        Wheel radius (m).
    l : float
        Distance from P to each wheel (m), half the track.
    theta : float
        Heading (rad).

    Returns
    -------
    ndarray (3,)
        (x_dot, y_dot, theta_dot) in the inertial frame (m/s, m/s, rad/s).
    """
    v = r * (phi_dot_A + phi_dot_B) / 2.0
    omega = r * (phi_dot_B - phi_dot_A) / (2.0 * l)
    return rotation_robot_inertial(theta).T @ np.array([v, 0.0, omega])


def diff_drive_inverse(v, omega, r, l):
    """Wheel rates (phi_dot_A, phi_dot_B) (rad/s) for forward speed v (m/s) and yaw rate omega
    (rad/s): phi_dot_A = (v - l omega) / r (left), phi_dot_B = (v + l omega) / r (right)
    (the rolling constraints (9.15)-(9.16))."""
    return (v - l * omega) / r, (v + l * omega) / r


def integrate_unicycle(pose, v, omega, dt):
    """Exact pose update over ``dt`` (s) at constant forward speed v (m/s), yaw rate omega (rad/s).

    pose = xi_I = (x, y, theta) (9.1) (m, m, rad) in the inertial frame; the robot moves on a
    circular arc (a straight line when omega = 0).
    """
    x, y, th = (float(p) for p in pose)
    dth = omega * dt
    if abs(dth) < 1e-9:
        # second-order expansion of the arc: the chord direction is the mid-angle
        mid = th + 0.5 * dth
        return np.array([x + v * dt * math.cos(mid), y + v * dt * math.sin(mid), th + dth])
    radius = v / omega
    return np.array([x + radius * (math.sin(th + dth) - math.sin(th)),
                     y - radius * (math.cos(th + dth) - math.cos(th)), th + dth])


class DiffDriveOdometry:
    """Wheel-encoder odometry of a differential drive with (9.19), integrated exactly per arc.

    Parameters
    ----------
    r : float
        Wheel radius (m).
    l : float
        Half the track (m): distance from P to each wheel.
    pose0 : array_like (3,)
        Initial (x, y, theta) (m, m, rad).
    """

    def __init__(self, r, l, pose0=(0.0, 0.0, 0.0)):
        if not r > 0 or not l > 0:
            raise InputError(f'DiffDriveOdometry needs r > 0 and l > 0 (m); got r={r}, l={l}')
        self.r, self.l = float(r), float(l)
        self._pose0 = _vec3('pose0', pose0)
        self.reset()

    def reset(self, pose=None, phi_A=None, phi_B=None):
        """Restart at ``pose`` (default pose0); encoder angles are latched on the next update
        unless given (rad)."""
        self.pose = self._pose0.copy() if pose is None else _vec3('pose', pose)
        self._phi = None if phi_A is None else (float(phi_A), float(phi_B))
        self.v = 0.0
        self.omega = 0.0

    def update(self, phi_A, phi_B, dt):
        """Advance with absolute encoder angles phi_A (left), phi_B (right) (rad) after ``dt`` (s).

        Returns the pose (x, y, theta) (m, m, rad); ``v`` (m/s) and ``omega`` (rad/s) hold the
        mean velocities over the step.
        """
        check_finite('phi_A, phi_B (rad)', [phi_A, phi_B])
        if self._phi is None:
            self._phi = (float(phi_A), float(phi_B))
            return self.pose.copy()
        dA, dB = phi_A - self._phi[0], phi_B - self._phi[1]
        self._phi = (float(phi_A), float(phi_B))
        ds = self.r * (dA + dB) / 2.0
        dth = self.r * (dB - dA) / (2.0 * self.l)
        self.pose = integrate_unicycle(self.pose, ds, dth, 1.0)
        if dt > 0:
            self.v, self.omega = ds / dt, dth / dt
        return self.pose.copy()
