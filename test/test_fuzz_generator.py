"""The fuzz generator (tools/fuzz.py) against the message definitions, and the per-kind log
throttle the fuzz made the planners use (robolab_ros/ros/log_throttle.py). No processes.

The references are counts read off the .msg files (sensor_msgs/JointState: a Header, then
three float64[]; nav_msgs/Odometry: Header, child_frame_id, PoseWithCovariance, TwistWith-
Covariance), not the generator's own walk.
"""

import math
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped, Quaternion, WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from robolab_ros.ros.log_throttle import KindThrottle, kind_of
from tools.fuzz import cases, get_path, numeric_fields

JOINTS = [f'j{i}' for i in range(7)]


def joint_state():
    m = JointState(name=JOINTS, position=[0.1] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
    m.header.stamp.sec = 12
    return m


def _path(field):
    """'points[0].positions[3]' -> ('points', 0, 'positions', 3)."""
    out = []
    for part in field.replace(']', '').split('.'):
        name, *idx = part.split('[')
        out.append(name)
        out += [int(i) for i in idx]
    return tuple(out)


def test_numeric_fields_match_the_message_definitions():
    # JointState: header.stamp.sec, .nanosec + 7 position, velocity and effort elements
    assert len(numeric_fields(JointState, joint_state())) == 2 + 3 * 7
    # Odometry: stamp 2, pose position 3 + orientation 4 + covariance 36, twist 3 + 3 + 36
    assert len(numeric_fields(Odometry)) == 2 + 3 + 4 + 36 + 3 + 3 + 36
    assert 'pose.covariance[35]' in numeric_fields(Odometry)
    # WrenchStamped: stamp 2 + force 3 + torque 3; Float64MultiArray: data_offset + data
    assert len(numeric_fields(WrenchStamped)) == 8
    assert numeric_fields(Float64MultiArray, Float64MultiArray(data=[0.0, 1.0])) == {
        'layout.data_offset', 'data[0]', 'data[1]'}


@pytest.mark.parametrize('template', [
    joint_state(), Odometry(), WrenchStamped(),
    JointTrajectory(joint_names=JOINTS, points=[JointTrajectoryPoint(
        positions=[0.0] * 7, velocities=[0.0] * 7, time_from_start=Duration(sec=1))]),
    Path(poses=[PoseStamped(), PoseStamped()])])
def test_every_numeric_field_gets_a_bad_value_and_it_goes_on_the_wire(template):
    """Long run: NaN, +-inf, +-1e300 on every float field (integer extremes on every integer
    one); each mutated message survives serialisation with the value in place."""
    wanted = numeric_fields(type(template), template)
    hit = {}
    for c in cases(template, 10.0, every=True):
        if c.kind in ('nan', 'inf', '-inf', 'huge', '-huge', 'int_max', 'int_min'):
            hit.setdefault(c.field, set()).add(c.kind)
            back = deserialize_message(serialize_message(c.messages[0]), type(template))
            got = get_path(back, _path(c.field))
            want = float(c.value) if c.kind not in ('int_max', 'int_min') else int(c.value)
            assert (math.isnan(got) and math.isnan(want)) or got == want, c
    assert set(hit) == wanted
    floats = {f for f, kinds in hit.items() if 'nan' in kinds}
    assert all(hit[f] == {'nan', 'inf', '-inf', 'huge', '-huge'} for f in floats)
    assert hit['header.stamp.sec' if hasattr(template, 'header') else next(iter(hit))]


def test_bounded_run_still_covers_every_numeric_field_once():
    template = joint_state()
    bounded = cases(template, 500.0, every=False, rotate=True)
    fields = {c.field for c in bounded if c.kind in ('nan', 'inf', '-inf', 'huge', '-huge',
                                                     'int_max', 'int_min')}
    # first and last element of each array, both stamp fields
    assert fields == {'header.stamp.sec', 'header.stamp.nanosec', 'position[0]', 'position[6]',
                      'velocity[0]', 'velocity[6]', 'effort[0]', 'effort[6]'}
    assert len(bounded) < len(cases(template, 500.0, every=True)) / 3


def test_structural_cases_of_a_joint_state():
    by = {}
    for c in cases(joint_state(), 500.0):
        by.setdefault(c.kind, []).append(c)
    sizes = {c.field: len(get_path(c.messages[0], (c.field,))) for c in by['short']}
    assert sizes == {'name': 6, 'position': 6, 'velocity': 6, 'effort': 6}
    assert all(len(get_path(c.messages[0], (c.field,))) == 0 for c in by['empty'])
    assert all(len(get_path(c.messages[0], (c.field,))) == 8 for c in by['long'])
    assert by['name_unknown'][0].messages[0].name[0] == 'fuzz_no_such_joint'
    dup = by['name_duplicated'][0].messages[0].name
    assert dup[0] == dup[1] and len(dup) == 7
    stamps = {k: by[k][0].messages[0].header.stamp for k in
              ('stamp_zero', 'stamp_past', 'stamp_future')}
    assert (stamps['stamp_zero'].sec, stamps['stamp_zero'].nanosec) == (0, 0)
    assert 0 < stamps['stamp_past'].sec < 12 and stamps['stamp_future'].sec == 1012
    assert [m.header.frame_id for k in ('frame_wrong',) for m in by[k][0].messages] == \
        ['fuzz_no_such_frame']
    # a burst is the valid message at 10x the rate; out of order: stamps going back
    burst = by['burst'][0]
    assert burst.period == pytest.approx(1 / 5000) and all(
        m is burst.messages[0] for m in burst.messages)
    t = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
         for m in by['out_of_order'][0].messages]
    assert np.all(np.diff(t) < 0)


def test_quaternion_cases():
    p = PoseStamped()
    p.pose.orientation = Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)
    by = {c.kind: c.messages[0] for c in cases(p, 10.0)}
    for kind, norm in (('quat_unnormalised', 2.0), ('quat_zero', 0.0)):
        q = by[kind].pose.orientation
        assert math.hypot(q.x, q.y, q.z, q.w) == pytest.approx(norm)
    assert 'frame_empty' not in by and by['frame_wrong'].header.frame_id == 'fuzz_no_such_frame'


def test_a_float64_multi_array_gets_padded_and_cut_layouts():
    m = Float64MultiArray(data=[0.0] * 7)
    kinds = {(c.kind, c.field) for c in cases(m, 500.0)}
    assert ('long', 'layout.dim') in kinds and ('empty', 'data') in kinds
    for c in cases(m, 500.0):
        serialize_message(c.messages[0])     # every case is a message the wire accepts


def test_kind_throttle_one_line_a_second_per_kind():
    now = [0.0]
    lines = []
    t = KindThrottle(1.0, clock=lambda: now[0])
    for i in range(1000):                    # the same mistake at 1 kHz for 2 s
        now[0] = i * 0.002
        t(lines.append, f'rejected /goal_joints: position of j{i % 7} is nan')
        if i % 100 == 0:                     # a different mistake now and then: its own line
            t(lines.append, 'rejected /goal_joints: names repeat a joint')
    assert len([ln for ln in lines if 'is nan' in ln]) == 2
    assert len([ln for ln in lines if 'repeat' in ln]) == 2
    assert '(499 more of this kind in the last 1.0 s)' in lines[-1] or \
        '(499 more of this kind in the last 1.0 s)' in lines[-2]
    assert kind_of('x = -1.5e+300 m at 3') == 'x = # m at #'
    # errors that name the field (a bad /plan: every pose and coordinate its own text) are
    # grouped by the kind the caller gives: one line a second for the topic, not per field
    lines, now[0] = [], 10.0
    for i in range(700):                     # 7 fields x 100 messages in 1 s
        now[0] = 10.0 + i / 700
        t(lines.append, f'rejected /plan: poses[{i % 7}].pose.position.{"xyz"[i % 3]} is nan',
          kind='/plan')
    now[0] = 11.1
    t(lines.append, 'rejected /plan: poses[0].pose.orientation is not unit', kind='/plan')
    assert len(lines) == 2 and lines[1].endswith('(699 more of this kind in the last 1.1 s)')


def test_checked_path_arrays_refuse_what_has_no_heading():
    """The lateral controller reads /plan with checked=True: the fuzz's huge, zero and
    unnormalised orientations (a yaw from them steered the car) and non-finite points are
    refused naming the pose; unchecked reading (the planner ignores headings) is unchanged."""
    from robolab_ros.errors import InputError
    from robolab_ros.ros.conversions import path_arrays, path_msg
    good = path_msg([0.0, 1.0, 2.0], [0.0, 0.0, 0.1], [0.0, 0.05, 0.1], 'odom', None)
    x, y, h = path_arrays(good, checked=True)
    np.testing.assert_allclose(h, [0.0, 0.05, 0.1], atol=1e-15)
    for field, value, said in (('x', 1e300, 'norm'), ('w', 0.0, 'norm'),
                               ('z', math.nan, 'not finite')):
        bad = path_msg([0.0, 1.0, 2.0], [0.0, 0.0, 0.1], [0.0, 0.05, 0.1], 'odom', None)
        setattr(bad.poses[1].pose.orientation, field, value)
        with pytest.raises(InputError, match=rf'poses\[1\]\.pose\.orientation .*{said}'):
            path_arrays(bad, checked=True)
        path_arrays(bad)                     # unchecked: no error
    bad = path_msg([0.0, math.inf], [0.0, 0.0], [0.0, 0.0], 'odom', None)
    with pytest.raises(InputError, match=r'poses\[1\]\.pose\.position \(inf, 0\.0\) m'):
        path_arrays(bad, checked=True)


def test_lateral_controller_ticks_on_after_the_clock_went_back():
    """The fuzz's /clock stamped 1000 s ahead, then the plant's own again: the controller
    stopped commanding (every tick looked older than the last). It must tick on from the
    new time."""
    import os

    import rclpy
    from rclpy.time import Time

    from robolab_ros.launch.domains import reserve_domain_id
    from robolab_ros.nodes.vehicle_lateral_controller import VehicleLateralController
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=reserve_domain_id())
    try:
        import rclpy.node
        orig = rclpy.node.Node.__init__

        def init(self, name, **kw):
            orig(self, name, context=ctx, **kw)
        rclpy.node.Node.__init__ = init
        try:
            node = VehicleLateralController()
        finally:
            rclpy.node.Node.__init__ = orig
        clock = node.get_clock()
        clock._set_ros_time_is_active(True)
        ticks = []
        for t in (10.0, 10.02, 1010.0, 10.04, 10.06, 10.08):
            clock.set_ros_time_override(Time(seconds=t, clock_type=clock.clock_type))
            node._tick()
            ticks.append(node.last_tick)
        np.testing.assert_allclose(ticks, [10.0, 10.02, 1010.0, 10.04, 10.06, 10.08], rtol=0,
                                   atol=1e-9)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_vehicle_planner_refuses_a_route_point_at_1e300_m():
    """The fuzz's /route with a waypoint at 1e300 m crashed the planner (the arc length
    overflowed, scipy's spline raised ValueError): now one error naming the waypoint."""
    from robolab_ros.errors import InputError
    from robolab_ros.ros.conversions import check_coordinates, path_arrays, path_msg
    from robolab_ros.vehicle.planning import spline_path
    for value in (1e300, -1e300, 2e6):
        for axis in ('x', 'y'):
            route = path_msg([-1.5, -0.75, 0.0], [0.0, 0.0, 0.0], [0.0] * 3, 'odom', None)
            setattr(route.poses[1].pose.position, axis, value)
            x, y, _ = path_arrays(route)
            with pytest.raises(InputError, match=r'poses\[1\]\.pose\.position .* beyond 1e\+06'):
                check_coordinates(x, y)
            with pytest.raises(InputError, match=r'poses\[1\].*beyond'):
                path_arrays(route, checked=True)
    x, y, _ = path_arrays(path_msg([-1.5, 0.0], [0.0, 999_999.0], [0.0] * 2, 'odom', None))
    check_coordinates(x, y)                  # within the bound
    spline_path(x, y, 0.05 * 1e5)


def test_kind_throttle_logs_info_warn_and_error_through_one_rclpy_logger():
    """rclpy's logger keys its calls by call site and raises ValueError when one site logs
    at two severities: a throttle shared by a node's info and error lines (the joint
    controller's) crashed it on the first error after an info."""
    import rclpy.logging
    logger = rclpy.logging.get_logger('kind_throttle_test')
    t = KindThrottle(1.0)
    for i in range(3):
        t(logger.info, f'executing a trajectory of {i} points')
        t(logger.error, f'rejected trajectory {i}')
        t(logger.warn, f'no joint states for {i} s')
        t(logger.warning, f'went back {i}')


def test_a_plan_shorter_than_a_microsecond_keeps_its_point_at_zero(iiwa):
    """A joint goal 0.1 urad from the commanded state plans 50 ns: the points closer than
    1 us merge, and the one left was moved to the end (50 ns), so the trajectory began 50
    ns after its start instead of at it (the controller's first segment, 50 ns long, asked
    for ~1e8 rad/s^2). The first point stays at 0."""
    from robolab_ros.robots import IIWA_READY
    from robolab_ros.trajectories.generation import GeneratorLimits, TrajectoryGenerator
    lim = GeneratorLimits([1.0] * 7, [2.0] * 7, [10.0] * 7, (0.2, 0.5, 5.0), (0.5, 1.0, 10.0))
    gen = TrajectoryGenerator(iiwa, lim, 'scurve', ik_period=0.01, max_jump=0.2,
                              resync_tolerance=0.1)
    q = np.array(IIWA_READY)
    gen.start_state(10.0, q)
    for dq in (2e-22, 1e-19, 0.0, 1e-7, 1e-3):     # joint 3 is at 0: 2e-22 rad is kept
        goal = q + np.array([0, 0, dq, 0, 0, 0, 0])
        plan = gen.plan_joints(10.2, q, goal[None], 10.0)
        t, Q, _, _ = plan.joint_points(0.01)
        assert t[0] == 0.0 and np.all(np.diff(t) > 0), (dq, t)
        np.testing.assert_allclose(Q[0], q, atol=1e-12)
        np.testing.assert_allclose(Q[-1], goal, atol=1e-6)


def test_trajectory_generator_refuses_a_via_point_beyond_the_joint_limits():
    """The fuzz's /manipulator_planner/joint_via_path with a waypoint at 1e300 rad crashed
    the trajectory generator (scipy raised LinAlgError fitting the via spline before the
    limit check ran). Now it is refused with one line naming the point and the joint; a
    valid via path after it is planned and published."""
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from test_joint_control import Received, _wait_matched, node_in_process

    from robolab_ros.nodes.trajectory_generator import TrajectoryGeneratorNode
    from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
    from robolab_ros.ros.topics import JOINT_STATES, JOINT_TRAJECTORY
    with node_in_process(TrajectoryGeneratorNode) as (node, probe, executor):
        out = Received(probe, executor, JointTrajectory, JOINT_TRAJECTORY, field='points')
        states = probe.create_publisher(JointState, JOINT_STATES, 10)
        assert _wait_matched(node.jtc_pub, executor)
        lines = []
        node.rejections = lambda fn, text: lines.append(text)
        q = list(IIWA_READY)

        def via(rows):
            return JointTrajectory(joint_names=list(IIWA_JOINTS), points=[
                JointTrajectoryPoint(positions=[float(x) for x in r]) for r in rows])

        def run(msg, seconds=3.0):
            node._on_via_path(msg)
            t, deadline = 10.0, time.monotonic() + seconds
            while time.monotonic() < deadline and not out.rows:
                js = JointState(name=list(IIWA_JOINTS), position=q)
                t += 0.002
                js.header.stamp.sec, js.header.stamp.nanosec = int(t), int(t % 1 * 1e9)
                states.publish(js)
                out.spin(0.005)
                node._poll()
        step = q[:-1] + [q[-1] + 3e-4]
        for bad in (1e300, -1e300, 4.0):
            run(via([step, q[:0] + [bad] + q[1:]]), seconds=0.5)
            assert not out.rows
        assert len(lines) == 3 and all('points[1].positions[0] (lbr_iiwa_joint_1)' in ln
                                       and 'outside its limits' in ln for ln in lines), lines
        run(via([step, q]))
        assert out.rows, 'a valid via path after the bad ones was not published'
