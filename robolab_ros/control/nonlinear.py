"""Nonlinear state-space models and their linearisation about an equilibrium (L2 §2.1).

Course notes mapping
--------------------
- A model is the pair of functions of (2.1)-(2.2): x_dot = f(x, u), y = g(x, u), with x the
  state (n,), u the input (m,) and y the output (p,). A time-varying model f(x, t, u) is
  linearised at one instant: bind t, ``lambda x, u: f(x, t0, u)``.
- :func:`find_equilibrium` -- a point (x0, u0) with f(x0, u0) = 0, solving for chosen
  components of x and u (scipy's ``least_squares``).
- :func:`linearize` -- the Jacobians A = df/dx, B = df/du, C = dg/dx, D = dg/du at (x0, u0):
  for small deviations dx = x - x0, du = u - u0 the model is the LTI system (2.3)-(2.6),
  dx_dot = A dx + B du, dy = C dx + D du, returned as a
  :class:`~robolab_ros.control.lti.StateSpace`, so its eigenvalues (2.11)-(2.12) say whether
  the equilibrium is stable.
- :func:`jacobian` -- central differences with one Richardson extrapolation step (error
  O(h^4)), with an error estimate.

Example
-------
A pendulum (length 1 m, mass 1 kg, viscous damping 0.5 1/s, torque input), state (theta,
theta_dot), hanging at theta = 0 and upright at theta = pi:

>>> import math
>>> def pendulum(x, u):
...     return [x[1], -9.81 * math.sin(x[0]) - 0.5 * x[1] + u[0]]
>>> down = linearize(pendulum, [0.0, 0.0], [0.0])
>>> down.system.A.round(6).tolist(), down.system.stability()
([[0.0, 1.0], [-9.81, -0.5]], 'asymptotically stable')
>>> linearize(pendulum, [math.pi, 0.0], [0.0]).system.stability()
'unstable'
>>> eq = find_equilibrium(pendulum, [0.5, 0.0], [4.905])      # hold it at 30 degrees
>>> eq.success, round(math.degrees(eq.x[0]), 6)
(True, 30.0)
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from robolab_ros.control.lti import StateSpace
from robolab_ros.errors import DimensionError, InputError, check_finite

__all__ = ['Equilibrium', 'Linearization', 'find_equilibrium', 'jacobian', 'linearize']

#: Relative step of :func:`jacobian`: ~eps^(1/5), the optimum for a fourth-order difference.
DEFAULT_STEP = 1e-3


def _vector(name, value):
    arr = check_finite(name, value)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise DimensionError(f'{name} has shape {arr.shape}; expected a vector (n,)')
    return arr.astype(float, copy=True)


def _call(name, fun, x, u, size=None):
    """fun(x, u) as a finite float vector, or an InputError naming the function."""
    try:
        out = np.asarray(fun(x, u), dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f'{name}(x, u) failed at x = {x.tolist()}, u = {u.tolist()}: '
                         f'{exc}') from exc
    if out.ndim == 0:
        out = out.reshape(1)
    if out.ndim != 1 or (size is not None and out.size != size):
        want = '(n,)' if size is None else f'({size},)'
        raise DimensionError(f'{name}(x, u) returned shape {out.shape}; expected {want}')
    if not np.all(np.isfinite(out)):
        raise InputError(f'{name}(x, u) must be finite; got {out.tolist()} at '
                         f'x = {x.tolist()}, u = {u.tolist()}')
    return out


def jacobian(fun, z0, step=DEFAULT_STEP):
    """Jacobian dF/dz of a vector function at z0, and an estimate of its error.

    Central differences D(h) with h_j = step * max(1, |z0_j|), extrapolated once
    (Richardson): J = (4 D(h/2) - D(h)) / 3, whose truncation error is O(h^4). The estimate
    is |J - D(h/2)|, an upper bound of the error of D(h/2) that J improves on.

    Parameters
    ----------
    fun : callable
        z (k,) -> F (p,), finite.
    z0 : array (k,)
    step : float
        Relative step (> 0).

    Returns
    -------
    (J (p, k), err (p, k))
    """
    z0 = _vector('z0', z0)
    if not (math.isfinite(step) and step > 0):
        raise InputError(f'step must be a finite number > 0; got {step}')
    f0 = np.asarray(fun(z0), dtype=float).reshape(-1)
    J = np.empty((f0.size, z0.size))
    err = np.empty_like(J)
    for j in range(z0.size):
        h = step * max(1.0, abs(z0[j]))

        def central(hh):
            zp, zm = z0.copy(), z0.copy()
            zp[j] += hh
            zm[j] -= hh
            return (np.asarray(fun(zp), float).reshape(-1)
                    - np.asarray(fun(zm), float).reshape(-1)) / ((zp[j] - zm[j]))
        d1, d2 = central(h), central(0.5 * h)
        J[:, j] = (4.0 * d2 - d1) / 3.0
        err[:, j] = np.abs(J[:, j] - d2)
    return J, err


@dataclass(frozen=True)
class Linearization:
    """The LTI model (2.3)-(2.6) of a nonlinear model (2.1)-(2.2) about (x0, u0).

    Attributes
    ----------
    system : StateSpace
        dx_dot = A dx + B du, dy = C dx + D du in the deviations dx = x - x0, du = u - u0,
        dy = y - y0.
    x0, u0 : ndarray
        The operating point.
    f0 : ndarray (n,)
        f(x0, u0): zero at an equilibrium (up to the solver's residual).
    y0 : ndarray (p,)
        g(x0, u0) (x0 without g).
    error : float
        Largest estimated error of an entry of A, B, C, D (see :func:`jacobian`).
    """

    system: StateSpace
    x0: np.ndarray
    u0: np.ndarray
    f0: np.ndarray
    y0: np.ndarray
    error: float


def linearize(f, x0, u0, g=None, step=DEFAULT_STEP, require_equilibrium=True,
              equilibrium_tol=1e-8):
    """Linearise x_dot = f(x, u), y = g(x, u) (2.1)-(2.2) about (x0, u0) into (2.3)-(2.6).

    A = df/dx, B = df/du, C = dg/dx, D = dg/du at (x0, u0), by :func:`jacobian`. Without
    ``g`` the output is the state (C = I, D = 0).

    Parameters
    ----------
    f : callable
        f(x (n,), u (m,)) -> x_dot (n,).
    x0 : array (n,)
        State of the operating point.
    u0 : array (m,) or float
        Input of the operating point.
    g : callable, optional
        g(x, u) -> y (p,).
    step : float
        Relative finite-difference step.
    require_equilibrium : bool
        When True (default), (x0, u0) must be an equilibrium: |f(x0, u0)| <= equilibrium_tol
        times max(1, |A| |x0| + |B| |u0|) (infinity norms), else InputError. With False the
        point may be any; the local model is then affine, x_dot ~ f0 + A dx + B du, and f0
        is in the result.
    equilibrium_tol : float
        Relative tolerance of that check.

    Returns
    -------
    Linearization

    Raises
    ------
    InputError
        (x0, u0) is not an equilibrium (the message gives |f(x0, u0)|), or f / g fail or
        return non-finite values.
    DimensionError
        f returns a vector of another length than x0.
    """
    x0 = _vector('x0', x0)
    u0 = _vector('u0', u0)
    n, m = x0.size, u0.size
    f0 = _call('f', f, x0, u0, n)

    def fz(z):
        return _call('f', f, z[:n], z[n:], n)

    z0 = np.concatenate([x0, u0])
    J, err = jacobian(fz, z0, step)
    A, B = J[:, :n], J[:, n:]
    errors = [err]
    if g is None:
        y0 = x0.copy()
        C, D = np.eye(n), np.zeros((n, m))
    else:
        y0 = _call('g', g, x0, u0)

        def gz(z):
            return _call('g', g, z[:n], z[n:], y0.size)

        Jg, errg = jacobian(gz, z0, step)
        C, D = Jg[:, :n], Jg[:, n:]
        errors.append(errg)
    if require_equilibrium:
        scale = max(1.0, np.abs(A).sum(axis=1).max() * np.abs(x0).max()
                    + (np.abs(B).sum(axis=1).max() * np.abs(u0).max() if m else 0.0))
        worst = float(np.abs(f0).max())
        if worst > equilibrium_tol * scale:
            raise InputError(f'(x0, u0) = ({x0.tolist()}, {u0.tolist()}) is not an '
                             f'equilibrium: max |f(x0, u0)| = {worst:.3g} > '
                             f'{equilibrium_tol * scale:.3g}; find one with find_equilibrium '
                             'or pass require_equilibrium=False')
    return Linearization(system=StateSpace(A, B, C, D), x0=x0, u0=u0, f0=f0, y0=y0,
                         error=float(max(e.max() if e.size else 0.0 for e in errors)))


@dataclass(frozen=True)
class Equilibrium:
    """A solution of f(x, u) = 0 from :func:`find_equilibrium`.

    Attributes
    ----------
    x, u : ndarray
        The point (fixed components as given, free ones solved).
    success : bool
        residual <= tol.
    residual : float
        max |f(x, u)|.
    evaluations : int
        Calls of f by the solver.
    message : str
        The solver's message.
    """

    x: np.ndarray
    u: np.ndarray
    success: bool
    residual: float
    evaluations: int
    message: str


def _indices(name, value, size):
    if value is None:
        return np.arange(size)
    idx = np.asarray(value, dtype=int).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= size):
        raise InputError(f'{name} must hold indices in [0, {size - 1}]; got {idx.tolist()}')
    if np.unique(idx).size != idx.size:
        raise InputError(f'{name} must not repeat an index; got {idx.tolist()}')
    return idx


def find_equilibrium(f, x_guess, u0, free_x=None, free_u=(), max_iter=200, tol=1e-10):
    """Solve f(x, u) = 0 of (2.1) for the free components of x and u.

    By default every state is free and the input fixed: the equilibrium a constant input
    holds. Fix a state and free an input to ask which input holds that state (``free_x``
    without index i, ``free_u`` with j). Solved by scipy's ``least_squares`` (Levenberg-
    Marquardt when there are at least as many equations as unknowns, trust-region
    reflective otherwise), from the guess.

    Parameters
    ----------
    f : callable
        f(x (n,), u (m,)) -> x_dot (n,).
    x_guess : array (n,)
        Initial guess of the free states; the fixed ones keep these values.
    u0 : array (m,) or float
        The input (fixed components), initial guess of the free ones.
    free_x, free_u : sequence of int, optional
        Indices solved for; default all states and no input.
    max_iter : int
        Iteration budget (the solver may call f up to max_iter * (k + 1) times, k unknowns).
    tol : float
        Success when max |f| <= tol.

    Returns
    -------
    Equilibrium
        Never raises on non-convergence: ``success`` is False and ``residual`` says how far.
    """
    x = _vector('x_guess', x_guess)
    u = _vector('u0', u0)
    n, m = x.size, u.size
    ix, iu = _indices('free_x', free_x, n), _indices('free_u', free_u, m)
    k = ix.size + iu.size
    if k == 0:
        raise InputError('find_equilibrium needs at least one free component; got '
                         'free_x = [] and free_u = []')
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise InputError(f'max_iter must be an integer >= 1; got {max_iter!r}')
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f'tol must be a finite number > 0; got {tol}')
    _call('f', f, x, u, n)

    def split(z):
        xx, uu = x.copy(), u.copy()
        xx[ix], uu[iu] = z[:ix.size], z[ix.size:]
        return xx, uu

    def residual(z):
        xx, uu = split(z)
        return _call('f', f, xx, uu, n)

    z0 = np.concatenate([x[ix], u[iu]])
    method = 'lm' if n >= k else 'trf'
    sol = least_squares(residual, z0, method=method, xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=max_iter * (k + 1))
    xx, uu = split(sol.x)
    res = float(np.abs(residual(sol.x)).max())
    return Equilibrium(x=xx, u=uu, success=res <= tol, residual=res, evaluations=int(sol.nfev),
                       message=str(sol.message))
