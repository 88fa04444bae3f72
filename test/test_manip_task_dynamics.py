"""Task-space dynamics (6.6)-(6.14): impedance, Jbar, dynamic null spaces, causality filters."""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dynamics import simulate
from robolab_ros.manipulator.planar import (planar_fk, planar_forward_dynamics, planar_gravity,
                                            planar_jacobian)
from robolab_ros.manipulator.task_dynamics import (Admittance, Impedance,
                                                   alternative_null_space_torque,
                                                   alternative_task_priority_torque,
                                                   cartesian_impedance_force,
                                                   dynamic_null_space_projector,
                                                   dynamic_task_priority_torque,
                                                   dynamically_consistent_inverse,
                                                   task_space_inertia, task_torque)


def test_cartesian_impedance_force_6_7():
    K, D = np.array([100.0, 200.0, 300.0]), 10.0
    F = cartesian_impedance_force([1, 1, 1], [0.9, 1.0, 1.2], [0.1, 0.0, -0.1], K, D)
    np.testing.assert_allclose(F, [100 * 0.1 - 1.0, 0.0, 300 * -0.2 + 1.0])
    np.testing.assert_allclose(cartesian_impedance_force([1, 2], [1, 2], [0, 0], 50.0, 5.0), 0)
    Kf = np.array([[10.0, 1.0], [1.0, 20.0]])
    np.testing.assert_allclose(cartesian_impedance_force([1, 0], [0, 0], [0, 0], Kf, 0.0),
                               [10.0, 1.0])
    with pytest.raises(DimensionError):
        cartesian_impedance_force([1, 0, 0], [0, 0], [0, 0], 1.0, 1.0)
    with pytest.raises(DimensionError, match='K'):
        cartesian_impedance_force([1, 0], [0, 0], [0, 0], np.ones(3), 1.0)


def test_dynamically_consistent_inverse_6_13(iiwa):
    rng = np.random.default_rng(0)
    q = iiwa.random_configuration(rng)
    M, J = iiwa.mass_matrix(q), iiwa.jacobian(q)
    Jbar = dynamically_consistent_inverse(J, M)
    np.testing.assert_allclose(J @ Jbar, np.eye(6), atol=1e-9)
    Lam = task_space_inertia(J, M)
    np.testing.assert_allclose(Jbar, np.linalg.solve(M, J.T) @ Lam, atol=1e-9)
    # the notes' formulas literally (well-conditioned here): the same matrices
    MiJT = np.linalg.solve(M, J.T)
    literal = MiJT @ np.linalg.inv(J @ MiJT)
    np.testing.assert_allclose(Jbar, literal, atol=1e-9)
    np.testing.assert_allclose(dynamic_null_space_projector(J, M), np.eye(7) - J.T @ literal.T,
                               atol=1e-9)
    Jp = np.linalg.pinv(J)
    MP = M @ (np.eye(7) - Jp @ J)
    tau_n = rng.normal(size=7)
    np.testing.assert_allclose(alternative_null_space_torque(J, M, tau_n),
                               MP @ np.linalg.pinv(MP, rcond=1e-10) @ tau_n, atol=1e-9)
    # with M = I it is the pseudo-inverse (4.10)
    np.testing.assert_allclose(dynamically_consistent_inverse(J, np.eye(7)), np.linalg.pinv(J),
                               atol=1e-9)


@pytest.mark.parametrize('rows', [slice(0, 3), slice(0, 6)])
def test_null_space_torques_cause_no_endpoint_acceleration(iiwa, rows):
    """(6.12) and (6.14): adding tau_null changes qdd only inside the endpoint null space.

    Through pinocchio's ABA: the endpoint acceleration is J qdd + Jdot qd, so the change is
    J (qdd(tau + tau_null) - qdd(tau)).
    """
    rng = np.random.default_rng(1)
    for _ in range(12):
        q = iiwa.random_configuration(rng)
        v = rng.normal(size=7)
        M, J = iiwa.mass_matrix(q), iiwa.jacobian(q)[rows]
        F = rng.normal(size=J.shape[0]) * 10
        tau_n = rng.normal(size=7) * 10
        base = task_torque(J, F) + iiwa.gravity(q)
        qdd0 = iiwa.aba(q, v, base)
        for tau in (dynamic_task_priority_torque(J, M, F, tau_n) + iiwa.gravity(q),
                    alternative_task_priority_torque(J, M, F, tau_n) + iiwa.gravity(q)):
            dqdd = iiwa.aba(q, v, tau) - qdd0
            assert np.abs(J @ dqdd).max() <= 1e-9
            assert np.linalg.norm(dqdd) > 1e-3  # the null-space torque does move the arm
        # the null-space torques themselves
        Nt = dynamic_null_space_projector(J, M)
        np.testing.assert_allclose(J @ np.linalg.solve(M, Nt @ tau_n), 0, atol=1e-9)
        alt = alternative_null_space_torque(J, M, tau_n)
        np.testing.assert_allclose(J @ np.linalg.solve(M, alt), 0, atol=1e-9)


def test_impedance_control_brings_planar_arm_to_reference():
    """(6.6)-(6.8) closed loop: tau = J^T F + G with F = K (x_r - x) - D xdot."""
    x_r = np.array([0.3, 0.5])
    K, D = 200.0, 30.0

    def controller(t, q, qd):
        J = planar_jacobian(q)
        F = cartesian_impedance_force(x_r, planar_fk(q), J @ qd, K, D)
        return task_torque(J, F, planar_gravity(q))

    res = simulate(planar_forward_dynamics, [0.2, 1.0], [0.0, 0.0], dt=1e-3, duration=3.0,
                   controller=controller)
    np.testing.assert_allclose(planar_fk(res.q[-1]), x_r, atol=1e-4)
    assert np.abs(res.qd[-1]).max() < 1e-3


def test_admittance_6_11_and_impedance_6_10():
    D = 4.0
    adm = Admittance(stiffness=0.0, damping=D)
    x_prev = adm.x.copy()
    for F in (2.0, -1.0, 0.5):
        x = adm.update([F], 0.01)
        np.testing.assert_allclose((x - x_prev) / 0.01, F / D, atol=1e-12)  # xdot = F / D
        x_prev = x
    imp = Impedance(stiffness=0.0, damping=D)
    for k in range(1, 5):
        F = imp.update([0.02 * k], 0.01)  # ramp at 2 m/s
        np.testing.assert_allclose(F, D * 2.0, atol=1e-12)  # F = D xdot


def test_impedance_and_admittance_are_inverse_filters():
    """Same law F = M xdd + D xd + K (x - x0): force -> admittance -> impedance -> force."""
    params = dict(stiffness=[50.0, 80.0], damping=[5.0, 2.0], mass=[1.0, 0.5],
                  x_rest=[0.1, -0.2])
    adm, imp = Admittance(**params), Impedance(**params)
    rng = np.random.default_rng(2)
    forces = rng.normal(size=(300, 2))
    for F in forces:
        x = adm.update(F, 1e-3)
        np.testing.assert_allclose(imp.update(x, 1e-3), F, atol=1e-9)
    # a constant force settles at x0 + K^-1 F (the spring), causality aside
    adm.reset()
    for _ in range(2000):
        x = adm.update([5.0, 8.0], 1e-2)
    np.testing.assert_allclose(x, [0.1 + 5.0 / 50.0, -0.2 + 8.0 / 80.0], atol=1e-6)
    adm.reset()
    np.testing.assert_array_equal(adm.x, [0.1, -0.2])


def test_filter_errors():
    with pytest.raises(InputError, match='positive semi-definite'):
        Impedance(stiffness=-1.0, damping=1.0)
    with pytest.raises(InputError, match='dt'):
        Impedance(1.0, 1.0).update([0.0], 0.0)
    with pytest.raises(DimensionError, match='x has shape'):
        Impedance(1.0, 1.0).update([0.0, 1.0], 0.01)
    with pytest.raises(InputError, match='singular'):
        Admittance(0.0, 0.0).update([1.0], 0.01)
    with pytest.raises(DimensionError, match='M'):
        dynamically_consistent_inverse(np.ones((3, 7)), np.eye(6))
    with pytest.raises(InputError, match='positive definite'):
        dynamically_consistent_inverse(np.ones((3, 7)), -np.eye(7))
