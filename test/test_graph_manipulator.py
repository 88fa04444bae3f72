"""The manipulator graph over real DDS: plant and controller as separate processes.

Each test runs on its own ROS domain (localhost discovery only), starts the graph with the
project's own launcher, talks to it from an in-test rclpy participant, and stops every
process it started by process group.
"""

import os
import re
import signal
import time

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.launch.harness import Launched, Monitor, graph_env
from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
from support import reserve_domain_id, start, stop, wait_for

GOAL = [0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5]
START = list(IIWA_READY)   # config/manipulator.yaml initial_positions


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split()[2] != 'Z'
    except FileNotFoundError:
        return False


@pytest.fixture
def graph():
    """Start ``robolab launch manipulator`` with extra args; yields (launched, probe)."""
    made = []

    def make(*args):
        d = reserve_domain_id()
        probe = Monitor(d)
        probe.record(JointState, '/joint_states')
        launched = Launched(['manipulator', '--domain-id', str(d), *args], graph_env(d))
        made.append((launched, probe))
        assert wait_for(lambda: len(probe.messages('/joint_states')) > 10, 60), \
            launched.output()
        return launched, probe

    yield make
    for launched, probe in made:
        launched.interrupt()
        launched.kill()
        probe.close()


def test_joint_states_contract(graph):
    launched, probe = graph()
    probe.record(Clock, '/clock', best_effort=True)
    probe.clear('/joint_states')
    assert wait_for(lambda: len(probe.messages('/joint_states')) >= 1000, 60)
    msgs = probe.messages('/joint_states')
    for m in msgs:
        assert list(m.name) == list(IIWA_JOINTS)
        assert len(m.position) == len(m.velocity) == len(m.effort) == 7
    t = np.array([stamp(m) for m in msgs])
    assert np.all(np.diff(t) > 0), 'stamps must strictly increase'
    # 500 Hz of sim time: the plant publishes every 2nd 1 ms physics step, so consecutive
    # stamps are 2 ms apart. (A listener starved of CPU may lose a sample from the writer's
    # depth-10 history: then the gap is a whole multiple of 2 ms.)
    ticks = np.diff(t) / 0.002
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-3)
    assert np.mean(np.round(ticks) == 1) > 0.9
    assert probe.messages('/clock'), 'the plant publishes /clock'


def _reach(probe, goal, timeout):
    pub = probe.publisher(JointState, '/goal_joints')
    assert probe.wait_subscribers(pub)
    pub.publish(JointState(name=list(IIWA_JOINTS), position=goal))

    def err():
        return np.max(np.abs(np.array(probe.messages('/joint_states')[-1].position) - goal))
    wait_for(lambda: err() < 0.005, timeout)
    time.sleep(0.5)  # and it stays there
    return err()


@pytest.mark.parametrize('interface', ['position', 'effort'])
def test_reaches_joint_goal(graph, interface):
    launched, probe = graph('--set', f'/**.command_interface={interface}')
    final = _reach(probe, GOAL, timeout=60)
    assert final < 0.01, launched.output()[-3000:]


def test_bad_commands_are_dropped_and_last_valid_kept():
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(JointState, '/joint_states')
    plant = start(['python', '-m', 'sim_nodes.manipulator_plant'], graph_env(d))
    try:
        assert wait_for(lambda: len(probe.messages('/joint_states')) > 10, 60)
        pub = probe.publisher(Float64MultiArray, '/forward_position_controller/commands')
        assert probe.wait_subscribers(pub)
        target = np.array(START) + np.array([0.2, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
        for _ in range(100):
            pub.publish(Float64MultiArray(data=target.tolist()))
            time.sleep(0.01)
        assert wait_for(lambda: np.max(np.abs(
            np.array(probe.messages('/joint_states')[-1].position) - target)) < 2e-3, 30)
        probe.clear('/joint_states')
        # wrong lengths for 1.2 s, then NaN/inf for 1.2 s: the warning is throttled to one
        # line a second, so each kind gets its line
        for bad in ([[0.0] * 6, [1.0] * 8], [[float('nan')] * 7, [float('inf')] + [0.0] * 6]):
            for i in range(120):
                pub.publish(Float64MultiArray(data=bad[i % 2]))
                time.sleep(0.01)
        msgs = probe.messages('/joint_states')
        assert len(msgs) > 100, 'the plant keeps running'
        q = np.array([m.position for m in msgs])
        assert np.max(np.abs(q - target)) < 2e-3, \
            'the arm stays where the last valid command put it'
        assert plant.poll() is None
    finally:
        code, out = stop(plant)
        probe.close()
    assert 'dropped command' in out and 'not matching the expected size (7)' in out
    assert 'non-finite' in out
    assert code == 0, out[-2000:]


def test_killed_controller_is_reported_and_plant_holds(graph):
    launched, probe = graph()
    pids = launched.pids()
    probe.record(Float64MultiArray, '/forward_position_controller/commands')
    # Kill it mid-run: once it is commanding the plant.
    assert wait_for(lambda: len(probe.messages('/forward_position_controller/commands')) > 50,
                    60), launched.output()
    q_before = np.array(probe.messages('/joint_states')[-1].position)
    os.kill(pids['joint_controller'], signal.SIGKILL)
    assert launched.wait_line('joint_controller exited with code -9', 15), launched.output()
    assert launched.wait_line('holding position', 15), launched.output()
    probe.clear('/joint_states')
    assert wait_for(lambda: len(probe.messages('/joint_states')) > 500, 30), launched.output()
    assert alive(pids['manipulator_plant'])
    q = np.array([m.position for m in probe.messages('/joint_states')])
    assert np.max(np.abs(q - q_before)) < 5e-3, 'the plant holds the arm where it was'
    t0 = time.monotonic()
    code = launched.interrupt()       # Ctrl-C
    assert code is not None and time.monotonic() - t0 < 6.0
    assert code == 3, 'a node died during the run'
    assert not any(alive(p) for p in pids.values()), 'no stray processes after Ctrl-C'


def test_exit_on_failure_stops_the_graph(graph):
    launched, probe = graph('--exit-on-failure')
    pids = launched.pids()
    os.kill(pids['joint_controller'], signal.SIGKILL)
    try:
        code = launched.proc.wait(15)
    except Exception:
        code = None
    assert code == 1, launched.output()
    assert 'joint_controller exited with code -9' in launched.output()
    assert not alive(pids['manipulator_plant'])


def test_duration_ends_the_run_in_graph_time():
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(JointState, '/joint_states')
    launched = Launched(['manipulator', '--domain-id', str(d), '--duration', '6.0'], graph_env(d))
    try:
        code = launched.proc.wait(90)
        assert code == 0, launched.output()
        assert 'stopping (duration)' in launched.output()
        t = [stamp(m) for m in probe.messages('/joint_states')]
        assert t, 'the probe heard the plant during the run'
        # The launcher stops the graph at 6.0 s of sim time; the plant (at real time) runs on
        # for as long as it takes to receive SIGINT and stop (0.2 s here, more under load).
        # The last state the probe hears may be the one before the stop (one publish period,
        # 2 ms, when the plant stops at once).
        assert 6.0 - 0.005 <= t[-1] < 7.5
        assert not any(alive(p) for p in launched.pids().values())
    finally:
        launched.kill()
        probe.close()


@pytest.mark.parametrize('discovery_range', ['LOCALHOST', 'SUBNET'])
def test_recorded_run_starts_at_graph_time_zero(tmp_path, discovery_range):
    """INTERFACES.md "Start of a graph": sim time waits until every node and the recorder
    subscribe, so ``--record --duration D`` holds D * 500 (+-1 %) joint states from t = 0
    (at most 2 ms), and the diagnostics summary names each node."""
    from rosbags.highlevel import AnyReader
    from pathlib import Path

    d = reserve_domain_id()
    bag = tmp_path / 'run'
    launched = Launched(['manipulator', '--domain-id', str(d), '--duration', '3.0',
                         '--record', str(bag)],
                        graph_env(d, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range))
    try:
        code = launched.proc.wait(150)
    finally:
        launched.kill()
    out = launched.output()
    assert code == 0, out
    assert 'graph ready after' in out, out
    for node in ('manipulator_plant', 'joint_controller', 'endpoint_controller',
                 'manipulator_planner', 'trajectory_generator'):
        assert f'diagnostics: {node} ' in out, out
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/joint_states']
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp
                  for c, _, raw in reader.messages(connections=conns)]
    t = sorted(s.sec + s.nanosec * 1e-9 for s in stamps)
    assert t[0] <= 0.002 + 1e-9, t[:3]
    in_run = [x for x in t if x <= 3.0 + 1e-9]
    assert abs(len(in_run) - 1500) <= 15, (len(in_run), len(t))


def test_plant_none_waits_for_the_driver_and_counts_the_duration_from_ready():
    """--plant none: the launcher names the missing driver until something publishes
    /joint_states (here the plant, started on its own as a real driver would be), then says
    the graph is ready and counts --duration (wall time) from that moment."""
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d), '--plant', 'none',
                         '--duration', '3.0'], graph_env(d))
    driver = None
    try:
        assert launched.wait_line('started joint_controller', 60), launched.output()
        time.sleep(3.0)
        assert 'graph ready' not in launched.output()           # no driver: not ready
        driver = start(['python', '-m', 'robolab_ros.cli', 'run', 'manipulator_plant',
                        '--ros-args', '-p', "ready_subscribers:=['']"], graph_env(d))
        assert launched.wait_line('graph ready after', 90), launched.output()
        t_ready = time.monotonic()
        code = launched.wait(90)
        ran = time.monotonic() - t_ready
    finally:
        if driver is not None:
            stop(driver)
        launched.kill()
    out = launched.output()
    assert code == 0, out
    assert 3.0 <= ran, (ran, out)                               # --duration from ready on
    assert re.search(r'diagnostics: joint_controller OK: .*commands out rate \(Hz\) '
                     r'[1-9]\d\d', out), out                        # it answered the driver


def _set_param_during(probe, count, node, name, value):
    """Set ``node``'s parameter through rclpy's parameter service client of the probe;
    returns (result, ``count()`` before and after the call)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = probe.node.create_client(SetParameters, f'/{node}/set_parameters')
    assert client.wait_for_service(timeout_sec=20), f'no /{node}/set_parameters'
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    i0 = count()
    future = client.call_async(req)
    assert wait_for(future.done, 20, interval=0.001), 'set_parameters did not answer'
    i1 = count()
    probe.node.destroy_client(client)
    return future.result().results[0], i0, i1


@pytest.mark.parametrize('ki', [1.0, 0.0])
def test_live_kp_change_mid_motion_is_bumpless_with_an_integrator(graph, ki):
    """Joint controller, velocity interface, a move under way: velocity_kp raised live
    10 -> 40 1/s. With ki > 0 the integral absorbs the change (JointTrackingController.
    set_params): the command has no step; with ki = 0 (the control case) it steps by dkp e."""
    cmd = '/forward_velocity_controller/commands'
    kis = [ki] * 7
    launched, probe = graph('--set', '/**.command_interface=velocity',
                            '--set', f'joint_controller.velocity_ki={kis}')
    # each command tagged with the stamp of the newest joint state (the one it answers):
    # at real time a tick now and then answers a state late or skips one, and the command's
    # first difference per tick then doubles without any step in the law
    tagged = []

    def on_command(msg):
        states = probe.received['/joint_states']
        if states:
            tagged.append((stamp(states[-1][1]), np.array(msg.data)))
    probe.node.create_subscription(Float64MultiArray, cmd, on_command, 20000)
    pub = probe.publisher(JointState, '/goal_joints')
    assert probe.wait_subscribers(pub)
    pub.publish(JointState(name=list(IIWA_JOINTS), position=GOAL))
    assert wait_for(lambda: np.max(np.abs(np.array(probe.messages('/joint_states')[-1].velocity)))
                    > 0.3, 30), 'the move did not start'
    r, i0, i1 = _set_param_during(probe, lambda: len(tagged), 'joint_controller',
                                  'velocity_kp', [40.0] * 7)
    assert r.successful, r.reason
    def err():
        return np.max(np.abs(np.array(probe.messages('/joint_states')[-1].position) - GOAL))
    reached = wait_for(lambda: err() < 0.01, 30)           # and the move goes on to the goal
    rows = list(tagged)
    keep = [k for k in range(len(rows) - 1) if rows[k + 1][0] > rows[k][0]] + [len(rows) - 1]
    i0 = sum(1 for k in keep if k < i0)
    i1 = sum(1 for k in keep if k < i1)
    t = np.array([rows[k][0] for k in keep])
    u = np.array([rows[k][1] for k in keep])
    # the command's rate per 2 ms period of state time; a step of the command at one tick is
    # a rate far off its neighbours' mean
    d = np.diff(u, axis=0) / (np.diff(t) / 0.002)[:, None]
    spike = np.abs(d[1:-1] - 0.5 * (d[:-2] + d[2:])).max(axis=1)
    around = spike[max(i0 - 3, 0):i1 + 1].max()
    before = spike[max(i0 - 250, 0):i0 - 3].max()
    print(f'ki {ki}: largest one-tick step of the command across the change {around:.5f} '
          f'rad/s, in the 0.5 s of motion before {before:.5f} rad/s (commands {i0}..{i1})')
    if ki:
        assert around < 5e-4, 'the kp change stepped the command'
    else:
        assert around > 1e-3, 'without an integrator the command steps by dkp e'
    assert reached, f'{err():.4f} rad from the goal\n' + launched.output()[-3000:]


def test_a_goal_at_the_joint_limits_is_reached_with_the_command_never_beyond(graph):
    """Position interface: a goal 1 nrad inside the URDF limits of joints 2, 4 and 6. At rest
    the integral of the PID (2.28) would push some of those joints' commands past their
    limits by the servo's tiny droop; the law clamps the command to the limit (anti-windup
    'clamp': the integrator holds), so every command is within the limits, some sit exactly
    on them, and the goal is reached."""
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path
    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS)
    lo, hi = model.lower, model.upper
    goal = np.array(START)
    near = {1: hi[1] - 1e-9, 3: lo[3] + 1e-9, 5: hi[5] - 1e-9}
    for j, v in near.items():
        goal[j] = v
    cmd = '/forward_position_controller/commands'
    launched, probe = graph()
    probe.record(Float64MultiArray, cmd)
    final = _reach(probe, goal.tolist(), timeout=60)
    time.sleep(1.0)                          # a second at rest on the limits
    u = np.array([m.data for m in probe.messages(cmd)])
    assert len(u) > 1000, launched.output()[-3000:]
    below, above = u - lo, hi - u
    on_limit = int(np.sum(below[:, [1, 3, 5]] == 0) + np.sum(above[:, [1, 3, 5]] == 0))
    print(f'{len(u)} commands; smallest margin to a limit {min(below.min(), above.min()):.3g} '
          f'rad; {on_limit} joint commands exactly on a limit; final error {final:.2e} rad')
    assert below.min() >= 0.0 and above.min() >= 0.0, 'a command beyond the URDF limits'
    assert on_limit > 0, 'the clamp never acted: the test did not reach the limits'
    assert final < 0.01, '\n'.join(line for line in launched.output().splitlines()
                                    if 'skipped' not in line)[-4000:]
