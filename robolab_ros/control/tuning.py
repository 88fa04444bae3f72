"""Ziegler-Nichols PID tuning from the open-loop step response (reaction curve, 2.4.2).

The notes: "examine the open-loop behaviour under a step input, and the output is required
to be roughly S-shaped". The construction (Ziegler & Nichols 1942): draw the tangent at the
inflection point (the point of steepest slope). It meets the initial level after the apparent
dead time L and the final level a time T later; K = (y_ss - y0) / u_step is the static gain.
The response is approximated by K e^{-L s} / (T s + 1) and the table gives

=====  ================  ==========  ==========
ctrl   Kp                tau_I       tau_D
=====  ================  ==========  ==========
P      T / (K L)         inf         0
PI     0.9 T / (K L)     L / 0.3     0
PID    1.2 T / (K L)     2 L         0.5 L
=====  ================  ==========  ==========

in the ideal form (2.29); Ki = Kp / tau_I and Kd = Kp tau_D give the parallel form (2.28)
used by :class:`robolab_ros.control.pid.PID` (``PID(**gains['PID'])`` with the keys kp, ki,
kd).

Example
-------
>>> t = np.linspace(0.0, 60.0, 6001)
>>> y = 1 - np.exp(-t) * (1 + t + t ** 2 / 2)          # step response of 1/(s + 1)^3
>>> r = ziegler_nichols_reaction_curve(t, y)
>>> round(r.K, 2), round(r.L, 2), round(r.T, 2)   # L = 2 - (e^2 - 5)/2, T = e^2/2
(1.0, 0.81, 3.69)
>>> round(r.gains['PID']['kp'], 2)
5.5
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite


@dataclass(frozen=True)
class ZNResult:
    """Reaction-curve identification and the Ziegler-Nichols gains (2.4.2).

    Attributes
    ----------
    K : float
        Static gain (y_ss - y0) / u_step, output units per input unit.
    L : float
        Apparent dead time, s (from t[0], the step instant).
    T : float
        Apparent time constant, s.
    gains : dict
        {'P': {...}, 'PI': {...}, 'PID': {...}}, each {'kp', 'ki', 'kd', 'tau_i', 'tau_d'}
        (Ki in 1/s times Kp's units, Kd in s times Kp's units, tau in s).
    t_inflection, y_inflection, slope : float
        The tangent point (s from t[0], output units) and its slope (output units / s).
    y0, y_ss : float
        Initial and final output.
    residual : float
        RMS of the response minus the model's, y - y_FOPDT (:func:`fopdt_step`), output units:
        how far the S-curve is from K e^{-Ls}/(Ts + 1).
    """

    K: float
    L: float
    T: float
    gains: dict
    t_inflection: float = math.nan
    y_inflection: float = math.nan
    slope: float = math.nan
    y0: float = math.nan
    y_ss: float = math.nan
    residual: float = math.nan


def fopdt_step(t, K, L, T, u_step=1.0, y0=0.0):
    """Step response of K e^{-Ls}/(Ts + 1) to a step of ``u_step`` at t = 0 (2.4.2):
    y = y0 + K u_step (1 - e^{-(t - L)/T}) for t > L, y0 before (t in s, array)."""
    t = np.asarray(t, dtype=float)
    tt = np.maximum(t - L, 0.0)
    return y0 + K * u_step * (1.0 - np.exp(-tt / T))


def zn_gains(K, L, T):
    """The Ziegler-Nichols reaction-curve table for K e^{-Ls}/(Ts + 1) (see the module doc)."""
    a = K * L / T
    table = {'P': (1.0 / a, math.inf, 0.0), 'PI': (0.9 / a, L / 0.3, 0.0),
             'PID': (1.2 / a, 2.0 * L, 0.5 * L)}
    out = {}
    for name, (kp, tau_i, tau_d) in table.items():
        out[name] = {'kp': kp, 'ki': 0.0 if math.isinf(tau_i) else kp / tau_i,
                     'kd': kp * tau_d, 'tau_i': tau_i, 'tau_d': tau_d}
    return out


def ziegler_nichols_reaction_curve(t, y, u_step=1.0, monotone_tol=0.01, settle_tol=0.01,
                                   tail_fraction=0.1):
    """Identify K, L, T from an open-loop step response by the inflection tangent (2.4.2).

    Parameters
    ----------
    t : array (N,)
        Strictly increasing times, s; the input step of size ``u_step`` acts at t[0] and
        the plant is at rest before it.
    y : array (N,)
        Output samples.
    u_step : float
        Size of the input step (input units, != 0).
    monotone_tol : float
        Largest allowed move against the direction of the change, as a fraction of the total
        change |y_ss - y0| (measurement noise); more is "not monotone".
    settle_tol : float
        The output may vary by at most this fraction of the change over the last
        ``tail_fraction`` of the record, otherwise it has not settled.
    tail_fraction : float
        Fraction of the record used to judge settling.

    Returns
    -------
    ZNResult

    Raises
    ------
    InputError
        When the response is not S-shaped, with the reason: no net change, not settled, not
        monotone (overshoot or oscillation), or steepest slope at the start (a first-order
        response without delay: no inflection, L <= 0), or the tangent has non-positive slope.
    """
    t = check_finite('t', t)
    y = check_finite('y', y)
    if t.ndim != 1 or t.size < 5:
        raise DimensionError(f't has shape {t.shape}; expected (N,) with N >= 5')
    if y.shape != t.shape:
        raise DimensionError(f'y has shape {y.shape}; expected {t.shape} (the shape of t)')
    if np.any(np.diff(t) <= 0):
        raise InputError('t must be strictly increasing (s)')
    u_step = float(check_finite('u_step', u_step))
    if u_step == 0:
        raise InputError('u_step must be != 0 (input units)')
    y0, y_ss = float(y[0]), float(y[-1])
    delta = y_ss - y0
    span = float(np.max(np.abs(y - y0)))
    if span == 0 or abs(delta) <= 1e-12 * max(1.0, abs(y0)):
        raise InputError('the response is not S-shaped: the output shows no net change '
                         f'(y[0] = {y0:.6g}, y[-1] = {y_ss:.6g})')
    tail = t >= t[-1] - tail_fraction * (t[-1] - t[0])
    tail_var = float(np.ptp(y[tail]))
    if tail_var > settle_tol * abs(delta):
        raise InputError(f'the response has not settled: it still varies by {tail_var:.3g} '
                         f'({tail_var / abs(delta):.1%} of the change) over the last '
                         f'{tail_fraction:.0%} of the record; record a longer response')
    z = (y - y0) / delta                        # normalised, rising 0 -> 1
    overshoot = float(np.max(z) - 1.0)
    back = float(np.max(np.maximum.accumulate(z) - z))
    if overshoot > monotone_tol or back > monotone_tol or np.min(z) < -monotone_tol:
        raise InputError('the response is not S-shaped: it is not monotone (overshoot '
                         f'{max(overshoot, 0):.1%}, largest fall back {back:.1%} of the change); '
                         'the reaction-curve method needs a non-oscillating, aperiodic response')
    slope_z = np.gradient(z, t)
    i = int(np.argmax(slope_z))
    s_max = float(slope_z[i])
    if s_max <= 0:
        raise InputError('the response is not S-shaped: no positive slope to draw a tangent')
    if i <= 1:
        raise InputError('the response is not S-shaped: its steepest slope is at the start '
                         f'(t = {t[i] - t[0]:.3g} s), as for a first-order lag without delay; '
                         'there is no inflection, so no dead time L to identify')
    # no sub-sample refinement: at the inflection the slope is stationary, and L, T depend on
    # the tangent point only to second order
    t_i, z_i = float(t[i]), float(z[i])
    L = t_i - z_i / s_max - float(t[0])
    T = 1.0 / s_max
    dt_typ = float(np.median(np.diff(t)))
    if L <= dt_typ:
        raise InputError('the response is not S-shaped: the inflection tangent meets the '
                         f'initial level at L = {L:.3g} s (<= one sample, {dt_typ:.3g} s); no '
                         'apparent dead time, so the Ziegler-Nichols table does not apply')
    K = delta / u_step
    model = fopdt_step(t - t[0], K, L, T, u_step, y0)
    residual = float(np.sqrt(np.mean((y - model) ** 2)))
    return ZNResult(K=K, L=L, T=T, gains=zn_gains(K, L, T), t_inflection=t_i - float(t[0]),
                    y_inflection=y0 + z_i * delta, slope=s_max * delta, y0=y0, y_ss=y_ss,
                    residual=residual)
