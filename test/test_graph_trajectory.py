"""Goals through the whole manipulator graph over DDS: manipulator_planner ->
trajectory_generator -> joint_controller -> manipulator_plant, as separate processes.

- /goal_joints and /goal_pose reach their goals (the pose along a straight line);
- an unreachable /goal_pose is rejected with one line, the arm stays where it is (or finishes
  its motion) and every node stays alive;
- a goal replaced mid-motion: the commanded motion, sampled at the control tick as the joint
  controller executes the published trajectories, has no velocity step above one tick of the
  acceleration limit;
- the joint step response in the position and in the effort interface meets the overshoot
  and settling specs configured for the joint controller (config/manipulator.yaml), measured
  with the core's step-response metrics;
- via points: a /goal_joint_path of several waypoints and a /goal_pose_path of several poses
  are passed without stopping (measured closest approach to each waypoint, measured speed
  there), the published trajectory within the generator's limits and the measured positions
  within the URDF's;
- a /goal_pose planned in joint space (pose_interpolation: joint) reaches its goal to the
  tolerance of the Cartesian line.
"""

import os
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory

from robolab_ros.launch.harness import Launched, Monitor, graph_env
from robolab_ros import rotations
from robolab_ros.control.lti import step_metrics
from robolab_ros.launch.graph import config_dir, load_config
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path
from robolab_ros.trajectories.execution import (RawTrajectory, TrajectoryExecutor,
                                                validate_trajectory)
from support import reserve_domain_id, wait_for

CONFIG = load_config(os.path.join(config_dir(), 'manipulator.yaml'))
SPEC = CONFIG['joint_controller']
GEN = CONFIG['trajectory_generator']
A_MAX = np.array(GEN['max_acceleration'])
TICK = 1.0 / CONFIG['manipulator_plant']['publish_rate']
RTF = 1.0           # the plant at real time, as a robot runs (INTERFACES.md "Real time")
# The effort-interface step at real time too: 0.00 % overshoot, 0.586 s settling in three
# runs at load ~6 (2026-12-17). Earlier the same day, at real time in fresh-clone CI, the
# computed-torque step overshot 178 % when the controller was starved for tens of ms (a stale
# torque acting all that time), and this test ran at half speed.
EFFORT_RTF = 1.0
GOAL = [0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5]
GOAL2 = [-0.3, 0.5, 0.2, -1.4, -0.2, 0.6, -0.4]
GOAL3 = [0.2, 0.7, -0.1, -1.1, 0.1, 0.9, 0.3]



def distinct(msgs):
    """Trajectories as sent, without copies: the generator resends each one until it
    starts; copies carry the same stamp."""
    out = []
    for m in msgs:
        if not out or stamp(m) != stamp(out[-1]):
            out.append(m)
    return out

def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def duration(d):
    return d.sec + d.nanosec * 1e-9


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as f:
        return f.read().split()[2] != 'Z'


def pose_stamped(T, frame):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in T[:3, 3])
    x, y, z, w = rotations.quat_to_xyzw(rotations.quat_from_matrix(T[:3, :3]))
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = float(x), float(y), float(z), float(w)
    return msg


class Graph:
    def __init__(self, interface, rtf, extra=()):
        self.domain = reserve_domain_id()
        self.probe = p = Monitor(self.domain)
        p.record(JointState, '/joint_states')
        p.record(JointTrajectory, '/joint_trajectory_controller/joint_trajectory')
        p.record(MultiDOFJointTrajectory, '/endpoint_controller/trajectory')
        p.record(Float64MultiArray, f'/forward_{interface}_controller/commands')
        self.interface = interface
        self.launched = Launched(['manipulator', '--domain-id', str(self.domain), '--set',
                                  f'/**.command_interface={interface}', '--set',
                                  f'manipulator_plant.real_time_factor={rtf}', *extra],
                                 graph_env(self.domain))
        self.goal_joints = p.publisher(JointState, '/goal_joints')
        self.goal_pose = p.publisher(PoseStamped, '/goal_pose')
        self.jtc = p.publisher(JointTrajectory, '/joint_trajectory_controller/joint_trajectory')
        self.goal_joint_path = p.publisher(JointTrajectory, '/goal_joint_path')
        self.goal_pose_path = p.publisher(Path, '/goal_pose_path')
        self.model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)

    def out(self):
        return self.launched.output()[-4000:]

    def start(self):
        assert wait_for(lambda: len(self.probe.messages('/joint_states')) > 10, 90), self.out()
        for pub in (self.goal_joints, self.goal_pose, self.jtc, self.goal_joint_path,
                    self.goal_pose_path):
            assert self.probe.wait_subscribers(pub, 60), self.out()
        # the whole chain is up once the generator subscribed to the planner (it logs it)
        assert wait_for(lambda: self.probe.node.count_subscribers(
            '/manipulator_planner/joint_path') > 0 and self.probe.node.count_subscribers(
            '/manipulator_planner/cartesian_path') > 0 and self.probe.node.count_subscribers(
            '/manipulator_planner/joint_via_path') > 0, 60), self.out()
        # and the controller commands the plant
        topic = f'/forward_{self.interface}_controller/commands'
        assert wait_for(lambda: len(self.probe.messages(topic)) > 20, 60), self.out()

    def q(self):
        return np.array(self.probe.messages('/joint_states')[-1].position)

    def now(self):
        return stamp(self.probe.messages('/joint_states')[-1])

    def wait_at(self, goal, tol=0.005, timeout=60):
        goal = np.asarray(goal)
        ok = wait_for(lambda: np.max(np.abs(self.q() - goal)) < tol, timeout)
        return ok, np.max(np.abs(self.q() - goal))

    def send_joints(self, goal):
        self.goal_joints.publish(JointState(name=list(IIWA_JOINTS),
                                            position=[float(x) for x in goal]))

    def send_pose(self, T, frame='lbr_iiwa_link_0'):
        self.goal_pose.publish(pose_stamped(T, frame))

    def send_joint_path(self, rows):
        self.goal_joint_path.publish(JointTrajectory(joint_names=list(IIWA_JOINTS), points=[
            JointTrajectoryPoint(positions=[float(x) for x in row]) for row in rows]))

    def send_pose_path(self, poses, frame='lbr_iiwa_link_0'):
        msg = Path(poses=[pose_stamped(T, frame) for T in poses])
        msg.header.frame_id = frame
        self.goal_pose_path.publish(msg)

    def trajectories(self):
        return distinct(self.probe.messages('/joint_trajectory_controller/joint_trajectory'))

    def close(self):
        self.launched.interrupt()
        self.launched.kill()
        self.probe.close()


@pytest.fixture(scope='module')
def position_graph():
    g = Graph('position', RTF)
    try:
        g.start()
        yield g
    finally:
        g.close()


def step_response(g, joint=3, size=0.2, record=2.5):
    """Step joint ``joint`` by ``size`` rad at a known instant: a one-point trajectory at
    time_from_start 0, stamped 3 s ahead of the newest state this process has seen (the
    controller starts it exactly then), sent three times as the generator resends (at real
    time on a loaded machine one copy can arrive after its stamp, or before the controller
    matched; and this process's view of sim time can lag: in CI a step stamped 1 s ahead
    reached the controller 0.38 s after its stamp, and was refused as past)."""
    assert wait_for(lambda: np.abs(g.probe.messages('/joint_states')[-1].velocity).max()
                    < 1e-3, 60), 'the arm is at rest before the step'
    q0 = g.q()
    target = q0.copy()
    target[joint] += size
    t_step = g.now() + 3.0
    msg = JointTrajectory()
    msg.header.stamp.sec = int(t_step)
    msg.header.stamp.nanosec = int(round((t_step - int(t_step)) * 1e9))
    msg.joint_names = list(IIWA_JOINTS)
    msg.points = [JointTrajectoryPoint(positions=target.tolist(), velocities=[0.0] * 7)]
    for _ in range(3):
        g.jtc.publish(msg)
        time.sleep(0.1)
    assert wait_for(lambda: g.now() > t_step + record, 60), g.out()
    msgs = g.probe.messages('/joint_states')
    ts = np.array([stamp(m) for m in msgs])
    i0 = int(np.flatnonzero(ts <= t_step)[-1])      # the state when the step is applied
    keep = [i0] + [i for i in range(i0 + 1, len(msgs)) if ts[i] <= t_step + record]
    t = np.concatenate([[t_step], ts[keep[1:]]])
    y = np.array([msgs[i].position for i in keep])
    metrics = step_metrics(t, y[:, joint], final_value=target[joint], reference=target[joint])
    others = np.abs(np.delete(y - q0, joint, axis=1)).max()
    return metrics, others


def check_step(g):
    m, others = step_response(g)
    assert m.settled, (m, g.out())
    assert m.overshoot_percent <= SPEC['step_overshoot_max'], m
    assert m.settling_time <= SPEC['step_settling_time_max'], m
    assert others < 0.01, others
    return m


def test_joint_step_response_position_interface_meets_the_spec(position_graph):
    m = check_step(position_graph)
    print(f'position step: overshoot {m.overshoot_percent:.2f} %, settling '
          f'{m.settling_time:.3f} s, rise {m.rise_time:.3f} s')


def test_goal_joints_through_planner_generator_controller(position_graph):
    g = position_graph
    before = len(g.trajectories())
    g.send_joints(GOAL)
    ok, err = g.wait_at(GOAL)
    assert ok, (err, g.out())
    time.sleep(0.3)
    assert np.max(np.abs(g.q() - GOAL)) < 0.01
    traj = g.trajectories()[before:]
    assert len(traj) == 1, 'one goal, one trajectory'
    last = traj[0].points[-1]
    np.testing.assert_allclose(last.positions, GOAL, atol=1e-9)
    v = np.array([p.velocities for p in traj[0].points])
    assert np.abs(v).max() <= max(GEN['max_velocity']) * (1 + 1e-9)
    assert 'goal reached' in g.launched.output()


def commanded_stream(msgs, t0, t1):
    """Execute the received trajectories at the control tick as the joint controller does
    (each hands over at its stamp); returns t, q, qd."""
    names = tuple(IIWA_JOINTS)
    ex = TrajectoryExecutor(7)
    ticks = np.arange(t0, t1, TICK)
    k, out = 0, []
    for t in ticks:
        while k < len(msgs) and stamp(msgs[k]) - 0.05 <= t:
            m = msgs[k]
            raw = RawTrajectory(tuple(m.joint_names), stamp(m), [
                (duration(p.time_from_start), list(p.positions), list(p.velocities),
                 list(p.accelerations)) for p in m.points])
            ex.set_trajectory(validate_trajectory(raw, joints=names, now=t, hold=np.zeros(7)))
            k += 1
        s = ex.update(t, np.zeros(7), np.zeros(7))
        out.append((s.q, s.qd))
    return ticks, np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_a_goal_replaced_mid_motion_has_no_velocity_step(position_graph):
    g = position_graph
    before = len(g.trajectories())
    g.send_joints(GOAL2)
    assert wait_for(lambda: len(g.trajectories()) > before, 30), g.out()
    first = g.trajectories()[before]
    t_mid = stamp(first) + 0.3 * duration(first.points[-1].time_from_start)
    assert wait_for(lambda: g.now() >= t_mid, 30)
    speed = np.abs(g.probe.messages('/joint_states')[-1].velocity).max()
    g.send_joints(GOAL3)
    ok, err = g.wait_at(GOAL3)
    assert ok, (err, g.out())
    msgs = g.trajectories()[before:]
    assert len(msgs) == 2, [stamp(m) for m in msgs]
    assert speed > 0.1, 'the second goal came while the arm was moving'
    second = msgs[1]
    # the new trajectory starts from the commanded state of the old one at its stamp
    t, q, qd = commanded_stream(msgs, stamp(first), stamp(second) +
                                duration(second.points[-1].time_from_start) + 0.1)
    dv = np.abs(np.diff(qd, axis=0))
    limit = A_MAX * TICK * (1 + 1e-3)    # 0.1 %: times travel rounded to ns in the messages
    assert np.all(dv <= limit), (dv.max(axis=0), limit)
    i = int(np.searchsorted(t, stamp(second)))
    assert np.abs(qd[i - 1]).max() > 0.05, 'the hand-over happened while moving'
    np.testing.assert_allclose(q[-1], GOAL3, atol=1e-9)
    assert 'rejected trajectory' not in g.launched.output()


def straight_line_error(points, p0, p1):
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    off = points - p0
    return np.linalg.norm(off - np.outer(off @ d, d), axis=1).max()


def test_goal_pose_reaches_its_goal_along_a_straight_line(position_graph):
    g = position_graph
    q0 = g.q()
    T0 = g.model.fk(q0)
    T_goal = T0.copy()
    T_goal[:3, 3] += [-0.08, 0.12, -0.05]
    T_goal[:3, :3] = rotations.rot_z(0.2) @ T0[:3, :3]
    before = len(g.probe.messages('/endpoint_controller/trajectory'))  # copies included
    g.send_pose(T_goal)

    def pose_err():
        T = g.model.fk(g.q())
        return (np.linalg.norm(T[:3, 3] - T_goal[:3, 3]),
                rotations.matrix_to_axis_angle(T[:3, :3] @ T_goal[:3, :3].T)[1])
    assert wait_for(lambda: pose_err()[0] < 2e-3 and pose_err()[1] < 0.01, 60), \
        (pose_err(), g.out())
    ep = distinct(g.probe.messages('/endpoint_controller/trajectory')[before:])
    assert len(ep) == 1 and ep[0].header.frame_id == 'lbr_iiwa_link_0'
    pts = np.array([[p.transforms[0].translation.x, p.transforms[0].translation.y,
                     p.transforms[0].translation.z] for p in ep[0].points])
    assert straight_line_error(pts, T0[:3, 3], T_goal[:3, 3]) < 1e-3
    np.testing.assert_allclose(pts[-1], T_goal[:3, 3], atol=1e-5)
    speed = max(np.linalg.norm([p.velocities[0].linear.x, p.velocities[0].linear.y,
                                p.velocities[0].linear.z]) for p in ep[0].points)
    assert speed <= GEN['linear_velocity'] * (1 + 1e-6)
    # the arm itself moved along the line too (measured endpoint, position interface; 5 mm
    # when the machine is quiet, more when the controller is starved of CPU)
    js = [m for m in g.probe.messages('/joint_states') if stamp(m) >= stamp(ep[0])]
    measured = np.array([g.model.fk(np.array(m.position))[:3, 3] for m in js[::10]])
    assert straight_line_error(measured, T0[:3, 3], T_goal[:3, 3]) < 0.02


def test_unreachable_goal_pose_is_rejected_and_everything_goes_on(position_graph):
    g = position_graph
    pids = g.launched.pids()
    T_far = np.eye(4)
    T_far[:3, 3] = [2.0, 0.0, 0.5]
    before = len(g.trajectories())
    # at rest: the arm stays where it is
    assert wait_for(lambda: np.abs(g.probe.messages('/joint_states')[-1].velocity).max()
                    < 1e-3, 30)
    q0 = g.q()
    g.send_pose(T_far)
    assert g.launched.wait_line('rejected /goal_pose: goal pose at [2.0, 0.0, 0.5] m is '
                                'unreachable', 30), g.out()
    t_end = g.now() + 1.5
    assert wait_for(lambda: g.now() > t_end, 30)
    assert np.max(np.abs(g.q() - q0)) < 1e-3
    assert len(g.trajectories()) == before
    # while moving: the current motion continues to its goal
    g.send_joints(GOAL)
    assert wait_for(lambda: len(g.trajectories()) > before, 30), g.out()
    time.sleep(0.3)
    g.send_pose(T_far)
    ok, err = g.wait_at(GOAL)
    assert ok, (err, g.out())
    assert len(g.trajectories()) == before + 1
    # the launcher's output reaches this process through a pipe: wait for the line
    assert wait_for(lambda: g.launched.output().count('rejected /goal_pose') == 2, 10), g.out()
    assert all(alive(pid) for pid in pids.values()), g.out()
    assert g.launched.proc.poll() is None


VIAS = np.array([[0.3, 0.8, -0.2, -1.1, 0.2, 0.9, 0.3],
                 [0.1, 0.4, 0.3, -1.4, -0.2, 0.6, -0.3],
                 [-0.3, 0.6, 0.1, -1.0, 0.1, 1.0, 0.2]])
V_MAX = np.array(GEN['max_velocity'])
# rad, largest joint: the measured closest approach to a joint waypoint passed at speed (the
# position loop lags its reference; 0.01-0.2 mrad measured on a quiet machine, the margin is
# for a starved controller under load)
VIA_JOINT_TOL = 0.005
VIA_POSE_TOL = 0.003    # m: the same for a pose waypoint (0.3 mm measured)
POSE_TOL = (2e-3, 0.01)  # m, rad: a pose goal reached (as the Cartesian line's test)


def at_rest(g):
    return wait_for(lambda: np.abs(g.probe.messages('/joint_states')[-1].velocity).max()
                    < 1e-3, 60)


def measured_during(g, traj, after=0.5):
    """Joint states (t, q, qd) from the trajectory's stamp to ``after`` s past its end."""
    t0 = stamp(traj)
    t1 = t0 + duration(traj.points[-1].time_from_start) + after
    js = [m for m in g.probe.messages('/joint_states') if t0 <= stamp(m) <= t1]
    return (np.array([stamp(m) for m in js]), np.array([m.position for m in js]),
            np.array([m.velocity for m in js]))


def published_within_limits(traj):
    qd = np.array([p.velocities for p in traj.points])
    qdd = np.array([p.accelerations for p in traj.points])
    assert np.all(np.abs(qd) <= V_MAX * (1 + 1e-9)), np.abs(qd).max(axis=0)
    assert np.all(np.abs(qdd) <= A_MAX * (1 + 1e-9)), np.abs(qdd).max(axis=0)
    return np.abs(qd).max() / V_MAX.max(), np.abs(qdd).max() / A_MAX.max()


def test_goal_joint_path_passes_every_waypoint_without_stopping(position_graph):
    g = position_graph
    assert at_rest(g)
    before = len(g.trajectories())
    g.send_joint_path(VIAS)
    ok, err = g.wait_at(VIAS[-1])
    assert ok, (err, g.out())
    assert wait_for(lambda: g.now() > stamp(g.trajectories()[-1]) + duration(
        g.trajectories()[-1].points[-1].time_from_start) + 0.5, 30)
    traj = g.trajectories()[before:]
    assert len(traj) == 1, 'one via path, one trajectory'
    v_use, a_use = published_within_limits(traj[0])
    sent = np.array([p.positions for p in traj[0].points])
    t, q, qd = measured_during(g, traj[0])
    figures = []
    for k, via in enumerate(VIAS[:-1]):
        assert np.abs(sent - via).max(axis=1).min() < 1e-9     # a published point is the via
        d = np.abs(q - via).max(axis=1)
        i = int(np.argmin(d))
        speed = float(np.linalg.norm(qd[i]))
        figures.append((round(float(d[i]), 5), round(speed, 3)))
        assert d[i] < VIA_JOINT_TOL and speed > 0.1, (k, d[i], speed, g.out())
    # measured: inside the URDF's position and velocity limits (the generator's 1 rad/s holds
    # for the published motion, above; the measured speed exceeds it by the tracking
    # transients, which grow when the controller is starved of CPU: 0.67 rad/s quiet, 1.6
    # and 5.5 rad/s seen at a load average of 40)
    assert np.all(q >= g.model.lower) and np.all(q <= g.model.upper)
    assert np.all(np.abs(qd) <= g.model.velocity_limit), np.abs(qd).max(axis=0)
    margin = float(np.min(np.minimum(q - g.model.lower, g.model.upper - q)))
    print(f'joint via path: (closest approach rad, speed rad/s) per via {figures}; peak '
          f'published |qd| {v_use:.3f} of the limit, |qdd| {a_use:.3f}; measured peak |qd| '
          f'{np.abs(qd).max():.3f} rad/s; nearest position limit {margin:.3f} rad')


def test_goal_pose_path_passes_every_pose_without_stopping(position_graph):
    g = position_graph
    assert at_rest(g)
    poses = [g.model.fk(c) for c in (GOAL, GOAL3, GOAL2)]
    before = len(g.trajectories())
    g.send_pose_path(poses)
    assert wait_for(lambda: len(g.trajectories()) > before, 30), g.out()
    traj = g.trajectories()[-1]
    t_end = stamp(traj) + duration(traj.points[-1].time_from_start) + 0.5
    assert wait_for(lambda: g.now() > t_end, 60), g.out()
    assert len(g.trajectories()) == before + 1
    v_use, a_use = published_within_limits(traj)
    t, q, qd = measured_during(g, traj)
    p = np.array([g.model.fk(x)[:3, 3] for x in q])
    figures = []
    for k, T in enumerate(poses[:-1]):
        d = np.linalg.norm(p - T[:3, 3], axis=1)
        i = int(np.argmin(d))
        speed = float(np.linalg.norm((g.model.jacobian(q[i]) @ qd[i])[:3]))
        figures.append((round(float(d[i]) * 1e3, 2), round(speed, 3)))
        assert d[i] < VIA_POSE_TOL and speed > 0.02, (k, d[i], speed, g.out())
    T = g.model.fk(q[-1])
    e_p = np.linalg.norm(T[:3, 3] - poses[-1][:3, 3])
    e_o = rotations.matrix_to_axis_angle(T[:3, :3] @ poses[-1][:3, :3].T)[1]
    assert e_p < POSE_TOL[0] and e_o < POSE_TOL[1], (e_p, e_o)
    assert np.all(q >= g.model.lower) and np.all(q <= g.model.upper)
    print(f'pose via path: (closest approach mm, endpoint speed m/s) per via {figures}; final '
          f'error {e_p * 1e3:.2f} mm, {e_o:.4f} rad; published |qd| {v_use:.3f}, |qdd| '
          f'{a_use:.3f} of the limits')


def test_goal_pose_in_joint_space_reaches_its_goal_as_the_line_does():
    g = Graph('position', RTF, extra=['--set', 'manipulator_planner.pose_interpolation=joint'])
    try:
        g.start()
        assert at_rest(g)
        q0 = g.q()
        T0 = g.model.fk(q0)
        T_goal = T0.copy()           # the goal of the Cartesian line's test
        T_goal[:3, 3] += [-0.08, 0.12, -0.05]
        T_goal[:3, :3] = rotations.rot_z(0.2) @ T0[:3, :3]
        before = len(g.trajectories())
        g.send_pose(T_goal)

        def pose_err():
            T = g.model.fk(g.q())
            return (np.linalg.norm(T[:3, 3] - T_goal[:3, 3]),
                    rotations.matrix_to_axis_angle(T[:3, :3] @ T_goal[:3, :3].T)[1])
        assert wait_for(lambda: pose_err()[0] < POSE_TOL[0] and pose_err()[1] < POSE_TOL[1],
                        60), (pose_err(), g.out())
        assert g.launched.wait_line('pose goal: joint-space move', 30), g.out()
        traj = g.trajectories()[before:]
        assert len(traj) == 1
        published_within_limits(traj[0])
        assert at_rest(g)
        e_p, e_o = pose_err()
        assert e_p < POSE_TOL[0] and e_o < POSE_TOL[1], (e_p, e_o)
        # a joint-space move: the endpoint leaves the straight line
        ep = distinct(g.probe.messages('/endpoint_controller/trajectory'))[-1]
        pts = np.array([[x.transforms[0].translation.x, x.transforms[0].translation.y,
                         x.transforms[0].translation.z] for x in ep.points])
        off = straight_line_error(pts, T0[:3, 3], T_goal[:3, 3])
        assert off > 1e-3, off       # the line's test holds it below 1e-3 (6 mm measured)
        print(f'joint-space pose goal: final error {e_p * 1e3:.2f} mm, {e_o:.4f} rad; the '
              f'endpoint left the line by up to {off * 1e3:.1f} mm')
    finally:
        g.close()


def test_effort_interface_step_response_and_joint_goal():
    g = Graph('effort', EFFORT_RTF)
    try:
        g.start()
        m = check_step(g)
        print(f'effort step: overshoot {m.overshoot_percent:.2f} %, settling '
              f'{m.settling_time:.3f} s, rise {m.rise_time:.3f} s')
        g.send_joints(GOAL)
        ok, err = g.wait_at(GOAL)
        assert ok, f'{err} rad from the goal\n' + g.out()[-5000:]
    finally:
        g.close()
