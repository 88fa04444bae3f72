"""F = J^-T tau (4.9): the endpoint wrench from joint torques, against independent references.

- pinocchio's RNEA with an external force on the tool's joint (``fext``): the torques a
  known wrench makes, with the arm moving, recovered by the estimate's full inverse dynamics;
- the notes' closed-form Jacobian of the planar 2-DoF arm (4.5) and tau = J^T F (4.8);
- numpy's least squares for the redundant 7-DoF arm, where J^T is tall (4.11);
- the damped normal equations (4.14) at a singular configuration;
- the PyBullet plant itself: the servo torques of an arm held against a push, and its wrist
  sensor, give the same wrench (sign, frame and reference point of the force laws' F_m).
"""

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from robolab_ros.control.endpoint_control import wrench_on_environment
from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.inverses import DLSParams
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.manipulator.planar import planar_jacobian
from robolab_ros.manipulator.wrench import (endpoint_wrench_from_torques,
                                            wrench_from_joint_torques)
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, IIWA_TOOL_DOWN, iiwa_urdf_path

TOOL = [0.0, 0.0, 0.07]


@pytest.fixture(scope='module')
def iiwa_tool():
    return RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS,
                                tool_offset=TOOL)


def _rnea_with_wrench_on_tool(q, v, a, f_env, m_env, tool):
    """tau of pinocchio's RNEA with the wrench (f_env N, m_env N m about the tool point,
    world axes) that the environment exerts on the tool, built with pinocchio alone."""
    model = pin.buildModelFromUrdf(iiwa_urdf_path())
    data = model.createData()
    jid = model.getJointId('lbr_iiwa_joint_7')
    pin.forwardKinematics(model, data, q)
    oMi = data.oMi[jid]
    p_tool = oMi.act(np.array(tool))
    at_tool = pin.Force(np.asarray(f_env, float), np.asarray(m_env, float))
    in_world = pin.SE3(np.eye(3), p_tool).act(at_tool)            # about the world origin
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[jid] = oMi.actInv(in_world)                                # in the joint's frame
    return pin.rnea(model, data, q, v, a, fext)


def test_recovers_the_wrench_pinocchio_applies_with_the_arm_moving(iiwa_tool):
    rng = np.random.default_rng(49)
    worst = 0.0
    for _ in range(20):
        q = iiwa_tool.random_configuration(rng) * 0.8
        v, a = rng.uniform(-1.0, 1.0, 7), rng.uniform(-3.0, 3.0, 7)
        f_env, m_env = rng.uniform(-20.0, 20.0, 3), rng.uniform(-2.0, 2.0, 3)
        tau = _rnea_with_wrench_on_tool(q, v, a, f_env, m_env, TOOL)
        est = endpoint_wrench_from_torques(iiwa_tool, q, tau, v, a)
        if est.sigma_min < 0.05:              # damped near a singularity: tested below
            continue
        # the wrench the endpoint exerts on the environment: the reaction
        err = np.abs(est.wrench + np.concatenate([f_env, m_env])).max()
        worst = max(worst, err)
        np.testing.assert_allclose(est.residual, 0.0, atol=1e-9)
        assert est.damping == 0.0
    print(f'(4.9) against pinocchio rnea with fext: worst error {worst:.2e} N / N m')
    assert worst < 1e-9


def test_quasi_static_and_velocity_terms(iiwa_tool):
    """Without qd the model torque is G(q); with qd (no qdd) C(q, qd) qd + G(q): at rest the
    two agree, in motion only the second recovers the wrench (qdd = 0)."""
    q = np.array(IIWA_TOOL_DOWN)
    F = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
    tau_rest = _rnea_with_wrench_on_tool(q, np.zeros(7), np.zeros(7), -F[:3], -F[3:], TOOL)
    np.testing.assert_allclose(endpoint_wrench_from_torques(iiwa_tool, q, tau_rest).wrench, F,
                               atol=1e-9)
    v = np.full(7, 0.8)
    tau_moving = _rnea_with_wrench_on_tool(q, v, np.zeros(7), -F[:3], -F[3:], TOOL)
    np.testing.assert_allclose(endpoint_wrench_from_torques(iiwa_tool, q, tau_moving, v).wrench,
                               F, atol=1e-9)
    quasi = endpoint_wrench_from_torques(iiwa_tool, q, tau_moving).wrench
    assert np.abs(quasi - F).max() > 0.1          # C qd matters at 0.8 rad/s


def test_planar_arm_closed_form(arm2):
    """The notes' arm: tau = G + J^T F with J of (4.5) in closed form (the notes' y is the
    URDF's z: the arm moves in the x-z plane). Two joints cannot tell a force from a moment,
    so the planar force comes back from the two rows of its task; the whole wrench is the
    minimum-norm one, whose torques are the same."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(-2.5, 2.5, 2)
        if abs(np.sin(q[1])) < 0.2:
            continue
        F_xy = rng.uniform(-5.0, 5.0, 2)
        tau = arm2.gravity(q) + planar_jacobian(q).T @ F_xy              # (4.8)
        J = arm2.jacobian(q)
        est = wrench_from_joint_torques(J[[0, 2]], tau - arm2.gravity(q))
        np.testing.assert_allclose(est.wrench, F_xy, atol=1e-9)
        full = endpoint_wrench_from_torques(arm2, q, tau)
        np.testing.assert_allclose(J.T @ full.wrench, tau - arm2.gravity(q), atol=1e-9)
        np.testing.assert_allclose(full.wrench, np.linalg.pinv(J.T) @ (tau - arm2.gravity(q)),
                                   atol=1e-9)


def test_redundant_arm_least_squares_and_null_space_residual(iiwa_tool):
    """7 joints, 6 wrench components: a null-space torque (J n = 0) cannot come from an
    endpoint wrench; the estimate is numpy's least-squares solution of J^T F = tau_ext and
    the null-space torque is the residual."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = iiwa_tool.random_configuration(rng) * 0.8
        J = iiwa_tool.jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue
        F = rng.uniform(-10.0, 10.0, 6)
        n = np.linalg.svd(J)[2][-1] * 3.0                          # J n = 0, 3 N m
        tau_ext = J.T @ F + n
        est = endpoint_wrench_from_torques(iiwa_tool, q, iiwa_tool.gravity(q) + tau_ext)
        np.testing.assert_allclose(est.wrench, F, atol=1e-9)
        np.testing.assert_allclose(est.wrench, np.linalg.lstsq(J.T, tau_ext, rcond=None)[0],
                                   atol=1e-9)
        np.testing.assert_allclose(est.residual, n, atol=1e-9)


def test_singular_configuration_damped_bounded_and_reported(iiwa):
    """Upright and stretched (q = 0) the arm cannot push along its own axis with its wrist
    aligned: sigma_min = 0. The estimate is the damped (4.14) solution (J J^T + lambda_max
    I)^-1 J tau, a wrench along the lost direction reads as zero instead of blowing up, and
    without damping it is refused."""
    q = np.zeros(7)
    J = iiwa.jacobian(q)
    U, s, _ = np.linalg.svd(J)
    assert s[-1] < 1e-9
    dls = DLSParams(epsilon=0.05, lambda_max=0.01)
    rng = np.random.default_rng(1)
    tau_ext = rng.uniform(-5.0, 5.0, 7)
    est = endpoint_wrench_from_torques(iiwa, q, iiwa.gravity(q) + tau_ext, dls=dls)
    assert est.sigma_min < 1e-9 and est.damping == pytest.approx(0.01)
    ref = np.linalg.solve(J @ J.T + 0.01 * np.eye(6), J @ tau_ext)             # (4.14)
    np.testing.assert_allclose(est.wrench, ref, atol=1e-9)
    lost = U[:, -1] * 50.0                   # 50 N (or N m) along the lost direction
    seen = endpoint_wrench_from_torques(iiwa, q, iiwa.gravity(q) + J.T @ lost, dls=dls)
    assert np.abs(seen.wrench).max() < 1e-6, seen.wrench
    with pytest.raises(InputError, match='lambda_max'):
        endpoint_wrench_from_torques(iiwa, q, iiwa.gravity(q), dls=DLSParams(0.05, 0.0))


def test_bad_input_named(iiwa):
    q = np.zeros(7) + 0.3
    with pytest.raises(DimensionError, match='tau has length 6'):
        endpoint_wrench_from_torques(iiwa, q, np.zeros(6))
    with pytest.raises(InputError, match='tau must be finite'):
        endpoint_wrench_from_torques(iiwa, q, [0.0] * 6 + [np.nan])
    with pytest.raises(InputError, match='qdd needs qd'):
        endpoint_wrench_from_torques(iiwa, q, np.zeros(7), qdd=np.zeros(7))
    with pytest.raises(DimensionError, match='qd has length 3'):
        endpoint_wrench_from_torques(iiwa, q, np.zeros(7), qd=np.zeros(3))


def test_mapping_alone_is_the_lever_law():
    """The notes' pendulum after (4.9): tau = l F, so F = tau / l."""
    est = wrench_from_joint_torques(np.array([[0.4]]), np.array([2.0]))
    assert est.wrench[0] == pytest.approx(5.0)
    assert est.residual[0] == pytest.approx(0.0)


def _plant(**overrides):
    from sim_nodes.manipulator_plant import ManipulatorSim
    from sim_nodes.parameters import MANIPULATOR_PLANT
    values = {k: v.default for k, v in MANIPULATOR_PLANT.items()}
    values.update(overrides)
    return ManipulatorSim(SimpleNamespace(**values), warn=lambda line: None)


@pytest.mark.parametrize('interface', ['position', 'velocity'])
def test_plant_servo_torques_and_wrist_sensor_agree(iiwa_tool, interface):
    """The PyBullet plant holds the arm (its servo motors) against a push at the endpoint:
    the estimate from its joint torques is the wrist sensor's reading turned into F_m
    (:func:`wrench_on_environment`), and both are the reaction of the push."""
    s = _plant(command_interface=interface, initial_positions=list(IIWA_TOOL_DOWN),
               tool_offset=TOOL)
    push_f, push_m = np.array([3.0, -6.0, 8.0]), np.array([0.0, 0.0, 0.3])
    q0 = s.read_state()[0]
    s.set_command(q0 if interface == 'position' else np.zeros(7))
    for _ in range(400):
        s.set_external_wrench(push_f, push_m)
        s.step()
    s.take_sensor_mean()
    s.set_external_wrench(push_f, push_m)
    s.step()
    w = s.take_sensor_mean()
    q, qd, tau = s.read_state()
    s.close()
    est = endpoint_wrench_from_torques(iiwa_tool, q, tau, qd)
    F_sensor = wrench_on_environment(iiwa_tool.frame_pose(q, IIWA_TIP_FRAME),
                                     iiwa_tool.fk(q)[:3, 3], w[:3], w[3:])
    diff = np.abs(est.wrench - F_sensor).max()
    print(f'{interface}: estimate {np.round(est.wrench, 4).tolist()}, sensor '
          f'{np.round(F_sensor, 4).tolist()}, max difference {diff:.2e}')
    np.testing.assert_allclose(F_sensor, -np.concatenate([push_f, push_m]), atol=1e-3)
    # measured 3e-7 (position), 2e-6 (velocity): the sensor's pose is float32 (DESIGN.md)
    np.testing.assert_allclose(est.wrench, F_sensor, atol=1e-4)
