"""Linear-quadratic regulator (2.4.3): continuous (2.30)-(2.32) and discrete.

For x_dot = A x + B u (2.30) and J = int_0^inf (x' Q x + u' R u) dt (2.31) the optimal state
feedback is u = -K x with K = R^{-1} B' P, P the stabilising solution of the continuous
algebraic Riccati equation P A + A' P - P B R^{-1} B' P + Q = 0 (2.32) (scipy's
``solve_continuous_are``). The discrete counterpart, for x[k+1] = Ad x[k] + Bd u[k] and
J = sum x' Q x + u' R u, is K = (R + Bd' P Bd)^{-1} Bd' P Ad with the discrete Riccati
equation (``solve_discrete_are``).

Before solving, the conditions under which the stabilising solution exists are checked and
reported by name: Q symmetric positive semidefinite, R symmetric positive definite, (A, B)
stabilisable and (Q^{1/2}, A) detectable, both by the PBH (Popov-Belevitch-Hautus) rank test
on the eigenvalues that are not stable.

Example
-------
>>> res = lqr([[0, 1], [0, 0]], [[0], [1]], [[1, 0], [0, 0]], [[1]])   # double integrator
>>> [round(float(k), 6) for k in res.K[0]]                               # [1, sqrt(2)]
[1.0, 1.414214]
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgError, solve_continuous_are, solve_discrete_are

from robolab_ros.errors import DimensionError, InputError, NotConvergedError, check_finite


class NotStabilizableError(InputError):
    """(A, B) has an unstable (or marginal) mode the input cannot move."""


class NotDetectableError(InputError):
    """(Q^{1/2}, A) has an unstable (or marginal) mode the cost does not see."""


@dataclass(frozen=True)
class LQRResult:
    """Result of :func:`lqr` / :func:`dlqr`.

    Attributes
    ----------
    K : ndarray (m, n)
        State-feedback gain, u = -K x.
    P : ndarray (n, n)
        Stabilising, symmetric positive semidefinite solution of the Riccati equation (2.32).
    closed_loop_eigenvalues : ndarray (n,) complex
        Eigenvalues of A - B K.
    residual : float
        Max-abs residual of the Riccati equation at P, relative to its largest term (and 1).
    success : bool
        The closed loop is asymptotically stable and the residual is small.
    """

    K: np.ndarray
    P: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    residual: float = 0.0
    success: bool = True


def _square(name, value, n=None):
    arr = check_finite(name, value)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise DimensionError(f'{name} has shape {arr.shape}; expected a square matrix')
    if n is not None and arr.shape[0] != n:
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({n}, {n})')
    return arr


def _symmetric(name, M, tol):
    scale = max(1.0, float(np.max(np.abs(M))))
    asym = float(np.max(np.abs(M - M.T)))
    if asym > tol * scale:
        raise InputError(f'{name} must be symmetric; max |{name} - {name}^T| = {asym:.3g}')
    return 0.5 * (M + M.T)


def check_psd(name, M, n, tol=1e-9):
    """``M`` as an (n, n) symmetric positive semidefinite matrix, or InputError naming it."""
    M = _symmetric(name, _square(name, M, n), tol)
    ev = np.linalg.eigvalsh(M)
    if ev.min() < -tol * max(1.0, float(np.abs(ev).max())):
        raise InputError(f'{name} must be positive semidefinite; smallest eigenvalue '
                         f'{ev.min():.3g}')
    return M


def check_pd(name, M, m, tol=1e-9):
    """``M`` as an (m, m) symmetric positive definite matrix, or InputError naming it."""
    M = _symmetric(name, _square(name, M, m), tol)
    ev = np.linalg.eigvalsh(M)
    if ev.min() <= tol * max(1.0, float(np.abs(ev).max())):
        raise InputError(f'{name} must be positive definite; smallest eigenvalue {ev.min():.3g}')
    return M


def check_weights(Q, R, n, m, tol=1e-9):
    """Validate LQR weights (2.31): Q (n, n) symmetric PSD, R (m, m) symmetric PD.

    Symmetry is judged to ``tol`` relative to the largest entry; the returned matrices are
    symmetrised. Raises InputError / DimensionError naming the matrix and the defect.
    """
    return check_psd('Q', Q, n, tol), check_pd('R', R, m, tol)


def _unstable_modes(A, discrete, tol):
    lam = np.linalg.eigvals(A)
    if discrete:
        return lam[np.abs(lam) >= 1.0 - tol]
    return lam[lam.real >= -tol * max(1.0, float(np.linalg.norm(A, 2)))]


def _pbh_rank_deficient(M_of_lam, lams, n, tol):
    """Eigenvalues lam for which the PBH matrix M(lam) has rank < n."""
    bad = []
    for lam in lams:
        M = M_of_lam(lam)
        sv = np.linalg.svd(M, compute_uv=False)
        scale = max(1.0, float(sv[0]))
        if sv.size < n or sv[n - 1] <= tol * scale:
            bad.append(lam)
    return bad


def check_stabilizable(A, B, discrete=False, tol=1e-9):
    """PBH test: rank [A - lam I, B] = n for every eigenvalue lam that is not stable.

    Continuous: Re(lam) >= 0 (within tol ||A||); discrete: |lam| >= 1 - tol.
    Raises :class:`NotStabilizableError` listing the unreachable eigenvalues.
    """
    n = A.shape[0]
    lams = _unstable_modes(A, discrete, tol)
    bad = _pbh_rank_deficient(lambda lam: np.hstack([A - lam * np.eye(n), B]), lams, n, tol)
    if bad:
        raise NotStabilizableError(
            f'(A, B) is not stabilisable: the eigenvalue(s) {np.round(bad, 6).tolist()} of A '
            f'are {"outside the unit circle" if discrete else "not in the open left half-plane"}'
            ' and rank [A - lam I, B] < n (PBH), so no feedback can move them')


def check_detectable(A, Q, discrete=False, tol=1e-9):
    """PBH test on (Q^{1/2}, A): rank [A - lam I; Q^{1/2}] = n for every non-stable lam.

    Raises :class:`NotDetectableError`: the cost (2.31) does not see such a mode, so the
    Riccati equation has no stabilising solution (or LQR leaves the mode unstable).
    """
    n = A.shape[0]
    w, V = np.linalg.eigh(Q)
    Qh = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
    lams = _unstable_modes(A, discrete, tol)
    bad = _pbh_rank_deficient(lambda lam: np.vstack([A - lam * np.eye(n), Qh]), lams, n, tol)
    if bad:
        raise NotDetectableError(
            f'(Q^(1/2), A) is not detectable: the eigenvalue(s) {np.round(bad, 6).tolist()} of '
            f'A are {"outside the unit circle" if discrete else "not in the open left half-plane"}'
            ' and invisible to the state cost Q (PBH); weight that mode in Q')


def _system(A, B):
    A = _square('A', A)
    n = A.shape[0]
    B = check_finite('B', B)
    if B.ndim == 1:
        B = B.reshape(n, 1) if B.size == n else B.reshape(1, -1)
    if B.ndim != 2 or B.shape[0] != n:
        raise DimensionError(f'B has shape {B.shape}; expected ({n}, m) (rows of A)')
    return A, B


def _relative(res, terms):
    scale = max([1.0] + [float(np.max(np.abs(t))) for t in terms])
    return float(np.max(np.abs(res))) / scale


def lqr(A, B, Q, R, tol=1e-9):
    """Continuous-time LQR (2.30)-(2.32): K = R^{-1} B' P, u = -K x.

    Parameters
    ----------
    A : array (n, n)
        State matrix, 1/s.
    B : array (n, m)
        Input matrix.
    Q : array (n, n)
        State weight, symmetric positive semidefinite (2.31).
    R : array (m, m)
        Input weight, symmetric positive definite (2.31).
    tol : float
        Relative tolerance of the symmetry, definiteness and PBH rank checks.

    Returns
    -------
    LQRResult

    Raises
    ------
    InputError, DimensionError
        Bad weights or shapes; :class:`NotStabilizableError`, :class:`NotDetectableError`.
    NotConvergedError
        scipy's Riccati solver failed (carries no residual).
    """
    A, B = _system(A, B)
    n, m = B.shape
    Q, R = check_weights(Q, R, n, m, tol)
    check_stabilizable(A, B, False, tol)
    check_detectable(A, Q, False, tol)
    try:
        P = solve_continuous_are(A, B, Q, R)
    except (LinAlgError, ValueError) as exc:
        raise NotConvergedError(f'continuous Riccati equation (2.32) not solved: {exc}') from exc
    P = 0.5 * (P + P.T)
    K = np.linalg.solve(R, B.T @ P)
    terms = (P @ A, P @ B @ K, Q)
    res = terms[0] + terms[0].T - terms[1] + terms[2]
    residual = _relative(res, terms)
    eig = np.linalg.eigvals(A - B @ K)
    return LQRResult(K=K, P=P, closed_loop_eigenvalues=eig, residual=residual,
                     success=bool(np.all(eig.real < 0) and residual < 1e-6))


def dlqr(Ad, Bd, Q, R, tol=1e-9):
    """Discrete-time LQR: K = (R + Bd' P Bd)^{-1} Bd' P Ad, u[k] = -K x[k].

    P solves P = Ad' P Ad - Ad' P Bd (R + Bd' P Bd)^{-1} Bd' P Ad + Q, the discrete analogue
    of (2.32), for x[k+1] = Ad x[k] + Bd u[k] (e.g. from
    :meth:`robolab_ros.control.lti.StateSpace.discretize`) and J = sum x'Qx + u'Ru.
    Same checks and result as :func:`lqr`; stability is |eigenvalue| < 1.
    """
    Ad, Bd = _system(Ad, Bd)
    n, m = Bd.shape
    Q, R = check_weights(Q, R, n, m, tol)
    check_stabilizable(Ad, Bd, True, tol)
    check_detectable(Ad, Q, True, tol)
    try:
        P = solve_discrete_are(Ad, Bd, Q, R)
    except (LinAlgError, ValueError) as exc:
        raise NotConvergedError(f'discrete Riccati equation not solved: {exc}') from exc
    P = 0.5 * (P + P.T)
    S = R + Bd.T @ P @ Bd
    K = np.linalg.solve(S, Bd.T @ P @ Ad)
    terms = (Ad.T @ P @ Ad, P, Ad.T @ P @ Bd @ K, Q)
    res = terms[0] - terms[1] - terms[2] + terms[3]
    residual = _relative(res, terms)
    eig = np.linalg.eigvals(Ad - Bd @ K)
    return LQRResult(K=K, P=P, closed_loop_eigenvalues=eig, residual=residual,
                     success=bool(np.all(np.abs(eig) < 1) and residual < 1e-6))
