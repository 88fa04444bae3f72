"""RobotModel (pinocchio wrapper): kinematics and dynamics invariants, errors, tool offset."""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import (IIWA_JOINTS, IIWA_TIP_FRAME, PLANAR_2DOF_JOINTS,
                                iiwa_urdf_path)

L1, L2 = 0.5, 0.4  # stated in the URDF's header




def _fd_jacobian(model, q, h=1e-6):
    """Central differences of fk: linear rows from the position, angular from R' R^T."""
    n = len(q)
    J = np.zeros((6, n))
    R0 = model.fk(q)[:3, :3]
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = h
        Tp, Tm = model.fk(q + dq), model.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R0.T
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


def test_attributes_from_urdf(iiwa, arm2):
    assert iiwa.joint_names == IIWA_JOINTS
    assert iiwa.nq == 7
    assert arm2.joint_names == PLANAR_2DOF_JOINTS
    for m in (iiwa, arm2):
        for arr in (m.lower, m.upper, m.velocity_limit, m.effort_limit):
            assert arr.shape == (m.nq,)
        assert np.all(m.lower < m.upper)
        assert np.all(m.velocity_limit > 0) and np.all(m.effort_limit > 0)
    np.testing.assert_allclose(arm2.upper, [np.pi, np.pi])
    np.testing.assert_allclose(iiwa.model.gravity.linear, [0, 0, -9.81])


def test_planar_fk_is_notes_4_3(arm2):
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, (50, 2)):
        T = arm2.fk(q)
        x = L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1])
        y = L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1])
        np.testing.assert_allclose(T[:3, 3], [x, 0.0, y], atol=1e-12)
        pts = arm2.joint_positions(q)
        np.testing.assert_allclose(pts[1], [L1 * np.cos(q[0]), 0, L1 * np.sin(q[0])],
                                   atol=1e-12)
        np.testing.assert_allclose(pts[2], T[:3, 3], atol=1e-12)


def test_jacobian_matches_finite_differences(iiwa):
    rng = np.random.default_rng(2)
    for q in iiwa.random_configuration(rng, 20):
        np.testing.assert_allclose(iiwa.jacobian(q), _fd_jacobian(iiwa, q), atol=1e-7)


def test_endpoint_state_is_fk_jacobian_and_drift_of_one_pass():
    """T and J against pinocchio's own single-purpose calls on a second data, Jdot qd
    against a central difference of J along qd."""
    import pinocchio as pin
    tool = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, tool_offset=[0.0, 0.02, 0.1])
    data = tool.model.createData()
    rng = np.random.default_rng(5)
    for q in tool.random_configuration(rng, 5):
        qd = rng.normal(size=7)
        pin.framesForwardKinematics(tool.model, data, q)
        T_ref = data.oMf[tool.tip_frame_id].homogeneous
        J_ref = pin.computeFrameJacobian(tool.model, data, q, tool.tip_frame_id,
                                         pin.LOCAL_WORLD_ALIGNED)
        T, J = tool.endpoint_state(q)
        np.testing.assert_allclose(T, T_ref, atol=1e-14)
        np.testing.assert_allclose(J, J_ref, atol=1e-14)
        T2, J2, jdq = tool.endpoint_state(q, qd)
        np.testing.assert_allclose(T2, T_ref, atol=1e-14)
        np.testing.assert_allclose(J2, J_ref, atol=1e-14)
        h = 1e-6
        Jdot = (tool.jacobian(q + h * qd) - tool.jacobian(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(jdq, Jdot @ qd, atol=1e-7)
    with pytest.raises(DimensionError, match='qd has length 6'):
        tool.endpoint_state(np.zeros(7), np.zeros(6))


def test_manipulability_gradient_from_the_kinematic_hessian():
    """Against central differences of w(q) = sqrt(det(J J^T)) of pinocchio's Jacobians, on
    the pinocchio Hessian path and on the closed-form fallback."""
    from robolab_ros.manipulator.task_priority import manipulability_gradient
    tool = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, tool_offset=[0.0, 0.02, 0.1])
    rng = np.random.default_rng(6)
    for q in tool.random_configuration(rng, 4):
        ref = manipulability_gradient(tool.jacobian, q)
        np.testing.assert_allclose(tool.manipulability_gradient(q), ref, atol=1e-8)
        assert tool._hessian_layout in ('raw', 'logical', False)
        layout, tool._hessian_layout = tool._hessian_layout, False
        np.testing.assert_allclose(tool.manipulability_gradient(q), ref, atol=1e-8)
        tool._hessian_layout = layout


def test_tool_offset_moves_endpoint_and_jacobian():
    off = np.array([0.01, -0.02, 0.1])
    plain = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
    tool = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, tool_offset=off)
    q = np.array([0.3, -0.5, 0.2, 1.1, -0.4, 0.7, 0.1])
    T0, T1 = plain.fk(q), tool.fk(q)
    np.testing.assert_allclose(T1[:3, :3], T0[:3, :3], atol=1e-14)
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3] + T0[:3, :3] @ off, atol=1e-14)
    J0, J1 = plain.jacobian(q), tool.jacobian(q)
    r = T0[:3, :3] @ off
    np.testing.assert_allclose(J1[3:], J0[3:], atol=1e-14)
    np.testing.assert_allclose(J1[:3], J0[:3] + np.cross(J0[3:].T, r).T, atol=1e-12)
    np.testing.assert_allclose(J1, _fd_jacobian(tool, q), atol=1e-7)
    np.testing.assert_allclose(tool.frame_pose(q, IIWA_TIP_FRAME), T0, atol=1e-14)


def test_dynamics_identities(iiwa):
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = iiwa.random_configuration(rng)
        v, a = rng.normal(size=(2, 7))
        M = iiwa.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        h = iiwa.nonlinear_effects(q, v)
        np.testing.assert_allclose(iiwa.rnea(q, v, a), M @ a + h, atol=1e-10)
        np.testing.assert_allclose(iiwa.nonlinear_effects(q, np.zeros(7)), iiwa.gravity(q),
                                   atol=1e-12)
        C = iiwa.coriolis_matrix(q, v)
        np.testing.assert_allclose(C @ v + iiwa.gravity(q), h, atol=1e-10)
        tau = rng.normal(size=7)
        np.testing.assert_allclose(iiwa.aba(q, v, tau), np.linalg.solve(M, tau - h),
                                   atol=1e-9)
        # dM/dt - 2C is skew-symmetric (passivity of the rigid-body model)
        eps = 1e-6
        Mdot = (iiwa.mass_matrix(q + eps * v) - iiwa.mass_matrix(q - eps * v)) / (2 * eps)
        S = Mdot - 2 * C
        np.testing.assert_allclose(S, -S.T, atol=1e-6)


def test_gravity_is_gradient_of_potential(arm2):
    """G = dV/dq with V = sum m g z of the point masses (2.0 kg at joint 2, 1.0 kg at tip)."""
    def potential(q):
        pts = arm2.joint_positions(q)
        return 9.81 * (2.0 * pts[1, 2] + 1.0 * pts[2, 2])
    q = np.array([0.4, -1.1])
    h = 1e-6
    grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(arm2.gravity(q), grad, atol=1e-7)


def test_reduced_model_and_joint_name_errors():
    keep = IIWA_JOINTS[:4]
    m = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=keep)
    full = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
    assert m.joint_names == keep and m.nq == 4
    q4 = np.array([0.2, 0.3, -0.4, 0.5])
    np.testing.assert_allclose(m.fk(q4), full.fk(np.r_[q4, 0, 0, 0]), atol=1e-14)
    with pytest.raises(InputError, match='nosuch'):
        RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=['nosuch'])
    with pytest.raises(InputError, match='URDF order'):
        RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME,
                             joint_names=[IIWA_JOINTS[1], IIWA_JOINTS[0]])
    with pytest.raises(InputError, match='no_frame'):
        RobotModel.from_urdf(iiwa_urdf_path(), 'no_frame')
    with pytest.raises(InputError):
        RobotModel.from_urdf('/nonexistent.urdf', 'tip')


def test_bad_q_is_rejected(iiwa):
    with pytest.raises(DimensionError, match=r"q has length 3; expected 7"):
        iiwa.fk(np.zeros(3))
    with pytest.raises(DimensionError, match=r"\bq\b.*\(2, 7\).*7"):
        iiwa.jacobian(np.zeros((2, 7)))
    with pytest.raises(InputError, match='q must be finite'):
        iiwa.mass_matrix([0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(DimensionError, match=r"v has length 6"):
        iiwa.nonlinear_effects(np.zeros(7), np.zeros(6))
    with pytest.raises(InputError, match='tau must be finite'):
        iiwa.aba(np.zeros(7), np.zeros(7), [np.inf] + [0] * 6)
    with pytest.raises(InputError, match='q must be finite'):
        iiwa.fk([1e308, 1e308, 0, 0, np.nan, 0, 0])
    # a finite q whose sum overflows passes the full check
    assert np.isfinite(iiwa.gravity([1e308, 1e308, 0, 0, 0, 0, 0])).all()
    with pytest.raises(InputError, match='nosuch'):
        iiwa.frame_pose(np.zeros(7), 'nosuch')
    with pytest.raises(DimensionError, match='tool_offset'):
        RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, tool_offset=[0, 1])
