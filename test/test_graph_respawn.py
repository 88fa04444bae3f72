"""Kill and come back (issue 19 item 3, README "Kill and come back"): each node of the
manipulator graph killed with SIGKILL mid-motion, at real time.

What is checked, against the plant's own joint states and the launcher's output:

- the launcher reports the death in one line (node, pid, code, what it means) and the other
  processes keep running;
- the joint controller killed mid-motion: the plant holds the arm (no motion > 1 mrad from
  its command timeout on, also while the respawned controller takes over);
- with ``--respawn`` each node starts again after ``--respawn-delay``, rejoins over DDS (a
  subscription of a new endpoint, not the dead one's that DDS keeps until its lease ends)
  and the next joint goal is reached;
- the planner, the generator and the endpoint controller killed mid-motion: the joint
  controller holds the whole trajectory, so the motion in progress still ends at its goal;
- a node that dies at start is restarted at most ``respawn_max`` times in a row, then left
  dead;
- ``--duration`` ends the run while a restart is pending, and nothing is restarted while the
  launcher stops.
"""

import os
import signal
import time

import numpy as np
import yaml
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.launch.graph import config_dir
from robolab_ros.launch.harness import Launched, Monitor, graph_env, pid_alive as alive, stamp
from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
from robolab_ros.ros.topics import GOAL_JOINTS, PLANNER_JOINT_PATH
from support import reserve_domain_id, wait_for

COMMANDS = '/forward_position_controller/commands'
POSE = '/endpoint_controller/pose'
START = np.array(IIWA_READY)
COMMAND_TIMEOUT = 0.5      # s of sim time, config/manipulator.yaml manipulator_plant
DELAY = 1.0                # --respawn-delay
REACHED = 0.005            # rad, as test_graph_manipulator's goals
HOLD_TOL = 1e-3            # rad: "the plant holds" (issue 19: no motion > 1 mrad)
SETTLE = 0.1               # s after the command timeout for the arm to come to rest
# the first goal moves far enough that a kill lands mid-motion (1 rad at 1 rad/s: ~1.5 s)
FAR = START + np.array([1.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
GOAL = np.array([0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5])


class Run:
    """The manipulator graph with respawn on ``nodes``, and a monitor of its topics."""

    def __init__(self, nodes):
        d = reserve_domain_id()
        self.probe = Monitor(d)
        self.probe.record(JointState, '/joint_states')
        self.probe.record(Float64MultiArray, COMMANDS)
        self.launched = Launched(['manipulator', '--domain-id', str(d), '--respawn',
                                  ','.join(nodes), '--respawn-delay', str(DELAY)], graph_env(d),
                                 log_path=os.environ.get('RESPAWN_LOG'))
        self.goal_pub = self.probe.publisher(JointState, GOAL_JOINTS)
        try:
            self._wait_up(d)
        except BaseException:
            self.close()      # the test's finally never sees a Run that failed to start
            raise

    def _wait_up(self, d):
        # the plant publishes its t = 0 state while it waits for the graph: wait for the start
        assert self.launched.wait_line('graph ready after', 120), self.out()
        assert wait_for(lambda: len(self.probe.messages('/joint_states')) > 10, 60), self.out()
        assert self.probe.wait_subscribers(self.goal_pub), self.out()
        # every node up: the generator takes the planner's paths, the planner the goals
        assert wait_for(lambda: self.gids(PLANNER_JOINT_PATH, 'trajectory_generator') and
                        self.gids(GOAL_JOINTS, 'manipulator_planner'), 60), self.out()
        names = [n for n, _ in self.probe.node.get_node_names_and_namespaces()]
        assert len(names) == len(set(names)), f'another graph on domain {d}? {sorted(names)}'

    def out(self):
        return self.launched.output()[-4000:]

    def q(self):
        return np.array(self.probe.messages('/joint_states')[-1].position)

    def send(self, goal):
        self.goal_pub.publish(JointState(name=list(IIWA_JOINTS), position=list(goal)))

    def reach(self, goal, timeout=30):
        assert wait_for(lambda: np.max(np.abs(self.q() - goal)) < REACHED, timeout), \
            (np.round(self.q() - goal, 4).tolist(), self.out())

    def moving_towards(self, goal, start):
        """Wait until the arm is on its way (a tenth of the way or more)."""
        size = np.max(np.abs(goal - start))
        assert wait_for(lambda: np.max(np.abs(self.q() - start)) > 0.1 * size, 60), self.out()
        assert np.max(np.abs(self.q() - goal)) > 0.3 * size, 'killed mid-motion, not after'

    def gids(self, topic, node):
        return {tuple(i.endpoint_gid) for i in self.probe.node.get_subscriptions_info_by_topic(
            topic) if i.node_name == node}

    def kill(self, node):
        pid = self.launched.pids()[node]
        t = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        return pid, t

    def death_line(self, node, pid):
        frag = f'{node} exited with code -9 (pid {pid}'
        assert self.launched.wait_line(frag, 15), self.out()
        line = next(x for x in self.launched.lines if frag in x)
        assert 'SIGKILL' in line and 'the others keep running' in line, line
        assert f'respawning in {DELAY:g} s' in line, line
        return line

    def respawned(self, node, timeout=30):
        """Wait for the second ``started NODE pid=`` line; its arrival time."""
        assert wait_for(lambda: len(self.launched.pid_history(node)) >= 2, timeout), self.out()
        return self.launched.line_time(f'started {node} pid=', 2)

    def rejoined(self, topic, node, old, timeout=30):
        """Wait until ``node`` has a subscription on ``topic`` with an endpoint not in
        ``old`` (the dead process's stays in the graph until its DDS lease ends)."""
        assert wait_for(lambda: self.gids(topic, node) - old, timeout), \
            (topic, node, self.out())
        time.sleep(0.3)   # and the monitor's writers have matched it (the same discovery)

    def close(self):
        code = self.launched.stop()
        self.probe.close()
        return code


def test_killed_controller_holds_the_plant_then_respawns_and_reaches_the_next_goal():
    run = Run(['joint_controller'])
    try:
        pids = run.launched.pids()
        run.send(FAR)
        run.moving_towards(FAR, START)
        pid, t_kill = run.kill('joint_controller')
        line = run.death_line('joint_controller', pid)
        assert 'command_timeout (0.5 s)' in line, line
        t_line = run.launched.line_time(f'(pid {pid}')
        t_started = run.respawned('joint_controller')
        # the respawned controller commands the plant again (the dead one's last commands
        # arrived within milliseconds of the kill)
        assert wait_for(lambda: any(t > t_started for t, _ in run.probe.timed(COMMANDS)), 30), \
            run.out()
        t_cmd = next(t for t, _ in run.probe.timed(COMMANDS) if t > t_started)
        time.sleep(1.0)     # the new controller holding the arm for a while
        states = run.probe.timed('/joint_states')
        s_kill = max(stamp(m) for t, m in states if t <= t_kill)
        held = np.array([m.position for _, m in states
                         if stamp(m) >= s_kill + COMMAND_TIMEOUT + SETTLE])
        assert len(held) > 500, 'the plant kept publishing'
        motion = np.max(np.abs(held - held[0]))
        assert motion < HOLD_TOL, f'{motion * 1e3:.2f} mrad of motion while held'
        assert np.max(np.abs(held[0] - FAR)) > 0.1, 'the arm stopped where the kill found it'
        assert [n for n, p in pids.items() if n != 'joint_controller' and not alive(p)] == []
        t_goal = time.monotonic()
        run.send(START)
        run.reach(START)
        t_reached = time.monotonic()
        print(f'\nkill -> death line {t_line - t_kill:.3f} s; respawn (started line) -> first '
              f'command {t_cmd - t_started:.2f} s; kill -> first command {t_cmd - t_kill:.2f} s;'
              f' held {motion * 1e3:.3f} mrad; next goal reached {t_reached - t_goal:.2f} s '
              'after it was sent')
    finally:
        code = run.close()
    out = run.launched.output()
    assert code == 3, 'a node died during the run'
    assert len(run.launched.pid_history('joint_controller')) == 2, 'not respawned at the stop'
    assert 'summary: 5 nodes; exits during the run: 1 (joint_controller -9); restarts: 1 ' \
           '(joint_controller 1); exit code 3' in out, out[-2000:]


def test_killed_planner_generator_and_endpoint_controller_come_back():
    nodes = ['manipulator_planner', 'trajectory_generator', 'endpoint_controller']
    run = Run(nodes)
    try:
        run.probe.record(PoseStamped, POSE)   # the endpoint controller publishes it to us
        assert wait_for(lambda: run.probe.messages(POSE), 30), run.out()
        pids = run.launched.pids()
        old = {'manipulator_planner': run.gids(GOAL_JOINTS, 'manipulator_planner'),
               'trajectory_generator': run.gids(PLANNER_JOINT_PATH, 'trajectory_generator')}
        assert all(old.values()), old
        run.send(GOAL)
        run.moving_towards(GOAL, START)
        killed = {n: run.kill(n) for n in nodes}
        for n, (pid, _) in killed.items():
            run.death_line(n, pid)
        # the joint controller holds the whole trajectory: the motion ends at its goal
        run.reach(GOAL)
        assert alive(pids['manipulator_plant']) and alive(pids['joint_controller'])
        t_started = {n: run.respawned(n) for n in nodes}
        run.rejoined(GOAL_JOINTS, 'manipulator_planner', old['manipulator_planner'])
        run.rejoined(PLANNER_JOINT_PATH, 'trajectory_generator', old['trajectory_generator'])
        t_ep = t_started['endpoint_controller']
        assert wait_for(lambda: any(t > t_ep for t, _ in run.probe.timed(POSE)), 30), run.out()
        t_goal = time.monotonic()
        run.send(START)
        run.reach(START)
        print('\nrespawned after the kill: ' + ', '.join(
            f'{n} {t_started[n] - killed[n][1]:.2f} s' for n in nodes) +
            f'; next goal reached {time.monotonic() - t_goal:.2f} s after it was sent')
    finally:
        code = run.close()
    assert code == 3
    assert 'restarts: 3 (' in run.launched.output(), run.out()


def test_a_node_that_dies_at_start_is_restarted_at_most_respawn_max_times(tmp_path):
    """A joint list the URDF does not have: the controller exits with code 2 at once, every
    time. respawn_max 1: started twice, then left dead; with --exit-on-failure the launcher
    stops only then. (The doubling delay of longer series: test_launcher.py.)"""
    with open(os.path.join(config_dir(), 'manipulator.yaml')) as f:
        cfg = yaml.safe_load(f)
    cfg['robolab_launcher']['ros__parameters'].update(
        respawn_max=1, joint_controller={'respawn': True, 'respawn_delay': 0.2})
    path = tmp_path / 'manipulator.yaml'
    path.write_text(yaml.safe_dump(cfg))
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d), '--config', str(path),
                         '--only', 'joint_controller', '--exit-on-failure',
                         '--set', 'joint_controller.joints=[a, b, c, d, e, f, g]'], graph_env(d))
    try:
        code = launched.wait(180)   # two starts of the node; each ~2 s on a quiet machine
    finally:
        launched.stop()
    out = launched.output()
    assert code == 1, out[-3000:]
    assert len(launched.pid_history('joint_controller')) == 2, out[-3000:]
    deaths = [x for x in launched.lines if x.startswith('joint_controller exited with code 2')]
    assert len(deaths) == 2, out[-3000:]
    assert 'refused its parameters' in deaths[0]
    assert 'respawning in 0.2 s (restart 1 of at most 1 in a row)' in deaths[0]
    assert 'not respawned any more: 1 restart in a row' in deaths[1]
    assert 'stopping (failure)' in out
    assert 'restarts: 1 (joint_controller 1); exit code 1' in out


def test_the_run_ends_at_its_duration_and_a_pending_respawn_is_cancelled():
    """--duration ends the run while a restart waits (a 60 s delay): the node is not started
    again while the launcher stops. Wall-time duration (one node, no plant, no /clock)."""
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d), '--only', 'joint_controller',
                         '--use-sim-time', 'false', '--duration', '4', '--respawn',
                         'joint_controller', '--respawn-delay', '60'], graph_env(d))
    try:
        assert launched.wait_line('started joint_controller pid=', 30), launched.output()
        pid = launched.pids()['joint_controller']
        os.kill(pid, signal.SIGKILL)
        code = launched.wait(60)
    finally:
        launched.stop()
    out = launched.output()
    assert code == 3, out[-3000:]
    assert f'joint_controller exited with code -9 (pid {pid}' in out
    assert 'respawning in 60 s' in out
    assert 'stopping (duration)' in out
    assert 'joint_controller: respawn cancelled (the launcher is stopping)' in out
    assert launched.pid_history('joint_controller') == [pid]
    assert 'restarts: 0; exit code 3' in out
