"""Linear time-invariant systems (L2, L3.2): state space, transfer functions, frequency response.

Course notes mapping
--------------------
- :class:`StateSpace` -- x_dot = A x + B u, y = C x + D u (2.3)-(2.6); eigenvalues and the
  stability classes (2.9)-(2.12); the exact trajectory (2.7)-(2.8) by the matrix exponential
  with zero-order hold of sampled inputs; the transfer function (2.15)-(2.19) and the
  frequency response G(jw) (2.2.3).
- :class:`TransferFunction` -- N(s)/D(s) (2.19): poles, zeros, static gain (2.2.1).
- :func:`bode`, :func:`margins`, :func:`nyquist` -- Bode magnitude and *unwrapped* phase, gain
  and phase margins with their crossover frequencies, closed-loop stability (3.1)-(3.2).
- :func:`closed_loop`, :func:`sensitivity`, :func:`disturbance_response` -- (2.26)-(2.27).
- :class:`MassSpringDamper` -- (2.20)-(2.25); :func:`step_metrics` -- 2.3.2.

Units: time in s, angular frequency in rad/s, phase in rad. scipy is the reference the tests
check against (``scipy.signal.ss2tf``, ``cont2discrete``, ``freqresp``, ``step``); the
computations here are the ones the notes teach.

Example
-------
>>> msd = MassSpringDamper(m=1.0, c=0.4, k=4.0)
>>> round(msd.omega_n, 6), round(msd.xi, 6), msd.case
(2.0, 0.1, 'underdamped')
>>> G = msd.transfer_function()
>>> G.static_gain()
0.25
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from robolab_ros.errors import DimensionError, InputError, check_finite

__all__ = [
    'StateSpace', 'Response', 'TransferFunction', 'Bode', 'Margins', 'MassSpringDamper',
    'StepMetrics', 'bode', 'margins', 'nyquist', 'closed_loop', 'sensitivity',
    'disturbance_response', 'series', 'step_metrics', 'unwrapped_phase', 'STABILITY_TOL',
    'CRITICAL_DAMPING_TOL',
]

#: Default relative tolerance of :meth:`StateSpace.stability` (see there).
STABILITY_TOL = 1e-7


def _matrix(name, value):
    arr = check_finite(name, value)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise DimensionError(f'{name} must be a 2-D matrix; got shape {arr.shape}')
    return arr


def _frozen(arr):
    arr = np.array(arr, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------------------------------------
# state space (2.3)-(2.8)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Response:
    """Trajectory of a :class:`StateSpace` on a time grid (2.7).

    Attributes
    ----------
    t : ndarray (N,)
        Sample times, s.
    x : ndarray (N, n)
        State, x = x_free + x_forced.
    y : ndarray (N, p)
        Output y = C x + D u (2.4).
    x_free : ndarray (N, n)
        Free movement e^{A (t - t0)} x0, the first term of (2.7).
    x_forced : ndarray (N, n)
        Forced movement, the convolution integral of (2.7) (zero initial state).
    u : ndarray (N, m)
        The input samples used (held constant over each sample interval).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x_free: np.ndarray
    x_forced: np.ndarray
    u: np.ndarray = None


class StateSpace:
    """A continuous-time LTI system x_dot = A x + B u, y = C x + D u (2.3)-(2.6).

    The matrices are validated, copied and made read-only; the object is immutable.

    Parameters
    ----------
    A : array (n, n)
        State matrix, 1/s.
    B : array (n, m)
        Input matrix. A 1-D array of length n is taken as one input column.
    C : array (p, n), optional
        Output matrix; default the identity (y = x).
    D : array (p, m), optional
        Feedthrough matrix; default zeros.

    Raises
    ------
    DimensionError
        Naming the matrix and both shapes, e.g. "B has 3 rows; expected 4 (rows of A)".

    Examples
    --------
    >>> sys = StateSpace([[0, 1], [0, 0]], [0, 1], [[1, 0]])
    >>> sys.n_states, sys.n_inputs, sys.n_outputs, sys.stability()
    (2, 1, 1, 'unstable')
    """

    __slots__ = ('A', 'B', 'C', 'D')

    def __init__(self, A, B, C=None, D=None):
        A = _matrix('A', A)
        if A.shape[0] != A.shape[1]:
            raise DimensionError(f'A has shape {A.shape}; expected a square matrix (n, n)')
        n = A.shape[0]
        B = check_finite('B', B)
        if B.ndim == 1:
            if B.shape[0] != n:
                raise DimensionError(f'B has {B.shape[0]} rows; expected {n} (rows of A)')
            B = B.reshape(n, 1)
        B = _matrix('B', B)
        if B.shape[0] != n:
            raise DimensionError(f'B has {B.shape[0]} rows; expected {n} (rows of A)')
        m = B.shape[1]
        if C is None:
            C = np.eye(n)
        C = check_finite('C', C)
        if C.ndim == 1:
            C = C.reshape(1, -1)
        C = _matrix('C', C)
        if C.shape[1] != n:
            raise DimensionError(f'C has {C.shape[1]} columns; expected {n} (columns of A)')
        p = C.shape[0]
        if D is None:
            D = np.zeros((p, m))
        D = check_finite('D', D)
        if D.ndim < 2:
            D = D.reshape(p, m) if D.size == p * m else D.reshape(1, -1)
        if D.shape[0] != p:
            raise DimensionError(f'D has {D.shape[0]} rows; expected {p} (rows of C)')
        if D.shape[1] != m:
            raise DimensionError(f'D has {D.shape[1]} columns; expected {m} (columns of B)')
        for name, value in (('A', A), ('B', B), ('C', C), ('D', D)):
            object.__setattr__(self, name, _frozen(value))

    def __setattr__(self, name, value):
        raise AttributeError(f'StateSpace is immutable; cannot set {name}')

    def __reduce__(self):
        return (StateSpace, (self.A, self.B, self.C, self.D))

    def __repr__(self):
        return (f'StateSpace(n_states={self.n_states}, n_inputs={self.n_inputs}, '
                f'n_outputs={self.n_outputs})')

    @property
    def n_states(self):
        """Number of states n."""
        return self.A.shape[0]

    @property
    def n_inputs(self):
        """Number of inputs m."""
        return self.B.shape[1]

    @property
    def n_outputs(self):
        """Number of outputs p."""
        return self.C.shape[0]

    # -- stability (2.9)-(2.12) ------------------------------------------------------------

    def eigenvalues(self):
        """Roots of the characteristic polynomial det(lambda I - A) (2.11)-(2.12), complex (n,)."""
        return np.linalg.eigvals(self.A)

    def stability(self, tol=STABILITY_TOL):
        """Internal stability class of the free movement (2.9)-(2.12).

        - 'asymptotically stable': every eigenvalue has Re < 0;
        - 'unstable': some eigenvalue has Re > 0, or an eigenvalue on the imaginary axis has a
          Jordan block larger than 1 (geometric multiplicity < algebraic multiplicity: the
          free movement grows like t^k, e.g. the double integrator);
        - 'simply stable': otherwise (imaginary-axis eigenvalues all semisimple, e.g. A = 0).

        Parameters
        ----------
        tol : float
            Relative tolerance, scaled by s = max(1, ||A||_2). An eigenvalue with
            |Re| <= tol * s is on the imaginary axis; eigenvalues closer than
            sqrt(tol) * s are one repeated eigenvalue (a Jordan block of size k splits into
            eigenvalues ~ eps^(1/k) apart under rounding); the geometric multiplicity is
            n - rank(A - lambda I) with singular values <= tol * s counted as zero.
        """
        lam = self.eigenvalues()
        n = self.n_states
        if n == 0:
            return 'asymptotically stable'
        scale = max(1.0, float(np.linalg.norm(self.A, 2)))
        on_axis_tol = tol * scale
        if np.any(lam.real > on_axis_tol):
            return 'unstable'
        axis = lam[np.abs(lam.real) <= on_axis_tol]
        if axis.size == 0:
            return 'asymptotically stable'
        cluster_tol = math.sqrt(tol) * scale
        remaining = list(axis)
        while remaining:
            lam0 = remaining[0]
            members = [z for z in remaining if abs(z - lam0) <= cluster_tol]
            remaining = [z for z in remaining if abs(z - lam0) > cluster_tol]
            algebraic = len(members)
            centre = 1j * float(np.mean(members).imag)
            sv = np.linalg.svd(self.A - centre * np.eye(n), compute_uv=False)
            geometric = int(np.sum(sv <= tol * scale))
            if geometric < algebraic:
                return 'unstable'
        return 'simply stable'

    # -- trajectory (2.7)-(2.8) --------------------------------------------------------------

    def discretize(self, dt):
        """Zero-order-hold discretisation x[k+1] = Ad x[k] + Bd u[k] over a step dt (s).

        From (2.7) with u constant over [0, dt]: Ad = e^{A dt} (2.8) and
        Bd = int_0^dt e^{A s} ds B, both read off one matrix exponential,
        expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]] (Van Loan).

        Returns
        -------
        (Ad (n, n), Bd (n, m))
        """
        dt = _positive_time('dt', dt)
        n, m = self.n_states, self.n_inputs
        M = np.zeros((n + m, n + m))
        M[:n, :n] = self.A
        M[:n, n:] = self.B
        E = expm(M * dt)
        return E[:n, :n].copy(), E[:n, n:].copy()

    def response(self, t, u=None, x0=None):
        """Exact trajectory (2.7) on the grid t, inputs held constant between samples (ZOH).

        u[k] acts on [t[k], t[k+1]); over each interval h the state moves by the exact
        x(t + h) = e^{A h} x(t) + int_0^h e^{A s} ds B u (2.7)-(2.8), so a step or any
        piecewise-constant input gives the exact continuous response at the samples.
        The grid may be non-uniform.

        Parameters
        ----------
        t : array (N,)
            Strictly increasing sample times, s (N >= 1).
        u : array (N,) or (N, m), optional
            Input samples; default zero. (N,) is accepted for a single input.
        x0 : array (n,), optional
            Initial state at t[0]; default zero.

        Returns
        -------
        Response
        """
        t = check_finite('t', t)
        if t.ndim != 1 or t.size < 1:
            raise DimensionError(f't has shape {t.shape}; expected (N,) with N >= 1')
        h = np.diff(t)
        if np.any(h <= 0):
            k = int(np.argmax(h <= 0))
            raise InputError(f't must be strictly increasing (s); t[{k + 1}] = {t[k + 1]} '
                             f'after t[{k}] = {t[k]}')
        N, n, m = t.size, self.n_states, self.n_inputs
        if u is None:
            u = np.zeros((N, m))
        else:
            u = check_finite('u', u)
            if u.ndim == 0:
                u = np.full((N, m), float(u))
            elif u.ndim == 1 and m == 1 and u.shape[0] == N:
                u = u.reshape(N, 1)
            if u.shape != (N, m):
                raise DimensionError(f'u has shape {u.shape}; expected ({N}, {m}) '
                                     f'(len(t), n_inputs)')
        x0 = np.zeros(n) if x0 is None else check_finite('x0', x0).reshape(-1)
        if x0.shape != (n,):
            raise DimensionError(f'x0 has {x0.size} values; expected {n} (n_states)')
        x_free = np.empty((N, n))
        x_forced = np.empty((N, n))
        x_free[0] = x0
        x_forced[0] = 0.0
        cache = {}
        for k in range(N - 1):
            key = round(float(h[k]), 15)
            if key not in cache:
                cache[key] = self.discretize(float(h[k]))
            Ad, Bd = cache[key]
            x_free[k + 1] = Ad @ x_free[k]
            x_forced[k + 1] = Ad @ x_forced[k] + Bd @ u[k]
        x = x_free + x_forced
        y = x @ self.C.T + u @ self.D.T
        return Response(t=t.copy(), x=x, y=y, x_free=x_free, x_forced=x_forced, u=u)

    # -- transfer function (2.15)-(2.19) and frequency response (2.2.3) -------------------

    def transfer_function(self, i_out=0, i_in=0):
        """Transfer function from input i_in to output i_out, C (sI - A)^{-1} B + D (2.18).

        The denominator is the characteristic polynomial det(sI - A) (2.11), so its roots
        are the eigenvalues (no cancellation is made, 2.2.2). The numerator uses the identity
        c adj(sI - A) b = det(sI - A + b c) - det(sI - A), plus d det(sI - A) (2.19).
        """
        i_out = _index('i_out', i_out, self.n_outputs)
        i_in = _index('i_in', i_in, self.n_inputs)
        b = self.B[:, i_in:i_in + 1]
        c = self.C[i_out:i_out + 1, :]
        d = float(self.D[i_out, i_in])
        den = np.real(np.poly(self.A)) if self.n_states else np.array([1.0])
        if self.n_states:
            num = np.real(np.poly(self.A - b @ c)) - den + d * den
        else:
            num = np.array([d])
        scale = max(1.0, float(np.max(np.abs(num))))
        num = np.where(np.abs(num) <= 1e-12 * scale, 0.0, num)
        return TransferFunction(num, den)

    def frequency_response(self, w):
        """G(jw) = C (jw I - A)^{-1} B + D (2.18) at angular frequencies w (rad/s) (2.2.3).

        Returns
        -------
        complex ndarray
            (len(w),) for a SISO system; (n_outputs, n_inputs, len(w)) otherwise.
        """
        w = check_finite('w', w).reshape(-1)
        n = self.n_states
        if n:
            M = 1j * w[:, None, None] * np.eye(n) - self.A
            X = np.linalg.solve(M, np.broadcast_to(self.B, (w.size,) + self.B.shape))
            G = self.C @ X + self.D
        else:
            G = np.broadcast_to(self.D.astype(complex), (w.size,) + self.D.shape)
        G = np.moveaxis(G, 0, -1)
        if self.n_inputs == 1 and self.n_outputs == 1:
            return G[0, 0].copy()
        return np.ascontiguousarray(G)


def _positive_time(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be a number of seconds > 0; got {value!r}') from None
    if not (math.isfinite(value) and value > 0):
        raise InputError(f'{name} must be a finite number of seconds > 0; got {value}')
    return value


def _index(name, value, size):
    if not isinstance(value, (int, np.integer)) or not 0 <= value < size:
        raise InputError(f'{name} = {value!r}; expected an integer in [0, {size - 1}]')
    return int(value)


# ---------------------------------------------------------------------------------------------
# transfer functions (2.19), 2.2.1
# ---------------------------------------------------------------------------------------------

def _poly(name, value):
    arr = check_finite(name, value)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise DimensionError(f'{name} has shape {arr.shape}; expected a 1-D coefficient list '
                             '(highest power first)')
    nz = np.flatnonzero(arr)
    return arr[nz[0]:].copy() if nz.size else np.zeros(1)


class TransferFunction:
    """A SISO transfer function N(s) / D(s) (2.19), coefficients highest power first.

    Leading zero coefficients are dropped. Improper transfer functions (deg N > deg D, e.g.
    an unfiltered PID) are allowed; :attr:`proper` says which.

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients of N(s) and D(s), highest power first. D must not be zero.

    Examples
    --------
    >>> G = TransferFunction([1.0], [1.0, 1.0, 0.0])     # 1 / (s (s + 1))
    >>> G.static_gain(), G.static_gain_finite
    (inf, False)
    """

    __slots__ = ('num', 'den')

    def __init__(self, num, den):
        num = _poly('num', num)
        den = _poly('den', den)
        if not np.any(den):
            raise InputError('den is the zero polynomial; a transfer function needs D(s) != 0')
        object.__setattr__(self, 'num', _frozen(num))
        object.__setattr__(self, 'den', _frozen(den))

    def __setattr__(self, name, value):
        raise AttributeError(f'TransferFunction is immutable; cannot set {name}')

    def __reduce__(self):
        return (TransferFunction, (self.num, self.den))

    def __repr__(self):
        return f'TransferFunction(num={self.num.tolist()}, den={self.den.tolist()})'

    @property
    def proper(self):
        """True when deg N <= deg D."""
        return self.num.size <= self.den.size

    def poles(self):
        """Roots of D(s) (2.2.1), complex."""
        return np.roots(self.den).astype(complex)

    def zeros(self):
        """Roots of N(s) (2.2.1), complex."""
        return np.roots(self.num).astype(complex) if np.any(self.num) else np.zeros(0, complex)

    def _at_zero(self):
        """(N0, D0): the lowest-order coefficients after cancelling common factors s^k."""
        num, den = self.num, self.den
        while num.size > 1 and den.size > 1 and num[-1] == 0 and den[-1] == 0:
            num, den = num[:-1], den[:-1]
        return float(num[-1]), float(den[-1])

    def static_gain(self):
        """N(0) / D(0) (2.2.1), after cancelling common factors s^k.

        Returns ``inf`` (signed) when D(0) = 0 and N(0) != 0 -- an integrator; check
        :attr:`static_gain_finite`.
        """
        if not np.any(self.num):
            return 0.0
        n0, d0 = self._at_zero()
        if d0 == 0:
            return math.copysign(math.inf, n0 * (self._den_sign_near_zero()))
        return n0 / d0

    def _den_sign_near_zero(self):
        nz = np.flatnonzero(self.den[::-1])
        return 1.0 if self.den[::-1][nz[0]] > 0 else -1.0

    @property
    def static_gain_finite(self):
        """False when the static gain does not exist finite (D(0) = 0 after cancelling s^k)."""
        return not np.any(self.num) or self._at_zero()[1] != 0

    def evaluate(self, s):
        """N(s) / D(s) at complex s (scalar or array)."""
        s = np.asarray(s, dtype=complex)
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.polyval(self.num, s) / np.polyval(self.den, s)

    def frequency_response(self, w):
        """G(jw) at angular frequencies w, rad/s (2.2.3); complex (len(w),)."""
        w = check_finite('w', w).reshape(-1)
        return self.evaluate(1j * w)


def _as_tf(name, sys):
    """A TransferFunction from a TransferFunction, a SISO StateSpace or a number (a gain)."""
    if isinstance(sys, TransferFunction):
        return sys
    if isinstance(sys, StateSpace):
        if sys.n_inputs != 1 or sys.n_outputs != 1:
            raise DimensionError(f'{name} is a {sys.n_outputs}x{sys.n_inputs} StateSpace; '
                                 'expected a SISO system (1 output, 1 input)')
        return sys.transfer_function()
    if np.ndim(sys) == 0:
        try:
            gain = float(sys)
        except (TypeError, ValueError):
            gain = None
        if gain is not None:
            if not math.isfinite(gain):
                raise InputError(f'{name} gain must be finite; got {gain}')
            return TransferFunction([gain], [1.0])
    raise InputError(f'{name} must be a TransferFunction, a SISO StateSpace or a number; '
                     f'got {type(sys).__name__}')


def series(P, C):
    """The series connection P(s) C(s) = L(s), the loop transfer function of (2.27)."""
    P, C = _as_tf('P', P), _as_tf('C', C)
    return TransferFunction(np.polymul(P.num, C.num), np.polymul(P.den, C.den))


def closed_loop(P, C):
    """Closed loop from r to y, PC / (1 + PC) = N / (N + D) with L = PC = N / D (2.26)-(2.27).

    Parameters
    ----------
    P, C : TransferFunction, SISO StateSpace, or number
        Plant and controller (a number is a static gain).
    """
    L = series(P, C)
    return TransferFunction(L.num, np.polyadd(L.num, L.den))


def sensitivity(P, C):
    """Sensitivity S = 1 / (1 + PC) = D / (N + D); S + T = 1 with T from :func:`closed_loop`."""
    L = series(P, C)
    return TransferFunction(L.den, np.polyadd(L.num, L.den))


def disturbance_response(P, C):
    """From the disturbance d to y, P / (1 + PC) (2.27)."""
    P, C = _as_tf('P', P), _as_tf('C', C)
    L = series(P, C)
    return TransferFunction(np.polymul(P.num, C.den), np.polyadd(L.num, L.den))


# ---------------------------------------------------------------------------------------------
# Bode, margins, Nyquist (2.2.3, 2.3.3, 3.1-3.2)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Bode:
    """Bode data of G(jw) (2.3.3, 3.2).

    Attributes
    ----------
    w : ndarray (K,)
        Angular frequencies, rad/s.
    mag : ndarray (K,)
        |G(jw)|.
    mag_db : ndarray (K,)
        20 log10 |G(jw)|, dB.
    phase_rad_unwrapped : ndarray (K,)
        arg G(jw), rad, continuous in w (no 2 pi jumps), see :func:`unwrapped_phase`.
    """

    w: np.ndarray
    mag: np.ndarray
    mag_db: np.ndarray
    phase_rad_unwrapped: np.ndarray


def unwrapped_phase(G, w):
    """Continuous arg G(jw) (rad) for a transfer function G, independent of the grid density.

    The phase is the sum of the factors' phases, arg k + sum arg(jw - z_i) - sum arg(jw - p_i),
    each continuous in w for roots off the imaginary axis; the 2 pi branch of that sum is
    then applied to the directly evaluated angle of G(jw), so the value is as accurate as
    G(jw) itself. At w = 0 a stable, minimum-phase G with k > 0 has phase 0.
    """
    G = _as_tf('G', G)
    w = check_finite('w', w).reshape(-1)
    jw = 1j * w
    k = G.num[0] / G.den[0]
    ref = np.full(w.shape, 0.0 if k > 0 else math.pi)
    for z in G.zeros():
        ref = ref + np.angle(jw - z)
    for p in G.poles():
        ref = ref - np.angle(jw - p)
    direct = np.angle(G.evaluate(jw))
    return direct + 2 * math.pi * np.round((ref - direct) / (2 * math.pi))


def bode(sys, w):
    """Bode magnitude and unwrapped phase of a SISO system at w, rad/s (2.3.3, 3.2).

    Parameters
    ----------
    sys : TransferFunction or SISO StateSpace
    w : array (K,)
        Angular frequencies, rad/s (> 0 for a dB scale).
    """
    G = _as_tf('sys', sys)
    w = check_finite('w', w).reshape(-1)
    mag = np.abs(G.frequency_response(w))
    with np.errstate(divide='ignore'):
        mag_db = 20.0 * np.log10(mag)
    return Bode(w=w.copy(), mag=mag, mag_db=mag_db, phase_rad_unwrapped=unwrapped_phase(G, w))


def nyquist(L, w):
    """Nyquist points L(jw) (complex, (K,)) of an open loop at w, rad/s (3.2)."""
    return _as_tf('L', L).frequency_response(w)


@dataclass(frozen=True)
class Margins:
    """Stability margins of an open loop L = KG (3.1)-(3.2).

    Attributes
    ----------
    gain_margin : float
        1 / |L(j w_pc)| at the first (lowest-frequency) phase crossover, where the Nyquist
        curve first meets the negative real axis (unwrapped phase -180 deg for a loop whose
        phase starts above it); inf when there is none. < 1 means the loop gain must be
        *reduced* by that factor to move the crossing onto -1 (100/(s+1)^8: 0.019, -34 dB).
    phase_margin_rad : float
        pi + arg L(j w_gc), the phase taken *unwrapped*, rad; inf when |L| never crosses 1.
        Not folded into (-pi, pi]: 100/(s+1)^8 has a phase margin of -4.65 rad, where a wrapped
        phase would report a comfortable +1.63 rad.
    w_gain_crossover : float
        Where |L(jw)| = 1, rad/s; nan when there is none.
    w_phase_crossover : float
        Where L(jw) is real negative, rad/s; nan when there is none.
    closed_loop_stable : bool
        All poles of 1 + L = 0, i.e. roots of N + D (2.27), have Re < 0 -- the verdict;
        the margins are indicators, only reliable for a stable, minimum-phase L.
    gain_margin_db : float
        20 log10(gain_margin).
    closed_loop_poles : ndarray
        Roots of N + D.
    w_gain_crossovers, phase_margins_rad : ndarray
        Every gain crossover (ascending) and its phase margin.
    w_phase_crossovers, gain_margins : ndarray
        Every phase crossover (ascending) and its gain margin.
    """

    gain_margin: float
    phase_margin_rad: float
    w_gain_crossover: float
    w_phase_crossover: float
    closed_loop_stable: bool
    gain_margin_db: float = math.nan
    closed_loop_poles: np.ndarray = None
    w_gain_crossovers: np.ndarray = None
    phase_margins_rad: np.ndarray = None
    w_phase_crossovers: np.ndarray = None
    gain_margins: np.ndarray = None


def _positive_real_roots(coeffs, include_zero):
    coeffs = np.trim_zeros(np.asarray(coeffs, dtype=float), 'f')
    if coeffs.size <= 1:
        return np.zeros(0)
    roots = np.roots(coeffs)
    scale = np.maximum(1.0, np.abs(roots))
    real = roots[np.abs(roots.imag) <= 1e-7 * scale].real
    real = real[real >= 0] if include_zero else real[real > 1e-12]
    return np.unique(np.round(real, 12))


def margins(L):
    """Gain and phase margins of the open loop L(s) = N(s)/D(s) with their crossovers (3.2).

    The crossovers are found exactly, as polynomial roots, not on a frequency grid:
    |L(jw)| = 1  <=>  |N(jw)|^2 - |D(jw)|^2 = 0, and L(jw) real negative  <=>
    Im(N(jw) D(-jw)) = 0 with Re(N(jw) D(-jw)) < 0. The phase at the gain crossover is the
    *unwrapped* phase (:func:`unwrapped_phase`). With several crossovers the smallest phase
    margin is reported, and the gain margin of the lowest-frequency phase crossover; all of
    them are in the result.
    Closed-loop stability is judged by the closed-loop poles, the roots of 1 + L = 0 (3.1),
    never by the sign of the margins.

    Parameters
    ----------
    L : TransferFunction, SISO StateSpace or number
        Open-loop transfer function L = KG (the loop gain).

    Examples
    --------
    >>> m = margins(TransferFunction([100.0], np.poly([-1.0] * 8)))
    >>> m.closed_loop_stable, m.phase_margin_rad < 0
    (False, True)
    """
    L = _as_tf('L', L)
    # polynomials in w of N(jw) and D(jw): substitute s = jw coefficient by coefficient
    def at_jw(p):
        deg = p.size - 1
        return p * (1j ** np.arange(deg, -1, -1))

    Nj, Dj = at_jw(L.num), at_jw(L.den)
    # |N|^2 - |D|^2 as polynomials in w: N(jw) conj(N(jw)) with conj(N(jw)) = N(-jw) for real N
    Nm = np.polymul(Nj, np.conj(Nj)).real
    Dm = np.polymul(Dj, np.conj(Dj)).real
    w_gc = _positive_real_roots(np.polysub(Nm, Dm), include_zero=False)
    ND = np.polymul(Nj, np.conj(Dj))
    w_pc_all = _positive_real_roots(ND.imag, include_zero=True)
    w_pc = np.array([w for w in w_pc_all if np.polyval(ND, w).real < 0])

    if w_gc.size:
        pms = math.pi + unwrapped_phase(L, w_gc)
        i = int(np.argmin(pms))
        phase_margin, w_gain = float(pms[i]), float(w_gc[i])
    else:
        phase_margin, w_gain = math.inf, math.nan
    with np.errstate(divide='ignore'):
        gms = 1.0 / np.abs(L.frequency_response(w_pc)) if w_pc.size else np.zeros(0)
    if w_pc.size:
        gain_margin, w_phase = float(gms[0]), float(w_pc[0])
    else:
        gain_margin, w_phase = math.inf, math.nan
    cl_poles = np.roots(np.polyadd(L.num, L.den)).astype(complex)
    stable = bool(np.all(cl_poles.real < 0))
    with np.errstate(divide='ignore'):
        gm_db = 20.0 * math.log10(gain_margin) if gain_margin > 0 else -math.inf
    return Margins(gain_margin=gain_margin, phase_margin_rad=phase_margin,
                   w_gain_crossover=w_gain, w_phase_crossover=w_phase,
                   closed_loop_stable=stable, gain_margin_db=gm_db,
                   closed_loop_poles=cl_poles, w_gain_crossovers=w_gc,
                   phase_margins_rad=pms if w_gc.size else np.zeros(0),
                   w_phase_crossovers=w_pc, gain_margins=gms)


# ---------------------------------------------------------------------------------------------
# mass-spring-damper (2.20)-(2.25)
# ---------------------------------------------------------------------------------------------

#: |xi - 1| below this counts as critically damped.
CRITICAL_DAMPING_TOL = 1e-9


@dataclass(frozen=True)
class MassSpringDamper:
    """The mass-spring-damper m x_ddot + c x_dot + k x = F (2.20).

    Attributes
    ----------
    m : float
        Mass, kg (> 0).
    c : float
        Viscous damping, N s/m (>= 0).
    k : float
        Spring stiffness, N/m (> 0).

    Examples
    --------
    >>> MassSpringDamper(1.0, 4.0, 4.0).case
    'critically damped'
    """

    m: float
    c: float
    k: float

    def __post_init__(self):
        for name, low, strict in (('m', 0.0, True), ('c', 0.0, False), ('k', 0.0, True)):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f'{name} must be a number; got {value!r}') from None
            ok = math.isfinite(value) and (value > low if strict else value >= low)
            if not ok:
                unit = {'m': 'kg', 'c': 'N*s/m', 'k': 'N/m'}[name]
                rel = '>' if strict else '>='
                raise InputError(f'{name} must be finite and {rel} 0 {unit}; got {value}')
            object.__setattr__(self, name, value)

    @property
    def omega_n(self):
        """Natural frequency sqrt(k/m), rad/s (2.21)."""
        return math.sqrt(self.k / self.m)

    @property
    def c_c(self):
        """Critical damping 2 sqrt(k m) = 2 m omega_n, N s/m."""
        return 2.0 * math.sqrt(self.k * self.m)

    @property
    def xi(self):
        """Damping ratio c / c_c."""
        return self.c / self.c_c

    @property
    def omega_d(self):
        """Damped frequency omega_n sqrt(1 - xi^2), rad/s; nan unless underdamped/undamped."""
        return self.omega_n * math.sqrt(1.0 - self.xi ** 2) if self.xi < 1 else math.nan

    @property
    def case(self):
        """'undamped' (xi = 0), 'underdamped' (xi < 1), 'critically damped' (|xi - 1| <=
        CRITICAL_DAMPING_TOL) or 'overdamped' (xi > 1)."""
        xi = self.xi
        if xi == 0:
            return 'undamped'
        if abs(xi - 1.0) <= CRITICAL_DAMPING_TOL:
            return 'critically damped'
        return 'underdamped' if xi < 1 else 'overdamped'

    def poles(self):
        """Roots of m s^2 + c s + k = 0 (2.21), complex (2,)."""
        return np.roots([self.m, self.c, self.k]).astype(complex)

    @property
    def static_gain(self):
        """x / F at steady state, 1/k m/N (2.3.2)."""
        return 1.0 / self.k

    def state_space(self):
        """State (x, x_dot) (2.22), dynamics (2.23), output y = x (2.24)."""
        A = [[0.0, 1.0], [-self.k / self.m, -self.c / self.m]]
        B = [[0.0], [1.0 / self.m]]
        return StateSpace(A, B, [[1.0, 0.0]], [[0.0]])

    def transfer_function(self):
        """x(s) / F(s) = 1 / (m s^2 + c s + k) (2.25)."""
        return TransferFunction([1.0], [self.m, self.c, self.k])


# ---------------------------------------------------------------------------------------------
# step response metrics (2.3.2)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics (2.3.2); times in s measured from t[0], the step instant.

    Attributes
    ----------
    steady_state : float or None
        Final value (given, or the last sample when the record has settled); None if unknown.
    rise_time : float or None
        From 10 % to 90 % of the change y0 -> steady_state (linear interpolation): t90 - t10.
    settling_time : float or None
        Last time the response is outside the band +-settling_band |steady_state - y0|;
        None when the response does not settle within the record.
    overshoot_percent : float or None
        100 (peak - steady_state) / (steady_state - y0), >= 0.
    peak_time : float or None
        Time of the extreme value in the direction of the change (parabolic refinement).
    peak : float or None
        That extreme value.
    steady_state_error : float or None
        reference - steady_state.
    settled : bool
    reason : str
        Empty when settled, otherwise why no settling time (or steady state) is given.
    t10, t90 : float or None
        The times behind the rise time (2.3.2): where y first reaches 10 % and 90 % of the
        change y0 -> steady_state (linear interpolation between samples); None when it does
        not reach that level within the record, or when the steady state is unknown.
    """

    steady_state: float
    rise_time: float
    settling_time: float
    overshoot_percent: float
    peak_time: float
    peak: float
    steady_state_error: float
    settled: bool
    reason: str = ''
    t10: float = None
    t90: float = None


def _first_crossing(t, z, level):
    """First time z reaches level (z rising through it), linearly interpolated, or None."""
    idx = np.flatnonzero(z >= level)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    z0, z1 = z[i - 1], z[i]
    return float(t[i - 1] + (level - z0) / (z1 - z0) * (t[i] - t[i - 1]))


def _peak(t, z):
    """Sample maximum of z refined by a parabola through its neighbours: (t_peak, z_peak)."""
    i = int(np.argmax(z))
    if 0 < i < z.size - 1:
        t0, t1, t2 = t[i - 1], t[i], t[i + 1]
        z0, z1, z2 = z[i - 1], z[i], z[i + 1]
        coef = np.polyfit([t0 - t1, 0.0, t2 - t1], [z0, z1, z2], 2)
        if coef[0] < 0:
            tau = -coef[1] / (2 * coef[0])
            if t0 - t1 <= tau <= t2 - t1:
                return float(t1 + tau), float(np.polyval(coef, tau))
    return float(t[i]), float(z[i])


def step_metrics(t, y, final_value=None, settling_band=0.02, reference=1.0,
                 min_settled_fraction=0.1):
    """Step-response metrics of a sampled response y(t) to a step applied at t[0] (2.3.2).

    Parameters
    ----------
    t : array (N,)
        Strictly increasing times, s.
    y : array (N,)
        Output samples; y[0] is the value before the step acts.
    final_value : float, optional
        The known steady-state value (e.g. the static gain times the step). Default: the
        last sample, accepted only if the record has settled (see below).
    settling_band : float
        Half-width of the settling band as a fraction of the change |y_ss - y0| (0.02: 2 %).
    reference : float
        The commanded value, for steady_state_error = reference - steady_state.
    min_settled_fraction : float
        The response counts as settled only if it stays inside the band over at least this
        fraction of the record's duration at its end (evidence that it settles, not a
        momentary pass through the band); otherwise ``settled`` is False, settling_time is
        None and ``reason`` says why. No number is made up for a response that does not
        settle (undamped, unstable, or a record too short).

    Returns
    -------
    StepMetrics
    """
    t = check_finite('t', t)
    y = check_finite('y', y)
    if t.ndim != 1 or t.size < 3:
        raise DimensionError(f't has shape {t.shape}; expected (N,) with N >= 3')
    if y.shape != t.shape:
        raise DimensionError(f'y has shape {y.shape}; expected {t.shape} (the shape of t)')
    if np.any(np.diff(t) <= 0):
        raise InputError('t must be strictly increasing (s)')
    if not (0 < settling_band < 1):
        raise InputError(f'settling_band must be in (0, 1); got {settling_band}')
    if not (0 < min_settled_fraction < 1):
        raise InputError(f'min_settled_fraction must be in (0, 1); got {min_settled_fraction}')
    if final_value is not None:
        final_value = float(check_finite('final_value', final_value))
    reference = float(check_finite('reference', reference))
    t_rel = t - t[0]
    duration = t_rel[-1]
    y0 = float(y[0])

    def settle_check(yss):
        delta = yss - y0
        band = settling_band * abs(delta)
        outside = np.flatnonzero(np.abs(y - yss) > band)
        if outside.size == 0:
            return 0.0, ''
        j = int(outside[-1])
        if j == y.size - 1:
            return None, (f'the response is outside the +-{settling_band:.0%} band around '
                          f'{yss:.6g} at the end of the record (t = {t_rel[-1]:.6g} s)')
        # interpolate the band crossing between samples j and j + 1
        e0, e1 = abs(y[j] - yss), abs(y[j + 1] - yss)
        frac = (e0 - band) / (e0 - e1) if e0 != e1 else 0.0
        ts = float(t_rel[j] + frac * (t_rel[j + 1] - t_rel[j]))
        if duration - ts < min_settled_fraction * duration:
            return None, (f'the response enters the +-{settling_band:.0%} band only at '
                          f't = {ts:.6g} s and stays for less than {min_settled_fraction:.0%} '
                          f'of the record ({duration:.6g} s): no evidence that it settles')
        return ts, ''

    if final_value is None:
        yss = float(y[-1])
        if yss == y0:
            return StepMetrics(None, None, None, None, None, None, None, False,
                               'the response shows no net change (y[-1] == y[0]); '
                               'pass final_value')
        ts, reason = settle_check(yss)
        if ts is None:
            t_pk, y_pk = _peak(t_rel, y) if yss > y0 else _peak(t_rel, -y)
            return StepMetrics(None, None, None, None, t_pk, y_pk if yss > y0 else -y_pk,
                               None, False, reason + '; steady state unknown')
    else:
        yss = final_value
        if yss == y0:
            return StepMetrics(yss, None, None, None, None, None, reference - yss, False,
                               'final_value equals y[0]: no change to measure')
        ts, reason = settle_check(yss)
    sign = 1.0 if yss > y0 else -1.0
    z = sign * (y - y0) / abs(yss - y0)       # normalised: 0 -> 1
    t10 = _first_crossing(t_rel, z, 0.1)
    t90 = _first_crossing(t_rel, z, 0.9)
    rise = None if t10 is None or t90 is None else t90 - t10
    t_pk, z_pk = _peak(t_rel, z)
    peak = y0 + sign * z_pk * abs(yss - y0)
    overshoot = max(0.0, 100.0 * (z_pk - 1.0))
    return StepMetrics(steady_state=yss, rise_time=rise, settling_time=ts,
                       overshoot_percent=overshoot, peak_time=t_pk, peak=peak,
                       steady_state_error=reference - yss, settled=ts is not None,
                       reason=reason, t10=t10, t90=t90)
