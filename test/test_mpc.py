"""Linear MPC (2.4.4) on OSQP: LQR equivalence, constraints in closed loop, infeasibility."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.optimize import lsq_linear

from robolab_ros.control import lti
from robolab_ros.control.lqr import dlqr
from robolab_ros.control.mpc import LinearMPC
from robolab_ros.errors import DimensionError, InputError

DT = 0.1
AD, BD = lti.StateSpace([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]).discretize(DT)
Q = np.diag([10.0, 1.0])
R = np.array([[0.1]])
# V_MAX = 1 would be reached after exactly 10 full-thrust steps: a degenerate active set
U_MAX, V_MAX = 1.0, 0.95


def test_unconstrained_mpc_equals_infinite_horizon_lqr():
    rng = np.random.default_rng(5)
    K = dlqr(AD, BD, Q, R).K
    mpc = LinearMPC(AD, BD, Q, R, 10)
    for _ in range(10):
        x0 = rng.standard_normal(2)
        res = mpc.solve(x0)
        assert res.feasible and res.status == 'solved'
        assert np.allclose(res.u, -K @ x0, rtol=1e-6, atol=1e-8)
    # a random 4-state, 2-input plant
    A = rng.standard_normal((4, 4)) * 0.5
    B = rng.standard_normal((4, 2))
    Ad, Bd = lti.StateSpace(A, B).discretize(0.05)
    Q4, R2 = np.eye(4), 0.3 * np.eye(2)
    K4 = dlqr(Ad, Bd, Q4, R2).K
    mpc4 = LinearMPC(Ad, Bd, Q4, R2, 15)
    x0 = rng.standard_normal(4)
    res = mpc4.solve(x0)
    assert np.allclose(res.u, -K4 @ x0, rtol=1e-6, atol=1e-8)
    # the prediction is the model's
    assert np.allclose(res.x_pred[0], x0)
    assert np.allclose(res.x_pred[1:], res.x_pred[:-1] @ Ad.T + res.u_seq @ Bd.T, atol=1e-8)
    assert res.u_seq.shape == (15, 2) and res.x_pred.shape == (16, 4)


def _run(policy, x0, steps=150):
    x = np.array(x0, dtype=float)
    xs, us = [x], []
    for _ in range(steps):
        u = policy(x)
        x = AD @ x + BD @ u
        xs.append(x)
        us.append(u)
    return np.array(xs), np.array(us)


def test_mpc_holds_constraints_where_lqr_violates_them():
    x0 = [4.0, 0.0]
    K = dlqr(AD, BD, Q, R).K
    xs_lqr, us_lqr = _run(lambda x: -K @ x, x0)
    assert np.max(np.abs(us_lqr)) > 10 * U_MAX                   # LQR violates the input bound
    assert np.max(np.abs(xs_lqr[:, 1])) > 3 * V_MAX              # and the speed bound
    xs_sat, _ = _run(lambda x: np.clip(-K @ x, -U_MAX, U_MAX), x0)
    assert np.max(np.abs(xs_sat[:, 1])) > 2 * V_MAX              # clipping u does not fix it

    mpc = LinearMPC(AD, BD, Q, R, 20, x_min=[-np.inf, -V_MAX], x_max=[np.inf, V_MAX],
                    u_min=[-U_MAX], u_max=[U_MAX])
    results = []

    def policy(x):
        res = mpc.solve(x)
        results.append(res)
        return res.u

    xs, us = _run(policy, x0)
    assert all(r.feasible for r in results)
    assert np.all(np.abs(us) <= U_MAX)                            # every step, exactly
    assert np.all(np.abs(xs[:, 1]) <= V_MAX + 1e-6)               # every step
    assert np.max(np.abs(xs[:, 1])) > V_MAX - 1e-6                # the bound was active
    assert np.allclose(xs[-1], 0.0, atol=1e-6)                   # and it still converges
    for r in results:                                             # plans respect them too
        assert np.all(np.abs(r.x_pred[1:, 1]) <= V_MAX + 1e-6)
        assert r.solve_time_s > 0 and r.iterations > 0


def test_reference_tracking_constant_and_per_step():
    mpc = LinearMPC(AD, BD, Q, R, 20, x_min=[-np.inf, -V_MAX], x_max=[np.inf, V_MAX],
                    u_min=[-U_MAX], u_max=[U_MAX])
    xs, _ = _run(lambda x: mpc.solve(x, x_ref=[2.0, 0.0]).u, [0.0, 0.0], steps=100)
    assert np.allclose(xs[-1], [2.0, 0.0], atol=1e-5)
    assert np.all(np.abs(xs[:, 1]) <= V_MAX + 1e-6)
    ramp = np.column_stack([0.05 * np.arange(21), np.full(21, 0.5)])
    res = LinearMPC(AD, BD, Q, R, 20).solve([0.0, 0.5], x_ref=ramp)
    assert np.allclose(res.x_pred[:, 0], ramp[:, 0], atol=1e-3)   # exactly trackable
    with pytest.raises(DimensionError, match='x_ref'):
        mpc.solve([0.0, 0.0], x_ref=np.zeros((5, 2)))


def test_input_rate_weight_smooths_the_input():
    rate = {}
    for rd in (None, [[50.0]]):
        mpc = LinearMPC(AD, BD, Q, R, 20, R_delta=rd, u_min=[-U_MAX], u_max=[U_MAX])
        xs, us = _run(lambda x: mpc.solve(x).u, [1.0, 0.0], steps=100)
        rate[rd is None] = np.max(np.abs(np.diff(us[:, 0], prepend=0.0)))   # u_prev = 0
        assert np.allclose(xs[-1], 0.0, atol=1e-3)
    assert rate[True] >= U_MAX - 1e-9             # without it the input jumps to the bound
    assert rate[False] < 0.5 * rate[True]


def test_infeasible_problem_returns_safe_fallback_without_raising():
    Ad, Bd = np.eye(1), np.eye(1)                   # x+ = x + u, |u| <= 1, x <= 1
    mpc = LinearMPC(Ad, Bd, np.eye(1), np.eye(1), 5, x_max=[1.0], u_min=[-1.0], u_max=[1.0])
    res = mpc.solve([10.0])                         # x1 >= 9 > 1: infeasible
    assert not res.feasible and 'infeasible' in res.status
    assert res.u_seq is None and res.x_pred is None
    assert np.array_equal(res.u, [0.0])             # no previous input: zeros
    res = mpc.solve([10.0], u_prev=[5.0])
    assert not res.feasible and np.array_equal(res.u, [1.0])     # previous input, clipped
    ok = mpc.solve([0.5])                           # recovers at a feasible state
    assert ok.feasible and ok.u[0] == pytest.approx(-0.5 / 1.0, abs=0.2)
    bounded = LinearMPC(Ad, Bd, np.eye(1), np.eye(1), 5, x_max=[1.0], u_min=[0.5],
                        u_max=[1.0])
    assert np.array_equal(bounded.solve([10.0]).u, [0.5])        # zeros clipped to the bounds


def box_constrained_mpc_reference(Ad, Bd, Q, R, Qf, N, x0, u_max):
    """Independent reference: the condensed MPC problem solved by scipy's bounded least squares.

    x_k = Ad^k x0 + sum_j Ad^(k-1-j) Bd u_j, so the cost sum x_k' Q x_k + u_k' R u_k +
    x_N' Qf x_N is || W (Phi x0 + Gamma U) ||^2 + || R^(1/2) U ||^2, minimised over
    |u_k| <= u_max by lsq_linear (bounded-variable least squares).
    """
    n, m = Bd.shape
    Phi = np.vstack([np.linalg.matrix_power(Ad, k) for k in range(1, N + 1)])
    Gamma = np.zeros((N * n, N * m))
    for k in range(1, N + 1):
        for j in range(k):
            Ak = np.linalg.matrix_power(Ad, k - 1 - j)
            Gamma[(k - 1) * n:k * n, j * m:(j + 1) * m] = Ak @ Bd
    W = np.kron(np.eye(N), np.linalg.cholesky(Q).T)
    W[-n:, -n:] = np.linalg.cholesky(Qf).T
    Rh = np.kron(np.eye(N), np.linalg.cholesky(R).T)
    A_ls = np.vstack([W @ Gamma, Rh])
    b_ls = -np.concatenate([W @ Phi @ x0, np.zeros(N * m)])
    res = lsq_linear(A_ls, b_ls, bounds=(-u_max, u_max), method='bvls', tol=1e-14)
    return res.x.reshape(N, m)


def test_reset_and_warm_start_give_the_same_answer():
    # every solve -- fresh, warm-started from other states, after reset -- against the same
    # QP solved by an independent solver (scipy's BVLS); the input bound is active at x0
    Qf = solve_discrete_are(AD, BD, Q, R)
    x0 = np.array([1.0, 0.0])
    ref = box_constrained_mpc_reference(AD, BD, Q, R, Qf, 20, x0, U_MAX)
    assert ref[0, 0] == pytest.approx(-U_MAX)
    mpc = LinearMPC(AD, BD, Q, R, 20, Qf=Qf, u_min=[-U_MAX], u_max=[U_MAX])
    first = mpc.solve(x0)
    np.testing.assert_allclose(first.u_seq, ref, atol=1e-6)
    for x in ([0.9, -0.2], [0.7, -0.3]):
        warm = mpc.solve(x)
        np.testing.assert_allclose(
            warm.u_seq, box_constrained_mpc_reference(AD, BD, Q, R, Qf, 20, np.array(x), U_MAX),
            atol=1e-6)
    mpc.reset()
    again = mpc.solve(x0)
    fresh = LinearMPC(AD, BD, Q, R, 20, u_min=[-U_MAX], u_max=[U_MAX]).solve(x0)  # default Qf
    np.testing.assert_allclose(again.u_seq, ref, atol=1e-6)
    np.testing.assert_allclose(fresh.u_seq, ref, atol=1e-6)


def test_bad_arguments():
    with pytest.raises(DimensionError, match='Bd'):
        LinearMPC(AD, np.ones((3, 1)), Q, R, 10)
    with pytest.raises(InputError, match='N'):
        LinearMPC(AD, BD, Q, R, 0)
    with pytest.raises(InputError, match='u_min must be <= u_max'):
        LinearMPC(AD, BD, Q, R, 10, u_min=[1.0], u_max=[-1.0])
    with pytest.raises(DimensionError, match='x_min'):
        LinearMPC(AD, BD, Q, R, 10, x_min=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match='R must be positive definite'):
        LinearMPC(AD, BD, Q, [[0.0]], 10)
    with pytest.raises(InputError, match='R_delta must be positive semidefinite'):
        LinearMPC(AD, BD, Q, R, 10, R_delta=[[-1.0]])
    mpc = LinearMPC(AD, BD, Q, R, 10)
    with pytest.raises(InputError, match='x0 must be finite'):
        mpc.solve([np.nan, 0.0])
    with pytest.raises(DimensionError, match='x0 has 3 values'):
        mpc.solve([0.0, 0.0, 0.0])
