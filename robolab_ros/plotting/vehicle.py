"""Handling plot (L9.6): the steady-state yaw-rate gain r/δ against speed, V_char / V_crit.

The gain is :func:`bicycle.yaw_rate_gain` (9.58), the speeds :func:`bicycle.characteristic_speed`
(9.59) and :func:`bicycle.critical_speed` (9.60); K_us is the vehicle's (9.54).

Example
-------
>>> d = yaw_rate_gain_data(bicycle.PASSENGER_CAR)
>>> round(d.v_char, 2), d.v_crit, d.steering
(28.63, inf, 'understeer')
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.plotting.figure import new_figure
from robolab_ros.vehicle import bicycle

__all__ = ['PRESETS', 'YawRateGainData', 'vehicle_params', 'yaw_rate_gain_data',
           'plot_yaw_rate_gain']

PRESETS = {'passenger_car': bicycle.PASSENGER_CAR, 'racecar': bicycle.RACECAR}


def vehicle_params(preset='passenger_car', **overrides):
    """A preset of :mod:`bicycle` with some fields replaced (``c_alpha_r=80e3``, ...)."""
    if preset not in PRESETS:
        raise InputError(f'unknown vehicle {preset!r}; expected one of {", ".join(PRESETS)}')
    given = {k: v for k, v in overrides.items() if v is not None}
    return replace(PRESETS[preset], **given) if given else PRESETS[preset]


@dataclass(frozen=True)
class YawRateGainData:
    """u (m/s), r/δ (1/s; nan beyond V_crit, where the gain is negative/unstable), the
    kinematic gain u/L and the two speeds (inf when the vehicle has none)."""

    u: np.ndarray
    gain: np.ndarray
    kinematic: np.ndarray
    v_char: float
    v_crit: float
    K_us: float
    steering: str
    params: bicycle.VehicleParams


def yaw_rate_gain_data(p, u_max=None, n=500):
    """The yaw-rate gain of (9.58) on 0..u_max m/s (default 2.5 V_char or 1.5 V_crit)."""
    v_char, v_crit = bicycle.characteristic_speed(p), bicycle.critical_speed(p)
    if u_max is None:
        if math.isfinite(v_char):
            u_max = 2.5 * v_char
        elif math.isfinite(v_crit):
            u_max = 1.5 * v_crit
        else:
            u_max = 30.0
    if not (math.isfinite(u_max) and u_max > 0):
        raise InputError(f'u_max must be a positive speed (m/s); got {u_max}')
    u = np.linspace(0.0, float(u_max), int(n))
    gain = np.array([bicycle.yaw_rate_gain(p, x) for x in u])
    gain[~np.isfinite(gain) | (gain < 0)] = np.nan
    return YawRateGainData(u=u, gain=gain, kinematic=u / p.L, v_char=v_char, v_crit=v_crit,
                           K_us=bicycle.understeer_gradient(p),
                           steering=bicycle.classify_steering(p), params=p)


def plot_yaw_rate_gain(d, title=None):
    fig, ax = new_figure()
    ax.plot(d.u, d.gain, color='C0', label='r/δ (9.58)', gid='gain')
    ax.plot(d.u, d.kinematic, color='0.5', ls=':', label='neutral u/L', gid='kinematic')
    if math.isfinite(d.v_char):
        ax.axvline(d.v_char, color='C1', ls='--', label=f'V_char {d.v_char:.3g} m/s',
                   gid='v_char')
    if math.isfinite(d.v_crit):
        ax.axvline(d.v_crit, color='C3', ls='--', label=f'V_crit {d.v_crit:.3g} m/s',
                   gid='v_crit')
    shown = np.isfinite(d.gain) & (d.u < 0.9 * d.v_crit)   # the gain diverges at V_crit
    if shown.any():
        ax.set_ylim(0.0, 1.5 * float(np.max(d.gain[shown])))
    name = d.params.name or 'vehicle'
    ax.set_title(title or f'{name}: yaw-rate gain, K_us = {d.K_us:.4g} rad ({d.steering})')
    ax.set_xlabel('u (m/s)')
    ax.set_ylabel('r/δ (1/s)')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig
