"""The safety envelope (robolab_ros/ros/driver.py JointEnvelope, CommandGuard) against cases
computed by hand from the iiwa URDF's <limit>s (joints 1, 3, 5: +-2.96705972839 rad; 2, 4,
6: +-2.09439510239; 7: +-3.05432619099; every joint 10 rad/s and 300 N m), and the
PyBullet plant (ManipulatorSim, in-process) and the mock driver (JointDriver) under it."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from robolab_ros.robots import IIWA_JOINTS, IIWA_READY, iiwa_urdf_path
from robolab_ros.ros.driver import CommandGuard, JointEnvelope, urdf_limits

J1, J2, J7 = 2.96705972839, 2.09439510239, 3.05432619099
UPPER = np.array([J1, J2, J1, J2, J1, J2, J7])
READY = np.array(IIWA_READY, float)          # (0, 0.6, 0, -1.3, 0, 0.8, 0)


def envelope(interface, **kw):
    return JointEnvelope(IIWA_JOINTS, *urdf_limits(iiwa_urdf_path(), IIWA_JOINTS), interface,
                         **kw)


def test_limits_are_the_urdf_ones():
    lower, upper, velocity, effort = urdf_limits(iiwa_urdf_path(), IIWA_JOINTS)
    np.testing.assert_array_equal(upper, UPPER)
    np.testing.assert_array_equal(lower, -UPPER)
    assert velocity.tolist() == [10.0] * 7 and effort.tolist() == [300.0] * 7


def test_each_field_is_clipped_to_its_limit_with_a_note_naming_joint_and_value():
    pos = envelope('position')
    out = pos.saturate(np.array([3.5, -2.5, 0, 0, 0, 0, 0]))
    np.testing.assert_array_equal(out, [J1, -J2, 0, 0, 0, 0, 0])
    # joint 1 is clipped most (0.533 rad against 0.406)
    assert pos.note == ('position command of lbr_iiwa_joint_1 = 3.5 rad clipped to its upper '
                        'limit 2.96706 rad (and 1 more joints)')
    assert pos.saturate(READY) is not None and pos.note is None
    vel = envelope('velocity')
    np.testing.assert_array_equal(vel.saturate(np.array([100.0, -100, 5, 0, 0, 0, -10])),
                                  [10, -10, 5, 0, 0, 0, -10])
    assert vel.note.startswith('velocity command of lbr_iiwa_joint_1 = 100 rad/s clipped to '
                               'its upper limit 10 rad/s')
    eff = envelope('effort')
    np.testing.assert_array_equal(eff.saturate(np.array([0, 0, 0, 0, 0, 0, -3000.0])),
                                  [0, 0, 0, 0, 0, 0, -300])
    assert eff.note == ('effort command of lbr_iiwa_joint_7 = -3000 N m clipped to its lower '
                        'limit -300 N m')


def test_a_position_jump_beyond_max_position_step_is_refused_after_the_clip():
    env = envelope('position', max_position_step=0.5)
    q = READY
    assert env.refuse_step(READY + 0.49, q) is None
    reason = env.refuse_step(READY + np.array([0, 0, 0, 0.6, 0, 0, 0]), q)
    assert reason == ('position command of lbr_iiwa_joint_4 = -0.7 rad is 0.6 rad from its '
                      'measured position -1.3 rad, more than max_position_step 0.5 rad')
    # a joint 0.17 rad below its limit, commanded 0.53 rad beyond it: the clipped command
    # is 0.17 rad away, so it is taken
    guard = CommandGuard(7, 0.5, 0.0, env)
    near = READY.copy()
    near[0] = J1 - 0.17
    cmd = near.copy()
    cmd[0] = 3.5
    np.testing.assert_array_equal(guard.check(cmd, 0.1, near)[0], J1)
    assert 'clipped to its upper limit' in guard.clipped
    # a velocity or effort envelope has no step rule
    assert envelope('velocity', max_position_step=0.5).refuse_step(READY + 5, q) is None


def test_guard_refused_commands_are_not_valid_and_are_counted():
    guard = CommandGuard(7, 0.5, 0.0, envelope('position', max_position_step=0.5))
    assert guard.check(READY, 0.0, READY) is not None and not guard.holding
    for t in (0.1, 0.2, 0.3, 0.4, 0.5):
        assert guard.check(READY + 1.0, t, READY) is None and guard.kind == 'refused'
    assert guard.check([math.nan] * 7, 0.52, READY) is None and guard.kind == 'malformed'
    assert guard.timed_out(0.51)                  # 0.5 s since the last valid one: hold
    guard.check(READY + np.array([5.0, 0, 0, 0, 0, 0, 0]), 0.6, READY)    # clipped, refused
    assert guard.check(np.r_[J1 + 1, READY[1:]], 0.7, np.r_[J1 - 0.1, READY[1:]]) is not None
    assert guard.counts() == {'dropped commands (malformed)': 1,
                              'refused commands (position step)': 6,
                              'clipped commands (beyond limits)': 1}


def test_velocity_band_stops_each_joint_at_its_limit():
    dt = 0.001
    env = envelope('velocity')        # ros2_control's rule: (upper - q) / dt, no deceleration
    q = np.zeros(7)
    q[0] = J1 - 0.005                 # 5 mrad below: at most 5 rad/s for one period
    q[1] = J2 + 0.001                 # 1 mrad past: driven back at 1 rad/s
    q[6] = -J7 + 0.002                # 2 mrad above the lower limit
    lo, hi = env.velocity_band(q, dt)
    np.testing.assert_allclose(hi[:2], [5.0, -1.0], rtol=1e-6)
    np.testing.assert_allclose(lo[6], -2.0, rtol=1e-6)
    np.testing.assert_allclose(hi[2:], 10.0)
    q[2] = J1                         # exactly at the limit: 0 outward, never NaN
    assert env.velocity_band(q, dt)[1][2] == 0.0
    np.testing.assert_allclose(env.limit(np.full(7, 10.0), q, np.zeros(7), dt)[:2],
                               [5.0, -1.0], rtol=1e-6)
    # with a deceleration of 50 rad/s^2, 0.1 rad from the limit: sqrt(2 * 50 * 0.1)
    env = envelope('velocity', deceleration=np.full(7, 50.0))
    q = np.zeros(7)
    q[3] = J2 - 0.1
    assert env.velocity_band(q, dt)[1][3] == pytest.approx(math.sqrt(10.0))
    # stop distance 10^2 / (2 50) = 1 rad: the ready pose (joint 4 0.79 rad from its limit)
    # is inside joint 4's braking zone
    assert env.quiet_periods(READY, dt) == 0


def test_quiet_periods_count_the_steps_no_joint_can_reach_a_limit_in():
    # at the ready pose joint 4 is closest: 2.0944 - 1.3 = 0.7944 rad, less the one period
    # at 10 rad/s that the band reaches (0.01 rad), over 0.01 rad a period: 78 periods
    assert envelope('velocity').quiet_periods(READY, 0.001) == 78


def test_effort_rules_at_a_limit():
    dt = 0.001
    sat = envelope('effort')                      # JointSaturationLimiter's rule
    q, v = np.zeros(7), np.zeros(7)
    q[0], v[0] = J1, 0.1                          # at the upper limit, moving out
    v[1] = 11.0                                   # beyond the velocity limit
    tau = sat.limit(np.full(7, 300.0), q, v, dt)
    np.testing.assert_array_equal(tau, [0, 0, 300, 300, 300, 300, 300])
    np.testing.assert_array_equal(sat.limit(np.full(7, -300.0), q, v, dt), -300.0)
    # the soft rule with k = 2 N m s/rad: 5 mrad below joint 1's limit the band is 5 rad/s,
    # so at 9 rad/s the effort is at most k (5 - 9) = -8 N m: a brake
    soft = envelope('effort', brake_gain=np.full(7, 2.0))
    q, v = np.zeros(7), np.zeros(7)
    q[0], v[0] = J1 - 0.005, 9.0
    tau = soft.limit(np.full(7, 300.0), q, v, dt)
    assert tau[0] == pytest.approx(-8.0) and np.all(tau[1:] == 300.0)   # the others: free


def make_sim(**overrides):
    from sim_nodes.manipulator_plant import ManipulatorSim
    from sim_nodes.parameters import MANIPULATOR_PLANT
    values = {k: v.default for k, v in MANIPULATOR_PLANT.items()}
    values.update(overrides)
    return ManipulatorSim(SimpleNamespace(**values), warn=lambda line: None)


def test_plant_refuses_a_jump_holds_and_clips():
    sim = make_sim()
    q0 = sim.read_state()[0]
    reason = sim.set_command(q0 + np.array([1.0, 0, 0, 0, 0, 0, 0]))
    assert 'more than max_position_step 0.5 rad' in reason and sim.guard.kind == 'refused'
    for _ in range(300):
        sim.step()
    assert np.max(np.abs(sim.read_state()[0] - q0)) < 1e-6 and sim.holding
    assert sim.set_command(q0 + 0.1) is None and sim.guard.clipped is None
    assert not sim.holding


@pytest.mark.parametrize('interface, command', [
    ('velocity', np.array([100.0, -100, 100, -100, 100, -100, 100])),
    ('effort', np.array([-3000.0, 0, 0, 0, 0, 0, 0]))])
def test_plant_stays_inside_the_limits_at_10x(interface, command):
    sim = make_sim(command_interface=interface, command_timeout=100.0)
    assert sim.set_command(command) is None and 'clipped' in sim.guard.clipped
    worst, vmax = -1.0, 0.0
    for _ in range(1500):
        sim.step()
        q, v, _ = sim.read_state()
        worst = max(worst, float(np.max(np.abs(q) - UPPER)))
        vmax = max(vmax, float(np.max(np.abs(v))))
    assert worst < 1e-3 and vmax < 10.0 + 1e-6, (worst, vmax)
    assert sim.limited_steps > 0


def test_mock_driver_takes_commands_through_the_envelope():
    import rclpy
    from robolab_ros.ros.cdr import Float64ArrayWriter
    from sim_nodes.mock_plant import MockPlant
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=0)
    node = None
    try:
        node = MockPlant(context=ctx, parameter_overrides=[])
        enc = Float64ArrayWriter(7).encode
        node.cycle()
        q0 = node.arm.q.copy()
        node.on_command(enc((q0 + np.array([1.0, 0, 0, 0, 0, 0, 0])).tolist()))
        assert node.arm.command is None and node.guard.n_refused == 1
        target = q0.copy()
        target[0] = q0[0] + 0.3
        node.on_command(enc(target.tolist()))
        np.testing.assert_array_equal(node.arm.command, target)
        node.cycle()
        while target[0] < J1 - 0.1:                    # up to 0.1 rad below the limit
            target[0] = min(target[0] + 0.4, J1 - 0.1)
            node.on_command(enc(target.tolist()))
            node.cycle()
        assert node.arm.q[0] == J1 - 0.1 and node.guard.n_refused == 1
        beyond = target.copy()
        beyond[0] = J1 + 2.0
        node.on_command(enc(beyond.tolist()))           # 2.1 rad, clipped to 0.1 rad away
        assert node.arm.command[0] == J1 and node.guard.n_clipped == 1
        node.cycle()
        assert node.arm.q[0] == J1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_wheeled_plants_clip_speed_and_steering_and_count_it():
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from sim_nodes.diff_drive_plant import DiffDrivePlant
    from sim_nodes.vehicle_plant import VehiclePlant
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=0)
    nodes = []
    try:
        husky = DiffDrivePlant(context=ctx)
        car = VehiclePlant(context=ctx)
        nodes += [husky, car]
        msg = TwistStamped()
        msg.twist.linear.x, msg.twist.angular.z = -5.0, 3.0        # husky: 1 m/s, 2 rad/s
        husky._on_cmd_vel(msg)
        assert (husky.v, husky.omega) == (-1.0, 2.0)
        assert husky.diag.counts == {'clipped cmd_vel (linear.x)': 1,
                                     'clipped cmd_vel (angular.z)': 1}
        # the racecar (L = 0.325 m): 10 m/s -> max_speed 5; omega 20 rad/s at 5 m/s asks
        # atan(20 * 0.325 / 5) = 0.915 rad -> max_steer 0.6
        msg.twist.linear.x, msg.twist.angular.z = 10.0, 20.0
        car._on_reference(msg)
        assert car.speed == 5.0 and car.delta == 0.6
        assert car.diag.counts == {'clipped references (speed)': 1,
                                   'clipped references (steering)': 1}
        msg.twist.linear.x = math.nan
        car._on_reference(msg)
        assert car.speed == 5.0 and car.diag.counts['dropped references (non-finite)'] == 1
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
