"""Jacobian inverses (4.6)-(4.15): pseudo-inverse, damped least squares, conditioning.

The notes' damped least squares (4.13), (4.14) add ``lambda I`` to J J^T (or J^T J), so
``lambda`` has the units of a squared singular value (m^2 for a position Jacobian). A fixed
lambda distorts the solution everywhere; :func:`adaptive_damping` makes it rise only near a
singularity, from the smallest singular value sigma_min (Nakamura & Hanafusa 1986,
Maciejewski & Klein 1988): lambda = lambda_max (1 - (sigma_min / epsilon)^2) for
sigma_min < epsilon, else 0.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack as _lapack

from robolab_ros.errors import DimensionError, InputError, check_finite


class SingularJacobianError(InputError):
    """The exact (pseudo-)inverse of a rank-deficient Jacobian was requested."""


def _matrix(name, J):
    arr = check_finite(name, J)
    if arr.ndim != 2 or 0 in arr.shape:
        raise InputError(f'{name} must be a non-empty 2-D matrix; got shape {arr.shape}')
    return arr


def _solve_spd(A, B, what, rcond=1e-12):
    """Solve A X = B for symmetric positive semi-definite A; raise if (nearly) singular."""
    w = np.linalg.eigvalsh(A)
    if w[0] <= rcond * max(w[-1], 1e-300):
        raise SingularJacobianError(f'{what} is singular (eigenvalues {w.min():.3e} .. '
                                    f'{w.max():.3e}); the Jacobian has lost rank: use '
                                    f'dls_inverse')
    return np.linalg.solve(A, B)


def pinv_wide(J):
    """Right pseudo-inverse J^+ = J^T (J J^T)^-1 for m <= n (4.10); J J^+ = I.

    Parameters
    ----------
    J : array_like (m, n)
        Full row rank Jacobian, m task rows, n joints.
    """
    J = _matrix('J', J)
    m, n = J.shape
    if m > n:
        raise InputError(f'pinv_wide needs m <= n (rows <= columns); J has shape {J.shape}: '
                         f'use pinv_tall (4.11)')
    return J.T @ _solve_spd(J @ J.T, np.eye(m), 'J J^T')


def pinv_tall(J):
    """Left pseudo-inverse J^+ = (J^T J)^-1 J^T for m >= n (4.11); J^+ J = I."""
    J = _matrix('J', J)
    m, n = J.shape
    if m < n:
        raise InputError(f'pinv_tall needs m >= n (rows >= columns); J has shape {J.shape}: '
                         f'use pinv_wide (4.10)')
    return _solve_spd(J.T @ J, J.T, 'J^T J')


def pseudo_inverse(J):
    """J^+ by (4.10) for a wide or square J, by (4.11) for a tall one (TNT); for a square,
    invertible J it is J^-1 of (4.7)."""
    J = _matrix('J', J)
    return pinv_wide(J) if J.shape[0] <= J.shape[1] else pinv_tall(J)


def dls_inverse(J, damping):
    """Damped least-squares inverse (4.13) for m <= n, (4.14) for m > n.

    Parameters
    ----------
    J : array_like (m, n)
        Jacobian.
    damping : float
        lambda >= 0 of (4.13), units of J^2. ``damping = 0`` is the plain pseudo-inverse.
    """
    J = _matrix('J', J)
    lam = float(damping)
    if not (np.isfinite(lam) and lam >= 0):
        raise InputError(f'damping must be finite and >= 0; got {damping!r}')
    m, n = J.shape
    if m <= n:
        return J.T @ _solve_spd(J @ J.T + lam * np.eye(m), np.eye(m), 'J J^T + lambda I')
    return _solve_spd(J.T @ J + lam * np.eye(n), J.T, 'J^T J + lambda I')


def singular_values(J):
    """Singular values of J, descending (min(m, n) of them)."""
    return np.linalg.svd(_matrix('J', J), compute_uv=False)


def thin_svd(J, compute_uv=True):
    """``np.linalg.svd(J, full_matrices=False)`` for a float64 2-D J, at half its cost.

    LAPACK's divide-and-conquer ``dgesdd`` (the routine numpy calls) through scipy's direct
    wrapper, without numpy's per-call checks and conversions: the per-tick SVD of a control
    loop (about 10 us against 21 us for a 6 x 7 Jacobian). J is not checked; if LAPACK
    reports a failure, numpy's SVD answers instead (and raises ``LinAlgError`` if it fails
    too).

    Returns
    -------
    (U, s, Vt) with U (m, k), s (k,) descending, Vt (k, n), k = min(m, n); or s alone with
    ``compute_uv=False``.
    """
    if compute_uv:
        u, s, vt, info = _lapack.dgesdd(J, compute_uv=1, full_matrices=0)
        if info != 0:
            return np.linalg.svd(J, full_matrices=False)
        return u, s, vt
    s, info = _lapack.dgesdd(J, compute_uv=0)[1::2]
    if info != 0:
        return np.linalg.svd(J, compute_uv=False)
    return s


def manipulability(J):
    """Yoshikawa's manipulability w = sqrt(det(J J^T)) = prod(sigma_i), for m <= n.

    For a tall J (m > n) the product of its n singular values, sqrt(det(J^T J)).

    Examples
    --------
    The planar arm (4.5) with l1 = 0.5, l2 = 0.4 m has w = l1 l2 |sin q2|:

    >>> from robolab_ros.manipulator.planar import planar_jacobian
    >>> round(manipulability(planar_jacobian([0.3, np.pi / 2])), 12)
    0.2
    """
    return float(np.prod(singular_values(J)))


def condition_number(J):
    """sigma_max / sigma_min of J (inf at a singularity)."""
    s = singular_values(J)
    return float(s[0] / s[-1]) if s[-1] > 0 else float('inf')


@dataclass(frozen=True)
class DLSParams:
    """Adaptive damping near singularities.

    Parameters
    ----------
    epsilon : float
        Singular-region width: damping starts when sigma_min < epsilon (units of J).
    lambda_max : float
        Damping at sigma_min = 0 (units of J^2), the lambda of (4.13) at the singularity.
    """

    epsilon: float = 0.05
    lambda_max: float = 0.01

    def __post_init__(self):
        if not (np.isfinite(self.epsilon) and self.epsilon > 0):
            raise InputError(f'epsilon must be finite and > 0; got {self.epsilon!r}')
        if not (np.isfinite(self.lambda_max) and self.lambda_max >= 0):
            raise InputError(f'lambda_max must be finite and >= 0; got {self.lambda_max!r}')


def full_svd(J):
    """``np.linalg.svd(J)`` (full U and Vt) of a float64 2-D J, as :func:`thin_svd` (LAPACK
    ``dgesdd`` directly, at the same cost as the thin one for a 6 x 7 Jacobian).

    The rows of Vt beyond min(m, n), and those of singular values that vanish, span the null
    space of J. The first min(m, n) rows are the thin SVD's.

    Returns
    -------
    (U, s, Vt) with U (m, m), s (k,) descending, Vt (n, n), k = min(m, n).
    """
    u, s, vt, info = _lapack.dgesdd(J, compute_uv=1, full_matrices=1)
    if info != 0:
        return np.linalg.svd(J)
    return u, s, vt


def adaptive_damping(sigma_min, params=DLSParams()):
    """lambda = lambda_max (1 - (sigma_min / epsilon)^2) inside the singular region, else 0.

    Zero away from singularities (the DLS inverse is then the exact pseudo-inverse) and
    rising smoothly to lambda_max at a singularity.

    Examples
    --------
    >>> p = DLSParams(epsilon=0.05, lambda_max=0.01)
    >>> adaptive_damping(0.2, p), adaptive_damping(0.0, p)
    (0.0, 0.01)
    >>> round(adaptive_damping(0.025, p), 12)  # halfway in: 0.01 (1 - 0.5^2)
    0.0075
    """
    s = float(sigma_min)
    if s >= params.epsilon:
        return 0.0
    return params.lambda_max * (1.0 - (s / params.epsilon) ** 2)


def dls_solve(J, xdot, params=DLSParams()):
    """qdot = J^+_DLS xdot (4.15) with :func:`adaptive_damping`; returns (qdot, lambda).

    Parameters
    ----------
    J : array_like (m, n)
        Jacobian.
    xdot : array_like (m,)
        Task velocity (or K_p (x_r - x) as in (4.15)).
    params : DLSParams
        Damping schedule; lambda_max > 0 keeps the solve defined at a singularity.
    """
    J = _matrix('J', J)
    xdot = check_finite('xdot', xdot)
    m, n = J.shape
    if xdot.shape != (m,):
        raise DimensionError(f'xdot has shape {xdot.shape}; expected ({m},) (one per row of J)')
    sigma = np.linalg.svd(J, compute_uv=False)
    lam = adaptive_damping(sigma[-1], params)
    if sigma[-1] <= 1e-12 * sigma[0] and lam == 0.0:
        raise SingularJacobianError(f'J is singular (sigma_min {sigma[-1]:.3e}) and '
                                    f'lambda_max is 0: no damped solution')
    if m <= n:
        A = J @ J.T
        A[np.diag_indices(m)] += lam
        return J.T @ np.linalg.solve(A, xdot), lam
    A = J.T @ J
    A[np.diag_indices(n)] += lam
    return np.linalg.solve(A, J.T @ xdot), lam
