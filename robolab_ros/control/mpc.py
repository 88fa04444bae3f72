"""Linear model predictive control (2.4.4) as a sparse QP solved by OSQP.

The notes' recipe: (1) the reference to track, (2) measure the state, (3) predict the
evolution over the next Np steps with the prediction model, (4) optimise under the state and
actuator constraints; apply the first input and repeat at the next sample. Here, with the
discrete prediction model x[k+1] = Ad x[k] + Bd u[k] (e.g. from
:meth:`robolab_ros.control.lti.StateSpace.discretize`):

    min   sum_{k=0}^{N-1} (x_k - r_k)' Q (x_k - r_k) + (u_k - u_ref)' R (u_k - u_ref)
                          + (u_k - u_{k-1})' R_delta (u_k - u_{k-1})
        + (x_N - r_N)' Qf (x_N - r_N)
    s.t.  x_0 = x(t),  x_{k+1} = Ad x_k + Bd u_k,
          x_min <= x_k <= x_max (k = 1..N),  u_min <= u_k <= u_max (k = 0..N-1)

with u_{-1} = the previously applied input. The decision vector z = (x_0..x_N, u_0..u_{N-1})
keeps the dynamics as sparse equality constraints (OSQP's MPC formulation); only the vectors
q, l, u change between solves, so the KKT factorisation is done once and each solve is
warm-started from the previous solution shifted by one step.

Infeasibility (e.g. a state bound that cannot be kept from the measured state) never raises:
the result says ``feasible=False`` and carries a safe fallback input, the previous input
clipped to the bounds (zeros clipped, when there is none).

Example
-------
>>> mpc = LinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], 5, u_min=[-1.0], u_max=[1.0])
>>> res = mpc.solve([10.0])                  # x+ = x + u: full thrust towards 0
>>> res.feasible, res.u.tolist()
(True, [-1.0])
>>> mpc.solve([10.0]).u.tolist() == [-1.0]
True
"""

import math
import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from robolab_ros.control.lqr import check_psd, check_weights, dlqr
from robolab_ros.errors import DimensionError, InputError, check_finite

_OSQP_INF = 1e30
_OK = (int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE))

#: Default OSQP settings; override per controller with ``osqp_settings``. ADMM to 1e-4, then
#: OSQP's polishing step solves the equality system of the active set, so an active bound
#: holds to ~1e-12 (without polishing, state bounds slip by about eps_abs). If polishing
#: fails the 1e-4 ADMM solution is used.
OSQP_DEFAULTS = dict(verbose=False, eps_abs=1e-4, eps_rel=1e-4, max_iter=4000, polishing=True,
                     warm_starting=True, check_termination=10)


@dataclass(frozen=True)
class MPCResult:
    """One MPC solve.

    Attributes
    ----------
    u : ndarray (m,)
        The input to apply now: the first optimal input (clipped to [u_min, u_max] against
        solver tolerance), or the fallback when infeasible.
    u_seq : ndarray (N, m) or None
        Optimal input sequence; None when no feasible solution was found.
    x_pred : ndarray (N + 1, n) or None
        Predicted states x_0 .. x_N; None when infeasible.
    status : str
        OSQP's status text ('solved', 'primal infeasible', ...).
    feasible : bool
        True when OSQP solved the QP (possibly 'solved inaccurate').
    solve_time_s : float
        Wall time of the update and solve, s.
    iterations : int
        ADMM iterations.
    cost : float
        QP objective 0.5 z'Pz + q'z (offset by a constant from the cost above); nan if none.
    """

    u: np.ndarray
    u_seq: np.ndarray
    x_pred: np.ndarray
    status: str
    feasible: bool
    solve_time_s: float
    iterations: int = 0
    cost: float = math.nan


def _bounds(name, value, size, default):
    if value is None:
        return np.full(size, default)
    arr = np.asarray(value, dtype=float)
    if np.any(np.isnan(arr)):
        raise InputError(f'{name} must not be NaN; got {arr.tolist()}')
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({size},)')
    return arr.copy()


class LinearMPC:
    """Linear MPC with horizon N over x[k+1] = Ad x[k] + Bd u[k] (2.4.4), solved by OSQP.

    Parameters
    ----------
    Ad : array (n, n)
        Discrete state matrix of the prediction model (sample time dt).
    Bd : array (n, m)
        Discrete input matrix.
    Q : array (n, n)
        State-error weight, symmetric PSD.
    R : array (m, m)
        Input weight, symmetric PD.
    N : int
        Prediction horizon Np in samples (>= 1); T_p = N dt.
    Qf : array (n, n), optional
        Terminal weight. Default: the discrete LQR Riccati solution P of (Ad, Bd, Q, R), so
        that with no active constraint the MPC input equals the infinite-horizon LQR's -K x
        (2.30)-(2.32); Q when that Riccati equation has no stabilising solution.
    R_delta : array (m, m), optional
        Input-rate weight on u_k - u_{k-1}, symmetric PSD; default none.
    x_min, x_max : array (n,), optional
        State bounds on x_1 .. x_N (the measured x_0 is not constrained); +-inf for none.
    u_min, u_max : array (m,), optional
        Input bounds on u_0 .. u_{N-1}; +-inf for none.
    osqp_settings : dict, optional
        Overrides of :data:`OSQP_DEFAULTS`.

    Notes
    -----
    Bounds hold to the solver's accuracy: ~1e-12 when OSQP's polishing succeeds, about
    eps_abs (1e-4) when it fails, which happens for degenerate active sets (e.g. a speed
    bound reached exactly after an integer number of full-thrust steps, where the active
    constraints are linearly dependent). The applied input is always clipped to the input
    bounds exactly.
    """

    def __init__(self, Ad, Bd, Q, R, N, *, Qf=None, R_delta=None, x_min=None, x_max=None,
                 u_min=None, u_max=None, osqp_settings=None):
        Ad = check_finite('Ad', Ad)
        if Ad.ndim != 2 or Ad.shape[0] != Ad.shape[1]:
            raise DimensionError(f'Ad has shape {Ad.shape}; expected a square matrix (n, n)')
        n = Ad.shape[0]
        Bd = check_finite('Bd', Bd)
        if Bd.ndim == 1 and Bd.size == n:
            Bd = Bd.reshape(n, 1)
        if Bd.ndim != 2 or Bd.shape[0] != n:
            raise DimensionError(f'Bd has shape {Bd.shape}; expected ({n}, m) (rows of Ad)')
        m = Bd.shape[1]
        if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 1:
            raise InputError(f'N (horizon, samples) must be an integer >= 1; got {N!r}')
        N = int(N)
        Q, R = check_weights(Q, R, n, m)
        if Qf is None:
            try:
                Qf = dlqr(Ad, Bd, Q, R).P
            except Exception:  # no stabilising Riccati solution: plain terminal weight
                Qf = Q
        else:
            Qf = check_psd('Qf', Qf, n)
        if R_delta is None:
            Rd = np.zeros((m, m))
        else:
            Rd = check_psd('R_delta', R_delta, m)
        self.x_min = _bounds('x_min', x_min, n, -np.inf)
        self.x_max = _bounds('x_max', x_max, n, np.inf)
        self.u_min = _bounds('u_min', u_min, m, -np.inf)
        self.u_max = _bounds('u_max', u_max, m, np.inf)
        for lo, hi, name in ((self.x_min, self.x_max, 'x'), (self.u_min, self.u_max, 'u')):
            if np.any(lo > hi):
                raise InputError(f'{name}_min must be <= {name}_max; got {lo.tolist()} and '
                                 f'{hi.tolist()}')
        self.Ad, self.Bd, self.Q, self.R, self.Qf, self.R_delta = Ad, Bd, Q, R, Qf, Rd
        self.N, self.n, self.m = N, n, m
        self._nx = (N + 1) * n
        self._nz = self._nx + N * m
        self._settings = dict(OSQP_DEFAULTS)
        self._settings.update(osqp_settings or {})
        self._build()
        self.reset()

    # -- QP structure -------------------------------------------------------------------------

    def _build(self):
        N, n, m = self.N, self.n, self.m
        I_N = sp.identity(N, format='csc')
        # cost: 0.5 z' P z + q' z
        Du = sp.identity(N * m, format='csc') - sp.kron(sp.eye(N, k=-1), sp.identity(m))
        Pu = sp.kron(I_N, self.R) + Du.T @ sp.kron(I_N, self.R_delta) @ Du
        Px = sp.block_diag([sp.kron(I_N, self.Q), self.Qf])
        self._P = sp.triu(sp.block_diag([Px, Pu]), format='csc')
        # dynamics as equalities: -x_0 = -x(t); Ad x_k - x_{k+1} + Bd u_k = 0
        Ax = sp.kron(sp.identity(N + 1), -sp.identity(n)) + sp.kron(sp.eye(N + 1, k=-1), self.Ad)
        Bu = sp.kron(sp.vstack([sp.csc_matrix((1, N)), I_N]), self.Bd)
        blocks = [sp.hstack([Ax, Bu])]
        lo = [np.zeros(self._nx)]
        hi = [np.zeros(self._nx)]
        self._has_x_bounds = bool(np.isfinite(np.r_[self.x_min, self.x_max]).any())
        self._has_u_bounds = bool(np.isfinite(np.r_[self.u_min, self.u_max]).any())
        if self._has_x_bounds:        # x_1 .. x_N
            sel = sp.hstack([sp.csc_matrix((N * n, n)), sp.identity(N * n),
                             sp.csc_matrix((N * n, N * m))])
            blocks.append(sel)
            lo.append(np.tile(self.x_min, N))
            hi.append(np.tile(self.x_max, N))
        if self._has_u_bounds:
            sel = sp.hstack([sp.csc_matrix((N * m, self._nx)), sp.identity(N * m)])
            blocks.append(sel)
            lo.append(np.tile(self.u_min, N))
            hi.append(np.tile(self.u_max, N))
        self._A = sp.vstack(blocks, format='csc')
        self._l = np.clip(np.concatenate(lo), -_OSQP_INF, _OSQP_INF)
        self._u = np.clip(np.concatenate(hi), -_OSQP_INF, _OSQP_INF)
        self._solver = osqp.OSQP()
        self._solver.setup(self._P, np.zeros(self._nz), self._A, self._l, self._u,
                           **self._settings)

    def reset(self):
        """Forget the previous input and the warm start."""
        self.u_last = None
        self._z_last = None
        self._y_last = None
        self._z_warm = np.zeros(self._nz)
        self._solver.warm_start(x=np.zeros(self._nz), y=np.zeros(self._A.shape[0]))

    # -- solve --------------------------------------------------------------------------------

    def _reference(self, x_ref):
        N, n = self.N, self.n
        if x_ref is None:
            return np.zeros((N + 1, n))
        r = check_finite('x_ref', x_ref)
        if r.shape == (n,):
            return np.broadcast_to(r, (N + 1, n))
        if r.shape != (N + 1, n):
            raise DimensionError(f'x_ref has shape {r.shape}; expected ({n},) or '
                                 f'({N + 1}, {n}) (N + 1, n)')
        return r

    def fallback(self, u_prev=None):
        """The safe input when no solution exists: u_prev (else the last input, else zeros)
        clipped to [u_min, u_max]."""
        base = u_prev if u_prev is not None else self.u_last
        base = np.zeros(self.m) if base is None else np.asarray(base, dtype=float)
        return np.clip(base, self.u_min, self.u_max)

    def solve(self, x0, x_ref=None, u_prev=None, u_ref=None):
        """Solve the QP at the measured state x0 and return the first input (2.4.4).

        Parameters
        ----------
        x0 : array (n,)
            Measured state x(t).
        x_ref : array (n,) or (N + 1, n), optional
            State reference, constant or per step k = 0..N; default the origin.
        u_prev : array (m,), optional
            The input applied over the last sample (for R_delta and the fallback); default
            the input this controller returned last, zeros after :meth:`reset`.
        u_ref : array (m,), optional
            Input reference of the R term (e.g. the steady-state input of x_ref); default 0.

        Returns
        -------
        MPCResult
        """
        t0 = time.perf_counter()
        N, n, m = self.N, self.n, self.m
        x0 = check_finite('x0', x0).reshape(-1)
        if x0.shape != (n,):
            raise DimensionError(f'x0 has {x0.size} values; expected {n} (n)')
        r = self._reference(x_ref)
        if u_prev is not None:
            u_prev = check_finite('u_prev', u_prev).reshape(-1)
            if u_prev.shape != (m,):
                raise DimensionError(f'u_prev has {u_prev.size} values; expected {m} (m)')
        if u_ref is not None:
            u_ref = check_finite('u_ref', u_ref).reshape(-1)
            if u_ref.shape != (m,):
                raise DimensionError(f'u_ref has {u_ref.size} values; expected {m} (m)')
        up = u_prev if u_prev is not None else (
            self.u_last if self.u_last is not None else np.zeros(m))
        q = np.empty(self._nz)
        q[:N * n] = -(r[:N] @ self.Q).reshape(-1)
        q[N * n:self._nx] = -(self.Qf @ r[N])
        qu = np.zeros((N, m))
        if u_ref is not None:
            qu -= u_ref @ self.R
        qu[0] -= self.R_delta @ up
        q[self._nx:] = qu.reshape(-1)
        self._l[:n] = -x0
        self._u[:n] = -x0
        self._solver.update(q=q, l=self._l, u=self._u)
        if self._z_last is not None:          # warm start: last plan shifted by one step
            z, w, nx = self._z_last, self._z_warm, self._nx
            w[:n] = x0
            w[n:nx - n] = z[2 * n:nx]
            w[nx - n:nx] = z[nx - n:nx]
            w[nx:-m] = z[nx + m:]
            w[-m:] = z[-m:]
            self._solver.warm_start(x=w, y=self._y_last)
        res = self._solver.solve(raise_error=False)
        info = res.info
        ok = int(info.status_val) in _OK and res.x is not None and np.all(np.isfinite(res.x))
        if ok:
            z = np.asarray(res.x, dtype=float)
            x_pred = z[:self._nx].reshape(N + 1, n).copy()
            u_seq = z[self._nx:].reshape(N, m).copy()
            u = np.clip(u_seq[0], self.u_min, self.u_max)
            self._z_last = z.copy()
            self._y_last = np.asarray(res.y, dtype=float).copy()
            cost = float(info.obj_val)
        else:
            u = self.fallback(u_prev)
            x_pred = u_seq = None
            self._z_last = self._y_last = None
            self._solver.warm_start(x=np.zeros(self._nz), y=np.zeros(self._A.shape[0]))
            cost = math.nan
        self.u_last = u.copy()
        return MPCResult(u=u, u_seq=u_seq, x_pred=x_pred, status=str(info.status),
                         feasible=bool(ok), solve_time_s=time.perf_counter() - t0,
                         iterations=int(info.iter), cost=cost)
