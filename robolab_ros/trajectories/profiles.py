"""Joint-space trajectory profiles (L8): cubic (8.2)-(8.10), quintic and trapezoidal velocity.

Every profile is a :class:`PiecewisePolynomial`: per joint, a sequence of polynomial segments
in local time. The common shape of all profiles of :mod:`robolab_ros.trajectories`:

- ``profile.sample(t) -> (q, qd, qdd)``; ``t`` a scalar or an array of seconds, clamped to
  ``[0, T]`` so that before the start the start state and after the end the end state is held;
- ``profile.duration`` (s), ``profile.n_joints``;
- ``profile.sampled(dt) -> Trajectory(t, q, qd, qdd, qddd)``.

A multi-joint profile takes arrays ``(n,)`` and returns ``(n,)`` for a scalar ``t`` and
``(len(t), n)`` for an array; a profile built from scalars returns scalars / ``(len(t),)``.

Multi-joint synchronisation: every joint of one profile starts at 0 and ends at the same
``duration``, set by the slowest joint (the one needing the longest minimum time).

Example
-------
The notes' (8.4)-(8.10) example, from rest at 0 to rest at pi/4 in T = 2 s:

>>> p = CubicProfile(0.0, np.pi / 4, 2.0)
>>> np.round(p.alpha, 6).tolist()            # alpha_0 .. alpha_3 of (8.2)
[0.0, 0.0, 0.589049, -0.19635]
>>> float(np.round(p.sample(1.0)[1], 6))     # peak velocity 1.5 * D / T at T/2
0.589049
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from robolab_ros.errors import DimensionError, InputError

REL_TOL = 1e-9     # relative slack of the limit and minimum-time checks (rounding)


# ---------------------------------------------------------------------------------------------
# container and piecewise-polynomial core
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Trajectory:
    """A sampled joint trajectory.

    Attributes
    ----------
    t : ndarray (N,)
        Sample times (s), increasing, starting at 0.
    q, qd, qdd : ndarray (N, n) or (N,)
        Positions (rad or m), velocities (rad/s), accelerations (rad/s^2).
    qddd : ndarray (N, n) or (N,), optional
        Jerk (rad/s^3) when the source knows it exactly; ``None`` otherwise.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: Optional[np.ndarray] = None

    @property
    def duration(self):
        """Time span of the samples (s)."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0


def _horner(c, tau):
    """Evaluate rows ``c`` (N, d+1) of ascending coefficients at ``tau`` (N,)."""
    out = c[:, -1].copy()
    for k in range(c.shape[1] - 2, -1, -1):
        out = out * tau + c[:, k]
    return out


# _FALLING[k, p] = p! / (p - k)!: coefficient p of q becomes coefficient p - k of d^k q / dt^k
_FALLING = np.array([[float(np.prod(np.arange(p - k + 1, p + 1))) if p >= k else 0.0
                      for p in range(8)] for k in range(4)])


class PiecewisePolynomial:
    """Per-joint piecewise polynomials in local time: the representation of every profile.

    Parameters
    ----------
    breaks : array (n, m+1)
        Segment boundaries of each joint (s), non-decreasing, starting at 0.
    coeffs : array (n, m, d+1)
        Ascending polynomial coefficients of each segment in the local time
        ``tau = t - breaks[j, i]``: ``q = sum_k coeffs[j, i, k] tau^k``.
    squeeze : bool
        Return scalars / (N,) arrays (a profile built from scalar inputs).
    """

    def __init__(self, breaks, coeffs, *, squeeze=False, _trusted=False):
        breaks = np.asarray(breaks, dtype=float)
        coeffs = np.asarray(coeffs, dtype=float)
        if _trusted:
            pass
        elif breaks.ndim != 2 or coeffs.ndim != 3 or coeffs.shape[:2] != (
                breaks.shape[0], breaks.shape[1] - 1):
            raise DimensionError(f'breaks {breaks.shape} and coeffs {coeffs.shape} do not fit; '
                                 'expected (n, m+1) and (n, m, d+1)')
        elif (np.diff(breaks, axis=1) < 0).any() or (breaks[:, 0] != 0.0).any():
            raise InputError(f'breaks must start at 0 s and not decrease; got {breaks.tolist()}')
        self._breaks = breaks
        d1 = coeffs.shape[-1]
        c_all = np.zeros((4,) + coeffs.shape)      # q, qd, qdd, qddd coefficients
        c_all[0] = coeffs
        for k in range(1, 4):
            if k < d1:
                c_all[k, ..., :d1 - k] = coeffs[..., k:] * _FALLING[k, k:d1]
        self._c_all = c_all                         # (4, n, m, d+1): one gather per call
        self._c = tuple(c_all)
        self._c_flat = c_all.reshape(-1, d1)
        self._b_start = np.ascontiguousarray(breaks[:, :-1]).reshape(-1)
        self._b_len = np.diff(breaks, axis=1).reshape(-1)
        self._squeeze = bool(squeeze) and breaks.shape[0] == 1
        self.n_joints = breaks.shape[0]
        self.duration = float(breaks[:, -1].max())
        self._rows = np.arange(self.n_joints)

    @property
    def breakpoints(self):
        """Sorted union of every joint's segment boundaries (s)."""
        return np.unique(self._breaks)

    @property
    def segments(self):
        """(breaks (n, m+1), ascending coefficients (n, m, d+1)); copies."""
        return self._breaks.copy(), self._c[0].copy()

    def _eval(self, t, orders):
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise InputError(f't must be finite seconds; got {t_arr.tolist()}')
        scalar_t = t_arr.ndim == 0
        tt = np.clip(t_arr.reshape(-1), 0.0, self.duration)
        b = self._breaks
        n, m = self.n_joints, b.shape[1] - 1
        # segment index of every (time, joint): number of interior boundaries <= t
        if tt.size <= 16:
            idx = (tt[:, None, None] >= b[None, :, 1:-1]).sum(axis=2)      # (N, n)
        else:
            idx = np.empty((tt.size, n), dtype=np.intp)
            for j in range(n):
                idx[:, j] = np.searchsorted(b[j, 1:-1], tt, side='right')
        seg = self._rows * m + idx                                         # (N, n)
        start = self._b_start.take(seg)
        tau = np.minimum(tt[:, None] - start, self._b_len.take(seg))       # hold the end
        flat = np.asarray(orders)[:, None, None] * (n * m) + seg
        c = self._c_flat.take(flat, axis=0)                                # (k, N, n, d+1)
        out = c[..., -1]
        for k in range(c.shape[-1] - 2, -1, -1):
            out = out * tau + c[..., k]
        res = []
        for o in out:
            if scalar_t:
                o = o[0]
                res.append(float(o[0]) if self._squeeze else o)
            else:
                res.append(o[:, 0] if self._squeeze else o)
        return res

    def sample(self, t):
        """Position, velocity and acceleration at ``t`` (s), clamped to ``[0, duration]``.

        Returns
        -------
        q, qd, qdd : float, (n,), (N,) or (N, n)
            rad, rad/s, rad/s^2 (or m, m/s, m/s^2 for prismatic joints).
        """
        return tuple(self._eval(t, (0, 1, 2)))

    __call__ = sample

    def jerk(self, t):
        """Third derivative (rad/s^3) at ``t`` (s), clamped to ``[0, duration]`` like
        :meth:`sample` (the last segment's jerk is reported at and after the end)."""
        return self._eval(t, (3,))[0]

    def jumps(self, order):
        """Largest jump of the ``order``-th derivative (0..3) at a segment boundary.

        A jump of derivative k means derivative k+1 is unbounded there (a trapezoid's
        acceleration jumps, so its jerk is infinite at the corners).

        Returns
        -------
        jump : ndarray (n,)
            Signed jump (value after minus value before) of largest magnitude, 0 if none.
        time : ndarray (n,)
            Where it happens (s).
        """
        if order not in (0, 1, 2, 3):
            raise InputError(f'order must be 0, 1, 2 or 3; got {order}')
        n = self.n_joints
        jump, when = np.zeros(n), np.zeros(n)
        c = self._c[order]
        for j in range(n):
            b = self._breaks[j]
            h = np.diff(b)
            live = np.flatnonzero(h > 0)
            for i0, i1 in zip(live[:-1], live[1:]):
                end = np.polynomial.polynomial.polyval(h[i0], c[j, i0])
                start = c[j, i1, 0]
                if abs(start - end) > abs(jump[j]):
                    jump[j], when[j] = start - end, b[i1]
        return jump, when

    def sampled(self, dt):
        """Sample every ``dt`` seconds from 0 to ``duration`` (the end is always included).

        Returns
        -------
        Trajectory
        """
        dt = float(dt)
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f'dt must be a positive number of seconds; got {dt}')
        k = int(np.floor(self.duration / dt + 1e-9))
        t = np.minimum(np.arange(k + 1) * dt, self.duration)
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        q, qd, qdd, qddd = self._eval(t, (0, 1, 2, 3))
        return Trajectory(t, q, qd, qdd, qddd)

    def extrema(self, order):
        """Exact largest magnitude of the ``order``-th derivative (0..3) of each joint.

        Evaluates every segment at its ends and at the real roots of the next derivative
        inside it.

        Returns
        -------
        value : ndarray (n,)
            max |d^order q / dt^order| over [0, duration].
        time : ndarray (n,)
            A time (s) where it is attained.
        """
        vmax, vmin, tmax, tmin = self._range(order)
        big_is_max = np.abs(vmax) >= np.abs(vmin)
        return np.where(big_is_max, np.abs(vmax), np.abs(vmin)), np.where(big_is_max, tmax, tmin)

    def value_range(self, order):
        """Exact (min, t_min, max, t_max) of the ``order``-th derivative for each joint."""
        vmax, vmin, tmax, tmin = self._range(order)
        return vmin, tmin, vmax, tmax

    def _range(self, order):
        """(max, min, t_max, t_min) of derivative ``order`` per joint, exactly: every segment
        at both ends and at the real roots of the next derivative inside it (the roots of
        all segments found at once, from batched companion matrices)."""
        if order not in (0, 1, 2, 3):
            raise InputError(f'order must be 0, 1, 2 or 3; got {order}')
        b = self._breaks
        h = np.diff(b, axis=1)                                        # (n, m)
        c = self._c[order]                                            # (n, m, d+1)
        d1 = c.shape[-1]
        cands = [np.zeros(h.shape + (1,)), h[..., None]]
        if order < 3 and d1 > 2:
            dc = self._c[order + 1][..., :d1 - 1]                     # degree <= d - 1
            k = np.arange(d1 - 1)
            size = np.abs(dc) * h[..., None] ** k                     # contribution on [0, h]
            live = size > 1e-13 * size.max(axis=-1, keepdims=True)
            deg = np.where(live.any(axis=-1), d1 - 2 - np.argmax(live[..., ::-1], axis=-1), 0)
            roots = np.full(h.shape + (d1 - 2,), np.nan)
            for g in range(1, d1 - 1):
                sel = (deg == g) & (h > 0)
                if not sel.any():
                    continue
                P = dc[sel][:, :g + 1]
                comp = np.zeros((P.shape[0], g, g))
                if g > 1:
                    comp[:, 1:, :-1] = np.eye(g - 1)
                comp[:, :, -1] = -P[:, :g] / P[:, g:g + 1]
                r = np.linalg.eigvals(comp)
                real = np.abs(r.imag) <= 1e-9 * (1.0 + np.abs(r.real))
                block = np.full((P.shape[0], d1 - 2), np.nan)
                block[:, :g] = np.where(real, r.real, np.nan)
                roots[sel] = block
            inside = (roots > 0) & (roots < h[..., None])
            cands.append(np.where(inside, roots, np.nan))
        tau = np.concatenate(cands, axis=-1)                          # (n, m, K)
        ok = ~np.isnan(tau)
        tau = np.where(ok, tau, 0.0)
        vals = c[..., -1:].copy()
        for kk in range(d1 - 2, -1, -1):
            vals = vals * tau + c[..., kk:kk + 1]
        n = self.n_joints
        t_abs = (b[:, :-1, None] + tau).reshape(n, -1)
        flat_max = np.where(ok, vals, -np.inf).reshape(n, -1)
        flat_min = np.where(ok, vals, np.inf).reshape(n, -1)
        rows = self._rows
        i_max, i_min = flat_max.argmax(axis=1), flat_min.argmin(axis=1)
        return (flat_max[rows, i_max], flat_min[rows, i_min], t_abs[rows, i_max],
                t_abs[rows, i_min])

    def time_scaled(self, k):
        """The same path, ``k`` times slower: q_new(t) = q(t / k).

        Velocities scale by 1/k, accelerations by 1/k^2, jerks by 1/k^3 (so a rest-to-rest
        profile stays rest-to-rest; non-zero boundary velocities change).
        """
        k = float(k)
        if not np.isfinite(k) or k <= 0:
            raise InputError(f'time scale k must be a positive number; got {k}')
        c = self._c[0] / k ** np.arange(self._c[0].shape[-1])
        return PiecewisePolynomial(self._breaks * k, c, squeeze=self._squeeze)

    def fit_to_limits(self, v_max, a_max=None, j_max=None):
        """Time-scale (slower or faster) so the tightest of the given limits is just met.

        Parameters
        ----------
        v_max, a_max, j_max : float or array (n,)
            Velocity (rad/s), acceleration (rad/s^2), jerk (rad/s^3) limits; ``None`` skips.
        """
        k = 0.0
        for order, lim in ((1, v_max), (2, a_max), (3, j_max)):
            if lim is None:
                continue
            lim = positive_per_joint(f'limit of derivative {order}', lim, self.n_joints)
            peak = self.extrema(order)[0]
            k = max(k, float(np.max((peak / lim) ** (1.0 / order))))
        if k == 0.0:
            return self
        return self.time_scaled(k)


# ---------------------------------------------------------------------------------------------
# argument helpers
# ---------------------------------------------------------------------------------------------

def joint_vectors(**named):
    """Broadcast named scalars / (n,) arrays to a common (n,); also report scalar-ness.

    Returns ``(arrays, scalar)``: a dict of finite float (n,) copies by name, and True when
    every input was a scalar (n = 1 then)."""
    arrs = {}
    n = None
    for name, v in named.items():
        a = np.asarray(v, dtype=float)
        if a.ndim > 1:
            raise DimensionError(f'{name} has shape {a.shape}; expected a scalar or (n,)')
        if a.ndim == 1:
            if n is None:
                n = a.shape[0]
            elif a.shape[0] != n:
                shapes = {k: np.shape(x) for k, x in named.items()}
                raise DimensionError(f'joint arrays do not have one length n: {shapes}')
        if not np.isfinite(a).all():
            raise InputError(f'{name} must be finite; got {a.tolist()}')
        arrs[name] = a
    scalar = n is None
    n = 1 if scalar else n
    out = {k: (a.copy() if a.ndim == 1 else np.full(n, float(a))) for k, a in arrs.items()}
    return out, scalar


def positive_per_joint(name, value, n):
    """``value`` (a scalar or (n,)) as a float (n,) array of finite numbers > 0."""
    a = np.asarray(value, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] != n):
        raise DimensionError(f'{name} has shape {a.shape}; expected a scalar or ({n},)')
    if not (np.isfinite(a).all() and (a > 0).all()):
        raise InputError(f'{name} must be positive and finite; got {a.tolist()}')
    return a.copy() if a.ndim == 1 else np.full(n, float(a))


def positive_duration(value, name='duration'):
    """``value`` as a float number of seconds, finite and > 0."""
    T = float(value)
    if not np.isfinite(T) or T <= 0:
        raise InputError(f'{name} must be a positive number of seconds; got {value}')
    return T


def _single_segment(coeffs, T):
    """(n, d+1) coefficients of one segment [0, T] -> (breaks, coeffs) of PiecewisePolynomial."""
    n = coeffs.shape[0]
    return np.tile([0.0, T], (n, 1)), coeffs[:, None, :]


# ---------------------------------------------------------------------------------------------
# cubic and quintic polynomials
# ---------------------------------------------------------------------------------------------

def cubic_coefficients(q0, q1, T, v0=0.0, v1=0.0):
    """alpha_0..alpha_3 of (8.2) from the boundary conditions (8.6)-(8.9), solving (8.10).

    Parameters
    ----------
    q0, q1 : float or array (n,)
        Start and end position (rad).
    T : float
        Duration (s).
    v0, v1 : float or array (n,)
        Start and end velocity (rad/s).

    Returns
    -------
    ndarray (n, 4)
        Ascending coefficients ``alpha_0 .. alpha_3`` per joint.
    """
    T = positive_duration(T)
    a, _ = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1)
    A = np.array([[1.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 0.0],
                  [1.0, T, T ** 2, T ** 3],
                  [0.0, 1.0, 2 * T, 3 * T ** 2]])                              # (8.10)
    rhs = np.vstack([a['q0'], a['v0'], a['q1'], a['v1']])
    # the first two rows give alpha_0 = q(0) (8.6) and alpha_1 = qd(0) (8.8) exactly; the
    # last two, with those moved to the right-hand side, give alpha_2 and alpha_3
    alpha = np.empty((4, rhs.shape[1]))
    alpha[:2] = rhs[:2]
    alpha[2:] = np.linalg.solve(A[2:, 2:], rhs[2:] - A[2:, :2] @ rhs[:2])
    return alpha.T


def quintic_coefficients(q0, q1, T, v0=0.0, v1=0.0, a0=0.0, a1=0.0):
    """Coefficients of the 5th-order polynomial with position, velocity and acceleration given
    at both ends (the notes' "5th order polynomial" after (8.10), same construction).

    Returns
    -------
    ndarray (n, 6)
        Ascending coefficients per joint.
    """
    T = positive_duration(T)
    a, _ = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1, a0=a0, a1=a1)
    A = np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 2.0, 0.0, 0.0, 0.0],
                  [1.0, T, T ** 2, T ** 3, T ** 4, T ** 5],
                  [0.0, 1.0, 2 * T, 3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [0.0, 0.0, 2.0, 6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.vstack([a['q0'], a['v0'], a['a0'], a['q1'], a['v1'], a['a1']])
    alpha = np.empty((6, rhs.shape[1]))
    alpha[:3] = rhs[:3] * np.array([1.0, 1.0, 0.5])[:, None]    # q(0), qd(0), qdd(0) / 2
    alpha[3:] = np.linalg.solve(A[3:, 3:], rhs[3:] - A[3:, :3] @ alpha[:3])
    return alpha.T


def _minimum_polynomial_duration(build, v_max, a_max, j_max, lower_bound, rtol=1e-7):
    """Smallest T with build(T) inside the limits: geometric scan up from ``lower_bound``
    (e.g. max D / v_max, which no profile can beat), then bisection to ``rtol``.

    For rest-to-rest moves feasibility is monotone in T (time scaling), so this is the exact
    minimum; with boundary velocities it is the smallest feasible T found on the scan.
    """
    def feasible(T):
        p = build(T)
        ok = True
        for order, lim in ((1, v_max), (2, a_max), (3, j_max)):
            if lim is not None:
                ok &= bool(np.all(p.extrema(order)[0] <= lim * (1 + REL_TOL)))
        return ok

    hi = max(lower_bound, 1e-6)
    lo = 0.0
    for _ in range(200):
        if feasible(hi):
            break
        lo, hi = hi, hi * 1.25
    else:
        raise InputError('no duration up to %.3g s keeps this polynomial inside the limits '
                         '(boundary velocity or acceleration above its limit?)' % hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if feasible(mid):
            hi = mid
        else:
            lo = mid
        if hi - lo <= rtol * hi:
            break
    return hi


class CubicProfile(PiecewisePolynomial):
    """Cubic polynomial (8.2)-(8.10) with position and velocity given at both ends.

    Parameters
    ----------
    q0, q1 : float or array (n,)
        Start and end position (rad).
    duration : float
        T (s); every joint starts at 0 and ends at T.
    v0, v1 : float or array (n,)
        Start and end velocity (rad/s).

    Attributes
    ----------
    alpha : ndarray (n, 4) or (4,)
        alpha_0..alpha_3 of (8.2).
    """

    def __init__(self, q0, q1, duration, v0=0.0, v1=0.0):
        T = positive_duration(duration)
        _, scalar = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1)
        c = cubic_coefficients(q0, q1, T, v0, v1)
        super().__init__(*_single_segment(c, T), squeeze=scalar)
        self.alpha = c[0] if scalar else c

    @classmethod
    def from_limits(cls, q0, q1, v_max, a_max, v0=0.0, v1=0.0, j_max=None):
        """Shortest cubic whose velocity, acceleration (and jerk) stay within the limits.

        Rest to rest this is T = max(1.5 D / v_max, sqrt(6 D / a_max), (12 D / j_max)^(1/3))
        for the slowest joint (D = |q1 - q0|); with boundary velocities the smallest feasible
        T is searched. All joints share T (the slowest sets it).
        """
        a, _ = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1)
        n = a['q0'].size
        v_max, a_max = positive_per_joint('v_max', v_max, n), positive_per_joint('a_max', a_max, n)
        j_max = None if j_max is None else positive_per_joint('j_max', j_max, n)
        _check_boundary('v0', a['v0'], v_max)
        _check_boundary('v1', a['v1'], v_max)
        D = np.abs(a['q1'] - a['q0'])
        cand = [1.5 * D / v_max, np.sqrt(6 * D / a_max)]
        if j_max is not None:
            cand.append(np.cbrt(12 * D / j_max))
        guess = float(np.max(cand))
        if not np.any(a['v0']) and not np.any(a['v1']):
            T = guess
        else:
            T = _minimum_polynomial_duration(lambda T: cls(q0, q1, T, v0, v1),
                                             v_max, a_max, j_max, float(np.max(D / v_max)))
        if T == 0.0:
            T = HOLD_DURATION
        return cls(q0, q1, T, v0, v1)


class QuinticProfile(PiecewisePolynomial):
    """Quintic polynomial with position, velocity and acceleration given at both ends.

    Parameters
    ----------
    q0, q1 : float or array (n,)
        Start and end position (rad).
    duration : float
        T (s).
    v0, v1 : float or array (n,)
        Boundary velocities (rad/s).
    a0, a1 : float or array (n,)
        Boundary accelerations (rad/s^2).

    Attributes
    ----------
    alpha : ndarray (n, 6) or (6,)
        Ascending coefficients.
    """

    def __init__(self, q0, q1, duration, v0=0.0, v1=0.0, a0=0.0, a1=0.0):
        T = positive_duration(duration)
        _, scalar = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1, a0=a0, a1=a1)
        c = quintic_coefficients(q0, q1, T, v0, v1, a0, a1)
        super().__init__(*_single_segment(c, T), squeeze=scalar)
        self.alpha = c[0] if scalar else c

    @classmethod
    def from_limits(cls, q0, q1, v_max, a_max, v0=0.0, v1=0.0, a0=0.0, a1=0.0, j_max=None):
        """Shortest quintic within the velocity, acceleration (and jerk) limits.

        Rest to rest: T = max(15 D / (8 v_max), sqrt(10 D / (sqrt(3) a_max)),
        (60 D / j_max)^(1/3)) for the slowest joint; otherwise the smallest feasible T is
        searched (use it to re-plan from a moving state without a velocity jump).
        """
        a, _ = joint_vectors(q0=q0, q1=q1, v0=v0, v1=v1, a0=a0, a1=a1)
        n = a['q0'].size
        v_max, a_max = positive_per_joint('v_max', v_max, n), positive_per_joint('a_max', a_max, n)
        j_max = None if j_max is None else positive_per_joint('j_max', j_max, n)
        for name in ('v0', 'v1'):
            _check_boundary(name, a[name], v_max)
        for name in ('a0', 'a1'):
            _check_boundary(name, a[name], a_max)
        D = np.abs(a['q1'] - a['q0'])
        cand = [15 * D / (8 * v_max), np.sqrt(10 * D / (np.sqrt(3) * a_max))]
        if j_max is not None:
            cand.append(np.cbrt(60 * D / j_max))
        guess = float(np.max(cand))
        if not any(np.any(a[k]) for k in ('v0', 'v1', 'a0', 'a1')):
            T = guess
        else:
            T = _minimum_polynomial_duration(lambda T: cls(q0, q1, T, v0, v1, a0, a1),
                                             v_max, a_max, j_max, float(np.max(D / v_max)))
        if T == 0.0:
            T = HOLD_DURATION
        return cls(q0, q1, T, v0, v1, a0, a1)


HOLD_DURATION = 1e-3  # s: a move of zero length is a hold of this duration


def _check_boundary(name, value, limit):
    bad = np.abs(value) > limit * (1 + REL_TOL)
    if np.any(bad):
        j = int(np.argmax(bad))
        raise InputError(f'{name}[{j}] = {value[j]:.6g} exceeds its limit {limit[j]:.6g}; '
                         'no profile can start or end there')


# ---------------------------------------------------------------------------------------------
# trapezoidal velocity
# ---------------------------------------------------------------------------------------------

#: Relative rounding of the discriminant a^2 T^2 - 4 a D of a trapezoid (16 eps): below it
#: the profile is a triangle.
_DISC_ROUNDING = 16.0 * np.finfo(float).eps


def trapezoidal_minimum_time(distance, v_max, a_max):
    """Minimum duration (s) of a rest-to-rest trapezoidal-velocity move.

    ``T = D / v_max + v_max / a_max`` when the cruise velocity is reached
    (``D >= v_max^2 / a_max``), otherwise the triangular case ``T = 2 sqrt(D / a_max)``.
    """
    D = np.abs(np.asarray(distance, dtype=float))
    v = np.asarray(v_max, dtype=float)
    a = np.asarray(a_max, dtype=float)
    return np.where(D >= v * v / a, D / v + v / a, 2.0 * np.sqrt(D / a))


class TrapezoidalProfile(PiecewisePolynomial):
    """Trapezoidal velocity, rest to rest: ramp up, cruise, ramp down (L8); triangular when
    the distance is too short to reach the cruise velocity.

    Driven either by the limits (minimum time of the slowest joint) or by a duration.

    Parameters
    ----------
    q0, q1 : float or array (n,)
        Start and end position (rad).
    duration : float, optional
        T (s). Alone: every joint accelerates for T/3 (cruise velocity 1.5 D / T). With
        ``a_max``: every joint uses its full acceleration and the cruise velocity
        ``v_c = (a T - sqrt(a^2 T^2 - 4 a D)) / 2``. Must not be shorter than the minimum.
    v_max, a_max : float or array (n,), optional
        Velocity (rad/s) and acceleration (rad/s^2) limits. Without ``duration`` both are
        needed and T is the slowest joint's minimum time; the other joints keep ``a_max``
        and cruise slower, so all start and finish together.

    Attributes
    ----------
    v_peak : ndarray (n,)
        Signed cruise (or triangle peak) velocity of each joint (rad/s).
    acceleration : ndarray (n,)
        Signed acceleration of the ramps (rad/s^2).
    t_accel : ndarray (n,)
        Ramp duration (s).
    triangular : ndarray (n,) of bool
        No cruise phase.
    minimum_duration : float
        The slowest joint's minimum time under the limits (``nan`` without limits).
    """

    def __init__(self, q0, q1, *, duration=None, v_max=None, a_max=None):
        a, scalar = joint_vectors(q0=q0, q1=q1)
        q0v, q1v = a['q0'], a['q1']
        n = q0v.size
        D = np.abs(q1v - q0v)
        s = np.sign(q1v - q0v)
        v_lim = None if v_max is None else positive_per_joint('v_max', v_max, n)
        a_lim = None if a_max is None else positive_per_joint('a_max', a_max, n)
        self.minimum_duration = float('nan')
        if v_lim is not None and a_lim is not None:
            self.minimum_duration = float(np.max(trapezoidal_minimum_time(D, v_lim, a_lim)))
        elif a_lim is not None:
            self.minimum_duration = float(np.max(2.0 * np.sqrt(D / a_lim)))
        if duration is None:
            if v_lim is None or a_lim is None:
                raise InputError('TrapezoidalProfile needs a duration or both v_max and a_max; '
                                 f'got duration=None, v_max={v_max}, a_max={a_max}')
            T = self.minimum_duration
            if T == 0.0:
                T = HOLD_DURATION
        else:
            T = positive_duration(duration)
            if np.isfinite(self.minimum_duration) and \
                    T < self.minimum_duration * (1 - REL_TOL):
                raise InputError(f'duration {T:.6g} s is shorter than the minimum '
                                 f'{self.minimum_duration:.6g} s for these limits')
        if a_lim is None:
            if v_lim is not None:
                raise InputError('TrapezoidalProfile with a duration needs a_max as well as '
                                 f'v_max (got v_max={v_max}, a_max=None)')
            ta = np.full(n, T / 3.0)
            vc = 1.5 * D / T
            acc = vc / ta
        else:
            acc = a_lim.copy()
            # the cruise lasts sqrt(disc) / a. At the minimum time of a triangle disc is 0 up
            # to the rounding of its two terms (a few eps (a T)^2), and the square root would
            # turn that into a cruise of ~1e-8 T: a disc within the rounding is 0
            aT2 = (acc * T) ** 2
            disc = aT2 - 4.0 * acc * D
            disc = np.where(disc <= _DISC_ROUNDING * aT2, 0.0, disc)
            vc = 0.5 * (acc * T - np.sqrt(disc))
            if v_lim is not None:
                vc = np.minimum(vc, v_lim)  # only rounding: T >= minimum guarantees vc <= v
            ta = np.where(disc == 0.0, 0.5 * T, vc / acc)
        zero = D == 0.0
        acc = np.where(zero, 0.0, acc)
        ta = np.where(zero, 0.0, np.minimum(ta, T / 2.0))
        vc = np.where(zero, 0.0, vc)
        self.v_peak = s * vc
        self.acceleration = s * acc
        self.t_accel = ta
        self.triangular = (T - 2 * ta) <= 1e-12 * T
        # three segments: accelerate, cruise, decelerate (ascending coefficients)
        breaks = np.stack([np.zeros(n), ta, T - ta, np.full(n, T)], axis=1)
        q_a = q0v + 0.5 * s * acc * ta ** 2
        q_c = q_a + s * vc * (T - 2 * ta)
        coeffs = np.zeros((n, 3, 3))
        coeffs[:, 0] = np.stack([q0v, np.zeros(n), 0.5 * s * acc], axis=1)
        coeffs[:, 1] = np.stack([q_a, s * vc, np.zeros(n)], axis=1)
        coeffs[:, 2] = np.stack([q_c, s * vc, -0.5 * s * acc], axis=1)
        super().__init__(breaks, coeffs, squeeze=scalar)
        self.q_start, self.q_goal = q0v, q1v
