"""Endpoint control over real DDS: the plant and the endpoint controller as processes.

Each test runs on its own ROS domain, starts ``test/endpoint_graph.py`` (the plant and the
endpoint controller of the manipulator graph, through the project's launcher, with the
shipped config reduced to those two nodes; the plant at real time, as a robot runs, except in
the one test that compares real time with the ``lockstep`` test mode) or the plant alone,
talks to it from an in-test
participant and stops every process by process group. The references (lines, pushes, force
goals) are made here, and every metric is computed here from the plant's own topics
(``/joint_states`` through pinocchio's FK, the wrist sensor), not from the controller's
diagnostics.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from endpoint_graph import write_config
from robolab_ros.launch.harness import Launched, Monitor, graph_env
from robolab_ros.control.lti import step_metrics
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import (IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_READY, IIWA_TOOL_DOWN,
                                resolve_urdf)
from robolab_ros.ros.conversions import endpoint_trajectory_msg
from robolab_ros.trajectories.cartesian import CartesianLine
from support import reserve_domain_id, start, stop, wait_for

HERE = os.path.dirname(os.path.abspath(__file__))
READY = list(IIWA_READY)
TOOL_DOWN = list(IIWA_TOOL_DOWN)     # the flange pointing straight down
TOOL = [0.0, 0.0, 0.07]                                  # a spherical tool tip, 15 mm radius
TABLE = ['manipulator_plant.contact_surface=true',
         'manipulator_plant.surface_position=[0.616, 0.0, 0.358]',   # top 3 mm below the tip
         'manipulator_plant.surface_half_extents=[0.2, 0.3, 0.05]',
         'manipulator_plant.tool_tip_radius=0.015',
         f'manipulator_plant.tool_offset={TOOL}', f'endpoint_controller.tool_offset={TOOL}',
         f'manipulator_plant.initial_positions={TOOL_DOWN}',
         f'endpoint_controller.posture={TOOL_DOWN}']
SPEED_LIMIT = 1.5            # rad/s, config/manipulator.yaml max_joint_velocity


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def model(tool=None):
    return RobotModel.from_urdf(resolve_urdf('iiwa'), 'lbr_iiwa_link_7', joint_names=IIWA_JOINTS,
                                tool_offset=tool)


class Graph:
    """Plant + endpoint controller (or the plant alone) on an isolated domain."""

    def __init__(self, tmp_path, sets, plant_only=False, lockstep=False):
        self.domain = reserve_domain_id()
        self.probe = Monitor(self.domain)
        self.probe.record(JointState, '/joint_states', depth=5000)
        self.probe.record(WrenchStamped, '/force_torque_sensor_broadcaster/wrench', depth=5000)
        env = graph_env(self.domain)
        if plant_only:
            args = ['python', '-m', 'sim_nodes.manipulator_plant', '--ros-args']
            for s in sets:
                name, value = s.split('=', 1)
                args += ['-p', f'{name.split(".", 1)[1]}:={value}']
            self.proc = start(args, env)
        else:
            self.probe.record(PoseStamped, '/endpoint_controller/pose', depth=5000)
            cfg = write_config(str(tmp_path / 'endpoint.yaml'))
            if lockstep:   # the test mode: the plant waits for each answer
                sets = ('manipulator_plant.lockstep=true',) + tuple(sets)
            args = ['python', os.path.join(HERE, 'endpoint_graph.py'), '--config', cfg,
                    '--domain-id', str(self.domain)]
            for s in sets:
                args += ['--set', s]
            self.proc = start(args, env)
        topics = ['/joint_states'] + ([] if plant_only else ['/endpoint_controller/pose'])
        up = wait_for(lambda: all(len(self.probe.messages(t)) > 20 for t in topics), 90)
        if not up:
            code, out = self.stop()
            pytest.fail(f'graph did not come up (exit {code}):\n{out[-3000:]}')
        self.pubs = {}

    def pub(self, msg_type, topic):
        if topic not in self.pubs:
            self.pubs[topic] = self.probe.publisher(msg_type, topic)
            assert self.probe.wait_subscribers(self.pubs[topic], 20), f'no subscriber on {topic}'
        return self.pubs[topic]

    def now(self):
        """Sim time of the newest joint state."""
        return stamp(self.probe.messages('/joint_states')[-1])

    def wait_sim(self, seconds, timeout=None):
        """Wait until ``seconds`` of sim time have passed."""
        t_end = self.now() + seconds
        assert wait_for(lambda: self.now() >= t_end, timeout or 10 * seconds + 20), \
            'sim time stopped'

    def states(self, t0=-np.inf, t1=np.inf):
        msgs = [m for m in self.probe.messages('/joint_states') if t0 <= stamp(m) <= t1]
        return (np.array([stamp(m) for m in msgs]), np.array([m.position for m in msgs]),
                np.array([m.velocity for m in msgs]), np.array([m.effort for m in msgs]))

    def wrenches(self, t0=-np.inf, t1=np.inf):
        msgs = [m for m in self.probe.messages('/force_torque_sensor_broadcaster/wrench')
                if t0 <= stamp(m) <= t1]
        f = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                       m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in msgs])
        return np.array([stamp(m) for m in msgs]), f

    def push(self, force, duration):
        """Push the endpoint with ``force`` (N, world) for ``duration`` s of sim time, one
        message per 5 ms of wall time; returns (sim time of the first, of the last msg)."""
        pub = self.pub(WrenchStamped, '/external_wrench')
        msg = WrenchStamped()
        msg.header.frame_id = 'world'
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force)
        t0 = self.now()
        t_last = t0
        while self.now() < t0 + duration:
            pub.publish(msg)
            t_last = self.now()
            time.sleep(0.005)
        return t0, t_last

    def wrench_reference(self, force):
        msg = WrenchStamped()
        msg.header.frame_id = 'lbr_iiwa_link_0'
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force)
        self.pub(WrenchStamped, '/endpoint_controller/wrench_reference').publish(msg)

    def stop(self):
        code, out = stop(self.proc)
        self.probe.close()
        return code, out


@pytest.fixture
def graph(tmp_path):
    made = []

    def make(*sets, plant_only=False, lockstep=False):
        g = Graph(tmp_path, sets, plant_only, lockstep)
        made.append(g)
        return g

    yield make
    for g in made:
        if g.proc.poll() is None or g.probe.ctx.ok():
            g.stop()


def trajectory_msg(line, t_start, period=0.01):
    """A MultiDOFJointTrajectory of ``line`` (CartesianLine) starting at sim time t_start."""
    t = line.sample_times(period)
    poses, twists, accels = line.sample(t)
    return endpoint_trajectory_msg(t, poses, twists, accels, t_start, frame=IIWA_BASE_FRAME)


def endpoint_path(q, tool=None):
    m = model(tool)
    return np.array([m.fk(qq)[:3, 3] for qq in q])


# ------------------------------------------------------------------------------------------
# the plant: motors, pushes, wrist sensor
# ------------------------------------------------------------------------------------------

def sim(**overrides):
    """The plant's physics in this process (no ROS)."""
    from types import SimpleNamespace

    from sim_nodes.manipulator_plant import ManipulatorSim
    from sim_nodes.parameters import MANIPULATOR_PLANT
    values = {k: v.default for k, v in MANIPULATOR_PLANT.items()}
    values.update(overrides)
    return ManipulatorSim(SimpleNamespace(**values), warn=lambda line: None)


def test_tool_tip_changes_no_dynamics():
    s = sim(command_interface='effort', tool_tip_radius=0.015, tool_offset=TOOL)
    mdl = model(TOOL)
    for q in np.random.default_rng(3).uniform(-1.5, 1.5, (3, 7)):
        v = np.linspace(-1.0, 1.0, 7)
        M = np.array(s.pb.calculateMassMatrix(s.robot, q.tolist()))
        C = np.array(s.pb.calculateInverseDynamics(s.robot, q.tolist(), v.tolist(), [0.0] * 7))
        np.testing.assert_allclose(M, mdl.mass_matrix(q), atol=1e-10)
        np.testing.assert_allclose(C, mdl.nonlinear_effects(q, v), atol=1e-9)
    s.close()


def test_wrist_sensor_sign_convention_and_push_timeout():
    """Resting on a table the sensor reads the table pushing the tool up (+z in the world);
    a push adds the pushed force; 0.1 s of sim time after the last push message it is gone."""
    s = sim(initial_positions=TOOL_DOWN, tool_tip_radius=0.015, tool_offset=TOOL,
            contact_surface=True, surface_position=[0.616, 0.0, 0.3625],   # 1.5 mm into the tip
            surface_half_extents=[0.2, 0.3, 0.05], surface_stiffness=1e4)
    for _ in range(300):          # position mode, holding: the motors press the tip on the table
        s.step()
    s.take_sensor_mean()
    for _ in range(20):
        s.step()
    w = s.take_sensor_mean()
    q = s.read_state()[0]
    R = model().frame_pose(q, 'lbr_iiwa_link_7')[:3, :3]
    f_world = R @ w[:3]
    assert s.in_contact() == 1
    assert f_world[2] > 5.0, f_world                                   # the table pushes up
    assert np.linalg.norm(f_world[:2]) <= 0.5 * f_world[2]             # inside the friction cone
    # the moment about the sensor's origin is that of the force at the sphere's lowest point
    r = R @ np.array(TOOL) + [0.0, 0.0, -0.015]
    np.testing.assert_allclose(R @ w[3:], np.cross(r, f_world), atol=2e-3)
    s.close()
    # a push at the endpoint (tool offset 0.07 m along the tool axis), no contact
    s = sim(initial_positions=TOOL_DOWN, tool_offset=TOOL)
    s.set_external_wrench([0.0, 8.0, 0.0], [0.0, 0.0, 0.5])
    for _ in range(20):
        s.step()
    w = s.take_sensor_mean()
    q = s.read_state()[0]
    T = model().frame_pose(q, 'lbr_iiwa_link_7')
    r = T[:3, :3] @ np.array(TOOL)
    np.testing.assert_allclose(T[:3, :3] @ w[:3], [0.0, 8.0, 0.0], atol=1e-4)   # float32 poses
    np.testing.assert_allclose(T[:3, :3] @ w[3:], [0.0, 0.0, 0.5] + np.cross(r, [0, 8.0, 0]),
                               atol=1e-3)
    for _ in range(100):          # no new message: the push stops 0.1 s after the last one
        s.step()
    assert np.any(s.take_sensor_mean())
    s.step()
    np.testing.assert_allclose(s.take_sensor_mean(), 0.0)
    assert s.set_external_wrench([np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]) is not None
    s.close()

def test_position_controlled_plant_rigidly_opposes_a_push_torque_controlled_gives_way(graph):
    """(3.3.1): the position motors hold against a 20 N push; (3.3.2) with the effort
    interface the same push moves the (gravity-compensated, PD-held) arm."""
    moved = {}
    for interface in ('position', 'effort'):
        g = graph(f'manipulator_plant.command_interface={interface}', plant_only=True)
        g.wait_sim(0.3)
        t, q, _, _ = g.states()
        x0 = endpoint_path(q[-1:])[0]
        t_push, t_last = g.push([0.0, 20.0, 0.0], 1.0)
        t, q, _, _ = g.states(t_push, t_last)
        moved[interface] = np.max(np.linalg.norm(endpoint_path(q) - x0, axis=1))
        # the sensor reports the push: environment on tool = +20 N along world y
        # a sample from the middle of the push: at real time on a loaded machine this
        # process's 5 ms pushes can pause past the 0.1 s timeout near the end
        tw, w = g.wrenches(t_push + 0.05, t_last)
        k = len(tw) // 2
        tq, q, _, _ = g.states(tw[k] - 0.0025, tw[k])
        R = model().frame_pose(q[-1], 'lbr_iiwa_link_7')[:3, :3]
        R_prev = model().frame_pose(q[0], 'lbr_iiwa_link_7')[:3, :3]
        # the reading is the mean over the 2 ms period, R the pose at its end: the moving
        # effort-mode arm turns the sensor by up to its rotation over that period (1.5 mN on
        # a quiet machine, 6.5 mN seen under load), so that much more is allowed
        turned = np.arccos(np.clip((np.trace(R_prev.T @ R) - 1.0) / 2.0, -1.0, 1.0))
        np.testing.assert_allclose(R @ w[k, :3], [0.0, 20.0, 0.0], atol=5e-3 + 20.0 * turned)
        code, out = g.stop()
        assert code == 0, out[-2000:]
    assert moved['position'] < 1e-3, moved
    assert moved['effort'] > 5 * moved['position'] and moved['effort'] > 2e-3, moved


# ------------------------------------------------------------------------------------------
# §3.4, §3.5: a Cartesian straight line at 0.2 m/s
# ------------------------------------------------------------------------------------------

def run_line(g):
    """Send the 0.25 m line at 0.2 m/s; returns (RMS m, final error m, (median cruise speed,
    p99 speed) m/s over 20 ms, exit code, output)."""
    g.wait_sim(0.5)
    _, q, _, _ = g.states()
    T0 = model().fk(q[-1])
    T1 = T0.copy()
    T1[:3, 3] += [0.0, 0.25, -0.1]
    line = CartesianLine(T0, T1, profile='trapezoidal', v_max=0.2, a_max=1.0)
    t_start = g.now() + 0.5
    g.pub(MultiDOFJointTrajectory, '/endpoint_controller/trajectory').publish(
        trajectory_msg(line, t_start))
    t_end = t_start + line.duration
    assert wait_for(lambda: g.now() > t_end + 0.5, 60)
    t, q, _, _ = g.states(t_start, t_end + 0.3)
    x = endpoint_path(q)
    x_ref = np.array([line.sample(min(tt - t_start, line.duration))[0][:3, 3] for tt in t])
    err = np.linalg.norm(x - x_ref, axis=1)
    rms = float(np.sqrt(np.mean(err ** 2)))
    # speed over 20 ms (10 states): a position-controlled motor's speed is a stair-step
    # from one 2 ms command to the next, and at real time a late command holds for a period
    speed = np.linalg.norm(x[10:] - x[:-10], axis=1) / (t[10:] - t[:-10])
    code, out = g.stop()
    print(f'RMS {rms * 1e3:.3f} mm, max {err.max() * 1e3:.3f} mm, '
          f'peak speed {speed.max():.3f} m/s')
    cruise = speed[speed > 0.5 * np.max(speed)]
    return rms, err[-1], (float(np.median(cruise)), float(np.percentile(speed, 99))), code, out


# Both at real time. §3.4 on the position interface tracked with 0.11-0.13 mm RMS (load ~6,
# 2026-12-17, three runs) but with 24-25 mm (an oscillation) in some runs on a heavily
# loaded machine earlier the same day, before the loop's messages went to CDR bytes: the
# 5 mm bound is for such a machine; the torque law §3.5 holds 0.07 mm.
@pytest.mark.parametrize('interface,rms_max,lockstep', [('position', 5e-3, False),
                                                        ('effort', 2e-3, False)])
def test_straight_line_at_0p2_m_per_s(graph, interface, rms_max, lockstep):
    rms, final, speed, code, out = run_line(graph(
        '/**.mode=endpoint_position', f'/**.command_interface={interface}',
        'endpoint_controller.dynamics=full', lockstep=lockstep))
    # cruises at 0.2 m/s; at real time the position interface ripples by up to ~0.09 m/s
    # (a late command holds for a period, 2026-12-17: p99 0.23-0.29 m/s over 20 ms)
    assert 0.18 < speed[0] < 0.22 and speed[1] < 0.35, speed
    assert rms < rms_max, out[-3000:]
    assert final < 1e-3
    assert code == 0, out[-2000:]


def test_lockstep_and_real_time_agree(graph):
    """The same torque-law line in the lock-step test mode and at real time: both within the
    line tolerance, and within it of each other (real time costs no accuracy)."""
    sets = ('/**.mode=endpoint_position', '/**.command_interface=effort',
            'endpoint_controller.dynamics=full')
    rms = {}
    for lockstep in (True, False):
        rms[lockstep], final, _, code, out = run_line(graph(*sets, lockstep=lockstep))
        assert code == 0, out[-2000:]
        assert final < 1e-3
    print(f'lockstep {rms[True] * 1e3:.3f} mm, real time {rms[False] * 1e3:.3f} mm')
    assert rms[True] < 2e-3 and rms[False] < 2e-3, rms
    assert abs(rms[True] - rms[False]) < 1e-3, rms


@pytest.mark.parametrize('lossy', ['manipulator_plant.publish_rate=250.0',
                                   'manipulator_plant.drop_joint_states=0.2'])
def test_torque_line_robust_to_slow_and_lost_ticks(graph, lossy):
    """The torque law acts on the measured interval between states: a 250 Hz plant, or one
    that loses 20 % of its joint states at random, still tracks the line (RMS < 2 mm)."""
    rms, final, _, code, out = run_line(graph(
        '/**.mode=endpoint_position', '/**.command_interface=effort',
        'endpoint_controller.dynamics=full', lossy))
    assert rms < 2e-3, out[-3000:]
    assert final < 1e-3
    assert code == 0, out[-2000:]
    if 'drop' in lossy:
        assert 'skipped' in out, 'the controller says that it lost joint states'


# ------------------------------------------------------------------------------------------
# §3.6, §3.7: force regulation against the table
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('interface,lossy,source', [
    ('velocity', None, 'sensor'), ('effort', None, 'sensor'),
    # §3.6 acts on the measured interval between states: stable on a 250 Hz plant and on
    # one that loses 20 % of its joint states at random
    ('effort', 'manipulator_plant.publish_rate=250.0', 'sensor'),
    ('effort', 'manipulator_plant.drop_joint_states=0.2', 'sensor'),
    # §3.7 on F_m = J^-T (tau - C qd - G) (4.9) from the velocity motors' torques, no sensor
    # in the loop (the plant's wrist sensor, read here, is the independent measurement)
    ('velocity', None, 'joint_torques')])
def test_force_regulation_against_the_table(graph, interface, lossy, source):
    g = graph('/**.mode=endpoint_force', f'/**.command_interface={interface}',
              'endpoint_controller.dynamics=gravity',
              f'endpoint_controller.wrench_source={source}', *TABLE, *([lossy] if lossy else []))
    g.wrench_reference([0.0, 0.0, -3.0])           # approach: push down with 3 N
    assert wait_for(lambda: len(g.wrenches(g.now() - 0.5)[1]) > 100
                    and np.all(-g.wrenches(g.now() - 0.5)[1][:, 2] > 2.0), 60), \
        'contact not made'
    t_contact = g.now() - 0.5
    g.wait_sim(0.5)
    t_step = g.now()
    g.wrench_reference([0.0, 0.0, -10.0])
    g.wait_sim(3.5)
    readers = [i.node_name for i in g.probe.node.get_subscriptions_info_by_topic(
        '/force_torque_sensor_broadcaster/wrench')]
    code, out = g.stop()
    # the controller reads the sensor (through its hidden _endpoint_controller_latest
    # helper) only when F_m comes from it
    assert any('endpoint_controller' in n for n in readers) == (source == 'sensor'), readers
    t, w = g.wrenches(t_contact)
    # the sensor frame's z points down along the tool: the table pushes the tool up, -z
    normal = -w[:, 2]
    assert np.all(normal > 1.0), f'contact lost: min normal force {normal.min():.3f} N'
    after = t >= t_step
    m = step_metrics(t[after], normal[after], final_value=10.0, reference=10.0,
                     settling_band=0.5 / abs(10.0 - normal[after][0]),
                     min_settled_fraction=0.3)
    held = normal[t >= t_step + 2.0]
    print(f'{interface}, F_m from {source}: settling (5 % of 10 N) {m.settling_time} s, '
          f'overshoot {m.overshoot_percent} %, steady {held.mean():.3f} N +- {held.std():.3f}, '
          f'RMS error {np.sqrt(np.mean((held - 10.0) ** 2)):.4f} N, max '
          f'{np.abs(held - 10.0).max():.4f} N over {len(held)} readings')
    assert m.settled and m.settling_time < 2.0, out[-3000:]
    assert np.all(np.abs(held - 10.0) < 0.5), (held.min(), held.max())
    assert code == 0, out[-2000:]
    if source == 'joint_torques':
        assert 'wrench from joint_torques' in out, out[-3000:]
        assert 'no valid effort' not in out and 'holding the present pose' not in out, \
            out[-3000:]
    if interface == 'effort' and lossy is None:
        # the wrist sensor agrees with the joint torques: at rest tau = G(q) - J_s^T W_env
        ts, q, _, tau = g.states(t_step + 2.5)
        mdl = model()
        Js = mdl.frame_jacobian(q[-1], 'lbr_iiwa_link_7')
        W = np.linalg.lstsq(Js.T, mdl.gravity(q[-1]) - tau[-1], rcond=None)[0]
        R = mdl.frame_pose(q[-1], 'lbr_iiwa_link_7')[:3, :3]
        np.testing.assert_allclose(R @ w[-1, :3], W[:3], atol=0.5)


# ------------------------------------------------------------------------------------------
# torque mode: gravity-compensated float, impedance
# ------------------------------------------------------------------------------------------

def test_gravity_compensated_float_moves_when_pushed_and_stays(graph):
    g = graph('/**.mode=endpoint_position', '/**.command_interface=effort',
              'endpoint_controller.stiffness=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]',
              'endpoint_controller.null_space_task=none')
    g.wait_sim(0.5)
    _, q, _, _ = g.states()
    x0 = endpoint_path(q[-1:])[0]
    t_push, t_last = g.push([0.0, 5.0, 0.0], 1.0)
    t_free = t_last + 0.1                   # the plant drops a push 0.1 s after its last message
    g.wait_sim(2.5)
    code, out = g.stop()
    t, q, _, _ = g.states(t_free)
    x = endpoint_path(q)
    moved = np.linalg.norm(x[0] - x0)
    drift = np.max(np.linalg.norm(x[t <= t_free + 2.0] - x[0], axis=1))
    print(f'float: pushed {moved * 1e3:.1f} mm, drift over 2 s {drift * 1e3:.2f} mm')
    assert moved > 0.03, 'a 5 N push moves the floating arm'
    assert drift < 0.01
    assert code == 0, out[-2000:]


def test_impedance_deflects_by_force_over_stiffness_and_returns(graph):
    K, F = 1000.0, 10.0          # config stiffness (N/m) and the push (N)
    # a push lasts 0.5 s after its last message here, so that a stalled test process (a
    # loaded machine) does not interrupt it; the 0.1 s default is tested above
    g = graph('/**.mode=endpoint_position', '/**.command_interface=effort',
              'manipulator_plant.external_wrench_timeout=0.5')
    g.wait_sim(0.5)
    _, q, _, _ = g.states()
    x0 = endpoint_path(q[-1:])[0]
    t_push, t_last = g.push([0.0, F, 0.0], 2.0)
    g.wait_sim(2.5)
    code, out = g.stop()
    t, q, _, _ = g.states(t_last - 0.5, t_last)
    deflection = endpoint_path(q).mean(axis=0) - x0
    # the wrist sensor feels the push: it was steady over that window
    tw, w = g.wrenches(t_last - 0.5, t_last)
    R = model().frame_pose(q[-1], 'lbr_iiwa_link_7')[:3, :3]
    pushed = (R @ w[:, :3].T).T
    t, q, _, _ = g.states(t_last + 2.0)
    back = np.linalg.norm(endpoint_path(q)[-1] - x0)
    print(f'impedance: deflection {np.round(deflection * 1e3, 3)} mm (F/K = {F / K * 1e3} mm), '
          f'push {pushed[:, 1].min():.2f}..{pushed[:, 1].max():.2f} N, '
          f'after release {back * 1e3:.3f} mm')
    assert np.all(np.abs(pushed[:, 1] - F) < 0.01 * F), 'the push was not steady'
    assert deflection[1] == pytest.approx(F / K, rel=0.2)
    assert abs(deflection[0]) < 0.2 * F / K and abs(deflection[2]) < 0.2 * F / K
    assert back < 0.1 * F / K
    assert code == 0, out[-2000:]


def _param(g, *args):
    """``robolab param ARGS`` against the graph, as a user types it."""
    return subprocess.run([sys.executable, '-m', 'robolab_ros.cli', 'param', *args],
                          env=graph_env(g.domain), capture_output=True, text=True, timeout=60)


def _deflection(g, F, duration=2.0):
    """y deflection (m) of the endpoint over the last 0.5 s of a push of F N along y."""
    _, q, _, _ = g.states()
    x0 = endpoint_path(q[-1:])[0]
    _, t_last = g.push([0.0, F, 0.0], duration)
    _, q, _, _ = g.states(t_last - 0.5, t_last)
    return (endpoint_path(q).mean(axis=0) - x0)[1]


def test_live_stiffness_softer_deflects_more_bad_and_structural_values_refused(graph):
    """Live tuning (ros/params.py) over DDS with the real CLI: the impedance stiffness
    lowered while the arm runs deflects it more under the same push, the change does not
    step the torque command, an invalid value and a structural parameter are refused with
    the node's reason and the run goes on with the value set before."""
    F, K1, K2 = 10.0, 1000.0, 400.0
    soft = f'[{K2}, {K2}, {K2}, 5.0, 5.0, 5.0]'
    g = graph('/**.mode=endpoint_position', '/**.command_interface=effort',
              'manipulator_plant.external_wrench_timeout=0.5')
    g.wait_sim(0.5)
    d1 = _deflection(g, F)
    g.wait_sim(2.0)                  # released 0.5 s after the last push message; settled
    t0 = g.now()
    done = _param(g, 'set', 'endpoint_controller', 'stiffness', soft)
    t1 = g.now()
    bad = _param(g, 'set', 'endpoint_controller', 'stiffness',
                 f'[{K2}, -1.0, {K2}, 5.0, 5.0, 5.0]')
    short = _param(g, 'set', 'endpoint_controller', 'damping', '[60.0, 60.0]')
    structural = _param(g, 'set', 'endpoint_controller', 'command_interface', 'velocity')
    kept = _param(g, 'get', 'endpoint_controller', 'stiffness')
    g.wait_sim(0.5)
    d2 = _deflection(g, F)
    g.wait_sim(0.5)
    code, out = g.stop()
    # the torque command around the change against the same span at rest before it
    t, _, _, tau = g.states(t0 - 1.0, t1 + 0.5)
    step = np.abs(np.diff(tau, axis=0)).max()
    rest = np.abs(np.diff(tau[t < t0], axis=0)).max()
    print(f'live stiffness: deflection {d1 * 1e3:.2f} mm at K = {K1}, {d2 * 1e3:.2f} mm at '
          f'K = {K2} (F/K: {F / K1 * 1e3:.1f}, {F / K2 * 1e3:.1f} mm); largest torque change '
          f'per state across the change {step:.4f} N m, at rest {rest:.4f} N m; set took '
          f'{t1 - t0:.2f} s of sim time')
    assert done.returncode == 0 and done.stdout == 'Set parameter successful\n', done.stderr
    assert bad.returncode == 2 and bad.stderr.startswith('Setting parameter failed: ') and \
        "'stiffness'" in bad.stderr and 'finite numbers >= 0' in bad.stderr, bad.stderr
    assert short.returncode == 2 and "'damping'" in short.stderr and \
        '(got 2)' in short.stderr, short.stderr
    assert structural.returncode == 2 and 'read at start only' in structural.stderr, \
        structural.stderr
    assert kept.stdout == f"Double values are: array('d', {[K2] * 3 + [5.0] * 3})\n", \
        kept.stdout
    assert d1 == pytest.approx(F / K1, rel=0.2)
    assert d2 == pytest.approx(F / K2, rel=0.2)         # the new, not the refused, value
    # a late answer (the parameter calls run in the controller's executor) lets the plant
    # hold a torque one period longer: 0.055 N m per state in a fresh-clone CI run, 0.011 on
    # a quiet machine. The change is made at rest (error ~0), so this bounds the torque
    # change to a late answer's; the bumpless rule itself is shown mid-move by the joint
    # controller's live-kp test
    assert step < max(3.0 * rest, 0.1), 'the gain change stepped the torque command'
    assert code == 0, out[-2000:]


# ------------------------------------------------------------------------------------------
# singularity robustness (4.3)
# ------------------------------------------------------------------------------------------

def test_point_beyond_reach_bounded_speeds_no_growing_oscillation(graph):
    g = graph('/**.mode=endpoint_position', '/**.command_interface=velocity')
    g.wait_sim(0.5)
    _, q, _, _ = g.states()
    mdl = model()
    shoulder = mdl.joint_positions(q[-1])[1]
    reach = np.linalg.norm(mdl.fk(np.zeros(7))[:3, 3] - shoulder)     # the arm stretched out
    T = mdl.fk(q[-1])
    direction = (T[:3, 3] - shoulder) / np.linalg.norm(T[:3, 3] - shoulder)
    T_goal = T.copy()
    T_goal[:3, 3] = shoulder + direction * (reach + 0.5)
    line = CartesianLine(T_goal, T_goal, profile='quintic', duration=0.01)
    t0 = g.now() + 0.2
    g.pub(MultiDOFJointTrajectory, '/endpoint_controller/trajectory').publish(
        trajectory_msg(line, t0))
    assert wait_for(lambda: g.now() > t0 + 5.5, 90)
    code, out = g.stop()
    t, q, qd, _ = g.states(t0)
    peak = np.abs(qd).max(axis=0)
    print(f'singularity: peak joint speeds {np.round(peak, 3)} rad/s')
    assert np.all(peak <= SPEED_LIMIT * 1.01), peak
    amplitude = []
    for k in range(5):
        w = (t >= t0 + 0.5 + k) & (t < t0 + 1.5 + k)
        amplitude.append(np.abs(qd[w]).max())
    print('max |qd| per second', np.round(amplitude, 5))
    assert all(b <= a * 1.05 + 1e-3 for a, b in zip(amplitude, amplitude[1:])), amplitude
    x = endpoint_path(q[-1:])[0]
    assert np.linalg.norm(x - shoulder) > 0.9 * reach, 'the arm stretches towards the point'
    assert 'limited this tick' in out
    assert code == 0, out[-2000:]


# ------------------------------------------------------------------------------------------
# the whole manipulator graph: joint mode leaves the commands to the joint controller
# ------------------------------------------------------------------------------------------

def test_manipulator_graph_joint_mode_pose_only(tmp_path):
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(PoseStamped, '/endpoint_controller/pose', depth=5000)
    probe.record(JointState, '/joint_states', depth=5000)
    launched = Launched(['manipulator', '--domain-id', str(d)], graph_env(d))
    try:
        assert wait_for(lambda: len(probe.messages('/endpoint_controller/pose')) > 200, 90), \
            launched.output()[-3000:]
        key = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec)  # noqa: E731

        def matched():
            js = {key(m): m for m in probe.messages('/joint_states')}
            return [(m, js[key(m)]) for m in probe.messages('/endpoint_controller/pose')
                    if key(m) in js]
        # (the two subscriptions may match the graph at different moments under load)
        assert wait_for(lambda: len(matched()) > 100, 60), \
            'the pose is stamped with the joint state it comes from'
        poses = probe.messages('/endpoint_controller/pose')
        assert all(m.header.frame_id == 'lbr_iiwa_link_0' for m in poses)
        pairs = matched()
        mdl = model()
        for m, s in pairs[-50:]:
            np.testing.assert_allclose(
                [m.pose.position.x, m.pose.position.y, m.pose.position.z],
                mdl.fk(np.array(s.position))[:3, 3], atol=1e-9)
        pubs = probe.node.get_publishers_info_by_topic('/forward_position_controller/commands')
        assert 'endpoint_controller' not in [p.node_name for p in pubs]
    finally:
        launched.interrupt()
        launched.kill()
        probe.close()



def test_a_push_beyond_max_external_force_is_dropped_with_the_reason():
    # the fuzz sent 1e300 N: applied, it flung the arm 6 rad
    s = sim()
    reason = s.set_external_wrench([1e300, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert reason is not None and 'max_external_force 500 N' in reason, reason
    assert s.set_external_wrench([0.0, 0.0, 0.0], [0.0, 60.0, 0.0]) is not None  # > 50 N m
    assert s.push is None
    assert s.set_external_wrench([0.0, 400.0, 0.0], [0.0, 0.0, 40.0]) is None
    s.close()
