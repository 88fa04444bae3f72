"""The plant's finite motor loops (§3.3, ``motor_loop: finite``) against closed forms and
pinocchio: a position-controlled motor (3.3) gives way under load by K^-1 tau, a
torque-controlled motor's current loop (3.4) lags the command as a first-order system, and
every motor torque stays inside its saturation.

The plant is sim_nodes.manipulator_plant.ManipulatorSim, stepped in-process (no DDS).
"""

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from robolab_ros.robots import resolve_urdf


def make_sim(**overrides):
    from sim_nodes.manipulator_plant import ManipulatorSim
    from sim_nodes.parameters import MANIPULATOR_PLANT
    values = {k: v.default for k, v in MANIPULATOR_PLANT.items()}
    values['command_timeout'] = 100.0        # one command holds for the whole test
    values.update(overrides)
    return ManipulatorSim(SimpleNamespace(**values), warn=lambda line: None)


@pytest.fixture(scope='module')
def pin_model():
    model = pin.buildModelFromUrdf(resolve_urdf('iiwa'))
    return model, model.createData()


def servo_gains(pin_model, q0, bandwidth, zeta):
    """K_j = M_jj omega^2, D_j = 2 zeta M_jj omega with M from pinocchio's CRBA."""
    model, data = pin_model
    m = pin.crba(model, data, np.asarray(q0, float))
    m = np.triu(m) + np.triu(m, 1).T
    return np.diag(m) * bandwidth ** 2, 2 * zeta * np.diag(m) * bandwidth


def settle(sim, steps):
    for _ in range(steps):
        sim.step()
    return sim.read_state()


def test_position_servo_gives_way_under_gravity_by_k_inverse_g(pin_model):
    # (3.3) at rest: K (q_c - q) = G(q), so the arm sags by -K^-1 G(q) below the command
    w = 30.0
    sim = make_sim(motor_loop='finite', servo_bandwidth=w, servo_damping_ratio=1.0)
    q_c = np.array(sim.p.initial_positions, float)
    assert sim.set_command(q_c) is None
    q, qd, tau = settle(sim, 3000)
    assert np.max(np.abs(qd)) < 1e-4                         # at rest
    model, data = pin_model
    g = pin.computeGeneralizedGravity(model, data, q)
    k, _ = servo_gains(pin_model, sim.p.initial_positions, w, 1.0)
    sag = q - q_c
    np.testing.assert_allclose(sag, -g / k, rtol=0.02, atol=2e-5)
    assert np.max(np.abs(sag)) > 5e-3                        # a compliance one can see
    np.testing.assert_allclose(sim.motor_torque, g, rtol=0.02, atol=0.02)

    # the ideal (PyBullet constraint) servo holds the same command far more rigidly
    ideal = make_sim()
    ideal.set_command(q_c)
    q_ideal, _, _ = settle(ideal, 3000)
    assert np.max(np.abs(q_ideal - q_c)) < 0.1 * np.max(np.abs(sag))


def test_position_servo_gives_way_to_a_push_by_k_inverse_jt_f(pin_model):
    # a push F at the tip adds J^T F to the load: the extra sag is K^-1 J^T F (small F)
    w = 30.0
    q_c = None
    results = []
    for force in ([0.0, 0.0, 0.0], [0.0, 0.0, -20.0]):
        sim = make_sim(motor_loop='finite', servo_bandwidth=w, servo_damping_ratio=1.0,
                       external_wrench_timeout=10.0)
        q_c = np.array(sim.p.initial_positions, float)
        sim.set_command(q_c)
        sim.set_external_wrench(force, [0.0, 0.0, 0.0])
        results.append(settle(sim, 3000)[0])
    model, data = pin_model
    q_push = results[1]
    frame = model.getFrameId('lbr_iiwa_link_7')
    pin.computeJointJacobians(model, data, q_push)
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    k, _ = servo_gains(pin_model, q_c, w, 1.0)
    # the two rest poses differ by K^-1 (J^T F + G(q0) - G(q1)): gravity changes with q too
    g0 = pin.computeGeneralizedGravity(model, data, results[0]).copy()
    g1 = pin.computeGeneralizedGravity(model, data, q_push).copy()
    want = (jac.T @ np.array([0.0, 0.0, -20.0]) + g0 - g1) / k
    np.testing.assert_allclose(q_push - results[0], want, rtol=0.05, atol=2e-4)
    assert np.max(np.abs(q_push - results[0])) > 2e-3


def test_position_servo_saturates_at_its_torque_limit():
    # a 0.8 rad jump: beyond the envelope's default max_position_step, so allowed here
    sim = make_sim(motor_loop='finite', motor_torque_fraction=0.2, max_position_step=1.0)
    target = np.array(sim.p.initial_positions, float) + 0.8       # far away: saturates
    sim.set_command(target)
    peak = np.zeros(7)
    for _ in range(400):
        sim.step()
        peak = np.maximum(peak, np.abs(sim.motor_torque))
    limit = 0.2 * sim.effort_limit
    assert np.all(peak <= limit + 1e-9)
    assert np.sum(np.isclose(peak, limit)) >= 4              # most joints hit it


def test_current_loop_is_a_first_order_lag_of_its_bandwidth():
    # (3.4): tau_m(t) = tau_c + (tau_0 - tau_c) e^{-omega_c t}, sampled at the steps
    wc = 300.0
    sim = make_sim(command_interface='effort', motor_loop='finite',
                   current_loop_bandwidth=wc)
    tau_c = np.array([5.0, -10.0, 2.0, 4.0, -1.0, 0.5, 0.2])
    sim.set_command(tau_c)
    got = []
    for _ in range(20):
        sim.step()
        got.append(sim.motor_torque.copy())
    k = np.arange(1, 21)[:, None]
    want = tau_c * (1.0 - np.exp(-wc * sim.p.time_step * k))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_velocity_motor_reaches_the_commanded_speed():
    # joint 1 turns about the vertical: no gravity load, so the P loop settles on the command
    sim = make_sim(command_interface='velocity', motor_loop='finite')
    cmd = np.zeros(7)
    cmd[0] = 0.3
    sim.set_command(cmd)
    _, qd, _ = settle(sim, 500)
    assert qd[0] == pytest.approx(0.3, rel=0.01)
