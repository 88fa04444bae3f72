"""Task-space dynamics (6.6)-(6.14): Cartesian impedance, dynamic task priority, causality.

* (6.6)  tau_c = tau_dyn + J^T F, and (6.7) the Cartesian impedance F = K (x_r - x) - D xd.
* (6.13) the dynamically consistent inverse  Jbar = M^-1 J^T (J M^-1 J^T)^-1.
* (6.12) tau = J^T F + (I - J^T Jbar^T) tau_N: the null-space torque causes no endpoint
  acceleration, since J M^-1 (I - J^T Jbar^T) = 0.
* (6.14) the alternative tau = J^T F + M (I - J^+ J) (M (I - J^+ J))^+ tau_N: the torque it
  adds accelerates the joints by (I - J^+ J)(...), inside the kinematic null space.
* (6.10), (6.11): an impedance maps measured motion to force, an admittance maps measured
  force to motion; :class:`Impedance` and :class:`Admittance` are the two discrete filters of
  one mass-spring-damper law F = M xdd + D xd + K (x - x_0), each the exact inverse of the
  other (backward differences).
"""

import numpy as np
from scipy.linalg import cholesky, solve_triangular

from robolab_ros.errors import DimensionError, InputError, check_finite


def _mat(name, A, shape=None):
    arr = check_finite(name, A)
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        want = shape if shape is not None else '(m, n)'
        raise DimensionError(f'{name} has shape {arr.shape}; expected {want}')
    return arr


def _gain(name, K, m):
    """A gain given as a scalar, a diagonal (m,) or a full (m, m) matrix -> (m, m)."""
    arr = check_finite(name, K)
    if arr.ndim == 0:
        return float(arr) * np.eye(m)
    if arr.shape == (m,):
        return np.diag(arr)
    if arr.shape == (m, m):
        return arr
    raise DimensionError(f'{name} has shape {arr.shape}; expected a scalar, ({m},) or ({m}, {m})')


def cartesian_impedance_force(x_r, x, xdot, K, D):
    """F = K (x_r - x) - D xdot (6.7), N (or N m for rotational rows).

    Parameters
    ----------
    x_r, x : array_like (m,)
        Reference and measured endpoint position, m (base frame).
    xdot : array_like (m,)
        Measured endpoint velocity, m/s.
    K, D : float, (m,) or (m, m)
        Stiffness N/m and damping N s/m.
    """
    x = check_finite('x', x)
    m = x.shape[0]
    x_r = check_finite('x_r', x_r)
    xdot = check_finite('xdot', xdot)
    if x_r.shape != (m,) or xdot.shape != (m,):
        raise DimensionError(f'x_r, x, xdot have shapes {x_r.shape}, {x.shape}, {xdot.shape}; '
                             f'expected three equal (m,)')
    return _gain('K', K, m) @ (x_r - x) - _gain('D', D, m) @ xdot


def task_torque(J, F, tau_dyn=None):
    """tau_c = tau_dyn + J^T F (6.6); ``tau_dyn`` defaults to zero, N m."""
    J = _mat('J', J)
    F = check_finite('F', F)
    if F.shape != (J.shape[0],):
        raise DimensionError(f'F has shape {F.shape}; expected ({J.shape[0]},)')
    tau = J.T @ F
    return tau if tau_dyn is None else tau + check_finite('tau_dyn', tau_dyn)


def task_space_inertia(J, M):
    """Lambda = (J M^-1 J^T)^-1, the endpoint's apparent inertia (kg for position rows)."""
    J, M = _jm(J, M)
    return np.linalg.inv(J @ np.linalg.solve(M, J.T))


def _row_space_projector(A, rcond=1e-10):
    """A^+ A = V_r V_r^T from the SVD of A (rank from ``rcond``), exact to rounding."""
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    Vr = Vt[s > rcond * s[0]]
    return Vr.T @ Vr


def _weighted(J, M):
    """Cholesky M = L L^T and the inertia-weighted Jacobian Jw = J L^-T."""
    try:
        L = cholesky(M, lower=True)
    except np.linalg.LinAlgError as exc:
        raise InputError('M must be symmetric positive definite (Cholesky failed)') from exc
    Jw = solve_triangular(L, J.T, lower=True).T
    return L, Jw


def dynamically_consistent_inverse(J, M):
    """Jbar = M^-1 J^T (J M^-1 J^T)^-1, n x m (6.13); J Jbar = I.

    Evaluated as L^-T Jw^+ with M = L L^T and Jw = J L^-T (the same matrix: M^-1 J^T =
    L^-T Jw^T and J M^-1 J^T = Jw Jw^T), which stays accurate near singularities where
    J M^-1 J^T is ill-conditioned.

    Parameters
    ----------
    J : array_like (m, n)
        Endpoint Jacobian, full row rank.
    M : array_like (n, n)
        Joint-space inertia, symmetric positive definite, kg m^2.
    """
    J, M = _jm(J, M)
    L, Jw = _weighted(J, M)
    return solve_triangular(L, np.linalg.pinv(Jw, rcond=1e-12), lower=True, trans='T')


def dynamic_null_space_projector(J, M):
    """N^T = I - J^T Jbar^T, n x n (6.12): maps any torque to one that moves no endpoint.

    Evaluated as L (I - Jw^+ Jw) L^-1 (M = L L^T, Jw = J L^-T), equal to I - J^T Jbar^T, with
    the projector I - Jw^+ Jw from the SVD so that J M^-1 N^T = Jw (I - Jw^+ Jw) L^-1 vanishes
    to rounding even close to a singularity.
    """
    J, M = _jm(J, M)
    L, Jw = _weighted(J, M)
    P = np.eye(M.shape[0]) - _row_space_projector(Jw)
    return L @ solve_triangular(L, P.T, lower=True, trans='T').T


def dynamic_task_priority_torque(J, M, F, tau_n):
    """tau = J^T F + (I - J^T Jbar^T) tau_N (6.12), N m."""
    J, M = _jm(J, M)
    tau_n = _vec('tau_n', tau_n, M.shape[0])
    return task_torque(J, F) + dynamic_null_space_projector(J, M) @ tau_n


def alternative_null_space_torque(J, M, tau_n, rcond=1e-10):
    """The null-space term of (6.14): M (I - J^+ J) (M (I - J^+ J))^+ tau_N, N m.

    J^+ J is the row-space projector of J from its SVD and (M (I - J^+ J))^+ the SVD
    pseudo-inverse (the matrix has rank n - m), dropping singular values below ``rcond``
    times the largest.
    """
    J, M = _jm(J, M)
    tau_n = _vec('tau_n', tau_n, M.shape[0])
    P = np.eye(M.shape[0]) - _row_space_projector(J, rcond)
    MP = M @ P
    return MP @ (np.linalg.pinv(MP, rcond=rcond) @ tau_n)


def alternative_task_priority_torque(J, M, F, tau_n):
    """tau = J^T F + M (I - J^+ J)(M (I - J^+ J))^+ tau_N (6.14), N m."""
    return task_torque(J, F) + alternative_null_space_torque(J, M, tau_n)


def _jm(J, M):
    J = _mat('J', J)
    M = _mat('M', M, (J.shape[1], J.shape[1]))
    return J, M


def _vec(name, v, n):
    arr = check_finite(name, v)
    if arr.shape != (n,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({n},)')
    return arr


class _MassSpringDamper:
    """Shared parameters of :class:`Impedance` and :class:`Admittance`."""

    def __init__(self, stiffness, damping, mass=0.0, x_rest=None, dim=None):
        x_rest = None if x_rest is None else check_finite('x_rest', x_rest).reshape(-1)
        m = dim if dim is not None else (1 if x_rest is None else len(x_rest))
        self.dim = int(m)
        self.K = _gain('stiffness', stiffness, m)
        self.D = _gain('damping', damping, m)
        self.M = _gain('mass', mass, m)
        self.x_rest = np.zeros(m) if x_rest is None else x_rest.copy()
        if self.x_rest.shape != (m,):
            raise DimensionError(f'x_rest has shape {self.x_rest.shape}; expected ({m},)')
        for name, A in (('stiffness', self.K), ('damping', self.D), ('mass', self.M)):
            if np.linalg.eigvalsh(0.5 * (A + A.T)).min() < 0:
                raise InputError(f'{name} must be positive semi-definite; got {A.tolist()}')

    @staticmethod
    def _dt(dt):
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f'dt must be finite and > 0 s; got {dt!r}')
        return dt

    def reset(self, x0=None, xdot0=None):
        """Start from position ``x0`` (default x_rest) and velocity ``xdot0`` (default 0)."""
        self.x = self.x_rest.copy() if x0 is None else self._v('x0', x0)
        self.xdot = np.zeros(self.dim) if xdot0 is None else self._v('xdot0', xdot0)

    def _v(self, name, v):
        arr = check_finite(name, v).reshape(-1)
        if arr.shape != (self.dim,):
            raise DimensionError(f'{name} has shape {arr.shape}; expected ({self.dim},)')
        return arr.copy()


class Impedance(_MassSpringDamper):
    """Impedance (6.10): measured motion in, force out. F = M xdd + D xd + K (x - x_0).

    Velocity and acceleration come from backward differences of the measured x. With
    ``stiffness = mass = 0`` it is the notes' F = D xdot.

    Parameters
    ----------
    stiffness : float, (m,) or (m, m)
        K, N/m.
    damping : float, (m,) or (m, m)
        D, N s/m.
    mass : float, (m,) or (m, m)
        Apparent mass, kg (default 0).
    x_rest : array_like (m,)
        Rest position x_0, m (default zeros, ``dim`` from here).
    """

    def __init__(self, stiffness, damping, mass=0.0, x_rest=None, dim=None):
        super().__init__(stiffness, damping, mass, x_rest, dim)
        self.reset()

    def update(self, x, dt):
        """Force (m,), N, for the new measured position ``x`` (m) after ``dt`` s."""
        dt = self._dt(dt)
        x = self._v('x', x)
        xdot = (x - self.x) / dt
        xddot = (xdot - self.xdot) / dt
        self.x, self.xdot = x, xdot
        return self.M @ xddot + self.D @ xdot + self.K @ (x - self.x_rest)


class Admittance(_MassSpringDamper):
    """Admittance (6.11): measured force in, motion out, from M xdd + D xd + K (x - x_0) = F.

    Integrated by backward Euler (unconditionally stable, the exact inverse of
    :class:`Impedance`'s differences). With ``stiffness = mass = 0``: xdot = F / D (6.11).
    At least one of mass, damping, stiffness must be positive definite.
    """

    def __init__(self, stiffness, damping, mass=0.0, x_rest=None, dim=None):
        super().__init__(stiffness, damping, mass, x_rest, dim)
        self.reset()

    def update(self, F, dt):
        """Position (m,), m, after ``dt`` s under the measured force ``F`` (N)."""
        dt = self._dt(dt)
        F = self._v('F', F)
        A = self.M / dt ** 2 + self.D / dt + self.K
        b = (F + self.M @ (self.x + dt * self.xdot) / dt ** 2 + self.D @ self.x / dt
             + self.K @ self.x_rest)
        try:
            x = np.linalg.solve(A, b)
        except np.linalg.LinAlgError as exc:
            raise InputError('admittance M/dt^2 + D/dt + K is singular: give it mass, '
                             'damping or stiffness') from exc
        self.xdot = (x - self.x) / dt
        self.x = x
        return x.copy()
