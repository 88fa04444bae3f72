"""Dynamics (6.1)-(6.9): the 2-DoF Lagrangian model against pinocchio, and the main loop."""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dynamics import ArmSimulator, forward_dynamics, simulate
from robolab_ros.manipulator.planar import (Planar2DofParams, planar_coriolis,
                                            planar_coriolis_matrix, planar_energy,
                                            planar_forward_dynamics, planar_gravity,
                                            planar_inverse_dynamics, planar_jacobian,
                                            planar_mass_matrix)

P = Planar2DofParams()


def test_closed_form_equals_pinocchio_on_the_urdf(arm2):
    """M (CRBA), C qd and C (Coriolis matrix), G, RNEA, ABA: all to 1e-9."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        qd, qdd, tau = rng.normal(scale=3.0, size=(3, 2))
        np.testing.assert_allclose(planar_mass_matrix(q), arm2.mass_matrix(q), atol=1e-9)
        np.testing.assert_allclose(planar_gravity(q), arm2.gravity(q), atol=1e-9)
        np.testing.assert_allclose(planar_coriolis(q, qd) + planar_gravity(q),
                                   arm2.nonlinear_effects(q, qd), atol=1e-9)
        np.testing.assert_allclose(planar_coriolis_matrix(q, qd), arm2.coriolis_matrix(q, qd),
                                   atol=1e-9)
        np.testing.assert_allclose(planar_inverse_dynamics(q, qd, qdd), arm2.rnea(q, qd, qdd),
                                   atol=1e-9)
        np.testing.assert_allclose(planar_forward_dynamics(q, qd, tau), arm2.aba(q, qd, tau),
                                   atol=1e-9)
        assert planar_energy(q, qd) == pytest.approx(
            arm2.kinetic_energy(q, qd) + arm2.potential_energy(q), abs=1e-9)


def test_mass_matrix_from_point_mass_kinetic_energy():
    """Notes' model (i1 = i2 = 0): T = 1/2 m1 |v1|^2 + 1/2 m2 |v2|^2 => M = sum m J_i^T J_i."""
    p = Planar2DofParams(i1=0.0, i2=0.0, l1=0.7, l2=0.3, m1=1.5, m2=0.8)
    q = np.array([0.4, -1.2])
    J1 = np.array([[-p.l1 * np.sin(q[0]), 0.0], [p.l1 * np.cos(q[0]), 0.0]])
    J2 = planar_jacobian(q, p)
    np.testing.assert_allclose(planar_mass_matrix(q, p), p.m1 * J1.T @ J1 + p.m2 * J2.T @ J2,
                               atol=1e-14)
    # dM/dt - 2C is skew-symmetric (so qd^T (dM/dt - 2C) qd = 0: passivity)
    qd = np.array([0.7, -0.3])
    h = 1e-6
    Mdot = (planar_mass_matrix(q + h * qd, p) - planar_mass_matrix(q - h * qd, p)) / (2 * h)
    S = Mdot - 2 * planar_coriolis_matrix(q, qd, p)
    np.testing.assert_allclose(S, -S.T, atol=1e-8)


def test_gravity_holds_the_arm_still(arm2):
    """tau = G(q) keeps the arm at rest: qdd = 0 (6.8)."""
    q = np.array([0.6, -0.9])
    np.testing.assert_allclose(planar_forward_dynamics(q, [0, 0], planar_gravity(q)), 0,
                               atol=1e-12)
    sim = ArmSimulator(lambda q_, qd_, tau: arm2.aba(q_, qd_, tau), q)
    for _ in range(100):
        sim.update(arm2.gravity(sim.q), 1e-3)
    np.testing.assert_allclose(sim.q, q, atol=1e-9)


def _planar_accel(q, qd, tau):
    return planar_forward_dynamics(q, qd, tau)


def test_rk4_keeps_energy_over_10_s_at_1_ms():
    q0, qd0 = np.array([0.3, 0.5]), np.array([1.0, -0.5])
    E0 = planar_energy(q0, qd0)
    res = simulate(_planar_accel, q0, qd0, dt=1e-3, duration=10.0, method='rk4')
    assert res.q.shape == (10001, 2) and res.t[-1] == pytest.approx(10.0)
    E = np.array([planar_energy(q, qd) for q, qd in zip(res.q[::50], res.qd[::50])])
    assert np.abs(E - E0).max() / abs(E0) <= 1e-6
    # the arm really swung: a large range of motion, speeds well above the start
    assert np.ptp(res.q[:, 0]) > 1.0 and np.abs(res.qd).max() > 3.0


def test_semi_implicit_euler_is_first_order_and_rk4_fourth():
    q0, qd0 = np.array([0.3, 0.5]), np.array([1.0, -0.5])
    E0 = planar_energy(q0, qd0)

    def drift(method, dt):
        res = simulate(_planar_accel, q0, qd0, dt=dt, duration=1.0, method=method)
        return max(abs(planar_energy(q, qd) - E0) for q, qd in zip(res.q, res.qd)) / abs(E0)

    e1, e2 = drift('semi_implicit_euler', 2e-3), drift('semi_implicit_euler', 1e-3)
    assert 1.6 < e1 / e2 < 2.5
    r1, r2 = drift('rk4', 2e-2), drift('rk4', 1e-2)
    assert 10.0 < r1 / r2 < 25.0
    assert r2 < e2


def test_closed_form_and_pinocchio_simulations_agree(arm2):
    q0, qd0 = np.array([-0.4, 1.1]), np.array([0.0, 2.0])
    a = simulate(_planar_accel, q0, qd0, dt=1e-3, duration=1.0)
    b = simulate(lambda q, qd, tau: arm2.aba(q, qd, tau), q0, qd0, dt=1e-3, duration=1.0)
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)


def test_iiwa_free_fall_energy_through_aba(iiwa):
    """URDF robot through pinocchio (ABA), without the URDF's joint damping: energy kept."""
    q0 = np.array([0.2, 0.8, -0.3, -1.0, 0.4, 0.6, 0.1])
    E0 = iiwa.kinetic_energy(q0, np.zeros(7)) + iiwa.potential_energy(q0)
    res = simulate(lambda q, qd, tau: iiwa.aba(q, qd, tau), q0, np.zeros(7), dt=1e-3,
                   duration=0.3)
    E1 = iiwa.kinetic_energy(res.q[-1], res.qd[-1]) + iiwa.potential_energy(res.q[-1])
    assert abs(E1 - E0) / abs(E0) < 1e-7
    assert iiwa.kinetic_energy(res.q[-1], res.qd[-1]) > 1.0  # it fell


def test_forward_dynamics_with_endpoint_force(iiwa):
    """(6.8) qdd = M^-1 (tau - C qd - G - J^T F)."""
    rng = np.random.default_rng(4)
    q = iiwa.random_configuration(rng)
    qd, tau = rng.normal(size=(2, 7))
    F = rng.normal(size=6)
    J = iiwa.jacobian(q)
    qdd = forward_dynamics(iiwa, q, qd, tau, F)
    np.testing.assert_allclose(iiwa.mass_matrix(q) @ qdd + iiwa.nonlinear_effects(q, qd),
                               tau - J.T @ F, atol=1e-9)
    np.testing.assert_allclose(forward_dynamics(iiwa, q, qd, tau, F[:3]),
                               forward_dynamics(iiwa, q, qd, tau, np.r_[F[:3], 0, 0, 0]))
    np.testing.assert_allclose(forward_dynamics(iiwa, q, qd, tau), iiwa.aba(q, qd, tau))
    with pytest.raises(DimensionError, match='f_ext'):
        forward_dynamics(iiwa, q, qd, tau, np.zeros(4))


def test_simulator_reset_update_and_errors():
    sim = ArmSimulator(_planar_accel, [0.1, 0.2], [0.0, 0.0], method='semi_implicit_euler')
    q1, _ = sim.update(np.zeros(2), 0.01)
    assert sim.t == pytest.approx(0.01) and not np.allclose(q1, [0.1, 0.2])
    sim.reset()
    np.testing.assert_array_equal(sim.q, [0.1, 0.2])
    assert sim.t == 0.0
    sim.reset(q0=[0.5, 0.5])
    np.testing.assert_array_equal(sim.q, [0.5, 0.5])
    with pytest.raises(InputError, match='dt'):
        sim.update(np.zeros(2), 0.0)
    with pytest.raises(DimensionError, match='tau'):
        sim.update(np.zeros(3), 0.01)
    with pytest.raises(InputError, match='method'):
        ArmSimulator(_planar_accel, [0, 0], method='euler')
    with pytest.raises(InputError, match='at least one step'):
        simulate(_planar_accel, [0, 0], [0, 0], dt=0.1, duration=0.01)
