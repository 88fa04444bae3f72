"""The nonlinear single-track (bicycle) model (L9 §9.7, (9.61)-(9.79)) with saturating tyres.

Derivation, as in the notes: in the vehicle frame the CoG velocity is u i + v j (9.61); the
frame turns at the yaw rate r, so di/dt = r j, dj/dt = -r i (9.63)-(9.66) and the acceleration
is (u_dot - v r) i + (v_dot + u r) j (9.62), (9.67). Newton-Euler (9.68)-(9.70) with u
constant (9.73) -- the drive supplies whatever longitudinal force keeps it so:

    m (v_dot + u r) = F_yf cos(delta) + F_yr            (9.69), (9.71), (9.74)
    Iz r_dot      = lf F_yf cos(delta) - lr F_yr         (9.70), (9.72), (9.75)

with the axle forces of a tyre law, F_yf = F_f(alpha_f), F_yr = F_r(alpha_r) (9.76)-(9.77),
and the slip angles of (9.39): alpha_f = delta - atan((v + lf r) / u),
alpha_r = -atan((v - lr r) / u). With ``small_angles=True`` the notes' approximations are
used instead -- cos(delta) = 1 (9.71) and the slip-angle ratios of (9.78)-(9.79) -- and with
linear tyres the model then *is* the linear dynamic bicycle (9.80)-(9.81).

State x = (v (m/s), r (rad/s)), input delta (rad); outputs y = (a_y (m/s^2), r (rad/s),
beta (rad)) with a_y = v_dot + u r (9.69) and beta = atan(v / u) (9.24), the outputs of
:func:`~robolab_ros.vehicle.bicycle.dynamic_bicycle`. The model is a nonlinear state-space
model (2.1)-(2.2): :meth:`SingleTrack.linearize` gives its LTI model about a steady state,
:meth:`SingleTrack.steady_state` the steady cornering a steering angle holds.

Example
-------
The passenger car at 20 m/s on a dry road (mu = 0.9): at a small steering angle (a_y =
0.05 g) the nonlinear model's steady yaw rate is within 1 % of the linear model's (9.58);
at a large one the tyres saturate and the lateral acceleration stays below mu g.

>>> from robolab_ros.vehicle.bicycle import PASSENGER_CAR, yaw_rate_gain
>>> car = SingleTrack.with_brush_tyres(PASSENGER_CAR, u=20.0, mu=0.9)
>>> ss = car.steady_state(0.005)
>>> round(float(ss.x[1] / (yaw_rate_gain(PASSENGER_CAR, 20.0) * 0.005)), 3)
0.993
>>> a_y = car.outputs(car.steady_state(0.1).x, 0.1)[0]
>>> bool(a_y < 0.9 * PASSENGER_CAR.g), round(float(a_y), 2)
(True, 8.05)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.control.nonlinear import find_equilibrium, linearize
from robolab_ros.errors import InputError, check_finite
from robolab_ros.vehicle.bicycle import VehicleParams, slip_angles
from robolab_ros.vehicle.tyre import LinearTyre, brush_tyres

__all__ = ['SingleTrack']


def _scalar_input(u_in):
    arr = np.asarray(u_in, dtype=float).reshape(-1)
    if arr.size != 1:
        raise InputError(f'the input of the single-track model is delta alone; got '
                         f'{arr.size} values {arr.tolist()}')
    return float(arr[0])


@dataclass(frozen=True)
class SingleTrack:
    """Nonlinear single-track model at constant forward speed (9.61)-(9.79).

    Attributes
    ----------
    params : VehicleParams
        Mass, yaw inertia and axle positions (the stiffnesses are the tyres').
    u : float
        Forward speed (m/s), > 0 (9.73).
    front, rear : tyre
        Axle force laws with ``force(alpha) -> F_y`` (N): :class:`~.tyre.BrushTyre`
        (saturating) or :class:`~.tyre.LinearTyre`.
    small_angles : bool
        True: the notes' approximations cos(delta) = 1 (9.71) and slip angles (9.78)-(9.79);
        False (default): exact projections and (9.39).
    """

    params: VehicleParams
    u: float
    front: object
    rear: object
    small_angles: bool = False

    def __post_init__(self):
        if not isinstance(self.params, VehicleParams):
            raise InputError(f'SingleTrack.params must be VehicleParams; got '
                             f'{type(self.params).__name__}')
        check_finite('SingleTrack.u', self.u)
        if not self.u > 0:
            raise InputError(f'SingleTrack.u (m/s) must be > 0; got {self.u}')
        for name in ('front', 'rear'):
            if not callable(getattr(getattr(self, name), 'force', None)):
                raise InputError(f'SingleTrack.{name} must be a tyre with force(alpha); got '
                                 f'{type(getattr(self, name)).__name__}')

    @classmethod
    def with_brush_tyres(cls, params, u, mu, small_angles=False):
        """The vehicle on :class:`~.tyre.BrushTyre` axles: its stiffnesses, static loads, mu."""
        front, rear = brush_tyres(params, mu)
        return cls(params, u, front, rear, small_angles)

    @classmethod
    def with_linear_tyres(cls, params, u, small_angles=True):
        """The vehicle on linear tyres (9.76)-(9.77); with the default small angles this is
        the linear dynamic bicycle (9.80)-(9.81) written as a nonlinear model."""
        return cls(params, u, LinearTyre(params.c_alpha_f), LinearTyre(params.c_alpha_r),
                   small_angles)

    def slip_angles(self, x, delta):
        """(alpha_f, alpha_r) (rad) at state x = (v, r) and steering delta: (9.39) or
        (9.78)-(9.79)."""
        v, r = x
        p = self.params
        return slip_angles(v, r, self.u, delta, p.lf, p.lr, small_angle=self.small_angles)

    def tyre_forces(self, x, delta):
        """Axle lateral forces (F_yf, F_yr) (N) (9.76)-(9.77), each perpendicular to its wheel."""
        alpha_f, alpha_r = self.slip_angles(x, delta)
        return self.front.force(alpha_f), self.rear.force(alpha_r)

    def f(self, x, u_in):
        """x_dot = (v_dot, r_dot) of (9.74)-(9.75) at x = (v, r), input delta (rad) (2.1)."""
        v, r = check_finite('x (v m/s, r rad/s)', x)
        delta = _scalar_input(u_in)
        fyf, fyr = self.tyre_forces((v, r), delta)
        p = self.params
        fyf_body = fyf if self.small_angles else fyf * math.cos(delta)
        return np.array([(fyf_body + fyr) / p.m - self.u * r,
                         (p.lf * fyf_body - p.lr * fyr) / p.Iz])

    def outputs(self, x, u_in):
        """Outputs y = (a_y (m/s^2), r (rad/s), beta (rad)) (2.2).

        a_y = v_dot + u r (9.69), beta = atan(v / u) (9.24).
        """
        v, r = check_finite('x (v m/s, r rad/s)', x)
        v_dot = self.f((v, r), u_in)[0]
        beta = v / self.u if self.small_angles else math.atan2(v, self.u)
        return np.array([v_dot + self.u * r, r, beta])

    def steady_state(self, delta, guess=None, tol=1e-9):
        """Steady cornering (x_dot = 0) at a constant steering angle delta (rad).

        Returns the :class:`~robolab_ros.control.nonlinear.Equilibrium` (x = (v, r)); beyond
        the friction limit there may be none (``success`` False). The default guess is the
        linear model's steady state, capped at the yaw rate of a_y = mu g when the tyres
        have a limit.
        """
        check_finite('delta (rad)', delta)
        if guess is None:
            p = self.params
            # the linear model's K_us (9.54) from the tyres' slopes at zero slip
            c_f = self.front.force(1e-9) / 1e-9
            c_r = self.rear.force(1e-9) / 1e-9
            k_us = p.m * p.g / p.L * (p.lr / c_f - p.lf / c_r)
            r = self.u * delta / (p.L + k_us * self.u ** 2 / p.g)
            limit = getattr(self.front, 'mu', None)
            if limit is not None:
                r = float(np.clip(r, -limit * p.g / self.u, limit * p.g / self.u))
            guess = (0.0, r)
        return find_equilibrium(self.f, guess, [delta], tol=tol)

    def linearize(self, x0=(0.0, 0.0), delta0=0.0, require_equilibrium=True, step=1e-6):
        """The LTI model (2.3)-(2.6) about (x0, delta0), outputs (a_y, r, beta); see
        :func:`~robolab_ros.control.nonlinear.linearize`.

        About straight running it is :func:`~robolab_ros.vehicle.bicycle.dynamic_bicycle`
        (exactly so with linear tyres and small angles). The small default step is for that
        point: at zero slip the brush tyre's force is C^1 but not C^2 (its |tan a| tan a
        term), where central differences converge only at O(step).
        """
        return linearize(self.f, x0, [delta0], g=self.outputs, step=step,
                         require_equilibrium=require_equilibrium)
