"""Soak (issue 19 item 5; ``make soak``, not part of ``make bench``): the manipulator graph at
real time for a long run (30 minutes by default) with a new random goal every few seconds and
the recorder on.

``robolab launch manipulator --record BAG`` runs on its own domain. Once the chain is up,
this process sends a goal every ``--period`` s (8), alternately on ``/goal_joints`` and
``/goal_pose``: a random joint set within ``--spread`` (0.5 rad) of the ready pose and inside
the URDF's limits (less a 0.05 rad margin); the pose goal is pinocchio's forward kinematics
of such a set, so it is reachable. A goal counts as reached when, at the end of its period,
the arm is within the tolerance (joint goals: every joint within 5 mrad; pose goals: the
forward kinematics of ``/joint_states`` within 5 mm and 10 mrad of the goal pose); the time
to first enter the tolerance is kept too. Planner rejections and the generator's dropped
paths (planning slower than its lead time) are counted from the launcher's output.

Every 10 s the RSS of every node process (and the recorder's and the launcher's) is read
from ``/proc/PID/status`` (VmRSS); the growth is the last sample less the first after the
warm-up (a tenth of the run, at most 60 s), the slope a least-squares line through the
samples after the warm-up, in MB per hour. The plant's ``/diagnostics`` (1 Hz) give, per
window (``--window-minutes``, 5), the rate of ``/joint_states`` (the joint states it
published over the window's wall time), the fraction of them answered by a fresh command
before the next, the worst second's fraction and the real-time factor (sim time over wall
time). The bag's size and the machine's load average are read with the RSS; after the run
the bag's ``metadata.yaml`` gives the message count and duration.

Usage: ``python -m bench.bench_soak [--minutes 30] [--period 8] [--window-minutes 5]
[--seed 1] [--spread 0.5] [--bag DIR] [--log FILE]`` (without ``--bag`` the bag goes to a
temporary directory that is removed afterwards; ``--log`` keeps the launcher's output).
``python -m bench soak`` runs the default 30 minutes.
"""

import argparse
import datetime
import os
import platform
import re
import shutil
import sys
import tempfile
import threading
import time

import numpy as np

from bench.common import Table
from robolab_ros.launch.harness import Launched, Monitor, graph_env, reserve_domain_id

SAMPLE_S = 10.0            # RSS sampling period, s
CHECK_S = 0.1              # goal error sampling period, s
JOINT_TOL = 0.005          # rad, every joint
POSITION_TOL = 0.005       # m
ANGLE_TOL = 0.010          # rad
LIMIT_MARGIN = 0.05        # rad inside the URDF limits
READY_TIMEOUT_S = 180.0
TICK = os.sysconf('SC_CLK_TCK')


def rss_mb(pid):
    """VmRSS of ``pid`` in MB (None when it is gone)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def cpu_s(pid):
    """utime + stime of ``pid``, s (None when it is gone)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICK
    except (FileNotFoundError, ProcessLookupError):
        return None


def dir_mb(path):
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass
    return total / 1e6


def slope_per_hour(t, y):
    """Least-squares slope of y(t) (t in s) per hour; nan with fewer than 3 samples."""
    if len(t) < 3 or np.ptp(t) <= 0:
        return float('nan')
    return float(np.polyfit(np.asarray(t), np.asarray(y), 1)[0] * 3600.0)


def rotation_angle(R1, R2):
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


class GraphProbe:
    """The bench's participant: the latest raw ``/joint_states``, the plant's diagnostics as
    (wall time, dict), and the goal publishers."""

    def __init__(self, domain):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from robolab_ros.ros.qos import DIAGNOSTICS_QOS
        from robolab_ros.ros.topics import DIAGNOSTICS, GOAL_JOINTS, GOAL_POSE, JOINT_STATES

        self.monitor = Monitor(domain, 'bench_soak')
        node = self.monitor.node
        self.lock = threading.Lock()
        self.latest = None
        self.states = 0
        self.plant = []          # (wall time, {key: value}) of the plant's status
        self.levels = {}         # node -> {level: count}
        self._JointState = JointState
        node.create_subscription(JointState, JOINT_STATES, self._on_state,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
                                 raw=True)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diag, DIAGNOSTICS_QOS)
        self.goal_joints = node.create_publisher(JointState, GOAL_JOINTS, 10)
        self.goal_pose = node.create_publisher(PoseStamped, GOAL_POSE, 10)
        self._PoseStamped = PoseStamped

    def _on_state(self, raw):
        with self.lock:
            self.latest = raw
            self.states += 1

    def _on_diag(self, msg):
        now = time.monotonic()
        with self.lock:
            for st in msg.status:
                counts = self.levels.setdefault(st.name, {})
                level = int.from_bytes(st.level, 'little') if isinstance(st.level, bytes) \
                    else int(st.level)
                counts[level] = counts.get(level, 0) + 1
                if st.name == 'manipulator_plant':
                    self.plant.append((now, {kv.key: kv.value for kv in st.values}))

    def position(self):
        """The newest joint positions (ndarray) or None."""
        from rclpy.serialization import deserialize_message
        with self.lock:
            raw = self.latest
        if raw is None:
            return None
        return np.array(deserialize_message(raw, self._JointState).position, dtype=float)

    def send_joints(self, names, q):
        self.goal_joints.publish(self._JointState(name=list(names),
                                                  position=[float(x) for x in q]))

    def send_pose(self, T, frame):
        from robolab_ros.ros.conversions import pose_msg
        msg = self._PoseStamped()
        msg.header.frame_id = frame
        msg.pose = pose_msg(T)
        self.goal_pose.publish(msg)

    def ready(self):
        """The chain is up: the planner takes goals and the generator takes its paths."""
        node = self.monitor.node
        return (self.latest is not None and self.goal_joints.get_subscription_count() > 0
                and self.goal_pose.get_subscription_count() > 0
                and node.count_subscribers('/manipulator_planner/joint_path') > 0
                and node.count_subscribers('/manipulator_planner/cartesian_path') > 0)

    def close(self):
        self.monitor.close()


def _goal_error(kind, model, q, goal_q, goal_T):
    """(within tolerance, error text numbers): joints max |dq|; pose position, angle."""
    if kind == 'joints':
        e = float(np.max(np.abs(q - goal_q)))
        return e < JOINT_TOL, (e,)
    T = model.fk(q)
    dp = float(np.linalg.norm(T[:3, 3] - goal_T[:3, 3]))
    da = rotation_angle(T[:3, :3], goal_T[:3, :3])
    return dp < POSITION_TOL and da < ANGLE_TOL, (dp, da)


def soak(minutes=30.0, period=8.0, window_minutes=5.0, seed=1, spread=0.5, bag=None,
         log=None, out=sys.stdout):
    """Run the soak; returns the result dict that :func:`tables` renders."""
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_READY, IIWA_TIP_FRAME, \
        iiwa_urdf_path

    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS)
    lo, hi = model.lower + LIMIT_MARGIN, model.upper - LIMIT_MARGIN
    rng = np.random.default_rng(seed)
    tmp = None
    if bag is None:
        tmp = tempfile.mkdtemp(prefix='robolab_soak_')
        bag = os.path.join(tmp, 'bag')
    domain = reserve_domain_id()
    probe = GraphProbe(domain)
    launched = Launched(['manipulator', '--domain-id', str(domain), '--record', bag],
                        graph_env(domain), log_path=log)
    duration = minutes * 60.0
    window = window_minutes * 60.0
    rss = {}                     # name -> [(t, MB)]
    cpu0 = {}
    goals = []                   # dicts: t_sent, t_end, kind, reached, t_reach, error
    bag_sizes = []               # (t, MB)
    loads = []                   # (t, 1-minute load average): the machine is shared
    result = {'minutes': minutes, 'period': period, 'window': window, 'seed': seed,
              'spread': spread, 'bag': bag}
    try:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not probe.ready():
            if time.monotonic() > deadline or not launched.running():
                raise RuntimeError('the manipulator graph did not come up: '
                                   + launched.output()[-2000:])
            time.sleep(0.2)
        pids = dict(launched.pids(), launcher=launched.proc.pid)
        print(f'soak: graph up on domain {domain}; {minutes:g} min, a goal every {period:g} '
              f's, bag {bag}', file=out, flush=True)
        t0 = time.monotonic()
        cpu0 = {n: cpu_s(p) for n, p in pids.items()}
        next_sample = t0
        k = 0
        # whole goal periods only: the run ends with the last one that fits
        while time.monotonic() - t0 + period <= duration + CHECK_S and launched.running():
            kind = 'joints' if k % 2 == 0 else 'pose'
            goal_q = np.clip(np.array(IIWA_READY) + rng.uniform(-spread, spread, 7), lo, hi)
            goal_T = model.fk(goal_q) if kind == 'pose' else None
            t_sent = time.monotonic()
            if kind == 'joints':
                probe.send_joints(IIWA_JOINTS, goal_q)
            else:
                probe.send_pose(goal_T, IIWA_BASE_FRAME)
            t_reach = None
            within, err = False, ()
            while time.monotonic() - t_sent < period:
                now = time.monotonic()
                if now >= next_sample:
                    for name, pid in pids.items():
                        mb = rss_mb(pid)
                        if mb is not None:
                            rss.setdefault(name, []).append((now - t0, mb))
                    bag_sizes.append((now - t0, dir_mb(bag)))
                    loads.append((now - t0, os.getloadavg()[0]))
                    next_sample += SAMPLE_S
                q = probe.position()
                if q is not None:
                    within, err = _goal_error(kind, model, q, goal_q, goal_T)
                    if within and t_reach is None:
                        t_reach = time.monotonic() - t_sent
                time.sleep(CHECK_S)
            goals.append({'t_sent': t_sent - t0, 't_end': time.monotonic() - t0, 'kind': kind,
                          'reached': within, 't_reach': t_reach, 'error': err})
            k += 1
        wall = time.monotonic() - t0
        cpu = {n: ((c1 - cpu0[n]) / wall * 100.0 if c1 is not None and cpu0.get(n) is not None
                   else float('nan'))
               for n, c1 in ((n, cpu_s(p)) for n, p in pids.items())}
        result.update(wall=wall, t0=t0, rss=rss, cpu=cpu, goals=goals, bag_sizes=bag_sizes,
                      loads=loads)
    finally:
        code = launched.stop(30.0)
        with probe.lock:
            plant = list(probe.plant)
            levels = {n: dict(c) for n, c in probe.levels.items()}
        probe.close()
    lines = launched.lines
    result.update(
        exit_code=code, plant=plant, levels=levels,
        rejected=[line for line in lines if re.search(r'rejected /goal_(pose|joints)', line)],
        dropped=[line for line in lines if 'path is dropped' in line],
        exits=[line for line in lines if re.search(r'exited with code', line)],
        bag_mb=dir_mb(bag), bag_info=_bag_info(bag))
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)
    return result


def _bag_info(bag):
    import yaml
    try:
        with open(os.path.join(bag, 'metadata.yaml')) as f:
            info = yaml.safe_load(f)['rosbag2_bagfile_information']
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        return {'error': f'{type(exc).__name__}: {exc}'}
    return {'messages': int(info.get('message_count', 0)),
            'duration_s': info.get('duration', {}).get('nanoseconds', 0) / 1e9,
            'topics': len(info.get('topics_with_message_count', []))}


def tables(r):
    """The soak's tables: per node (RSS, CPU), per window (rate, answered, goals, bag)."""
    if 'goals' not in r:
        raise RuntimeError('the soak did not run')
    wall, t0 = r['wall'], r['t0']
    warm = min(60.0, 0.1 * wall)
    node_rows = []
    for name, samples in sorted(r['rss'].items()):
        t = np.array([s[0] for s in samples])
        y = np.array([s[1] for s in samples])
        keep = t >= warm
        if keep.sum() < 2:
            keep = np.ones_like(t, dtype=bool)
        tk, yk = t[keep], y[keep]
        late = tk >= (tk[0] + tk[-1]) / 2
        node_rows.append([name, float(yk[0]), float(yk[-1]), float(y.max()),
                          float(yk[-1] - yk[0]), slope_per_hour(tk, yk),
                          slope_per_hour(tk[late], yk[late]),
                          r['cpu'].get(name, float('nan'))])
    n_windows = max(1, int(np.ceil(wall / r['window'] - 1e-9)))
    plant = [(t - t0, d) for t, d in r['plant']]
    rows = []
    for i in range(n_windows):
        a, b = i * r['window'], min((i + 1) * r['window'], wall)
        diag = [d for t, d in plant if a <= t < b]
        states = sum(int(d.get('joint states', 0)) for d in diag)
        answered = sum(int(d.get('answered', 0)) for d in diag)
        worst = min((int(d['answered']) / int(d['joint states']) for d in diag
                     if int(d.get('joint states', 0)) > 0), default=float('nan'))
        sim = [float(d['sim time (s)']) for d in diag if 'sim time (s)' in d]
        times = [t for t, d in plant if a <= t < b and 'sim time (s)' in d]
        rtf = (sim[-1] - sim[0]) / (times[-1] - times[0]) if len(sim) > 1 and \
            times[-1] > times[0] else float('nan')
        g = [x for x in r['goals'] if a <= x['t_end'] < b or (i == n_windows - 1 and
                                                                x['t_end'] >= b)]
        reached = [x for x in g if x['reached']]
        t_reach = [x['t_reach'] for x in g if x['t_reach'] is not None]
        joints = [x for x in g if x['kind'] == 'joints']
        poses = [x for x in g if x['kind'] == 'pose']
        bag = [mb for t, mb in r['bag_sizes'] if t < b]
        load = [x for t, x in r['loads'] if a <= t < b]
        rows.append([f'{a / 60:g}-{b / 60:.3g} min', states / (b - a) if b > a else 0.0,
                     answered / states if states else float('nan'), worst, rtf,
                     f'{len(reached)}/{len(g)}',
                     f'{sum(x["reached"] for x in joints)}/{len(joints)}',
                     f'{sum(x["reached"] for x in poses)}/{len(poses)}',
                     float(np.median(t_reach)) if t_reach else float('nan'),
                     bag[-1] if bag else float('nan'),
                     float(np.mean(load)) if load else float('nan')])
    goals = r['goals']
    misses = [x for x in goals if not x['reached']]
    info = r['bag_info']
    summary = [
        ['run', f'{wall / 60:.1f} min of wall time, a goal every {r["period"]:g} s '
                f'(joints and pose alternately, within {r["spread"]:g} rad of the ready '
                f'pose), seed {r["seed"]}'],
        ['goals reached', f'{len(goals) - len(misses)}/{len(goals)} (tolerance: joints '
                          f'{JOINT_TOL * 1e3:g} mrad each; pose {POSITION_TOL * 1e3:g} mm, '
                          f'{ANGLE_TOL * 1e3:g} mrad)'],
        ['planner rejections', str(len(r['rejected']))],
        ['generator: paths dropped (planning slower than its lead; throttled lines)',
         str(len(r['dropped']))],
        ['missed goals (kind, error)', '; '.join(
            f'{x["kind"]} ' + ', '.join(f'{e:.3g}' for e in x['error']) for x in misses[:8])
         or 'none'],
        ['node exits during the run', str(len(r['exits'])) + (
            ': ' + '; '.join(r['exits'][:3]) if r['exits'] else '')],
        ['launcher exit code', str(r['exit_code'])],
        ['bag', f'{r["bag_mb"]:.0f} MB, ' + (
            f'{info["messages"]} messages, {info["duration_s"]:.0f} s, {info["topics"]} '
            f'topics' if 'messages' in info else info.get('error', '?'))],
        ['diagnostics ERROR statuses', ', '.join(
            f'{n} {c[2]}' for n, c in sorted(r['levels'].items()) if c.get(2)) or 'none'],
    ]
    return [
        Table(f'Soak: RSS per process (MB; start after a {warm:.0f} s warm-up), growth, slope '
              '(least squares, MB/hour; over the whole run after the warm-up and over its '
              'second half) and CPU (% of one core)',
              ['process', 'RSS start', 'RSS end', 'RSS peak', 'growth', 'slope MB/h',
               '2nd half MB/h', 'CPU %'], node_rows),
        Table(f'Soak: per {r["window"] / 60:g}-minute window: /joint_states rate (Hz, plant '
              'diagnostics), answered fraction (window, worst second), real-time factor, '
              'goals reached (all, joints, pose), median time to reach (s), bag size (MB), '
              "the machine's mean 1-minute load average",
              ['window', 'rate Hz', 'answered', 'worst s', 'RTF', 'goals', 'joints', 'pose',
               'reach s', 'bag MB', 'load'], rows),
        Table('Soak: summary', ['what', 'result'], summary),
    ]


def run(minutes=30.0, **kw):
    """The bench interface (``python -m bench soak``): the full soak's tables."""
    return tables(soak(minutes=minutes, **kw))


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m bench.bench_soak', description=__doc__.split(
        '\n\n')[0])
    p.add_argument('--minutes', type=float, default=30.0, help='length of the run (30)')
    p.add_argument('--period', type=float, default=8.0, help='seconds between goals (8)')
    p.add_argument('--window-minutes', type=float, default=5.0,
                   help='length of a window of the over-time table (5)')
    p.add_argument('--seed', type=int, default=1, help='goal generator seed (1)')
    p.add_argument('--spread', type=float, default=0.5,
                   help='goals within this many rad of the ready pose, per joint (0.5)')
    p.add_argument('--bag', default=None, help='keep the bag in this (new) directory')
    p.add_argument('--log', default=None, help="write the launcher's output to this file")
    a = p.parse_args(argv)
    if not (a.minutes > 0 and a.period > 0 and a.window_minutes > 0 and a.spread >= 0):
        p.error('--minutes, --period and --window-minutes must be > 0, --spread >= 0')
    if a.bag and os.path.exists(a.bag):
        p.error(f'--bag {a.bag}: exists; give a new directory')
    print(f'# robolab_ros soak, {datetime.date.today().isoformat()}, Python '
          f'{platform.python_version()}, {os.cpu_count()} cores, load average '
          f'{os.getloadavg()[0]:.1f} at the start', flush=True)
    for table in tables(soak(a.minutes, a.period, a.window_minutes, a.seed, a.spread, a.bag,
                              a.log)):
        print()
        print(table.render())
    print(f'\nload average {os.getloadavg()[0]:.1f} at the end')
    return 0


if __name__ == '__main__':
    sys.exit(main())
