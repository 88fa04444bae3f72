"""One manipulator graph on two simulated hosts: the plant in network namespace A, planner,
generator and controllers in B, joined by a veth pair, on one ROS domain (SUBNET discovery,
multicast over the veth; or static peers without multicast). ``ip link set ... down`` cuts
the link. Needs root (network namespaces); skipped with the reason otherwise.

What a cut link does (README "Running on several machines"): the plant holds after its
command timeout, so the arm stops within the timeout; when the link comes back the graph
resumes and the next goal is reached, and no launcher or node has crashed.
"""

import os
import subprocess
import threading
import time

import numpy as np
import pytest

from robolab_ros.launch.graph import config_dir, load_config
from robolab_ros.launch.harness import Launched, graph_env
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path
from support import reserve_domain_id, wait_for

GOAL = [0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5]
GOAL2 = [-0.3, 0.5, 0.2, -1.4, -0.2, 0.6, -0.4]
HERE = os.path.dirname(os.path.abspath(__file__))
V_MAX = max(load_config(os.path.join(config_dir(), 'manipulator.yaml'))
            ['trajectory_generator']['max_velocity'])     # rad/s, the plans' limit


def _ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True)


class Hosts:
    """Namespaces ``A`` and ``B`` with addresses 10.77.K.1 and .2 on a veth pair."""

    def __init__(self, tag):
        k = os.getpid() % 200 + 20
        self.ns = {'A': f'rlA{tag}{k}', 'B': f'rlB{tag}{k}'}
        self.dev = {'A': f'rlvA{tag}{k}', 'B': f'rlvB{tag}{k}'}
        self.addr = {'A': f'10.77.{k}.1', 'B': f'10.77.{k}.2'}
        self.up = False

    def create(self):
        steps = [('netns', 'add', self.ns['A']), ('netns', 'add', self.ns['B']),
                 ('link', 'add', self.dev['A'], 'type', 'veth', 'peer', 'name', self.dev['B'])]
        for h in 'AB':
            steps += [('link', 'set', self.dev[h], 'netns', self.ns[h]),
                      ('-n', self.ns[h], 'addr', 'add', f'{self.addr[h]}/24', 'dev', self.dev[h]),
                      ('-n', self.ns[h], 'link', 'set', self.dev[h], 'up'),
                      ('-n', self.ns[h], 'link', 'set', 'lo', 'up')]
        for step in steps:
            r = _ip(*step)
            if r.returncode != 0:
                self.delete()
                return f'ip {" ".join(step)}: {r.stderr.strip()}'
        self.up = True
        return None

    def multicast(self, on):
        for h in 'AB':
            _ip('-n', self.ns[h], 'route', 'add' if on else 'del', '224.0.0.0/4', 'dev',
                self.dev[h])

    def link(self, up):
        _ip('-n', self.ns['A'], 'link', 'set', self.dev['A'], 'up' if up else 'down')

    def prefix(self, h):
        return ['ip', 'netns', 'exec', self.ns[h]]

    def delete(self):
        for h in 'AB':
            _ip('netns', 'del', self.ns[h])     # takes its end of the veth with it


@pytest.fixture
def hosts():
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root')
    h = Hosts('t')
    reason = h.create()
    if reason:
        pytest.skip(f'cannot create network namespaces here: {reason}')
    yield h
    h.delete()


class Probe:
    """host_probe.py in a namespace: the newest (stamp, q) it printed."""

    def __init__(self, prefix, env):
        self.proc = Launched([], env, prefix=prefix,
                             command=[_python(), os.path.join(HERE, 'host_probe.py')])
        self.samples = []
        self._t = threading.Thread(target=self._parse, daemon=True)
        self._t.start()

    def _parse(self):
        seen = 0
        while self.proc.running() or seen < len(self.proc.lines):
            lines = self.proc.lines[seen:]
            seen += len(lines)
            for line in lines:
                parts = line.split()
                if parts and parts[0] == 'q' and len(parts) == 2 + len(IIWA_JOINTS):
                    self.samples.append((float(parts[1]), np.array(parts[2:], float)))
            time.sleep(0.02)

    def q(self):
        return self.samples[-1][1] if self.samples else None


def _python():
    import sys
    return sys.executable


def _env(domain, **extra):
    env = graph_env(domain, discovery_range='SUBNET')
    env.update(extra)
    return env


def _publish_goal(hosts, env, goal):
    msg = ('{name: [' + ', '.join(IIWA_JOINTS) + '], position: ['
           + ', '.join(f'{x:.4f}' for x in goal) + ']}')
    r = subprocess.run([*hosts.prefix('B'), _python(), '-m', 'robolab_ros.cli', 'topic', 'pub',
                        '--once', '-w', '1', '/goal_joints', 'sensor_msgs/msg/JointState', msg],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def _start_split(hosts, env_a, env_b):
    domain = env_a['ROS_DOMAIN_ID']
    plant = Launched(['manipulator', '--only', 'manipulator_plant', '--domain-id', domain],
                     env_a, prefix=hosts.prefix('A'))
    rest = Launched(['manipulator', '--without', 'manipulator_plant', '--domain-id', domain],
                    env_b, prefix=hosts.prefix('B'))
    probe = Probe(hosts.prefix('A'), env_a)
    return plant, rest, probe


def _stop(*launched):
    for x in launched:
        x.interrupt()
    for x in launched:
        x.kill()


def _reach(probe, goal, timeout):
    return wait_for(lambda: probe.q() is not None and
                    np.max(np.abs(probe.q() - goal)) < 0.005, timeout)


def _graph_ready(plant, rest, probe):
    return (plant.wait_line('graph ready after', 90) and
            wait_for(lambda: probe.q() is not None, 30))


def test_split_graph_reaches_goals_and_holds_through_a_cut_link(hosts):
    hosts.multicast(True)
    d = str(reserve_domain_id())
    env = _env(d)
    plant, rest, probe = _start_split(hosts, env, env)
    try:
        assert _graph_ready(plant, rest, probe), plant.output()[-3000:] + rest.output()[-3000:]
        _publish_goal(hosts, env, GOAL)
        assert _reach(probe, GOAL, 60), rest.output()[-3000:]

        # a second goal, and the link cut for 2 s while the arm moves
        model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
        _publish_goal(hosts, env, GOAL2)
        assert wait_for(lambda: np.max(np.abs(probe.q() - GOAL)) > 0.05, 30)
        hosts.link(False)
        t_cut = probe.samples[-1][0]
        time.sleep(2.0)
        cut = [(t, q) for t, q in probe.samples if t > t_cut + 0.5 + 0.1]   # after the timeout
        hosts.link(True)
        t_back = probe.samples[-1][0]
        assert len(cut) > 10, 'the plant keeps publishing on its own host'
        tip = np.array([model.fk(q)[:3, 3] for _, q in cut])
        drift = np.max(np.linalg.norm(tip - tip[0], axis=1))
        assert drift < 1e-3, f'the arm moved {drift * 1e3:.2f} mm after the command timeout'
        assert 'holding' in plant.output()

        # restored: how it resumes (joint speed over the 2 s after the link came back)
        time.sleep(2.0)
        back = [(t, q) for t, q in probe.samples if t_back <= t <= t_back + 2.0]
        tb = np.array([t for t, _ in back])
        qb = np.array([q for _, q in back])
        speed = np.max(np.abs(np.diff(qb, axis=0)) / np.diff(tb)[:, None])
        print(f'cut: drift {drift * 1e3:.3f} mm after the timeout; after it, peak joint '
              f'speed {speed:.3f} rad/s')
        # the trajectory paused over the gap (max_input_gap): no jump to where it would be
        assert speed < 1.5 * V_MAX, f'a jump on resuming: {speed:.2f} rad/s'
        # restored: the next goal is reached, nothing crashed
        _publish_goal(hosts, env, GOAL)
        assert _reach(probe, GOAL, 60), rest.output()[-3000:]
        assert plant.running() and rest.running()
        assert 'exited with code' not in plant.output() + rest.output()
    finally:
        _stop(plant, rest, probe.proc)


def test_split_graph_by_static_peers_without_multicast(hosts):
    hosts.multicast(False)
    d = str(reserve_domain_id())
    env_a = _env(d, ROS_STATIC_PEERS=hosts.addr['B'])
    env_b = _env(d, ROS_STATIC_PEERS=hosts.addr['A'])
    plant, rest, probe = _start_split(hosts, env_a, env_b)
    try:
        assert _graph_ready(plant, rest, probe), plant.output()[-3000:] + rest.output()[-3000:]
        _publish_goal(hosts, env_b, GOAL)
        assert _reach(probe, GOAL, 60), rest.output()[-3000:]
    finally:
        _stop(plant, rest, probe.proc)
