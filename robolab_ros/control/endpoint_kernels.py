"""The per-tick arithmetic of the endpoint laws, compiled (numba): one call a tick.

:class:`~robolab_ros.control.endpoint_control.EndpointController` does the pinocchio work of
a tick in Python (FK, J, Jdot qd, M(q), G(q) or C(q, qd) qd + G(q), the kinematic Hessian)
and hands the arrays to one kernel here, which does the rest: the pose error (8.14), the task
law, its limits, the SVD of J and the DLS inverse (4.13), (4.15) with the adaptive damping,
the null-space task and its projection ((5.1) kinematic, (6.12) dynamic), the joint-speed
brake, the joint velocity and acceleration limits and the integrated position command. In
numpy each of those small-array operations costs 0.5-1.7 us of call overhead on this
machine, about two dozen a tick; compiled, the whole law is about as long as numpy's SVD
alone. The equations are those of ``endpoint_control``'s docstring, numbered as the notes.

The kernels are compiled for fixed argument types (float64 arrays of any layout, read-only
or not) when this module is first imported, or loaded from numba's cache in ``__pycache__``
(``cache=True``); they never compile again, so no control tick waits for the compiler (an
argument of another type raises TypeError). Each kernel returns one float64 array; the
``*_OUT`` offsets below say where each result is in it.

Configuration arrays (built once per parameter set by the controller):

- ``six`` (6, 6): rows KP, STIFFNESS, DAMPING, FORCE_GAIN, FORCE_DAMPING, FORCE_AXES (1.0 on
  a force axis), one column per base-frame axis x, y, z, rx, ry, rz;
- ``joint`` (8, n): rows POSTURE, MID, LIMIT_WEIGHT, VMAX, AMAX, BAND, LOWER, UPPER;
- ``scal`` (12,): NS_GAIN, NS_STIFFNESS, NS_DAMPING, MAX_LINEAR, MAX_ANGULAR, MAX_FORCE,
  MAX_TORQUE, LEAD, MAX_TICK, SPEED_DAMPING, DLS_EPSILON, DLS_LAMBDA_MAX.

``hess``: pinocchio's kinematic Hessian of the endpoint, flat, H[i, j, k] = d J_kj / d q_i
at flat index (i n + j) 6 + k; empty: the manipulability gradient in closed form from J.
"""

import numpy as np
from numba import njit
from numba import types as nt

# rows of ``six``
KP, STIFFNESS, DAMPING, FORCE_GAIN, FORCE_DAMPING, FORCE_AXES = range(6)
# rows of ``joint``
POSTURE, MID, LIMIT_WEIGHT, VMAX, AMAX, BAND, LOWER, UPPER = range(8)
# entries of ``scal``
(NS_GAIN, NS_STIFFNESS, NS_DAMPING, MAX_LINEAR, MAX_ANGULAR, MAX_FORCE, MAX_TORQUE, LEAD,
 MAX_TICK, SPEED_DAMPING, DLS_EPSILON, DLS_LAMBDA_MAX) = range(12)
# null-space tasks and dynamics, as in endpoint_control.NULL_SPACE_TASKS and DYNAMICS
TASK_NONE, TASK_POSTURE, TASK_JOINT_LIMITS, TASK_MANIPULABILITY = range(4)
DYN_NONE, DYN_GRAVITY, DYN_FULL = range(3)
# bits of the ``limited`` entry, in the order EndpointCommand.limited names them
LIMITED = ('task_velocity', 'task_force', 'joint_velocity', 'joint_acceleration',
           'command_lead')
TASK_VELOCITY, TASK_FORCE, JOINT_VELOCITY, JOINT_ACCELERATION, COMMAND_LEAD = 1, 2, 4, 8, 16
# the ``status`` entry: what the caller must raise, if anything
OK, SINGULAR, BAD_WRENCH, BAD_STATE = range(4)

RANK_RCOND = 1e-10        # singular values below this times sigma_max: rank lost
SINGULAR_RCOND = 1e-12    # with lambda = 0 below this: no solution

# the result layout: twist J qd (6), pose error e (6), then per kernel
TWIST, ERROR, VEL_QDOT = 0, 6, 12


def velocity_out(n):
    """Offsets of qdot (n), the position command (n), its copy (n), and the four scalars
    lambda, sigma_min, limited, status in the result of :func:`velocity_tick`."""
    return 12, 12 + n, 12 + 2 * n, 12 + 3 * n


def torque_out(n):
    """Offsets of tau (n) and of lambda, sigma_min, limited, status in the result of
    :func:`torque_tick`."""
    return 12, 12 + n


_F1 = nt.Array(nt.float64, 1, 'A', readonly=True)
_F2 = nt.Array(nt.float64, 2, 'A', readonly=True)


# ------------------------------------------------------------------------------------------
# pieces (compiled into the kernels that call them)
# ------------------------------------------------------------------------------------------

@njit(cache=True)
def _finite(x):
    s = 0.0
    for v in x:
        s += v
    return np.isfinite(s)           # NaN and inf propagate into the sum


@njit(cache=True)
def _twist_and_error(J, qd, T_ref, T, out):
    """out[0:6] = J qd, the measured twist; out[6:12] = e = [p_r - p; e_O] (8.14), with
    e_O = r sin(theta) of R = R_ref R^T the axial vector of (R - R^T) / 2 (8.15)."""
    m, n = J.shape
    for r in range(m):
        acc = 0.0
        for c in range(n):
            acc += J[r, c] * qd[c]
        out[TWIST + r] = acc
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = T_ref[i, 0] * T[j, 0] + T_ref[i, 1] * T[j, 1] + T_ref[i, 2] * T[j, 2]
    for i in range(3):
        out[ERROR + i] = T_ref[i, 3] - T[i, 3]
    out[ERROR + 3] = 0.5 * (R[2, 1] - R[1, 2])
    out[ERROR + 4] = 0.5 * (R[0, 2] - R[2, 0])
    out[ERROR + 5] = 0.5 * (R[1, 0] - R[0, 1])


@njit(cache=True)
def _limit_halves(x, limit_a, limit_b):
    """Scale x[:3] to norm limit_a and x[3:] to limit_b where longer (in place, the
    directions kept); True if either was."""
    na = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    nb = np.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
    if na <= limit_a and nb <= limit_b:
        return False
    a = limit_a / na if na > limit_a else 1.0
    b = limit_b / nb if nb > limit_b else 1.0
    for i in range(3):
        x[i] *= a
        x[3 + i] *= b
    return True


@njit(cache=True)
def _adaptive_damping(s_min, epsilon, lambda_max):
    """lambda = lambda_max (1 - (sigma_min / epsilon)^2) for sigma_min < epsilon, else 0
    (:func:`robolab_ros.manipulator.inverses.adaptive_damping`)."""
    if s_min >= epsilon:
        return 0.0
    r = s_min / epsilon
    return lambda_max * (1.0 - r * r)


@njit(cache=True)
def _svd_and_damping(J, scal):
    """The SVD of J, U (m, k), s (k,) descending, Vt (k, n) and the full Vt (n, n) whose
    rows beyond the rank span the null space; the adaptive lambda of sigma_min; and whether
    J is singular with no damping (no solution of (4.13))."""
    U_full, s, Vt_full = np.linalg.svd(J)
    k = s.size
    lam = _adaptive_damping(s[k - 1], scal[DLS_EPSILON], scal[DLS_LAMBDA_MAX])
    singular = s[k - 1] <= SINGULAR_RCOND * s[0] and lam == 0.0
    return U_full[:, :k], s, Vt_full[:k], Vt_full, lam, singular


@njit(cache=True)
def _dls_gains(s, lam):
    """The diagonal of J^+_DLS = V diag(s / (s^2 + lambda)) U^T (4.13), 1 / s at lambda 0."""
    d = np.empty(s.size)
    for i in range(s.size):
        d[i] = 1.0 / s[i] if lam == 0.0 else s[i] / (s[i] * s[i] + lam)
    return d


@njit(cache=True)
def _dls_apply(d, U, Vt, x):
    """V diag(d) U^T x, (n,): the DLS solution (4.13) of task vector x from the SVD."""
    k = d.size
    m = U.shape[0]
    n = Vt.shape[1]
    y = np.empty(k)
    for a in range(k):
        acc = 0.0
        for r in range(m):
            acc += U[r, a] * x[r]
        y[a] = d[a] * acc
    out = np.zeros(n)
    for a in range(k):
        for c in range(n):
            out[c] += y[a] * Vt[a, c]
    return out


@njit(cache=True)
def _solve_spd(A, b):
    """A^-1 b for a small symmetric positive definite A (N M N^T: as well conditioned as
    M), by Cholesky A = L L^T; one division for the usual 1 x 1."""
    k = b.size
    x = np.empty(k)
    if k == 1:
        x[0] = b[0] / A[0, 0]
        return x
    L = np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1):
            acc = A[i, j]
            for p in range(j):
                acc -= L[i, p] * L[j, p]
            L[i, j] = np.sqrt(acc) if i == j else acc / L[j, j]
    for i in range(k):                         # L z = b
        x[i] = b[i]
        for p in range(i):
            x[i] -= L[i, p] * x[p]
        x[i] /= L[i, i]
    for i in range(k - 1, -1, -1):             # L^T x = z
        for p in range(i + 1, k):
            x[i] -= L[p, i] * x[p]
        x[i] /= L[i, i]
    return x


@njit(cache=True)
def _rank(s):
    """Number of singular values above RANK_RCOND sigma_max (all of them when the smallest
    is above it)."""
    k = s.size
    if k and s[k - 1] <= RANK_RCOND * s[0]:
        r = 0
        for v in s:
            if v > RANK_RCOND * s[0]:
                r += 1
        return r
    return k


@njit(cache=True)
def manipulability_gradient(J, U, s, Vt, hess):
    """dw/dq of Yoshikawa's w = sqrt(det(J J^T)) (5.1), (n,), from the thin SVD of J.

    Jacobi's formula dw/dq_i = w tr(J^+ dJ/dq_i) = sum_kj A_kj dJ_kj/dq_i with
    A = w J^+T = U diag(prod_{l != a} s_l) Vt (finite at a singularity). With pinocchio's
    Hessian ``hess`` (flat, module docstring) the sum is read off it; without (empty), the
    closed form of a serial chain's point Jacobian J = [v; w]
    (:func:`robolab_ros.manipulator.task_priority.manipulability_gradient_serial`):
    dw/dq_i = w_i . sum_{j > i} (v_j x a_j + w_j x alpha_j) + v_i . sum_{j <= i} a_j x w_j.
    """
    m, n = J.shape
    k = s.size
    A = np.zeros((m, n))
    for a in range(k):
        w_a = 1.0                                    # prod_{l != a} s_l
        for b in range(k):
            if b != a:
                w_a *= s[b]
        for r in range(m):
            ua = U[r, a] * w_a
            for c in range(n):
                A[r, c] += ua * Vt[a, c]
    g = np.zeros(n)
    if hess.size:
        for i in range(n):
            acc = 0.0
            for j in range(n):
                base = (i * n + j) * m
                for r in range(m):
                    acc += hess[base + r] * A[r, j]
            g[i] = acc
        return g
    # closed form: P_j = v_j x a_j + w_j x alpha_j, Q_j = a_j x w_j for every column j
    P = np.empty((3, n))
    Q = np.empty((3, n))
    for j in range(n):
        v0, v1, v2, w0, w1, w2 = J[0, j], J[1, j], J[2, j], J[3, j], J[4, j], J[5, j]
        a0, a1, a2, b0, b1, b2 = A[0, j], A[1, j], A[2, j], A[3, j], A[4, j], A[5, j]
        P[0, j] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
        P[1, j] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
        P[2, j] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0
        Q[0, j] = a1 * w2 - a2 * w1
        Q[1, j] = a2 * w0 - a0 * w2
        Q[2, j] = a0 * w1 - a1 * w0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            for r in range(3):
                if j > i:
                    acc += J[3 + r, i] * P[r, j]
                else:
                    acc += J[r, i] * Q[r, j]
        g[i] = acc
    return g


@njit(cache=True)
def _null_space_direction(task, q, joint, J, U, s, Vt, hess):
    """g(q) of the secondary task: posture - q, the joint-limit push
    (qbar - q) (span_min / span)^2, or dw/dq; zeros for none."""
    n = q.size
    g = np.zeros(n)
    if task == TASK_POSTURE:
        for i in range(n):
            g[i] = joint[POSTURE, i] - q[i]
    elif task == TASK_JOINT_LIMITS:
        for i in range(n):
            g[i] = (joint[MID, i] - q[i]) * joint[LIMIT_WEIGHT, i]
    elif task == TASK_MANIPULABILITY:
        g = manipulability_gradient(J, U, s, Vt, hess)
    return g


@njit(cache=True)
def _check_inputs(q, qd, F_r, F_m, out, status_at):
    """The finiteness screen of the state and the wrenches (their shapes are checked by the
    caller): False, with the status set, if one holds NaN or inf."""
    if not (_finite(q) and _finite(qd)):
        out[status_at] = BAD_STATE
        return False
    if not (_finite(F_r) and _finite(F_m)):
        out[status_at] = BAD_WRENCH
        return False
    return True


# ------------------------------------------------------------------------------------------
# the kernels
# ------------------------------------------------------------------------------------------

@njit((_F2, _F2, _F2, _F1, _F1, _F1, _F1, _F1, _F1, _F2, _F2, _F1, nt.int64, nt.boolean,
       nt.boolean, _F1, _F1, nt.float64), cache=True)
def velocity_tick(J, T, T_ref, q, qd, ref_twist, F_r, F_m, hess, six, joint, scal, task,
                  force, position, qdot_prev, q_cmd, dt):
    """RESOLVED_RATE (§3.4) and, with ``force``, FORCE_ADMITTANCE (§3.7), one tick.

    xd = xd_r + Kp e (3.8) (tracking form), K_F (F_r - F_m) on the force axes (3.16),
    limited in norm; qd = J^+_DLS xd + (I - J^+ J) k_N g(q) (3.9), (3.17), (4.15), (5.1);
    scaled uniformly to the joint velocity limits, its change since ``qdot_prev`` (empty:
    none) to the acceleration limits; with ``position`` the command q_c += qd min(dt, max_tick),
    within LEAD of q and inside the joint limits, from ``q_cmd`` (empty: from q).
    """
    m, n = J.shape
    o_qc, o_copy, o_end = 12 + n, 12 + 2 * n, 12 + 3 * n
    out = np.zeros(o_end + 4)
    if not _check_inputs(q, qd, F_r, F_m, out, o_end + 3):
        return out
    _twist_and_error(J, qd, T_ref, T, out)
    limited = 0
    xdot = np.empty(m)                                   # (3.8), tracking form
    for i in range(m):
        xdot[i] = ref_twist[i] + six[KP, i] * out[ERROR + i]
    if force:                                            # (3.16) corrected
        for i in range(m):
            if six[FORCE_AXES, i] != 0.0:
                xdot[i] = six[FORCE_GAIN, i] * (F_r[i] - F_m[i])
    if _limit_halves(xdot, scal[MAX_LINEAR], scal[MAX_ANGULAR]):
        limited |= TASK_VELOCITY
    U, s, Vt, _, lam, singular = _svd_and_damping(J, scal)
    out[o_end], out[o_end + 1] = lam, s[-1]
    if singular:
        out[o_end + 3] = SINGULAR
        return out
    qdot = _dls_apply(_dls_gains(s, lam), U, Vt, xdot)          # (3.9), (4.15)
    if task != TASK_NONE:                                # + (I - J^+ J) qd_N (5.1)
        qdot_n = _null_space_direction(task, q, joint, J, U, s, Vt, hess)
        for c in range(n):
            qdot_n[c] *= scal[NS_GAIN]                   # qd_N = k_N g(q)
        r = _rank(s)          # the exact projector: directions of the rank of J only
        for a in range(r):
            p = 0.0
            for c in range(n):
                p += Vt[a, c] * qdot_n[c]
            for c in range(n):
                qdot_n[c] -= p * Vt[a, c]
        for c in range(n):
            qdot[c] += qdot_n[c]
    # joint speed limits: uniform scaling keeps the direction (the choice of §4.3)
    ratio = 0.0
    for c in range(n):
        ratio = max(ratio, abs(qdot[c]) / joint[VMAX, c])
    if ratio > 1.0:
        for c in range(n):
            qdot[c] = qdot[c] / ratio
        limited |= JOINT_VELOCITY
    # joint acceleration limits: the change since the last command, scaled uniformly
    if qdot_prev.size:
        ratio = 0.0
        for c in range(n):
            ratio = max(ratio, abs(qdot[c] - qdot_prev[c]) / (joint[AMAX, c] * dt))
        if ratio > 1.0:
            limited |= JOINT_ACCELERATION
        for c in range(n):
            step = qdot[c] - qdot_prev[c]
            qdot[c] = qdot_prev[c] + (step / ratio if ratio > 1.0 else step)
    for c in range(n):
        out[VEL_QDOT + c] = qdot[c]
    if position:        # the integrated command, within LEAD of q, inside the limits
        h = min(dt, scal[MAX_TICK])
        lead = scal[LEAD]
        clipped = False
        for c in range(n):
            qc = (q_cmd[c] if q_cmd.size else q[c]) + qdot[c] * h
            lo, hi = q[c] - lead, q[c] + lead
            if qc < lo:
                qc, clipped = lo, True
            elif qc > hi:
                qc, clipped = hi, True
            qc = min(max(qc, joint[LOWER, c]), joint[UPPER, c])
            out[o_qc + c] = qc
            out[o_copy + c] = qc
        if clipped:
            limited |= COMMAND_LEAD
    out[o_end + 2] = limited
    return out


@njit((_F2, _F2, _F2, _F1, _F1, _F1, _F1, _F1, _F1, _F1, _F2, _F1, _F1, _F2, _F2, _F1,
       nt.int64, nt.boolean, nt.int64), cache=True)
def torque_tick(J, T, T_ref, q, qd, ref_twist, ref_accel, jdq, F_r, F_m, M, tau_dyn, hess,
                six, joint, scal, task, force, dynamics):
    """IMPEDANCE (§3.5) and, with ``force``, DIRECT_FORCE (§3.6), one tick.

    F = K e + D (xd_r - xd) (3.10), (6.7), on the force axes F_r + K_F (F_r - F_m) - D_F xd
    (3.13), limited in norm; tau = J^T F (3.11), (3.14) + tau_dyn (3.12), (3.15), (6.6):
    ``tau_dyn`` is G(q) (DYN_GRAVITY) or C(q, qd) qd + G(q) (DYN_FULL, plus M qdd_r with
    qdd_r = J^+_DLS (xdd_r - Jdot qd), ``jdq`` = Jdot qd); the dynamic null space (6.12)
    M N (N^T M N)^-1 N^T M u of u = K_N g(q) - D_N qd, N the null basis of J; the brake
    -M k (qd - sat(qd)) beyond the band.
    """
    m, n = J.shape
    o_end = 12 + n
    out = np.zeros(o_end + 4)
    if not _check_inputs(q, qd, F_r, F_m, out, o_end + 3):
        return out
    _twist_and_error(J, qd, T_ref, T, out)
    limited = 0
    F = np.empty(m)                            # (3.10), (6.7), tracking form
    for i in range(m):
        F[i] = six[STIFFNESS, i] * out[ERROR + i] - \
            six[DAMPING, i] * (out[TWIST + i] - ref_twist[i])
    if force:                                  # (3.13) on the force axes
        for i in range(m):
            if six[FORCE_AXES, i] != 0.0:
                F[i] = F_r[i] + six[FORCE_GAIN, i] * (F_r[i] - F_m[i]) - \
                    six[FORCE_DAMPING, i] * out[TWIST + i]
    if _limit_halves(F, scal[MAX_FORCE], scal[MAX_TORQUE]):
        limited |= TASK_FORCE
    U, s, Vt, Vt_full, lam, singular = _svd_and_damping(J, scal)
    out[o_end], out[o_end + 1] = lam, s[-1]
    tau = np.zeros(n)                          # J^T F (3.11), (3.14), (4.8)
    for c in range(n):
        for r in range(m):
            tau[c] += J[r, c] * F[r]
    if dynamics == DYN_FULL:                   # + M qdd_r + C qd + G (3.12), (3.15), (6.6)
        if singular:
            out[o_end + 3] = SINGULAR
            return out
        a = np.empty(m)                        # xdd_r - Jdot qd
        for r in range(m):
            a[r] = ref_accel[r] - jdq[r]
        qdd = _dls_apply(_dls_gains(s, lam), U, Vt, a)
        for r in range(n):
            acc = tau_dyn[r]
            for c in range(n):
                acc += M[r, c] * qdd[c]
            tau[r] += acc
    elif dynamics == DYN_GRAVITY:
        for c in range(n):
            tau[c] += tau_dyn[c]
    # tau_N = M u, u = K_N g(q) - D_N qd, and its dynamic null-space part (6.12):
    # M N (N^T M N)^-1 N^T M u, N the rows of Vt_full beyond the rank of J
    u = _null_space_direction(task, q, joint, J, U, s, Vt, hess)
    for c in range(n):
        u[c] = scal[NS_STIFFNESS] * u[c] - scal[NS_DAMPING] * qd[c]
    r0 = _rank(s)
    nk = n - r0
    if nk:
        MN = np.zeros((n, nk))                 # M N^T, (n, nk)
        for b in range(nk):
            for r in range(n):
                acc = 0.0
                for c in range(n):
                    acc += M[r, c] * Vt_full[r0 + b, c]
                MN[r, b] = acc
        A = np.zeros((nk, nk))                 # N M N^T
        y = np.zeros(nk)                       # N M u
        for a in range(nk):
            for r in range(n):
                y[a] += MN[r, a] * u[r]
                for b in range(nk):
                    A[a, b] += Vt_full[r0 + a, r] * MN[r, b]
        x = _solve_spd(A, y)                   # (N M N^T)^-1 N M u
        for r in range(n):
            for b in range(nk):
                tau[r] += MN[r, b] * x[b]
    # the joint-speed brake: -M k (qd - sat(qd)), sat() the band +-0.8 vmax
    over = np.zeros(n)
    brake = False
    for c in range(n):
        band = joint[BAND, c]
        if qd[c] > band or qd[c] < -band:
            over[c] = scal[SPEED_DAMPING] * (qd[c] - min(max(qd[c], -band), band))
            brake = True
    if brake:
        for r in range(n):
            for c in range(n):
                tau[r] -= M[r, c] * over[c]
        limited |= JOINT_VELOCITY
    for c in range(n):
        out[12 + c] = tau[c]
    out[o_end + 2] = limited
    return out


def _warm_up():
    """One call of each kernel (a 6 x 7 arm at rest), so that what numba and LAPACK set up
    on a first call is done at import, not on a control tick."""
    n = 7
    J = np.vstack([np.eye(6), np.ones(6)]).T.copy()
    T = np.eye(4)
    z6, zn, empty = np.zeros(6), np.zeros(n), np.zeros(0)
    six = np.ones((6, 6))
    joint = np.ones((8, n))
    scal = np.ones(12)
    velocity_tick(J, T, T, zn, zn, z6, z6, z6, empty, six, joint, scal, TASK_POSTURE, True,
                  True, zn, zn, 0.002)
    torque_tick(J, T, T, zn, zn, z6, z6, z6, z6, z6, np.eye(n), zn, empty, six, joint, scal,
                TASK_MANIPULABILITY, True, DYN_FULL)


_warm_up()
