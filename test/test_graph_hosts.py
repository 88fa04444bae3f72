"""One graph on two simulated hosts: the plant in network namespace A, the rest of the graph
(planner, generator and controllers; or the vehicle's planner and lateral controller) in B,
joined by a veth pair, on one ROS domain (SUBNET discovery, multicast over the veth; or
static peers without multicast). ``ip link set ... down`` cuts the link, ``tc ... tbf``
limits its rate. Needs root (network namespaces); skipped with the reason otherwise.

What a cut link does (README "Running on several machines"): the manipulator plant holds
after its command timeout, so the arm stops within the timeout; the car drives on its last
reference for ``reference_timeout``, then brakes to a stop. When the link comes back the
graph resumes and the next goal is reached, and no launcher or node has crashed. On a link
too slow for the loop (1 Mbit/s) the plant keeps stepping and moves only by commands, and
the graph recovers when the limit is lifted; how much gets through is bench_hosts' figure."""

import contextlib
import json
import os
import re
import signal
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

    def limit(self, rate='1mbit', burst='32kbit', latency='50ms'):
        """A token-bucket rate limit (tc tbf) on both ends of the veth, so both directions;
        an error message, or None."""
        for h in 'AB':
            r = subprocess.run(['tc', '-n', self.ns[h], 'qdisc', 'replace', 'dev', self.dev[h],
                                'root', 'tbf', 'rate', rate, 'burst', burst,
                                'latency', latency], capture_output=True, text=True)
            if r.returncode != 0:
                return f'tc tbf on {self.dev[h]}: {r.stderr.strip()}'
        return None

    def unlimit(self):
        for h in 'AB':
            subprocess.run(['tc', '-n', self.ns[h], 'qdisc', 'del', 'dev', self.dev[h], 'root'],
                           capture_output=True, text=True)

    def counters(self, h):
        """{'tx_bytes', 'tx_packets', 'rx_bytes', 'rx_packets', 'dropped'} of host ``h``'s end
        (dropped: packets its qdisc dropped)."""
        r = subprocess.run(['ip', '-j', '-s', '-n', self.ns[h], 'link', 'show', 'dev',
                            self.dev[h]], capture_output=True, text=True)
        stats = json.loads(r.stdout or '[{}]')[0].get('stats64', {})
        out = {f'{d}_{k}': int(stats.get(d, {}).get(k, 0))
               for d in ('tx', 'rx') for k in ('bytes', 'packets')}
        r = subprocess.run(['tc', '-n', self.ns[h], '-s', 'qdisc', 'show', 'dev', self.dev[h]],
                           capture_output=True, text=True)
        m = re.search(r'dropped (\d+)', r.stdout)
        out['dropped'] = int(m.group(1)) if m else 0
        return out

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
    """host_probe.py MODE ARGS in a namespace, its output parsed as it comes: ``samples``
    holds (stamp, q) of /joint_states (mode 'joints'), ``odom`` (stamp, x, y, yaw, u,
    monotonic time of receipt) of /odom (mode 'odom'), ``diag`` the /diagnostics statuses
    as dicts (mode 'diag')."""

    def __init__(self, prefix, env, mode='joints', *args):
        self.proc = Launched([mode, *args], env, prefix=prefix,
                             command=[_python(), os.path.join(HERE, 'host_probe.py')])
        self.samples, self.odom, self.diag = [], [], []
        self._t = threading.Thread(target=self._parse, daemon=True)
        self._t.start()

    def _parse(self):
        seen = 0
        while self.proc.running() or seen < len(self.proc.lines):
            lines = self.proc.lines[seen:]
            seen += len(lines)
            for line in lines:
                parts = line.split(maxsplit=1)
                if not parts:
                    continue
                if parts[0] == 'q' and len(line.split()) == 2 + len(IIWA_JOINTS):
                    x = line.split()
                    self.samples.append((float(x[1]), np.array(x[2:], float)))
                elif parts[0] == 'o' and len(line.split()) == 7:
                    self.odom.append(tuple(float(v) for v in line.split()[1:]))
                elif parts[0] == 'd':
                    self.diag.append(json.loads(parts[1]))
            time.sleep(0.02)

    def q(self):
        return self.samples[-1][1] if self.samples else None

    def stop(self):
        self.proc.interrupt(5.0)
        self.proc.kill()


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
    """SIGINT to every launcher at once (each stops its nodes), then SIGKILL what is left."""
    for x in launched:
        if x.running():
            x.proc.send_signal(signal.SIGINT)
    for x in launched:
        x.wait(10.0)
    for x in launched:
        x.kill()


def _reach(probe, goal, timeout):
    return wait_for(lambda: probe.q() is not None and
                    np.max(np.abs(probe.q() - goal)) < 0.005, timeout)


def _graph_ready(plant, rest, probe):
    return (plant.wait_line('graph ready after', 90) and
            wait_for(lambda: probe.q() is not None, 30))


@contextlib.contextmanager
def _ready_split(hosts):
    """The manipulator split over the hosts with multicast, once ready: (env, plant, rest,
    probe); every process stopped at the end."""
    hosts.multicast(True)
    env = _env(str(reserve_domain_id()))
    plant, rest, probe = _start_split(hosts, env, env)
    try:
        assert _graph_ready(plant, rest, probe), plant.output()[-3000:] + rest.output()[-3000:]
        yield env, plant, rest, probe
    finally:
        _stop(plant, rest, probe.proc)


def test_split_graph_reaches_goals_and_holds_through_a_cut_link(hosts):
    with _ready_split(hosts) as (env, plant, rest, probe):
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


# -- the vehicle graph over two hosts ---------------------------------------------------------

VEHICLE = load_config(os.path.join(config_dir(), 'vehicle.yaml'))
LR = VEHICLE['vehicle_lateral_controller']['lr']              # rear axle -> CoG (m)
SPEED = VEHICLE['vehicle_lateral_controller']['speed']        # cruise speed (m/s)
REFERENCE_TIMEOUT = VEHICLE['vehicle_plant']['reference_timeout']   # s of sim time


class Routes:
    """host_probe.py routes FILE on host B: :meth:`send` appends a route and waits until the
    planner has it."""

    def __init__(self, hosts, env, path):
        self.path = str(path)
        self.sent = 0
        self.probe = Probe(hosts.prefix('B'), env, 'routes', self.path)

    def send(self, *route):
        with open(self.path, 'a') as f:
            f.write(' '.join(str(x) for x in route) + '\n')
        self.sent += 1
        out = self.probe.proc
        assert out.wait_line(f'route sent {self.sent} ', 60), out.output()[-2000:]


def _odom_since(probe, t0):
    return np.array([o for o in list(probe.odom) if o[0] >= t0]).reshape(-1, 6)


def _drove_and_stopped(probe, t0, end):
    """True once the car, having moved since sim time ``t0``, stands (|u| < 5 mm/s over 0.3 s)
    with its CoG within 0.2 m of ``end``."""
    o = _odom_since(probe, t0)
    if not len(o) or not np.any(np.abs(o[:, 4]) > 0.05):
        return False
    last = o[o[:, 0] > o[-1, 0] - 0.3]
    cog = last[-1, 1:3] + LR * np.array([np.cos(last[-1, 3]), np.sin(last[-1, 3])])
    return bool(np.all(np.abs(last[:, 4]) < 0.005) and np.hypot(*(cog - end)) < 0.2)


def _tracking(o, path):
    """(rms, max) of the CoG's distance to ``path`` from 1 s after the car starts moving, and
    its final distance to the path's end (m), as test_graph_vehicle.py measures them."""
    from scipy.spatial import cKDTree
    sd = np.linspace(0.0, path.length, int(path.length / 0.002) + 1)
    tree = cKDTree(np.array([path.sample(s)[:2] for s in sd]))
    cog = o[:, 1:3] + LR * np.c_[np.cos(o[:, 3]), np.sin(o[:, 3])]
    err = tree.query(cog)[0]
    t_start = o[np.nonzero(np.abs(o[:, 4]) > 0.05)[0][0], 0]
    e = err[o[:, 0] > t_start + 1.0]
    end = np.array(path.sample(path.length)[:2])
    return float(np.sqrt(np.mean(e * e))), float(e.max()), float(np.hypot(*(cog[-1] - end)))


def test_split_vehicle_graph_tracks_a_route_and_brakes_on_a_cut_link(hosts, tmp_path):
    """Plant in A, planner and lateral controller in B. A double lane change to the tolerance
    of one host; then a straight route with the link cut at cruise speed: the car drives on its
    last reference for ``reference_timeout``, brakes to a stop and stands; restored, it drives
    on to the route's end."""
    from robolab_ros.vehicle.planning import scenario_path
    hosts.multicast(True)
    d = str(reserve_domain_id())
    env = _env(d)
    plant = Launched(['vehicle', '--only', 'vehicle_plant', '--domain-id', d], env,
                     prefix=hosts.prefix('A'))
    rest = Launched(['vehicle', '--without', 'vehicle_plant', '--domain-id', d,
                     '--set', 'vehicle_planner.scenario=none',
                     '--set', 'vehicle_planner.use_route_headings=true'], env,
                    prefix=hosts.prefix('B'))
    probe = Probe(hosts.prefix('A'), env, 'odom')
    routes = Routes(hosts, env, tmp_path / 'routes')
    try:
        assert wait_for(lambda: len(probe.odom) > 10, 60), plant.output()[-3000:]
        # 1. the double lane change, as on one host (test_graph_vehicle.py's tolerances)
        dlc = scenario_path('double_lane_change', scale=0.1)
        t0 = probe.odom[-1][0]
        routes.send('double_lane_change', 0.0, 0.0, 0.0)
        end = np.array(dlc.sample(dlc.length)[:2])
        assert wait_for(lambda: _drove_and_stopped(probe, t0, end), 60), \
            rest.output()[-3000:]
        rms, worst, final = _tracking(_odom_since(probe, t0), dlc)
        print(f'\ndouble lane change across the veth: CoG error rms {rms:.4f} m, max '
              f'{worst:.4f} m, final distance to the end {final:.4f} m')
        assert rms < 0.025 and worst < 0.05 and final < 0.1

        # 2. a straight route from where the car stands; the link cut at cruise speed
        _, x, y, psi, _, _ = probe.odom[-1]
        length = 8.0
        t1 = probe.odom[-1][0]
        routes.send('straight', x, y, psi, length)
        assert wait_for(lambda: probe.odom[-1][4] > 0.9 * SPEED, 30), rest.output()[-3000:]
        hosts.link(False)
        wall_cut = time.monotonic()
        t_seen, u_cut = probe.odom[-1][0], probe.odom[-1][4]

        def standing():
            o = _odom_since(probe, t_seen + REFERENCE_TIMEOUT)
            return len(o) > 30 and np.all(np.abs(o[o[:, 0] > o[-1, 0] - 0.3, 4]) < 0.005)
        stopped = wait_for(standing, 15)
        time.sleep(0.5)
        hosts.link(True)
        o = _odom_since(probe, t_seen - 1.0)
        assert stopped, f'the car did not stop: u {o[-1, 4] if len(o) else None} m/s'
        # the sim time of the cut: the wall time of the cut less the smallest lag of receipt
        # (receipt wall time - stamp) around it; the probe may lag behind on a loaded machine,
        # the plant runs at real time
        near = np.abs(o[:, 5] - wall_cut) < 1.0
        t_cut = wall_cut - np.min(o[near, 5] - o[near, 0])
        o = o[o[:, 0] >= t_cut]
        t, u = o[:, 0], o[:, 4]
        dist = np.cumsum(np.r_[0.0, np.hypot(np.diff(o[:, 1]), np.diff(o[:, 2]))])
        k_brake = np.nonzero(u < u_cut - 0.1)[0][0]
        k_stop = k_brake + np.nonzero(np.abs(u[k_brake:]) < 0.01)[0][0]
        print(f'link cut at {u_cut:.2f} m/s: drove on for {t[k_brake] - t_cut:.2f} s and '
              f'{dist[k_brake]:.2f} m (reference_timeout {REFERENCE_TIMEOUT} s), then braked '
              f'to a stop in {t[k_stop] - t[k_brake]:.2f} s and '
              f'{dist[k_stop] - dist[k_brake]:.3f} m')
        # on its last reference until the timeout, then it brakes, and stands until the link
        # returns
        assert np.all(u[t < t_seen + 0.8 * REFERENCE_TIMEOUT] > 0.8 * u_cut)
        assert t[k_brake] - t_cut < REFERENCE_TIMEOUT + 0.5
        assert dist[-1] - dist[k_stop] < 0.01, 'the car stands once stopped'
        assert wait_for(lambda: 'braking to a stop' in plant.output(), 5)

        # 3. restored: it drives on to the route's end
        straight = scenario_path('straight', start_pose=(x, y, psi), length=length)
        end = np.array(straight.sample(straight.length)[:2])
        assert wait_for(lambda: _drove_and_stopped(probe, t[k_stop], end), 60), \
            rest.output()[-3000:]
        assert 'reference received: driving' in plant.output()
        _, _, final = _tracking(_odom_since(probe, t1), straight)
        print(f'restored: drove on to {final:.3f} m of the route end')
        assert final < 0.1
        assert plant.running() and rest.running()
        assert 'exited with code' not in plant.output() + rest.output()
    finally:
        _stop(plant, rest, probe.proc, routes.probe.proc)


# -- a rate-limited link ----------------------------------------------------------------------

def test_split_graph_on_a_rate_limited_link_stays_safe_and_recovers(hosts):
    """The veth limited to 1 Mbit/s both ways (tc tbf), less than the 500 Hz loop needs: what
    is defined is that the plant, on its own host, keeps stepping and publishing and moves the
    arm only by commands (no jump), nothing crashes and the launchers keep running; once the
    limit is lifted the next goal is reached. How much gets through is a figure, measured by
    bench/bench_hosts.py."""
    with _ready_split(hosts) as (env, plant, rest, probe):
        reason = hosts.limit('1mbit', '32kbit', '50ms')
        if reason:
            pytest.skip(f'no rate limit here: {reason}')
        wall0 = time.monotonic()
        t0 = probe.samples[-1][0]
        _publish_goal(hosts, env, GOAL)
        time.sleep(6.0)
        limited = [(t, q) for t, q in probe.samples if t > t0]
        wall = time.monotonic() - wall0
        drops = hosts.counters('A')['dropped'] + hosts.counters('B')['dropped']
        hosts.unlimit()
        t = np.array([x for x, _ in limited])
        q = np.array([x for _, x in limited])
        speed = np.max(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None])
        moved = np.max(np.abs(q[-1] - q[0]))
        print(f'\nunder tbf 1 Mbit/s: {t[-1] - t[0]:.2f} s of sim time in {wall:.2f} s of wall '
              f'time, arm moved {moved:.3f} rad toward the goal, peak joint speed '
              f'{speed:.3f} rad/s, {drops} packets dropped by the tbf queues')
        assert t[-1] - t[0] > 0.4 * wall, 'the plant keeps stepping on its own host'
        assert speed < 1.5 * V_MAX, f'a jump under the limit: {speed:.2f} rad/s'
        assert plant.running() and rest.running()
        assert 'exited with code' not in plant.output() + rest.output()
        # lifted: the loop is back within ~1 s (bench_hosts); then the next goal is reached.
        # (A goal sent at the moment of lifting could be planned from the generator's stale
        # newest state and be rejected as ending in the past: README "Running on several
        # machines".)
        time.sleep(3.0)
        _publish_goal(hosts, env, GOAL2)
        assert _reach(probe, GOAL2, 60), rest.output()[-3000:]
        assert 'exited with code' not in plant.output() + rest.output()
