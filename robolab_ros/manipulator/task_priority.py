"""Kinematic task-priority control (5.1): null-space projection and secondary tasks.

    qdot = J^+ xdot + (I - J^+ J) qdot_N                                     (5.1)

(I - J^+ J) projects any joint velocity onto the null space of J: it moves no endpoint.
:func:`prioritized_velocity` stacks any number of levels (Siciliano & Slotine 1991): level k
is solved in the null space of levels 1..k-1, so it never disturbs them. Secondary tasks that
produce qdot_N: joint-limit avoidance (gradient of a distance-to-centre cost), the elbow as a
secondary endpoint through its own Jacobian (the notes' example after (5.1)), and the
manipulability gradient (by central differences of any Jacobian function, or in closed form
from one Jacobian of a serial chain: :func:`manipulability_gradient_serial`).
"""

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite
from robolab_ros.manipulator.inverses import dls_inverse, pseudo_inverse, thin_svd


def null_space_projector(J, J_pinv=None):
    """N = I - J^+ J, n x n (5.1); J N = 0 for a full-row-rank J.

    Parameters
    ----------
    J : array_like (m, n)
        Task Jacobian.
    J_pinv : array_like (n, m), optional
        A pseudo-inverse to use (default (4.10)/(4.11)). Only the exact pseudo-inverse gives an
        exact projector; a damped one leaks a little motion into the task.
    """
    J = check_finite('J', J)
    Jp = pseudo_inverse(J) if J_pinv is None else check_finite('J_pinv', J_pinv)
    if Jp.shape != J.shape[::-1]:
        raise DimensionError(f'J_pinv has shape {Jp.shape}; expected {J.shape[::-1]}')
    return np.eye(J.shape[1]) - Jp @ J


def task_priority_velocity(J, xdot, qdot_n):
    """qdot = J^+ xdot + (I - J^+ J) qdot_N (5.1), rad/s.

    Parameters
    ----------
    J : array_like (m, n)
        Primary (endpoint) Jacobian.
    xdot : array_like (m,)
        Primary task velocity.
    qdot_n : array_like (n,)
        Secondary joint velocity, projected onto the null space of J.
    """
    J = check_finite('J', J)
    xdot = _vec('xdot', xdot, J.shape[0])
    qdot_n = _vec('qdot_n', qdot_n, J.shape[1])
    Jp = pseudo_inverse(J)
    return Jp @ xdot + (qdot_n - Jp @ (J @ qdot_n))


def prioritized_velocity(tasks, n=None, damping=0.0):
    """Joint velocity for a list of prioritised tasks [(J_1, xdot_1), (J_2, xdot_2), ...].

    Recursive null-space projection (Siciliano & Slotine):
    qdot_1 = J_1^+ xdot_1,  P_1 = I - J_1^+ J_1,
    qdot_k = qdot_{k-1} + (J_k P_{k-1})^+ (xdot_k - J_k qdot_{k-1}),
    P_k = P_{k-1} - (J_k P_{k-1})^+ (J_k P_{k-1}).
    Level k never changes the velocity of levels < k. A task given as a joint velocity
    (e.g. joint-limit avoidance) is the pair (I, qdot_N). The projectors P_k always use the
    exact pseudo-inverse (SVD, directions below 1e-10 sigma_max dropped), so no level
    disturbs a higher one for any damping; ``damping > 0`` makes each level's own solve the
    DLS inverse (4.13), which trades that level's accuracy for bounded speed near its
    singularities (the level sets J_k P_{k-1} often lose rank).

    Returns
    -------
    qdot : ndarray (n,)
    """
    tasks = list(tasks)
    if not tasks:
        raise InputError('tasks must hold at least one (J, xdot) pair')
    n = np.asarray(tasks[0][0]).shape[1] if n is None else n
    qdot = np.zeros(n)
    P = np.eye(n)
    for k, (J, xdot) in enumerate(tasks):
        J = check_finite(f'tasks[{k}] J', J)
        if J.ndim != 2 or J.shape[1] != n:
            raise DimensionError(f'tasks[{k}] J has shape {J.shape}; expected (m, {n})')
        xdot = _vec(f'tasks[{k}] xdot', xdot, J.shape[0])
        JP = J @ P
        JP_pinv = np.linalg.pinv(JP, rcond=1e-10)
        JP_inv = dls_inverse(JP, damping) if damping > 0 else JP_pinv
        qdot = qdot + JP_inv @ (xdot - J @ qdot)
        P = P - JP_pinv @ JP
    return qdot


def joint_limit_cost(q, lower, upper):
    """H(q) = 1/(2n) sum ((q_i - qbar_i) / (q_max,i - q_min,i))^2, dimensionless.

    Zero with every joint at the middle of its range (Liegeois' distance from mid-range).
    """
    q, lo, hi = _limits(q, lower, upper)
    return float(np.sum(((q - 0.5 * (lo + hi)) / (hi - lo)) ** 2) / (2 * len(q)))


def joint_limit_avoidance_velocity(q, lower, upper, gain=1.0):
    """qdot_N = -gain dH/dq, rad/s: pushes every joint toward the middle of its range."""
    q, lo, hi = _limits(q, lower, upper)
    grad = (q - 0.5 * (lo + hi)) / (hi - lo) ** 2 / len(q)
    return -float(gain) * grad


def elbow_null_velocity(J_elbow, xdot_elbow, n_elbow_joints, n=None):
    """The notes' secondary endpoint: qdot_N = [J_E^+ xdot_E; 0] (after (5.1)).

    Parameters
    ----------
    J_elbow : array_like (m_E, n) or (m_E, n_elbow_joints)
        Elbow Jacobian; only its first ``n_elbow_joints`` columns (the joints proximal to
        the elbow) are used.
    xdot_elbow : array_like (m_E,)
        Desired elbow velocity, m/s.
    n_elbow_joints : int
        Number of joints between the base and the elbow.
    n : int, optional
        Total number of joints (default: columns of ``J_elbow``).
    """
    J_elbow = check_finite('J_elbow', J_elbow)
    n = J_elbow.shape[1] if n is None else int(n)
    k = int(n_elbow_joints)
    if not 0 < k <= min(n, J_elbow.shape[1]):
        raise InputError(f'n_elbow_joints must be in 1..{min(n, J_elbow.shape[1])}; got {k}')
    xdot_elbow = _vec('xdot_elbow', xdot_elbow, J_elbow.shape[0])
    out = np.zeros(n)
    out[:k] = np.linalg.pinv(J_elbow[:, :k], rcond=1e-10) @ xdot_elbow
    return out


def manipulability_gradient(jacobian_fn, q, h=1e-6):
    """dw/dq of w(q) = sqrt(det(J J^T)) by central differences, (n,).

    ``qdot_N = k dw/dq`` moves the arm away from singularities inside the null space.

    Parameters
    ----------
    jacobian_fn : callable q -> (m, n) Jacobian
    q : array_like (n,)
        rad.
    h : float
        Finite-difference step, rad.
    """
    q = check_finite('q', q)

    def w(qq):
        J = jacobian_fn(qq)
        return np.sqrt(max(np.linalg.det(J @ J.T), 0.0))

    grad = np.empty(len(q))
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = h
        grad[i] = (w(q + e) - w(q - e)) / (2 * h)
    return grad


# E maps the outer product J_j (x) A_j (36 entries, J row-major) of a Jacobian column
# J_j = [v; w] and a column A_j = [a; alpha] to [w x a; v x a + w x alpha]
_OUTER_TO_CROSSES = np.zeros((6, 36))
for _k, _l, _m, _eps in ((0, 1, 2, 1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0),
                         (0, 2, 1, -1.0), (1, 0, 2, -1.0), (2, 1, 0, -1.0)):
    _OUTER_TO_CROSSES[_k, (3 + _l) * 6 + _m] += _eps                   # w x a
    _OUTER_TO_CROSSES[3 + _k, _l * 6 + _m] += _eps                     # v x a
    _OUTER_TO_CROSSES[3 + _k, (3 + _l) * 6 + 3 + _m] += _eps           # w x alpha
_SUFFIX_SUMS = {}


def _suffix_sums(n):
    """(n, n + 1): column i sums the columns j > i, the last one sums all."""
    S = _SUFFIX_SUMS.get(n)
    if S is None:
        S = np.zeros((n, n + 1))
        S[:, :n] = np.tril(np.ones((n, n)), -1)
        S[:, n] = 1.0
        _SUFFIX_SUMS[n] = S
    return S


def weighted_pinv_transpose(svd):
    """w J^+T, the manipulability w = prod(s) times the transposed pseudo-inverse, from the
    thin SVD ``(U, s, Vt)`` of J: U diag(prod_{l != k} s_l) Vt (defined at singularities too).
    """
    U, s, Vt = svd
    sv = s.tolist()
    if sv[-1] > 0.0:
        w = 1.0
        for x in sv:
            w *= x
        ws = w / s                                     # prod_{l != k} s_l
    else:
        ws = np.array([float(np.prod(sv[:k] + sv[k + 1:])) for k in range(len(sv))])
    return np.dot(U * ws, Vt)


def manipulability_gradient_serial(J, svd=None):
    """dw/dq of Yoshikawa's w(q) = sqrt(det(J J^T)) in closed form, (n,).

    For the Jacobian J (6 x n, rows [v; w], base-frame axes: pinocchio's LOCAL_WORLD_ALIGNED)
    of a point of a serial chain of revolute or prismatic joints, the gradient
    :func:`manipulability_gradient` approximates by 2n Jacobian evaluations. A column
    J_j = [v_j; w_j] changes with q_i as dJ_j/dq_i = [w_i x v_j; w_i x w_j] for i < j and
    [w_j x v_i; 0] for i >= j (the joints beyond j move the point, not the axis), and Jacobi's
    formula gives dw/dq_i = w tr(J^+ dJ/dq_i) with w J^+T = U diag(w / sigma) V^T from the SVD
    of J (finite at a singularity). Summed over the columns:

        dw/dq_i = w_i . sum_{j > i} (v_j x a_j + w_j x alpha_j) + v_i . sum_{j <= i} a_j x w_j

    with [a_j; alpha_j] the columns of w J^+T.

    Parameters
    ----------
    J : ndarray (6, n)
        Point Jacobian [v; w] (m/s and rad/s per joint velocity), base-frame axes.
    svd : tuple (U, s, Vt), optional
        The thin SVD of J if already computed.

    Examples
    --------
    A point 1 m from a single revolute z axis has w = 1 for every q: no gradient.

    >>> J = np.array([[0.0], [1.0], [0.0], [0.0], [0.0], [1.0]])
    >>> manipulability_gradient_serial(J).tolist()
    [0.0]
    """
    svd = thin_svd(J) if svd is None else svd
    n = J.shape[1]
    A = weighted_pinv_transpose(svd)                   # w (J J^T)^-1 J = w J^+T, (6, n)
    # rows [w_j x a_j; P_j], P_j = v_j x a_j + w_j x alpha_j, for every column j at once
    Y = np.dot(_OUTER_TO_CROSSES, (J[:, None, :] * A[None, :, :]).reshape(36, n))
    W = np.dot(Y, _suffix_sums(n))          # sums over j > i, and over all j (last column)
    # sum_{j<=i} a_j x w_j = sum_{j>i} w_j x a_j - sum_j w_j x a_j
    return (J * W[:, :n]).sum(axis=0) - np.dot(W[:3, n], J[:3])


def _vec(name, value, n):
    arr = check_finite(name, value)
    if arr.shape != (n,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected ({n},)')
    return arr


def _limits(q, lower, upper):
    q = check_finite('q', q)
    lo = check_finite('lower', lower)
    hi = check_finite('upper', upper)
    if not (q.shape == lo.shape == hi.shape) or q.ndim != 1:
        raise DimensionError(f'q, lower, upper have shapes {q.shape}, {lo.shape}, {hi.shape}; '
                             f'expected three equal (n,)')
    if np.any(hi <= lo):
        raise InputError(f'upper must exceed lower for every joint; got lower {lo.tolist()}, '
                         f'upper {hi.tolist()}')
    return q, lo, hi

