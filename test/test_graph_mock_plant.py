"""The mocks and the driver base classes end to end, at real time: ``robolab launch
manipulator --plant mock`` (planner, generator, joint controller on the ideal integrator, no
pybullet) and ``robolab launch vehicle --plant mock`` (the kinematic bicycle); ``--plant
none`` with the template drivers (robolab_ros.ros.driver JointDriver / VehicleDriver) in
processes of their own reaching a joint goal, a pose goal and the end of a route."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64MultiArray

from robolab_ros import rotations
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path
from support import wait_for
from robolab_ros.vehicle.planning import scenario_path
from test_graph_manipulator import GOAL, _reach, graph  # noqa: F401  (fixture)
from test_graph_vehicle import drive


@pytest.mark.parametrize('interface', ['position', 'velocity'])
def test_mock_plant_reaches_joint_and_pose_goals(graph, interface):  # noqa: F811
    launched, probe = graph('--plant', 'mock', '--set', f'/**.command_interface={interface}')
    assert 'mock arm' in launched.output()
    assert _reach(probe, GOAL, timeout=60) < 0.005, launched.output()[-3000:]

    # a pose goal: the endpoint pose of another configuration, by forward kinematics
    position_error, _ = _reach_pose(probe, POSE_GOAL_Q, timeout=60)
    assert position_error < 1e-3, launched.output()[-3000:]


# the endpoint pose of this configuration is the pose goal (a goal the IK can reach)
POSE_GOAL_Q = np.array(GOAL) + np.array([0.2, -0.1, 0.1, 0.15, 0.0, -0.1, 0.0])


def _reach_pose(probe, q_target, timeout):
    """Publish the endpoint pose of ``q_target`` (FK) on /goal_pose; wait until the arm's
    endpoint (FK of the latest /joint_states) is within 1 mm of it (or ``timeout``), then
    0.5 s more: (position error m, orientation error rad) of the last state."""
    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
    T = model.fk(q_target)
    msg = PoseStamped()
    msg.header.frame_id = 'lbr_iiwa_link_0'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in T[:3, 3])
    x, y, z, w = rotations.quat_to_xyzw(rotations.quat_from_matrix(T[:3, :3]))
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = float(x), float(y), float(z), float(w)
    pub = probe.publisher(PoseStamped, '/goal_pose')
    assert probe.wait_subscribers(pub)
    pub.publish(msg)

    def errors():
        Tq = model.fk(np.array(probe.messages('/joint_states')[-1].position))
        R = Tq[:3, :3].T @ T[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
        return float(np.linalg.norm(Tq[:3, 3] - T[:3, 3])), angle
    wait_for(lambda: errors()[0] < 1e-3, timeout)
    time.sleep(0.5)   # and it stays there
    return errors()


def test_mock_plant_drops_bad_commands_and_holds():
    from test_graph_manipulator import reserve_domain_id, start, stop
    from robolab_ros.launch.harness import Monitor, graph_env
    from sensor_msgs.msg import JointState
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(JointState, '/joint_states')
    plant = start(['python', '-m', 'sim_nodes.mock_plant'], graph_env(d))
    try:
        assert wait_for(lambda: len(probe.messages('/joint_states')) > 10, 60)
        pub = probe.publisher(Float64MultiArray, '/forward_position_controller/commands')
        assert probe.wait_subscribers(pub)
        q0 = np.array(probe.messages('/joint_states')[-1].position)
        target = q0 + 0.1
        pub.publish(Float64MultiArray(data=target.tolist()))
        assert wait_for(lambda: np.allclose(probe.messages('/joint_states')[-1].position,
                                            target), 10)
        probe.clear('/joint_states')
        # each kind for 1.2 s (one warning a second, as the plant's test), past the 0.5 s
        # command timeout
        for bad in ([0.0] * 6, [float('nan')] * 7):
            for _ in range(120):
                pub.publish(Float64MultiArray(data=bad))
                time.sleep(0.01)
        q = np.array([m.position for m in probe.messages('/joint_states')])
        assert len(q) > 100 and np.max(np.abs(q - target)) < 1e-12
        code, out = stop(plant)
        assert 'dropped command: size of input data (6)' in out, out
        assert 'dropped command: non-finite' in out, out
        assert 'holding position' in out, out
        plant = None
    finally:
        if plant is not None:
            stop(plant)
        probe.close()


def test_a_driver_on_the_base_class_serves_the_graph_with_plant_none():
    # issue 17 end to end: the template driver in its own process, our graph without a plant
    from test_graph_manipulator import reserve_domain_id, start, stop
    from robolab_ros.launch.harness import Launched, Monitor, graph_env
    from sensor_msgs.msg import JointState
    d = reserve_domain_id()
    env = graph_env(d)
    probe = Monitor(d)
    probe.record(JointState, '/joint_states')
    driver = start(['python', '-m', 'sim_nodes.example_driver'], env)
    launched = Launched(['manipulator', '--plant', 'none', '--domain-id', str(d)], env)
    try:
        assert wait_for(lambda: 'graph ready after' in launched.output(), 60), \
            launched.output()[-3000:]
        assert _reach(probe, GOAL, timeout=60) < 0.005, launched.output()[-3000:]
        # a pose goal (the planner's IK to a joint trajectory, the driver's lagging servos)
        position_error, angle_error = _reach_pose(probe, POSE_GOAL_Q, timeout=60)
        print(f'\npose goal through the example driver: endpoint {position_error * 1e3:.3f} mm, '
              f'{angle_error * 1e3:.3f} mrad from the goal')
        assert position_error < 1e-3 and angle_error < 5e-3, launched.output()[-3000:]
    finally:
        launched.interrupt()
        launched.kill()
        code, out = stop(driver)
        probe.close()
    assert 'FakeArmSDK connected' in out


# -- the vehicle --------------------------------------------------------------------------------

DLC = scenario_path('double_lane_change', scale=0.1)


def test_a_car_driver_on_the_base_class_drives_the_vehicle_graph_with_plant_none():
    # issue 17 end to end: a driver standing in for the racecar (a made-up car SDK with
    # lagging speed and steering servos, on VehicleDriver) in its own process, our planner
    # and lateral controller on wall time without a plant
    from robolab_ros.launch.harness import graph_env
    from test_graph_manipulator import reserve_domain_id, start, stop
    d = reserve_domain_id()
    driver = start(['python', '-m', 'sim_nodes.example_vehicle_driver'], graph_env(d))
    try:
        run = drive('path', DLC, sets=('--plant', 'none'), domain_id=d)
    finally:
        code, out = stop(driver)
    run.report('example vehicle driver, --plant none, the path law on the double lane change')
    assert code == 0, out[-3000:]
    assert 'FakeCarSDK connected' in out and 'reference received: driving' in out, out
    assert run.rms_error_after(1.0) < 0.025 and run.max_error_after(1.0) < 0.05
    assert run.final_distance_to_end() < 0.1, 'stops at the end of the plan'


def test_the_vehicle_graph_drives_the_car_mock():
    # robolab launch vehicle --plant mock: the kinematic bicycle where the racecar stands
    run = drive('path', DLC, sets=('--plant', 'mock'))
    run.report('the car mock, the path law on the double lane change')
    assert any('mock car: kinematic bicycle' in line for line in run.lines), run.lines[-20:]
    assert run.rms_error_after(1.0) < 0.025 and run.max_error_after(1.0) < 0.05
    assert run.final_distance_to_end() < 0.1, 'stops at the end of the plan'
