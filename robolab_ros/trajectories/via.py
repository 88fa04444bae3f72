"""Trajectories through via points (L8): cubic segments with given or heuristic via
velocities, a cubic spline with continuous acceleration, a quintic spline at rest at both
ends, and an approximating B-spline.

All take via times ``t_via`` (m+1,), strictly increasing from 0 s, and via positions
``q_via`` (m+1, n) (or (m+1,) for one joint), and share the sampler interface of
:class:`~robolab_ros.trajectories.profiles.PiecewisePolynomial`. Time a path first (e.g.
with :func:`via_times_from_limits`), then build the curve, then
:meth:`~robolab_ros.trajectories.profiles.PiecewisePolynomial.fit_to_limits` if the curve
overshoots the limits between via points.

A path through via points without stopping, timed within the joint limits, is
:func:`timed_via_spline` (the trajectory generator's via paths).

Example
-------
>>> p = ViaSpline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
>>> [round(float(x), 6) for x in p.sample(1.0)]      # passes the via point at rest?
[1.0, 0.0, -6.0]
"""

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.linalg import solve_banded

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.limits import JointLimits, check_limits
from robolab_ros.trajectories.profiles import (PiecewisePolynomial, positive_per_joint,
                                               cubic_coefficients, trapezoidal_minimum_time)


def _via_arrays(t_via, q_via):
    t = np.asarray(t_via, dtype=float)
    q = np.asarray(q_via, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise DimensionError(f't_via has shape {t.shape}; expected (m+1,) with m+1 >= 2')
    squeeze = q.ndim == 1
    q2 = q[:, None] if squeeze else q
    if q2.ndim != 2 or q2.shape[0] != t.size:
        raise DimensionError(f'q_via has shape {q.shape}; expected ({t.size}, n) or ({t.size},)')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q2))):
        raise InputError('t_via and q_via must be finite')
    if t[0] != 0.0 or np.any(np.diff(t) <= 0):
        raise InputError(f't_via must start at 0 s and increase strictly; got {t.tolist()}')
    return t, q2, squeeze


def _boundary(name, v, n):
    a = np.asarray(v, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.size != n):
        raise DimensionError(f'{name} has shape {a.shape}; expected a scalar or ({n},)')
    if not np.all(np.isfinite(a)):
        raise InputError(f'{name} must be finite; got {a.tolist()}')
    return np.broadcast_to(a, (n,)).astype(float)


def _piecewise_form(spline):
    """(breaks (n, m+1), coeffs (n, m, k+1)) of a vector-valued scipy BSpline of degree k:
    the Taylor coefficients at the left end of each knot span."""
    k = spline.k
    b = np.unique(spline.t)
    n = int(np.prod(spline.c.shape[1:]))
    coeffs = np.empty((n, b.size - 1, k + 1))
    fact = 1.0
    for p in range(k + 1):
        fact = fact * max(p, 1)
        coeffs[:, :, p] = (spline(b[:-1], nu=p).reshape(b.size - 1, n) / fact).T
    return np.tile(b, (n, 1)), coeffs


class ViaCubic(PiecewisePolynomial):
    """Cubic segments (8.2)-(8.10) between via points with the via velocities given (L8).

    Position and velocity are continuous (C1); acceleration generally jumps at the vias.

    Parameters
    ----------
    t_via : array (m+1,)
        Via times (s), strictly increasing from 0.
    q_via : array (m+1, n) or (m+1,)
        Via positions (rad).
    qd_via : array like q_via
        Velocity at each via point (rad/s), including start and end.
    """

    def __init__(self, t_via, q_via, qd_via):
        t, q, squeeze = _via_arrays(t_via, q_via)
        qd = np.asarray(qd_via, dtype=float).reshape(q.shape) if np.size(qd_via) == q.size \
            else None
        if qd is None:
            raise DimensionError(f'qd_via has shape {np.shape(qd_via)}; expected {q.shape}')
        if not np.all(np.isfinite(qd)):
            raise InputError('qd_via must be finite')
        m, n = t.size - 1, q.shape[1]
        coeffs = np.empty((n, m, 4))
        for i in range(m):
            coeffs[:, i] = cubic_coefficients(q[i], q[i + 1], t[i + 1] - t[i], qd[i], qd[i + 1])
        super().__init__(np.tile(t, (n, 1)), coeffs, squeeze=squeeze)
        self.t_via = t
        self.q_via = q[:, 0] if squeeze else q
        self.qd_via = qd[:, 0] if squeeze else qd


def heuristic_via_velocities(t_via, q_via, v_start=0.0, v_end=0.0):
    """Via velocities by the usual heuristic: at an interior via, zero when the slopes of the
    two adjacent segments differ in sign (or one is zero), otherwise their mean.

    Parameters
    ----------
    t_via : array (m+1,)
        Via times (s).
    q_via : array (m+1, n) or (m+1,)
        Via positions (rad).
    v_start, v_end : float or array (n,)
        Velocity at the first and last via point (rad/s).

    Returns
    -------
    ndarray like q_via
        Via velocities (rad/s).
    """
    t, q, squeeze = _via_arrays(t_via, q_via)
    n = q.shape[1]
    slope = np.diff(q, axis=0) / np.diff(t)[:, None]
    v = np.zeros_like(q)
    v[0], v[-1] = _boundary('v_start', v_start, n), _boundary('v_end', v_end, n)
    same = np.sign(slope[:-1]) * np.sign(slope[1:]) > 0
    v[1:-1] = np.where(same, 0.5 * (slope[:-1] + slope[1:]), 0.0)
    return v[:, 0] if squeeze else v


def spline_via_velocities(t_via, q_via, v_start=0.0, v_end=0.0):
    """Via velocities that make the cubic segments' accelerations continuous (C2 spline).

    With ``h_k = t_{k+1} - t_k``, continuity of acceleration at each interior via k gives the
    tridiagonal system

        v_{k-1}/h_{k-1} + 2 (1/h_{k-1} + 1/h_k) v_k + v_{k+1}/h_k
            = 3 ((q_k - q_{k-1})/h_{k-1}^2 + (q_{k+1} - q_k)/h_k^2),

    with the end velocities given (a clamped spline).

    Returns
    -------
    ndarray like q_via
        Via velocities (rad/s).
    """
    t, q, squeeze = _via_arrays(t_via, q_via)
    n = q.shape[1]
    v = np.zeros_like(q)
    v[0], v[-1] = _boundary('v_start', v_start, n), _boundary('v_end', v_end, n)
    m = t.size - 1
    if m >= 2:
        h = np.diff(t)
        ih = 1.0 / h
        rhs = 3.0 * (np.diff(q, axis=0)[:-1] * (ih[:-1] ** 2)[:, None]
                     + np.diff(q, axis=0)[1:] * (ih[1:] ** 2)[:, None])
        rhs[0] -= ih[0] * v[0]
        rhs[-1] -= ih[-1] * v[-1]
        ab = np.zeros((3, m - 1))
        ab[0, 1:] = ih[1:-1]                     # super-diagonal: 1/h_k
        ab[1] = 2.0 * (ih[:-1] + ih[1:])         # diagonal
        ab[2, :-1] = ih[1:-1]                    # sub-diagonal: 1/h_{k-1} of the next row
        v[1:-1] = solve_banded((1, 1), ab, rhs)
    return v[:, 0] if squeeze else v


class ViaSpline(ViaCubic):
    """Cubic spline through the via points with continuous acceleration (C2), clamped to the
    given end velocities (default rest); via velocities from :func:`spline_via_velocities`.
    """

    def __init__(self, t_via, q_via, v_start=0.0, v_end=0.0):
        super().__init__(t_via, q_via, spline_via_velocities(t_via, q_via, v_start, v_end))


class ViaQuinticSpline(PiecewisePolynomial):
    """Quintic spline through the via points, at rest (velocity and acceleration zero) at
    the first and the last: the via-point form of the notes' 5th-order polynomial after
    (8.10) ("match our velocities and accelerations at each point", L8).

    Position and its first four derivatives are continuous at every interior via (C4), so
    acceleration and jerk have no steps there; unlike the clamped cubic :class:`ViaSpline`
    the accelerations are zero at both ends, so a motion from rest and to rest has no
    acceleration step either. With two via points it is the rest-to-rest quintic.

    Parameters
    ----------
    t_via : array (m+1,)
        Via times (s), strictly increasing from 0.
    q_via : array (m+1, n) or (m+1,)
        Via positions (rad).

    Attributes
    ----------
    t_via, q_via : ndarray
        The via times and positions.
    """

    def __init__(self, t_via, q_via):
        t, q, squeeze = _via_arrays(t_via, q_via)
        zero = np.zeros(q.shape[1])
        rest = [(1, zero), (2, zero)]
        spline = make_interp_spline(t, q, k=5, axis=0, bc_type=(rest, rest))
        super().__init__(*_piecewise_form(spline), squeeze=squeeze)
        self.t_via = t
        self.q_via = q[:, 0] if squeeze else q


class BSplineApproximation(PiecewisePolynomial):
    """Clamped B-spline with the via points as control points: it starts and ends at the
    first and last via at rest and passes near, not through, the interior vias (L8).

    The first and last via are repeated ``degree`` times in the control polygon, so velocity
    and (for degree >= 3) acceleration are zero at both ends; the interior knots are spread
    over the via times. The curve is C^(degree-1).

    Parameters
    ----------
    t_via : array (m+1,)
        Via times (s), strictly increasing from 0; the last one is the duration.
    q_via : array (m+1, n) or (m+1,)
        Via positions (rad), used as control points.
    degree : int
        Spline degree k, 2..5.

    Attributes
    ----------
    deviations : ndarray (m+1, n) or (m+1,)
        B(t_i) - q_i at each via time (rad).
    max_deviation : float
        Largest |deviation| over all vias and joints (rad).
    max_deviation_index : int
        The via point where it occurs.
    spline : scipy.interpolate.BSpline
        The underlying spline (vector valued).
    """

    def __init__(self, t_via, q_via, degree=3):
        t, q, squeeze = _via_arrays(t_via, q_via)
        k = int(degree)
        if k < 2 or k > 5:
            raise InputError(f'degree must be 2..5; got {degree}')
        m = t.size - 1
        T = t[-1]
        ctrl = np.vstack([np.repeat(q[:1], k, axis=0), q[1:-1], np.repeat(q[-1:], k, axis=0)])
        n_ctrl = ctrl.shape[0]
        n_int = n_ctrl - k - 1
        frac = np.linspace(0.0, m, n_int + 2)[1:-1]
        interior = np.interp(frac, np.arange(m + 1), t)
        knots = np.concatenate([np.zeros(k + 1), interior, np.full(k + 1, T)])
        self.spline = BSpline(knots, ctrl, k)
        super().__init__(*_piecewise_form(self.spline), squeeze=squeeze)
        dev = self.spline(t) - q
        self.deviations = dev[:, 0] if squeeze else dev
        flat = np.abs(dev).max(axis=1)
        self.max_deviation = float(flat.max())
        self.max_deviation_index = int(np.argmax(flat))


def via_times_from_limits(q_via, v_max, a_max):
    """Via times (s) giving each segment the rest-to-rest trapezoidal minimum time of its
    slowest joint: a simple, conservative timing for a path of via points.

    Parameters
    ----------
    q_via : array (m+1, n) or (m+1,)
        Via positions (rad).
    v_max, a_max : float or array (n,)
        Velocity (rad/s) and acceleration (rad/s^2) limits.

    Returns
    -------
    ndarray (m+1,)
        Cumulative via times starting at 0; segments of zero length get 1 ms.
    """
    q = np.asarray(q_via, dtype=float)
    q2 = q[:, None] if q.ndim == 1 else q
    if q2.ndim != 2 or q2.shape[0] < 2 or not np.all(np.isfinite(q2)):
        raise InputError(f'q_via must be a finite (m+1, n) array with m+1 >= 2; got {q.shape}')
    n = q2.shape[1]
    v, a = positive_per_joint('v_max', v_max, n), positive_per_joint('a_max', a_max, n)
    seg = trapezoidal_minimum_time(np.diff(q2, axis=0), v, a).max(axis=1)
    return np.concatenate([[0.0], np.cumsum(np.maximum(seg, 1e-3))])


def distinct_vias(q_via, tol=1e-9):
    """The via points without repeats: a via within ``tol`` (rad, every joint) of the one
    before it is dropped (a zero-length segment would force a 1 ms segment on the spline and
    slow the whole path down). Returns an (m+1, n) array."""
    q = np.atleast_2d(np.asarray(q_via, dtype=float))
    keep = np.concatenate([[True], np.abs(np.diff(q, axis=0)).max(axis=1) > tol])
    return q[keep]


def timed_via_spline(q_via, v_max, a_max, j_max=None, *, lower=None, upper=None,
                     joint_names=None):
    """Through every via point without stopping, at rest at the first and the last, as fast
    as the tightest joint limit allows (L8 "match our velocities and accelerations at each
    point").

    The path is the quintic spline of :class:`ViaQuinticSpline` (velocities and
    accelerations matched at every interior via, zero at both ends), on the via times of
    :func:`via_times_from_limits`, then time-scaled so the tightest of the velocity,
    acceleration and jerk limits is just met
    (:meth:`~robolab_ros.trajectories.profiles.PiecewisePolynomial.fit_to_limits`); time
    scaling keeps the path and the rest at both ends. Between the vias a cubic spline may
    overshoot; the position range is checked against ``lower`` / ``upper`` exactly.

    Parameters
    ----------
    q_via : array (m+1, n)
        Via positions (rad), the start first; repeated consecutive vias are dropped
        (:func:`distinct_vias`).
    v_max, a_max : float or array (n,)
        Velocity (rad/s) and acceleration (rad/s^2) limits.
    j_max : float or array (n,), optional
        Jerk limit (rad/s^3).
    lower, upper : array (n,), optional
        Position limits (rad), checked on the whole spline.
    joint_names : sequence of str, optional
        For the messages.

    Returns
    -------
    PiecewisePolynomial
        q(t) on [0, duration]; ``breakpoints`` are the via times.

    Raises
    ------
    LimitViolation
        The spline leaves the position limits between two vias.
    InputError
        Fewer than two distinct vias, or bad limits.

    Example
    -------
    >>> p = timed_via_spline([[0.0], [1.0], [0.5]], v_max=1.0, a_max=2.0)
    >>> q, qd, qdd = p.sample(p.breakpoints[1])     # passes the via, moving (reverses after)
    >>> float(q[0]), round(float(qd[0]), 4), round(float(p.extrema(2)[0][0]), 9)  # a_max met
    (1.0, -0.1633, 2.0)
    """
    q = distinct_vias(q_via)
    if q.shape[0] < 2:
        raise InputError(f'a via path needs two distinct via points; got {q.shape[0]}')
    n = q.shape[1]
    v = positive_per_joint('v_max', v_max, n)
    a = positive_per_joint('a_max', a_max, n)
    j = None if j_max is None else positive_per_joint('j_max', j_max, n)
    spline = ViaQuinticSpline(via_times_from_limits(q, v, a), q).fit_to_limits(v, a, j)
    if lower is not None or upper is not None:
        check_limits(spline, JointLimits(lower=lower, upper=upper), joint_names=joint_names)
    return spline
