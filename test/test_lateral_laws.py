"""The 'lqr' and 'mpc' laws of the lateral controller (10.6)-(10.13) against independent
references: scipy's discretisation and discrete Riccati solver, the closed-form steady state
of cornering (9.53), the unconstrained MPC equal to the LQR of its cost, and the solver work
of warm against cold starts on one sequence of problems."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.signal import cont2discrete

from robolab_ros.errors import InputError
from robolab_ros.vehicle.bicycle import (PASSENGER_CAR, RACECAR, error_model_lpv,
                                         steady_state_sideslip, steady_state_steer)
from robolab_ros.vehicle.lateral import (LateralLQR, LateralLQRParams, LateralMPC,
                                         LateralMPCParams, discrete_error_model,
                                         error_model_steady_state)

DT = 0.02
Q, R = (4.0, 0.0, 1.0, 0.0), 1.0


def scipy_discrete(p, u, dt=DT):
    A, B1, B2 = error_model_lpv(p).matrices(u)
    Ad, Bd, *_ = cont2discrete((A, np.hstack([B1, B2]), np.eye(4), np.zeros((4, 2))), dt,
                               method='zoh')
    return Ad, Bd[:, :1], Bd[:, 1:]


def test_discrete_error_model_is_scipys_zero_order_hold():
    for u in (0.5, 2.0, 3.0):
        for ours, ref in zip(discrete_error_model(RACECAR, u, DT), scipy_discrete(RACECAR, u)):
            np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12)


def test_discrete_lqr_gain_is_scipys_riccati_and_stabilises_between_grid_speeds():
    speeds = (0.5, 1.0, 2.0, 3.0)
    ctl = LateralLQR(RACECAR, LateralLQRParams(q=Q, r=R, speeds=speeds, dt=DT))
    Qm, Rm = np.diag(Q), np.array([[R]])
    for u, K in zip(speeds, ctl.gains):
        Ad, Bd, _ = scipy_discrete(RACECAR, u)
        P = solve_discrete_are(Ad, Bd, Qm, Rm)
        K_ref = np.linalg.solve(Rm + Bd.T @ P @ Bd, Bd.T @ P @ Ad).ravel()
        np.testing.assert_allclose(K, K_ref, rtol=1e-7)
    # the interpolated gain keeps the sampled loop stable over the whole range
    for u in np.linspace(0.5, 3.0, 26):
        Ad, Bd, _ = scipy_discrete(RACECAR, u)
        rho = np.abs(np.linalg.eigvals(Ad - Bd @ ctl.gain(u)[None, :])).max()
        assert rho < 0.99, (u, rho)


def test_steady_state_of_the_error_model_is_9_53_and_the_sideslip():
    for p, u, Rad in ((RACECAR, 2.0, 2.0), (RACECAR, 1.0, -3.0), (PASSENGER_CAR, 25.0, 200.0)):
        A, B1, B2 = error_model_lpv(p).matrices(u)
        x_ss, d_ss = error_model_steady_state(A, B1, B2, u / Rad)
        assert d_ss == pytest.approx(steady_state_steer(p, Rad, u), rel=1e-9)
        # the CoG moves along the path: heading error = -sideslip, no rates
        np.testing.assert_allclose(x_ss, [0.0, 0.0, -steady_state_sideslip(p, Rad, u), 0.0],
                                   atol=1e-12)


def simulate(law, p, u, kappa, x0, steps, dt=DT):
    """The sampled error model under ``law``: states and commands."""
    Ad, Bd, Ed = scipy_discrete(p, u, dt)
    x, xs, cmds = np.asarray(x0, float), [], []
    for _ in range(steps):
        cmd = law.update(*x, kappa, u)
        cmds.append(cmd)
        x = Ad @ x + Bd[:, 0] * cmd.delta + Ed[:, 0] * u * kappa
        xs.append(x)
    return np.array(xs), cmds


def test_discrete_lqr_holds_a_circle_with_zero_lateral_error():
    u, Rad = 2.0, 2.0
    ctl = LateralLQR(RACECAR, LateralLQRParams(q=Q, r=R, speeds=(1.0, 2.0, 3.0), dt=DT))
    xs, cmds = simulate(ctl, RACECAR, u, 1 / Rad, (0.1, 0.0, 0.05, 0.0), 500)
    assert abs(xs[-1, 0]) < 1e-6
    assert xs[-1, 2] == pytest.approx(-steady_state_sideslip(RACECAR, Rad, u), abs=1e-6)
    assert cmds[-1].delta == pytest.approx(steady_state_steer(RACECAR, Rad, u), abs=1e-6)


def mpc_params(**kw):
    return LateralMPCParams(**dict(dict(q=Q, r=R, r_rate=0.5, horizon=25, dt=DT,
                                        max_steer=0.6, max_steer_rate=2.0,
                                        speeds=(1.0, 2.0, 3.0)), **kw))


def test_unconstrained_mpc_is_the_lqr_of_its_cost():
    """Far from the limits the MPC's first move is the infinite-horizon discrete LQR of the
    augmented (steering-rate) system, from scipy's Riccati solution."""
    p, u, kappa = RACECAR, 2.0, 0.3
    mpc = LateralMPC(p, mpc_params(max_steer=50.0, max_steer_rate=1e4))
    Ad, Bd, _ = scipy_discrete(p, u)
    Az = np.block([[Ad, Bd], [np.zeros((1, 4)), np.ones((1, 1))]])
    Bz = np.r_[Bd[:, 0], 1.0].reshape(5, 1)
    Qz, Rz = np.diag(np.r_[Q, R]), np.array([[0.5]])
    P = solve_discrete_are(Az, Bz, Qz, Rz)
    K = np.linalg.solve(Rz + Bz.T @ P @ Bz, Bz.T @ P @ Az).ravel()
    A, B1, B2 = error_model_lpv(p).matrices(u)
    x_ss, d_ss = error_model_steady_state(A, B1, B2, u * kappa)
    mpc.delta_prev = 0.05
    x = np.array([0.04, -0.02, 0.03, 0.1])
    cmd = mpc.update(*x, kappa, u)
    z_dev = np.r_[x - x_ss, 0.05 - d_ss]
    assert cmd.delta - 0.05 == pytest.approx(-K @ z_dev, abs=2e-4)
    assert cmd.delta_ff == pytest.approx(steady_state_steer(p, 1 / kappa, u), rel=1e-9)


def test_mpc_keeps_the_steering_and_rate_limits_and_holds_a_circle():
    u, Rad = 2.0, 2.0
    prm = mpc_params(max_steer=0.3, max_steer_rate=1.0)
    mpc = LateralMPC(RACECAR, prm)
    xs, cmds = simulate(mpc, RACECAR, u, 1 / Rad, (0.5, 0.0, -0.2, 0.0), 400)
    delta = np.array([c.delta for c in cmds])
    assert np.abs(delta).max() <= 0.3 + 1e-9
    assert np.abs(delta).max() > 0.3 - 1e-3, 'the limit is reached (the test bites)'
    steps = np.abs(np.diff(np.r_[0.0, delta]))
    assert steps.max() <= 1.0 * DT + 1e-9
    assert steps.max() > 1.0 * DT - 1e-4, 'the rate limit is reached'
    assert mpc.failures == 0
    assert abs(xs[-1, 0]) < 1e-3
    assert delta[-1] == pytest.approx(steady_state_steer(RACECAR, Rad, u), abs=1e-3)


def test_mpc_warm_start_cuts_the_solver_iterations():
    """The same sequence of problems (recorded from a warm closed loop on the lane change's
    curvatures) solved warm and cold: warm needs far fewer ADMM iterations."""
    u = 2.0
    Ad, Bd, Ed = scipy_discrete(RACECAR, u)
    recorder = LateralMPC(RACECAR, mpc_params())
    x, problems = np.array([0.2, 0.0, 0.1, 0.0]), []
    for k in range(300):
        kappa = (0.0, 0.5, -0.5, 0.0)[(k // 50) % 4]
        problems.append((recorder.delta_prev, (*x, kappa, u)))
        cmd = recorder.update(*x, kappa, u)
        x = Ad @ x + Bd[:, 0] * cmd.delta + Ed[:, 0] * u * kappa
    work = {}
    for warm in (True, False):
        mpc = LateralMPC(RACECAR, mpc_params(), warm_start=warm)
        iters = []
        for delta_prev, args in problems:
            mpc.delta_prev = delta_prev
            mpc.update(*args)
            iters.append(mpc.last_result.iterations)
        work[warm] = sum(iters)
    print(f'\nADMM iterations over {len(problems)} ticks: warm {work[True]}, cold {work[False]}')
    assert work[True] < 0.8 * work[False]


def test_bad_mpc_and_lqr_parameters_are_named():
    with pytest.raises(InputError, match='horizon'):
        LateralMPCParams(horizon=0)
    with pytest.raises(InputError, match='max_steer_rate'):
        LateralMPCParams(max_steer_rate=-1.0)
    with pytest.raises(InputError, match='q'):
        LateralMPCParams(q=(1.0, 2.0))
    with pytest.raises(InputError, match='dt'):
        LateralLQRParams(dt=-0.02)
    with pytest.raises(InputError, match='psi_e'):
        LateralMPC(RACECAR, mpc_params()).update(0.0, 0.0, math.nan, 0.0, 0.0, 2.0)
