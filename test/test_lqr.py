"""LQR (2.30)-(2.32): closed forms, an independent Riccati solution, and the checks."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from robolab_ros.control import lti
from robolab_ros.control.lqr import (NotDetectableError, NotStabilizableError, dlqr, lqr)
from robolab_ros.errors import DimensionError, InputError

A_DI = np.array([[0.0, 1.0], [0.0, 0.0]])
B_DI = np.array([[0.0], [1.0]])


@pytest.mark.parametrize('q1, q2, r', [(1.0, 0.0, 1.0), (4.0, 1.0, 0.5), (100.0, 3.0, 0.01),
                                       (0.2, 10.0, 7.0)])
def test_double_integrator_closed_form(q1, q2, r):
    # P = [[p1, p2], [p2, p3]] in (2.32) with A = [[0,1],[0,0]], B = [0;1], Q = diag(q1, q2):
    #   (1,1): q1 - p2^2/r = 0            -> p2 = sqrt(q1 r)
    #   (2,2): 2 p2 + q2 - p3^2/r = 0     -> p3 = sqrt(r (2 p2 + q2))
    #   (1,2): p1 - p2 p3 / r = 0         -> p1 = p2 p3 / r
    # K = R^-1 B' P = [p2, p3] / r = [sqrt(q1/r), sqrt(2 sqrt(q1/r) + q2/r)]
    res = lqr(A_DI, B_DI, np.diag([q1, q2]), [[r]])
    k1 = math.sqrt(q1 / r)
    k2 = math.sqrt(2 * math.sqrt(q1 / r) + q2 / r)
    assert np.allclose(res.K, [[k1, k2]], rtol=1e-9)
    p2 = math.sqrt(q1 * r)
    p3 = math.sqrt(r * (2 * p2 + q2))
    assert np.allclose(res.P, [[p2 * p3 / r, p2], [p2, p3]], rtol=1e-9)
    # closed loop s^2 + k2 s + k1: its roots
    assert np.allclose(np.sort_complex(res.closed_loop_eigenvalues),
                       np.sort_complex(np.roots([1.0, k2, k1])), rtol=1e-9)
    assert res.success and res.residual < 1e-10
    assert np.allclose(res.P, solve_continuous_are(A_DI, B_DI, np.diag([q1, q2]), [[r]]))


def _hamiltonian_care(A, B, Q, R):
    """Stabilising CARE solution from the stable invariant subspace of the Hamiltonian."""
    n = A.shape[0]
    H = np.block([[A, -B @ np.linalg.solve(R, B.T)], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    Vs = V[:, w.real < 0]
    X1, X2 = Vs[:n], Vs[n:]
    return np.real(X2 @ np.linalg.inv(X1))


def test_random_systems_match_hamiltonian_solution_and_are_optimal():
    rng = np.random.default_rng(11)
    for n, m in ((2, 1), (4, 1), (4, 2), (6, 3)):
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, m))
        G = rng.standard_normal((n, n))
        Q = G @ G.T + 0.1 * np.eye(n)
        H = rng.standard_normal((m, m))
        R = H @ H.T + 0.5 * np.eye(m)
        res = lqr(A, B, Q, R)
        P_ref = _hamiltonian_care(A, B, Q, R)
        assert np.allclose(res.P, P_ref, rtol=1e-7, atol=1e-9)
        assert np.allclose(res.K, np.linalg.solve(R, B.T @ P_ref), rtol=1e-7, atol=1e-9)
        assert np.all(res.closed_loop_eigenvalues.real < 0)
        assert np.allclose(np.sort_complex(res.closed_loop_eigenvalues),
                           np.sort_complex(np.linalg.eigvals(A - B @ res.K)))
        # optimality: x0' P x0 is the cost (2.31) of u = -K x, and any other stabilising
        # gain costs more; the cost of a gain F solves a Lyapunov equation
        x0 = rng.standard_normal(n)

        def cost(F):
            Acl = A - B @ F
            M = Q + F.T @ R @ F
            X = np.linalg.solve(np.kron(np.eye(n), Acl.T) + np.kron(Acl.T, np.eye(n)),
                                -M.reshape(-1)).reshape(n, n)
            return x0 @ X @ x0

        assert cost(res.K) == pytest.approx(x0 @ res.P @ x0, rel=1e-8)
        for _ in range(5):
            F = res.K + 0.05 * rng.standard_normal(res.K.shape)
            if np.all(np.linalg.eigvals(A - B @ F).real < 0):
                assert cost(F) > cost(res.K)


def test_dlqr_matches_riccati_iteration_and_continuous_limit():
    dt = 0.01
    Ad, Bd = lti.StateSpace(A_DI, B_DI).discretize(dt)
    Q, R = np.diag([1.0, 0.5]), np.array([[0.2]])
    res = dlqr(Ad, Bd, Q, R)
    P = Q.copy()                        # independent: iterate the Riccati difference equation
    for _ in range(200000):
        K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
        P_new = Q + Ad.T @ P @ (Ad - Bd @ K)
        if np.max(np.abs(P_new - P)) < 1e-13:
            break
        P = P_new
    assert np.allclose(res.P, P_new, rtol=1e-8)
    assert np.allclose(res.K, K, rtol=1e-8)
    assert np.all(np.abs(res.closed_loop_eigenvalues) < 1) and res.success
    # J = sum (x'Qx + u'Ru) approximates (1/dt) int (...) dt: K_d -> K_c as dt -> 0
    Kc = lqr(A_DI, B_DI, Q, R).K
    Kd_small = dlqr(*lti.StateSpace(A_DI, B_DI).discretize(1e-4), Q * 1e-4, R * 1e-4).K
    assert np.allclose(Kd_small, Kc, rtol=1e-3)


def test_stabilisability_and_detectability_pbh():
    # an unstable mode the input cannot reach
    A = np.diag([1.0, -1.0])
    with pytest.raises(NotStabilizableError, match='not stabilisable'):
        lqr(A, [[0.0], [1.0]], np.eye(2), [[1.0]])
    # an uncontrollable but stable mode is fine
    res = lqr(A, [[1.0], [0.0]], np.eye(2), [[1.0]])
    assert np.all(res.closed_loop_eigenvalues.real < 0)
    # an unstable mode the cost does not see
    with pytest.raises(NotDetectableError, match='not detectable'):
        lqr(A, np.eye(2), np.diag([0.0, 1.0]), np.eye(2))
    # a marginal (imaginary-axis) mode invisible to Q: the double integrator with Q = 0
    with pytest.raises(NotDetectableError):
        lqr(A_DI, B_DI, np.zeros((2, 2)), [[1.0]])
    # Q only on position is enough (position observes velocity through the dynamics)
    assert lqr(A_DI, B_DI, np.diag([1.0, 0.0]), [[1.0]]).success
    # discrete: a mode on the unit circle, unreachable
    with pytest.raises(NotStabilizableError, match='unit circle'):
        dlqr(np.diag([1.0, 0.5]), [[0.0], [1.0]], np.eye(2), [[1.0]])


def test_weight_and_shape_errors():
    with pytest.raises(InputError, match='Q must be symmetric'):
        lqr(A_DI, B_DI, [[1.0, 0.5], [0.0, 1.0]], [[1.0]])
    with pytest.raises(InputError, match='Q must be positive semidefinite'):
        lqr(A_DI, B_DI, np.diag([1.0, -0.1]), [[1.0]])
    with pytest.raises(InputError, match='R must be positive definite'):
        lqr(A_DI, B_DI, np.eye(2), [[0.0]])
    with pytest.raises(InputError, match='R must be symmetric'):
        lqr(A_DI, np.eye(2), np.eye(2), [[1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(DimensionError, match=r'Q has shape \(3, 3\); expected \(2, 2\)'):
        lqr(A_DI, B_DI, np.eye(3), [[1.0]])
    with pytest.raises(DimensionError, match='B has shape'):
        lqr(A_DI, np.ones((3, 1)), np.eye(2), [[1.0]])
    with pytest.raises(InputError, match='finite'):
        lqr(A_DI, B_DI, np.eye(2) * np.nan, [[1.0]])
