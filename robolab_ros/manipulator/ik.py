"""Iterative inverse kinematics: position + orientation, joint limits, several seeds (L4, L7).

Damped least squares (4.13)/(4.14) iterated to convergence, in the Levenberg-Marquardt form
of Sugihara (2011): with the pose error e = [p_t - p; log(R_t R^T)] (base-frame axes; the
orientation part is the rotation vector, as :func:`robolab_ros.rotations.rotation_vector`,
valid for every angle below pi) and E = 1/2 e^T W e,

    dq = (J^T W J + (E + lambda) I)^-1 J^T W e                                  (4.14)

The damping grows with the error, so far from the target the step is short and safe and at
the target it is the Gauss-Newton step; a step that does not lower E is rejected and retried
with more damping. Joints are clipped into [lower, upper] after each step, and a joint
resting on a limit that the step would push further out is held (an active set), so the
others still converge. The solve restarts from further seeds until one converges.

Success means the returned configuration is within ``tol`` of the target (position in m and
orientation in rad, each) and inside the limits; an unreachable or singular target returns
``success=False`` with the best residual found, never a wrong success.
"""

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robolab_ros.errors import DimensionError, InputError, check_finite


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`solve_ik`.

    Attributes
    ----------
    q : ndarray (n,)
        Best configuration found, rad (inside the limits).
    success : bool
        ``position_error <= tol`` and (unless position-only) ``orientation_error <= tol``.
    residual : float
        sqrt(position_error^2 + orientation_error^2) at ``q`` (m and rad mixed 1:1).
    iterations : int
        Iterations of the attempt that produced ``q``.
    position_error : float
        |p_target - p(q)|, m.
    orientation_error : float
        Angle of R_target R(q)^T, rad (0 for position-only solves).
    attempts : int
        Seeds tried.
    """

    q: np.ndarray
    success: bool
    residual: float
    iterations: int
    position_error: float = float('nan')
    orientation_error: float = float('nan')
    attempts: int = 1


def pose_error(T_target, T, position_only=False):
    """e = [p_t - p; theta r] (6,) or p_t - p (3,): base-frame axes, m and rad.

    theta r is the rotation vector of R_t R^T (the SO(3) log map, the same as
    :func:`robolab_ros.rotations.rotation_vector`, here by pinocchio's ``log3``, which is
    about 100x faster inside the iteration): the rotation that takes the actual orientation
    to the target, in the base frame (the axes of a LOCAL_WORLD_ALIGNED Jacobian).
    """
    dp = T_target[:3, 3] - T[:3, 3]
    if position_only:
        return dp
    return np.concatenate([dp, pin.log3(T_target[:3, :3] @ T[:3, :3].T)])


def _check_target(T_target):
    T = check_finite('T_target', T_target)
    if T.shape != (4, 4):
        raise DimensionError(f'T_target has shape {T.shape}; expected (4, 4) (m)')
    R = T[:3, :3]
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    if not (np.abs(R.T @ R - np.eye(3)).max() <= 1e-6 and det > 0
            and np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0])):
        raise InputError('T_target must be a homogeneous transform (orthonormal rotation with '
                         'det +1, last row [0 0 0 1])')
    return T


def _seeds(q_seed, seeds, n, lo, hi, rng):
    """Yield q_seed, then the further seeds (random ones drawn only when needed)."""
    yield q_seed
    if seeds is None:
        return
    if np.isscalar(seeds):
        rng = np.random.default_rng(0) if rng is None else rng
        lo_f = np.where(np.isfinite(lo), lo, -np.pi)
        hi_f = np.where(np.isfinite(hi), hi, np.pi)
        for _ in range(int(seeds)):
            yield rng.uniform(lo_f, hi_f)
        return
    yield from seeds


def _check_seeds(seeds, n):
    if seeds is None:
        return None
    if np.isscalar(seeds):
        if int(seeds) != seeds or seeds < 0:
            raise InputError(f'seeds must be an int >= 0 or an (k, {n}) array; got {seeds!r}')
        return int(seeds)
    arr = check_finite('seeds', seeds)
    if arr.ndim != 2 or arr.shape[1] != n:
        raise DimensionError(f'seeds has shape {arr.shape}; expected (k, {n}) or an int')
    return arr


def solve_ik(model, T_target, q_seed, *, position_only=False, max_iter=200, tol=1e-6,
             seeds=8, lower=None, upper=None, damping=1e-6, orientation_weight=1.0,
             max_step=0.5, rng=None):
    """Joint configuration that puts the endpoint of ``model`` at ``T_target``.

    Parameters
    ----------
    model : RobotModel or DHChain
        Anything with ``nq``, ``lower``, ``upper``, ``fk(q) -> 4x4`` and
        ``jacobian(q) -> 6 x nq`` (rows [v; w], base-frame axes).
    T_target : array_like (4, 4)
        Target endpoint pose in the base frame, m. With ``position_only`` only its
        translation is used.
    q_seed : array_like (nq,)
        First initial guess, rad (clipped into the limits).
    position_only : bool
        Solve the 3 position rows only.
    max_iter : int
        Iterations per seed.
    tol : float
        Convergence tolerance on the position error (m) and the orientation error (rad).
    seeds : int or array_like (k, nq)
        Further initial guesses after ``q_seed``: a number of uniform random ones inside the
        limits (reproducible, from ``rng``), or explicit configurations. 0 or None: only
        ``q_seed``.
    lower, upper : array_like (nq,), optional
        Joint limits, rad (default the model's).
    damping : float
        The constant part lambda of the damping (units of J^2), > 0 keeps the step defined
        at singularities.
    orientation_weight : float
        W = diag(1, 1, 1, w, w, w): metres per radian in the error norm that is minimised.
    max_step : float
        Largest joint step per iteration, rad.
    rng : numpy.random.Generator, optional
        Source of the random seeds (default: a fixed seed, so results are reproducible).

    Returns
    -------
    IKResult
    """
    n = int(model.nq)
    T_target = _check_target(T_target)
    q_seed = check_finite('q_seed', q_seed)
    if q_seed.shape != (n,):
        raise DimensionError(f'q_seed has length {q_seed.size}; expected {n}')
    lo = np.asarray(model.lower if lower is None else lower, dtype=float)
    hi = np.asarray(model.upper if upper is None else upper, dtype=float)
    if lo.shape != (n,) or hi.shape != (n,):
        raise DimensionError(f'lower, upper have shapes {lo.shape}, {hi.shape}; expected ({n},)')
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise InputError(f'joint limits must satisfy lower <= upper; got lower {lo.tolist()}, '
                         f'upper {hi.tolist()}')
    if int(max_iter) < 1:
        raise InputError(f'max_iter must be >= 1; got {max_iter!r}')
    for name, v in (('tol', tol), ('damping', damping), ('orientation_weight',
                                                          orientation_weight),
                    ('max_step', max_step)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f'{name} must be finite and > 0; got {v!r}')
    seeds = _check_seeds(seeds, n)
    m = 3 if position_only else 6
    w = np.ones(m)
    if not position_only:
        w[3:] = orientation_weight

    best = None
    attempt = 0
    for attempt, q0 in enumerate(_seeds(q_seed, seeds, n, lo, hi, rng), start=1):
        res = _solve_from(model, T_target, np.clip(q0, lo, hi), lo, hi, m, w, int(max_iter),
                          float(tol), float(damping), float(max_step), position_only)
        res = IKResult(res.q, res.success, res.residual, res.iterations, res.position_error,
                       res.orientation_error, attempt)
        if best is None or res.residual < best.residual:
            best = res
        if res.success:
            return res
    return IKResult(best.q, False, best.residual, best.iterations, best.position_error,
                    best.orientation_error, attempt)


def _errors(model, T_target, q, position_only):
    e = pose_error(T_target, model.fk(q), position_only)
    ep = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    eo = 0.0 if position_only else math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    return e, ep, eo


def _solve_from(model, T_target, q, lo, hi, m, w, max_iter, tol, damping, max_step,
                position_only):
    e, ep, eo = _errors(model, T_target, q, position_only)
    E = 0.5 * float(e @ (w * e))
    mu = 1.0  # extra damping factor after rejected steps
    eye = np.eye(len(q))
    it = 0
    while it < max_iter and not (ep <= tol and eo <= tol):
        J = model.jacobian(q)[:m]
        on_limit = bool(((q <= lo) | (q >= hi)).any())
        JtW = J.T * w
        A = JtW @ J
        g = JtW @ e
        accepted = False
        for _ in range(12):
            lam = mu * (E + damping)
            dq = np.linalg.solve(A + lam * eye, g)
            # active set: a joint on its limit that the step pushes outward stays put
            blocked = ((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0)) if on_limit else None
            if on_limit and blocked.any():
                free = ~blocked
                dq = np.zeros_like(q)
                if free.any():
                    dq[free] = np.linalg.solve(A[np.ix_(free, free)] + lam * eye[:free.sum(),
                                               :free.sum()], g[free])
            big = np.abs(dq).max()
            if big > max_step:
                dq *= max_step / big
            q_new = np.minimum(np.maximum(q + dq, lo), hi)
            e_new, ep_new, eo_new = _errors(model, T_target, q_new, position_only)
            E_new = 0.5 * float(e_new @ (w * e_new))
            if E_new < E:
                accepted = True
                break
            mu *= 10.0
        if not accepted:
            break  # no descent from here: a local minimum (unreachable, limits, singular)
        it += 1
        stalled = E - E_new <= 1e-12 * E
        q, e, ep, eo, E = q_new, e_new, ep_new, eo_new, E_new
        mu = max(mu / 10.0, 1.0)
        if stalled:
            break
    success = bool(ep <= tol and eo <= tol and np.all(q >= lo) and np.all(q <= hi))
    return IKResult(q.copy(), success, float(np.hypot(ep, eo)), it, ep, eo)
