"""Tyre lateral force laws (L9 §9.5.3, §9.7): linear (9.40)-(9.41), and one that saturates.

The linear tyre F_y = C_alpha alpha (9.40)-(9.41), (9.76)-(9.77) has no limit: "acceleration
is linearly proportional to steering input resulting in unrealistic values" (end of §9.7).
A real tyre's force rises with the slip angle at the slope C_alpha and then levels off at
the friction limit mu F_z. :class:`BrushTyre` is the brush model with a parabolic contact
pressure (Fiala's closed form): bristles of the contact patch deflect laterally with the
slip, each holding at most mu times its share of the load, so

    F_y = C t - C^2 |t| t / (3 mu F_z) + C^3 t^3 / (27 mu^2 F_z^2),   t = tan(alpha)

while |alpha| < alpha_sl = atan(3 mu F_z / C), and F_y = mu F_z sign(alpha) beyond (the
whole patch slides). Its slope at alpha = 0 is C, so for small slip angles it is the linear
tyre; it is monotonic and bounded, |F_y| <= mu F_z, and smooth at alpha_sl.

Signs follow :mod:`robolab_ros.vehicle.bicycle`: a positive slip angle gives a positive
(leftward) force. Forces in N, angles in rad, per axle (both tyres of an axle together).

Example
-------
The passenger car's front axle (C_alpha 80 kN/rad, static load 7.92 kN) on a dry road
(mu = 0.9): at a slip angle of 0.001 rad the force is within 0.4 % of the linear one; from
15 degrees on it is the friction limit mu F_z.

>>> from robolab_ros.vehicle.bicycle import PASSENGER_CAR
>>> front, rear = brush_tyres(PASSENGER_CAR, mu=0.9)
>>> round(front.f_z, 1), round(front.force(0.001) / LinearTyre(80e3).force(0.001), 4)
(7923.5, 0.9963)
>>> round(front.force(0.5), 1), round(math.degrees(front.saturation_angle), 2)
(7131.1, 14.97)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import InputError, check_finite

__all__ = ['LinearTyre', 'BrushTyre', 'static_axle_loads', 'brush_tyres']


def _positive(owner, name, value, unit):
    check_finite(f'{owner}.{name}', value)
    if not value > 0:
        raise InputError(f'{owner}.{name} ({unit}) must be > 0; got {value}')


def _slip(alpha):
    alpha = check_finite('alpha (rad)', alpha)
    if np.any(np.abs(alpha) >= math.pi / 2):
        raise InputError(f'alpha (rad) must lie in (-pi/2, pi/2); got {alpha.tolist()}')
    return alpha


@dataclass(frozen=True)
class LinearTyre:
    """F_y = C_alpha alpha (9.40)-(9.41), (9.76)-(9.77): no friction limit.

    Attributes
    ----------
    c_alpha : float
        Cornering stiffness (N/rad), > 0.
    """

    c_alpha: float

    def __post_init__(self):
        _positive('LinearTyre', 'c_alpha', self.c_alpha, 'N/rad')

    def force(self, alpha):
        """Lateral force (N) at slip angle alpha (rad), float or array."""
        out = self.c_alpha * _slip(alpha)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class BrushTyre:
    """Brush tyre with a parabolic pressure distribution (Fiala): saturates at mu F_z.

    Attributes
    ----------
    c_alpha : float
        Cornering stiffness (N/rad): the slope at alpha = 0, as in (9.40)-(9.41).
    mu : float
        Friction coefficient (-), > 0.
    f_z : float
        Vertical load (N), > 0.
    """

    c_alpha: float
    mu: float
    f_z: float

    def __post_init__(self):
        _positive('BrushTyre', 'c_alpha', self.c_alpha, 'N/rad')
        _positive('BrushTyre', 'mu', self.mu, '-')
        _positive('BrushTyre', 'f_z', self.f_z, 'N')

    @property
    def max_force(self):
        """The friction limit mu F_z (N)."""
        return self.mu * self.f_z

    @property
    def saturation_angle(self):
        """alpha_sl = atan(3 mu F_z / C_alpha) (rad): from here on the whole patch slides."""
        return math.atan(3.0 * self.max_force / self.c_alpha)

    def force(self, alpha):
        """Lateral force (N) at slip angle alpha (rad), float or array; |F| <= mu F_z."""
        alpha = _slip(alpha)
        c, fmax = self.c_alpha, self.max_force
        t = np.tan(alpha)
        adhesive = c * t - c * c * np.abs(t) * t / (3 * fmax) + c ** 3 * t ** 3 / (27 * fmax ** 2)
        out = np.where(np.abs(alpha) < self.saturation_angle, adhesive, fmax * np.sign(alpha))
        return float(out) if out.ndim == 0 else out


def static_axle_loads(p):
    """Static axle loads (F_zf, F_zr) (N) of a vehicle: m g lr / L and m g lf / L.

    §9.7 assumes no longitudinal or lateral load transfer, so these hold while driving.
    """
    return p.m * p.g * p.lr / p.L, p.m * p.g * p.lf / p.L


def brush_tyres(p, mu):
    """(front, rear) :class:`BrushTyre` of a :class:`~robolab_ros.vehicle.bicycle.VehicleParams`:
    its axle cornering stiffnesses, the static axle loads and friction coefficient mu."""
    fzf, fzr = static_axle_loads(p)
    return BrushTyre(p.c_alpha_f, mu, fzf), BrushTyre(p.c_alpha_r, mu, fzr)
