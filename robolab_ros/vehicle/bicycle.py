"""Vehicle models (L9 9.5-9.7, L10 10.1-10.3): Ackermann, bicycles, tyres, handling, error model.

Conventions
-----------
- Vehicle frame at the centre of gravity (CoG): x forward, y left, z up. u (m/s) forward
  speed, v (m/s) lateral speed, r (rad/s) yaw rate, beta = v / u (rad) sideslip (9.24).
- delta (rad) is the road-wheel steering angle of the single front wheel of the bicycle,
  positive to the left. R (m) is a turn radius, positive for a left turn; the curvature is
  kappa = 1 / R (1/m, 9.47).
- Cornering stiffnesses ``c_alpha_f``, ``c_alpha_r`` (N/rad) are per axle (both tyres of an
  axle together), slip angles alpha (rad) positive when they produce a positive (leftward)
  force: F_y = C_alpha * alpha (9.40)-(9.41).
- K_us (rad) is the understeer gradient of (9.54) with a_y / g dimensionless (the DESIGN.md
  erratum: (9.53), (9.58), (10.14) divide by g). K_us > 0 understeer, = 0 neutral,
  < 0 oversteer (the notes' third case in 9.6.1 is oversteer, not neutral steer).

Presets
-------
:data:`PASSENGER_CAR` (a mid-size saloon, mildly understeering) and :data:`RACECAR`
(pybullet_data's 1:10 ``racecar/racecar.urdf``; tyre stiffnesses are estimates, see there).

Example
-------
The passenger car's understeer gradient and its characteristic speed (9.59):

>>> round(PASSENGER_CAR.K_us, 5), round(characteristic_speed(PASSENGER_CAR), 2)
(0.03113, 28.63)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.control.lti import StateSpace
from robolab_ros.errors import InputError, check_finite

G = 9.81


# ---------------------------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleParams:
    """Single-track (bicycle) vehicle parameters (9.5-9.7).

    Attributes
    ----------
    m : float
        Mass (kg).
    Iz : float
        Yaw moment of inertia about the CoG (kg m^2).
    lf, lr : float
        CoG to front / rear axle (m); the wheelbase is L = lf + lr.
    c_alpha_f, c_alpha_r : float
        Front / rear axle cornering stiffness (N/rad), both tyres of the axle.
    track : float
        Track width B (m) of the steered axle, for the Ackermann angles (9.26)-(9.27).
    max_steer : float
        Road-wheel steering limit (rad).
    g : float
        Gravitational acceleration (m/s^2).
    name : str
    """

    m: float
    Iz: float
    lf: float
    lr: float
    c_alpha_f: float
    c_alpha_r: float
    track: float = 0.0
    max_steer: float = 0.6
    g: float = G
    name: str = ''

    def __post_init__(self):
        for f in ('m', 'Iz', 'lf', 'lr', 'c_alpha_f', 'c_alpha_r', 'max_steer', 'g'):
            val = getattr(self, f)
            check_finite(f'VehicleParams.{f}', val)
            if not val > 0:
                raise InputError(f'VehicleParams.{f} must be > 0; got {val}')
        check_finite('VehicleParams.track', self.track)
        if self.track < 0:
            raise InputError(f'VehicleParams.track (m) must be >= 0; got {self.track}')

    @property
    def L(self):
        """Wheelbase lf + lr (m)."""
        return self.lf + self.lr

    @property
    def K_us(self):
        """Understeer gradient (rad) of (9.54)."""
        return understeer_gradient(self)


#: A mid-size passenger car (typical values; Gillespie / Rajamani ranges): 1500 kg,
#: Iz = 2500 kg m^2, lf = 1.2 m, lr = 1.4 m (54 % of the weight on the front axle),
#: C_alpha_f = 80 kN/rad, C_alpha_r = 100 kN/rad per axle, track 1.55 m, steer limit 0.6 rad.
#: K_us = 0.0311 rad (1.8 deg/g, understeer), V_char = 28.6 m/s.
PASSENGER_CAR = VehicleParams(m=1500.0, Iz=2500.0, lf=1.2, lr=1.4, c_alpha_f=80e3,
                              c_alpha_r=100e3, track=1.55, max_steer=0.6,
                              name='passenger car')



def _positive(name, value):
    check_finite(name, value)
    if not value > 0:
        raise InputError(f'{name} must be > 0; got {value}')
    return float(value)


# ---------------------------------------------------------------------------------------------
# low-speed turning: Ackermann (9.25)-(9.27)
# ---------------------------------------------------------------------------------------------

def ackermann_angles(L, B, R):
    """Exact Ackermann steering angles (inner, outer) (rad) for a turn of radius R (9.26)-(9.27).

    The instantaneous centre lies on the rear-axle line at distance R (m) from the rear-axle
    centre; each front wheel (B/2 from the centre line) points perpendicular to its ray:
    delta_i = atan(L / (R - B/2)) > delta_o = atan(L / (R + B/2)), and
    cot(delta_o) - cot(delta_i) = B / L (9.27) holds exactly.

    Parameters
    ----------
    L : float
        Wheelbase (m).
    B : float
        Track width of the steered axle (m).
    R : float
        Turn radius of the rear-axle centre (m), > B / 2.
    """
    L = _positive('L (m)', L)
    check_finite('B (m)', B)
    check_finite('R (m)', R)
    if not R > B / 2:
        raise InputError(f'R (m) must exceed half the track B/2 = {B / 2}; got {R}')
    return math.atan(L / (R - B / 2)), math.atan(L / (R + B / 2))


def ackermann_small_angle(L, B, R):
    """Small-angle Ackermann angles (inner, outer) (rad) of (9.26): L / (R -+ B/2), each
    wheel's arctan(L / R) ~ L / R of (9.25)."""
    return L / (R - B / 2), L / (R + B / 2)


def ackermann_residual(delta_o, delta_i, L, B):
    """cot(delta_o) - cot(delta_i) - B / L of (9.27); zero for an exact Ackermann pair."""
    return 1.0 / math.tan(delta_o) - 1.0 / math.tan(delta_i) - B / L


def ackermann_wheel_angles(delta, L, B):
    """(delta_left, delta_right) (rad) of an Ackermann linkage for a bicycle angle delta (rad).

    The virtual centre wheel's delta sets the turn (R = L / tan(delta) about the rear-axle
    centre); cot(delta_left) = cot(delta) - B/(2L), cot(delta_right) = cot(delta) + B/(2L).
    Works for both signs of delta (the inner wheel is the left one for delta > 0); delta = 0
    gives (0, 0). For a plant that positions the two steering hinges.
    """
    check_finite('delta (rad)', delta)
    if abs(delta) < 1e-12:
        return 0.0, 0.0
    if not abs(delta) < math.pi / 2:
        raise InputError(f'delta (rad) must lie in (-pi/2, pi/2); got {delta}')
    t = math.tan(abs(delta))
    # tan(delta_w) = 1 / (cot(delta) -+ B/(2L)) = t / (1 -+ t B / (2L)); atan2 keeps an inner
    # wheel beyond 90 deg (very tight turns) on the right branch
    inner = math.atan2(t, 1.0 - t * B / (2.0 * L))
    outer = math.atan2(t, 1.0 + t * B / (2.0 * L))
    return (inner, outer) if delta > 0 else (-outer, -inner)


# ---------------------------------------------------------------------------------------------
# kinematic bicycle (9.28)-(9.38)
# ---------------------------------------------------------------------------------------------

def kinematic_sideslip(delta, lf, lr):
    """Kinematic sideslip at the CoG (rad): beta = atan(lr tan(delta) / (lf + lr)) (9.34),
    (9.38)."""
    return math.atan(lr * math.tan(delta) / (lf + lr))


def kinematic_turn_radius(delta, lf, lr):
    """Turn radius of the CoG (m) of the kinematic bicycle: R = lr / sin(beta) (9.29)-(9.31),
    equal to (lf + lr) / (tan(delta) cos(beta)) (9.32). Signed like delta; inf for delta = 0."""
    beta = kinematic_sideslip(delta, lf, lr)
    return math.inf if beta == 0 else lr / math.sin(beta)


def kinematic_bicycle_rhs(state, V, delta, lf, lr):
    """Time derivative of (X, Y, psi) of the kinematic bicycle (9.35)-(9.38).

    X_dot = V cos(psi + beta), Y_dot = V sin(psi + beta),
    psi_dot = V cos(beta) tan(delta) / (lf + lr) (9.37; the DESIGN.md erratum: (9.33) prints
    tan(beta)). (X, Y) is the CoG in the inertial frame (m), psi the heading (rad),
    V the CoG speed (m/s).
    """
    _, _, psi = state
    beta = kinematic_sideslip(delta, lf, lr)
    return np.array([V * math.cos(psi + beta), V * math.sin(psi + beta),
                     V * math.cos(beta) * math.tan(delta) / (lf + lr)])


class KinematicBicycle:
    """The kinematic bicycle (9.35)-(9.38) integrated with RK4 (constant V, delta over a step).

    Parameters
    ----------
    lf, lr : float
        CoG to front / rear axle (m).
    state0 : array_like (3,)
        Initial (X, Y, psi) (m, m, rad).
    """

    def __init__(self, lf, lr, state0=(0.0, 0.0, 0.0)):
        self.lf, self.lr = _positive('lf (m)', lf), _positive('lr (m)', lr)
        self._state0 = check_finite('state0', np.asarray(state0, dtype=float)).copy()
        self.reset()

    def reset(self, state=None):
        """Restart at ``state`` (default state0)."""
        self.state = self._state0.copy() if state is None else np.asarray(state, float).copy()

    def update(self, V, delta, dt):
        """Advance ``dt`` (s) at speed V (m/s) and steering delta (rad); returns (X, Y, psi)."""
        check_finite('V, delta, dt', [V, delta, dt])
        f = lambda s: kinematic_bicycle_rhs(s, V, delta, self.lf, self.lr)  # noqa: E731
        x = self.state
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        self.state = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return self.state.copy()


def yaw_rate_from_steer(delta, V, L):
    """Yaw rate (rad/s) of a bicycle referenced at the rear axle: omega = V tan(delta) / L.

    The ros2_controllers bicycle_steering_controller convention of INTERFACES.md.
    """
    return V * math.tan(delta) / L


def steer_from_yaw_rate(omega, V, L, v_min=1e-3):
    """Steering angle (rad) for a yaw rate omega (rad/s) at speed V (m/s): atan(omega L / V).

    Below ``v_min`` (m/s) the yaw rate carries no steering information and 0 is returned.
    """
    if abs(V) < v_min:
        return 0.0
    return math.atan(omega * L / V)


# ---------------------------------------------------------------------------------------------
# tyres (9.39)-(9.41), (9.78)-(9.79)
# ---------------------------------------------------------------------------------------------

def slip_angles(v, r, u, delta, lf, lr, small_angle=True):
    """Front and rear slip angles (alpha_f, alpha_r) (rad) (9.78)-(9.79), or (9.39) exactly.

    alpha_f = delta - (v + lf r) / u, alpha_r = -(v - lr r) / u; with ``small_angle`` False
    the arctangent of (9.39) replaces the ratio.

    Parameters
    ----------
    v, r : float
        Lateral speed (m/s) and yaw rate (rad/s) at the CoG.
    u : float
        Forward speed (m/s), > 0.
    delta : float
        Front steering angle (rad).
    lf, lr : float
        CoG to axles (m).
    """
    u = _positive('u (m/s)', u)
    if small_angle:
        return delta - (v + lf * r) / u, -(v - lr * r) / u
    return delta - math.atan2(v + lf * r, u), -math.atan2(v - lr * r, u)


def linear_tyre_forces(alpha_f, alpha_r, c_alpha_f, c_alpha_r):
    """Axle lateral forces (N) of the linear tyre (9.40)-(9.41): F_y = C_alpha alpha."""
    return c_alpha_f * alpha_f, c_alpha_r * alpha_r


# ---------------------------------------------------------------------------------------------
# steady-state cornering and handling (9.42)-(9.60)
# ---------------------------------------------------------------------------------------------

def understeer_gradient(p):
    """Understeer gradient K_us (rad) of (9.54): (m g / L) (lr / C_alpha_f - lf / C_alpha_r)."""
    return p.m * p.g / p.L * (p.lr / p.c_alpha_f - p.lf / p.c_alpha_r)


def classify_steering(K_us, tol=1e-6):
    """'understeer' (K_us > tol), 'oversteer' (K_us < -tol) or 'neutral' (9.6.1, corrected).

    Parameters
    ----------
    K_us : float or VehicleParams
        Understeer gradient (rad), or a vehicle.
    tol : float
        Band (rad) treated as neutral.
    """
    k = understeer_gradient(K_us) if isinstance(K_us, VehicleParams) else float(K_us)
    if k > tol:
        return 'understeer'
    if k < -tol:
        return 'oversteer'
    return 'neutral'


def steady_state_axle_forces(p, R, u):
    """Axle forces (F_yf, F_yr) (N) of steady cornering (9.51)-(9.52): the solution of the
    force balance F_yf + F_yr = m u^2 / R (9.48) and the moment balance
    lf F_yf - lr F_yr = 0 (9.49)-(9.50)."""
    may = p.m * u * u / R
    return p.lr / p.L * may, p.lf / p.L * may


def steady_state_steer(p, R, u):
    """Steering angle (rad) for steady cornering at radius R (m), speed u (m/s) (9.53).

    delta = L / R + K_us a_y / g with a_y = u^2 / R (9.45), (9.56) (erratum: the notes print a
    for g): delta = L / R + alpha_f - alpha_r (9.43) = L / R + F_yf / C_alpha_f - F_yr /
    C_alpha_r (9.44) with the axle forces of (9.51)-(9.52).
    """
    check_finite('R (m)', R)
    if R == 0:
        raise InputError('R (m) must be non-zero (use inf for straight driving); got 0')
    return p.L / R + understeer_gradient(p) * (u * u / R) / p.g


def yaw_rate_gain(p, u):
    """Steady-state yaw-rate gain r / delta (1/s) of (9.58): u / (L + K_us u^2 / g), from
    r = u / R (9.55) in delta = (r / u) (L + K_us u^2 / g) (9.57).

    Infinite at the critical speed of an oversteering vehicle and negative beyond it.
    """
    den = p.L + understeer_gradient(p) * u * u / p.g
    return math.inf if den == 0 else u / den


def characteristic_speed(p):
    """Characteristic speed (m/s) of an understeering vehicle: sqrt(g L / K_us) (9.59).

    There the steering needed for a turn is twice the low-speed (Ackermann) angle and the
    yaw-rate gain (9.58) is at its maximum. inf for a neutral vehicle, nan for an oversteering
    one (it has none).
    """
    k = understeer_gradient(p)
    if k > 0:
        return math.sqrt(p.g * p.L / k)
    return math.inf if k == 0 else math.nan


def critical_speed(p):
    """Critical speed (m/s) of an oversteering vehicle: sqrt(g L / -K_us) (9.60).

    Above it the vehicle is unstable (a positive real eigenvalue of (10.1)). inf for neutral
    and understeering vehicles (they have none).
    """
    k = understeer_gradient(p)
    return math.sqrt(p.g * p.L / -k) if k < 0 else math.inf


def steady_state_sideslip(p, R, u):
    """Steady-state CoG sideslip (rad) at radius R (m), speed u (m/s) of the linear bicycle.

    beta_ss = lr / R - m lf u^2 / (L C_alpha_r R), from the rear slip angle (9.79) and the rear
    axle force (9.51); it changes sign at u = sqrt(lr L C_alpha_r / (m lf)). Needed by the
    sideslip term of the feedforward (10.13).
    """
    return p.lr / R - p.m * p.lf * u * u / (p.L * p.c_alpha_r * R)


@dataclass(frozen=True)
class UndersteerFit:
    """Least-squares K_us from circle runs (9.53): delta - L/R = K_us a_y / g.

    Attributes
    ----------
    K_us : float
        Understeer gradient (rad).
    residual_rms : float
        RMS of delta - L/R - K_us a_y / g over the runs (rad).
    residual_max : float
        Largest |residual| (rad).
    K_us_std : float
        Standard error of K_us (rad) from the residuals (nan with one run).
    n : int
        Number of runs.
    """

    K_us: float
    residual_rms: float
    n: int
    residual_max: float = math.nan
    K_us_std: float = math.nan


def fit_understeer_gradient(delta, R, u, L, g=G, exact_kinematic=False):
    """Identify K_us (rad) from steady-state circle runs, the test of 9.6 (9.53).

    Least squares of delta - L/R = K_us a_y / g, a_y = u^2 / R (9.45), through the origin as
    (9.53) is (with the DESIGN.md erratum: a_y / g). With ``exact_kinematic`` the low-speed
    term is the exact Ackermann angle atan(L / R) of the rear-axle circle (9.25)-(9.27)
    instead of its small-angle form L / R, which at delta = 0.15 rad already differs by
    1e-3 rad, the size of K_us a_y / g of a mildly understeering car at a_y = 0.05 g.

    Parameters
    ----------
    delta : array_like (n,)
        Steady steering angles (rad).
    R : array_like (n,)
        Measured turn radii (m), e.g. V / r from the yaw rate (of the rear-axle centre with
        ``exact_kinematic``).
    u : array_like (n,)
        Speeds (m/s).
    L : float
        Wheelbase (m).
    g : float
        m/s^2.
    exact_kinematic : bool
        atan(L / R) in place of L / R.

    Returns
    -------
    UndersteerFit
        K_us, the rms and largest residual (rad), the standard error of K_us and the number
        of runs. Use runs in the linear range (small a_y / g); a large residual signals tyre
        saturation or a car that (9.53) does not describe.

    Example
    -------
    Two runs of a car with K_us = 0.05 rad (delta - L/R = 0.05 a_y / g exactly):

    >>> R, u = np.array([5.0, 5.0]), np.array([2.0, 3.0])
    >>> fit = fit_understeer_gradient(0.3 / R + 0.05 * u**2 / R / 9.81, R, u, 0.3)
    >>> round(fit.K_us, 12), fit.residual_rms < 1e-15
    (0.05, True)
    """
    delta, R, u = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (delta, R, u))
    if not (delta.shape == R.shape == u.shape) or delta.ndim != 1 or delta.size < 1:
        raise InputError(f'delta, R, u must be equal-length 1-D arrays; got shapes '
                         f'{delta.shape}, {R.shape}, {u.shape}')
    check_finite('delta, R, u', np.concatenate([delta, R, u]))
    if np.any(R == 0):
        raise InputError(f'R (m) must be non-zero (inf for straight runs); got {R.tolist()}')
    x = u * u / R / g                                                   # a_y / g (9.45)
    y = delta - (np.arctan(L / R) if exact_kinematic else L / R)        # (9.53)
    if not np.any(np.abs(x) > 0):
        raise InputError('fit_understeer_gradient needs at least one run with a_y != 0')
    k = float(x @ y / (x @ x))
    res = y - k * x
    n = delta.size
    std = float(np.sqrt(res @ res / (n - 1) / (x @ x))) if n > 1 else math.nan
    return UndersteerFit(K_us=k, residual_rms=float(np.sqrt(np.mean(res ** 2))), n=n,
                         residual_max=float(np.max(np.abs(res))), K_us_std=std)


def front_stiffness_for_understeer(p, K_us):
    """C_alpha_f (N/rad) that gives ``p`` the understeer gradient K_us (rad) with its
    C_alpha_r: (9.54) K_us = (m g / L) (lr / C_alpha_f - lf / C_alpha_r) solved for
    C_alpha_f.

    For a vehicle whose K_us is identified (circle runs, :func:`fit_understeer_gradient`) but
    whose tyre stiffnesses are not: the model then has the measured steady-state handling.

    >>> round(front_stiffness_for_understeer(PASSENGER_CAR, PASSENGER_CAR.K_us), 6)
    80000.0
    """
    check_finite('K_us (rad)', K_us)
    inv = K_us * p.L / (p.m * p.g) + p.lf / p.c_alpha_r
    if not inv > 0:
        raise InputError(f'K_us = {K_us} rad is out of reach with C_alpha_r = '
                         f'{p.c_alpha_r} N/rad: it needs C_alpha_f <= 0')
    return p.lr / inv


#: The racecar's understeer gradient (rad), identified by ``tools/identify_kus.py`` from 14
#: steady-state circle runs of the PyBullet plant (1-3 m/s, delta 0.05-0.2 rad, a_y <= 0.2 g):
#: the least-squares fit of (9.53) gives 0.0598 rad, standard error 0.016, residual rms
#: 0.0056 rad (max 0.0087). The residual is as large as the signal: PyBullet's contact
#: friction has no slip stiffness, and the racecar's steering excess delta - atan(L/R) is
#: nearly constant in a_y at each speed (about 0.01 rad at 1-1.5 m/s, 0.005 at 2-2.5 m/s), so
#: (9.53) describes it only roughly. The preset, config/vehicle.yaml's ``k_us`` and the
#: controller's feedforward (10.14) all use this value.
RACECAR_K_US = 0.060

#: pybullet_data's ``racecar/racecar.urdf`` (1:10 scale, front-steered, rear-driven).
#: From the URDF: total mass 5.89 kg, wheelbase 0.325 m, track 0.2 m, wheel radius 0.05 m,
#: CoG 0.155 m ahead of the rear axle (lr = 0.155, lf = 0.170), Iz about the CoG 0.248 kg m^2
#: (every link's izz plus its m d^2 about the CoG, = pinocchio's centroidal inertia; the plant
#: loads the URDF with URDF_USE_INERTIA_FROM_FILE; the earlier 0.12 left out the m d^2).
#: Steering hinges are limited to +-1.0 rad in the URDF; 0.6 rad is used here.
#: The cornering stiffnesses are ESTIMATES, not identified: PyBullet's contact friction
#: (lateral friction 0.5) has no slip-stiffness parameter. C_alpha_r = 300 N/rad (c_r = 10 /rad
#: of F_z,r = 30.3 N) is assumed; C_alpha_f (about 172 N/rad, c_f = 6.2 /rad of F_z,f =
#: 27.6 N) is the one that gives the identified :data:`RACECAR_K_US` through (9.54)
#: (:func:`front_stiffness_for_understeer`). At delta = 0.4 rad and 2 m/s the circle run gives
#: an apparent K_us of 0.39 rad (the tyres saturate near a_y = 0.3 g): the linear model holds
#: only in the linear range.
_RACECAR_GEOMETRY = VehicleParams(m=5.9, Iz=0.248, lf=0.170, lr=0.155, c_alpha_f=170.0,
                                  c_alpha_r=300.0, track=0.2, max_steer=0.6)
RACECAR = VehicleParams(m=5.9, Iz=0.248, lf=0.170, lr=0.155,
                        c_alpha_f=front_stiffness_for_understeer(_RACECAR_GEOMETRY,
                                                                 RACECAR_K_US),
                        c_alpha_r=300.0, track=0.2, max_steer=0.6,
                        name='pybullet racecar (K_us identified, tyre stiffnesses estimated)')


# ---------------------------------------------------------------------------------------------
# dynamic bicycle (9.80)-(9.81), (10.1)-(10.2)
# ---------------------------------------------------------------------------------------------

def dynamic_bicycle_matrices(p, u):
    """A (2x2) and B (2x1) of the linear dynamic bicycle (9.80)-(9.81), state (v, r).

    v_dot = -(Cf + Cr)/(m u) v + (-u + (lr Cr - lf Cf)/(m u)) r + Cf/m delta,
    r_dot = (lr Cr - lf Cf)/(Iz u) v - (lf^2 Cf + lr^2 Cr)/(Iz u) r + lf Cf/Iz delta
    (the DESIGN.md erratum: the notes divide the r coefficient by m u instead of Iz u).
    """
    u = _positive('u (m/s)', u)
    cf, cr, lf, lr, m, iz = p.c_alpha_f, p.c_alpha_r, p.lf, p.lr, p.m, p.Iz
    A = np.array([[-(cf + cr) / (m * u), -u + (lr * cr - lf * cf) / (m * u)],
                  [(lr * cr - lf * cf) / (iz * u), -(lf * lf * cf + lr * lr * cr) / (iz * u)]])
    B = np.array([[cf / m], [lf * cf / iz]])
    return A, B


def dynamic_bicycle(p, u):
    """The dynamic bicycle as a StateSpace (10.1)-(10.2) at forward speed u (m/s).

    State x = (v (m/s), r (rad/s)), input delta (rad), outputs y = (a_y (m/s^2), r (rad/s),
    beta (rad)) with a_y = v_dot + u r (9.69) and beta = v / u (9.24).
    """
    A, B = dynamic_bicycle_matrices(p, u)
    C = np.vstack([A[0] + np.array([0.0, u]), [0.0, 1.0], [1.0 / u, 0.0]])
    D = np.array([[B[0, 0]], [0.0], [0.0]])
    return StateSpace(A, B, C, D)


@dataclass(frozen=True)
class YawMode:
    """The dynamic bicycle's eigen-structure at one speed (10.1).

    Attributes
    ----------
    eigenvalues : ndarray (2,) complex
    natural_frequency : float
        sqrt(det A) (rad/s); nan when det A < 0 (a positive real eigenvalue).
    damping : float
        -trace(A) / (2 sqrt(det A)); > 1 for two real eigenvalues, nan when det A < 0.
    oscillatory : bool
        A complex pair.
    stable : bool
        Both eigenvalues in the open left half-plane.
    """

    eigenvalues: np.ndarray
    natural_frequency: float
    damping: float
    oscillatory: bool
    stable: bool


def yaw_mode(p, u):
    """Eigenvalues, natural frequency and damping of the dynamic bicycle at u (m/s) (10.1)."""
    A, _ = dynamic_bicycle_matrices(p, u)
    lam = np.linalg.eigvals(A)
    det, tr = float(np.linalg.det(A)), float(np.trace(A))
    if det > 0:
        wn = math.sqrt(det)
        zeta = -tr / (2 * wn)
    else:
        wn = zeta = math.nan
    return YawMode(eigenvalues=lam, natural_frequency=wn, damping=zeta,
                   oscillatory=bool(np.any(np.abs(lam.imag) > 1e-12)),
                   stable=bool(np.all(lam.real < 0)))


# ---------------------------------------------------------------------------------------------
# vehicle-road error model (10.3)-(10.10)
# ---------------------------------------------------------------------------------------------
# Sign convention of the errors (the one of robolab_ros.vehicle.lateral): y_e is the lateral
# offset of the CoG from the path, positive when the vehicle is LEFT of the path; psi_e =
# psi - psi_path. The notes' (10.3)-(10.4) define y_e = y_des - y and psi_e = psi_des - psi,
# the negatives of these; the equations below are (10.6)-(10.10) with that sign flipped.

def vehicle_road_model(p, u):
    """The vehicle-road model of 10.3 at speed u (m/s): the dynamic bicycle plus the road errors.

    State x = (v, r, y_e, psi_e) (m/s, rad/s, m, rad), input (delta (rad), kappa (1/m)):
    y_e_dot = v + u psi_e (10.9), psi_e_dot = r - u kappa (10.10, psi_des_dot = u / R).
    Four poles: the two of the vehicle and two at the origin (10.3). Outputs (y_e, psi_e).
    """
    A2, B2 = dynamic_bicycle_matrices(p, u)
    A = np.zeros((4, 4))
    A[:2, :2] = A2
    A[2, 0], A[2, 3] = 1.0, u
    A[3, 1] = 1.0
    B = np.zeros((4, 2))
    B[:2, 0] = B2[:, 0]
    B[3, 1] = -u
    C = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return StateSpace(A, B, C, np.zeros((2, 2)))


@dataclass(frozen=True)
class ErrorModelLPV:
    """The error model (10.3)-(10.10) written as a linear parameter-varying system in u.

    State x = (y_e, y_e_dot, psi_e, psi_e_dot), inputs delta (rad) and psi_des_dot (rad/s):
    x_dot = A(u) x + B1 delta + B2(u) psi_des_dot with A(u) = A0 + A1 / u and
    B2(u) = B2_inv_u / u + B2_u u. B1 does not depend on u.
    """

    A0: np.ndarray
    A1: np.ndarray
    B1: np.ndarray
    B2_inv_u: np.ndarray
    B2_u: np.ndarray

    def matrices(self, u):
        """(A, B1, B2) (4x4, 4x1, 4x1) at forward speed u (m/s) > 0."""
        u = _positive('u (m/s)', u)
        return self.A0 + self.A1 / u, self.B1.copy(), self.B2_inv_u / u + self.B2_u * u


def error_model_lpv(p):
    """The LPV error model of the vehicle (10.3)-(10.10) in the states of the errors and rates.

    Derived from (9.80)-(9.81) with v = y_e_dot - u psi_e and r = psi_e_dot + psi_des_dot
    (constant psi_des_dot), giving Rajamani's lateral error dynamics (with axle stiffnesses):

    y_e_ddot = -(Cf+Cr)/(m u) y_e_dot + (Cf+Cr)/m psi_e + (lr Cr - lf Cf)/(m u) psi_e_dot
               + Cf/m delta + (-(lf Cf - lr Cr)/(m u) - u) psi_des_dot
    psi_e_ddot = -(lf Cf - lr Cr)/(Iz u) y_e_dot + (lf Cf - lr Cr)/Iz psi_e
               - (lf^2 Cf + lr^2 Cr)/(Iz u) psi_e_dot + lf Cf/Iz delta
               - (lf^2 Cf + lr^2 Cr)/(Iz u) psi_des_dot
    """
    cf, cr, lf, lr, m, iz = p.c_alpha_f, p.c_alpha_r, p.lf, p.lr, p.m, p.Iz
    A0 = np.zeros((4, 4))
    A1 = np.zeros((4, 4))
    A0[0, 1] = 1.0
    A0[2, 3] = 1.0
    A1[1, 1] = -(cf + cr) / m
    A0[1, 2] = (cf + cr) / m
    A1[1, 3] = (lr * cr - lf * cf) / m
    A1[3, 1] = -(lf * cf - lr * cr) / iz
    A0[3, 2] = (lf * cf - lr * cr) / iz
    A1[3, 3] = -(lf * lf * cf + lr * lr * cr) / iz
    B1 = np.array([[0.0], [cf / m], [0.0], [lf * cf / iz]])
    B2_inv_u = np.array([[0.0], [-(lf * cf - lr * cr) / m], [0.0],
                         [-(lf * lf * cf + lr * lr * cr) / iz]])
    B2_u = np.array([[0.0], [-1.0], [0.0], [0.0]])
    return ErrorModelLPV(A0=A0, A1=A1, B1=B1, B2_inv_u=B2_inv_u, B2_u=B2_u)


def error_model(p, u):
    """The error model at speed u (m/s) as a StateSpace; inputs (delta, psi_des_dot), C = I."""
    A, B1, B2 = error_model_lpv(p).matrices(u)
    return StateSpace(A, np.hstack([B1, B2]), np.eye(4), np.zeros((4, 2)))
