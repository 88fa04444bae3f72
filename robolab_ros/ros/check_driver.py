"""``robolab check-driver manipulator | vehicle | diff_drive``: check whatever serves the
plant's topics -- a real robot's driver or one of our PyBullet plants -- against the contract
(INTERFACES.md).

It joins the domain as a hidden participant, finds the plant-side topics (publishers and
subscriptions with their offered QoS, from the ROS graph), subscribes to what the driver
publishes with QoS it can match, records ``--duration`` s (default 5) and runs the checks of
:mod:`robolab_ros.driver_check` on the record. With ``--allow-motion`` it then commands the
robot -- a hold, NaN and wrong-length commands, a small motion and silence -- and checks what
the driver did. Each check prints PASS / FAIL / SKIP with the measured figure and the reason;
``--json`` prints one JSON object instead. Exit code 1 when a check FAILs, 2 on a bad command
line, else 0.

What the robot does under ``--allow-motion`` (so a user can clear the space first):

- manipulator, position or velocity interface: holds where it is for about 3 s, then turns
  its last joint (the flange) by about 0.02 rad (position) or 0.045 rad (velocity: the last
  velocity stays for the command timeout, as the contract says); effort interface: nothing
  (a hold torque needs the robot's dynamics: the active checks are skipped);
- vehicles: stand still for about 3 s, then drive 0.2 m/s straight ahead for 0.5 s plus the
  command timeout (about 0.2 m for the racecar, 0.1 m for the husky) and brake.

What it expects (joint names, rates, the command interface, timeouts) comes from the graph's
config file (``config/GRAPH.yaml``, the plant's section; ``--config`` for a real robot's).
"""

import importlib
import json
import math
import os
import sys
import time

import numpy as np

from robolab_ros import driver_check as dc
from robolab_ros.argparsing import OneLineParser, parse
from robolab_ros.errors import InputError

COMMAND_RATE_HZ = 100.0
HOLD_S = 1.0          # a hold command, INTERFACES.md "moves nothing" over 1 s
REARM_S = 0.3         # valid hold commands before each bad-command phase
BAD_S = 0.5           # bad commands
AFTER_BAD_S = 0.2     # watched after the bad commands (a driver that took one moves by then)
MOVE_S = 0.4          # commanded motion before the commands stop
WATCH_S = 0.5         # the window after timeout + period in which nothing may move
JOINT_STEP_RAD = 0.02  # what an accepted bad command would move a joint by
JOINT_SPEED = 0.05    # rad/s of the last joint in the timeout test
DRIVE_SPEED = 0.2     # m/s of the vehicles in the timeout test
# Braking allowance of the vehicles: from 0.2 m/s at 1 m/s^2 (a gentle brake) a car stops in
# 0.2 s; the window after it must then show no motion (2 mm: the suspension settles).
BRAKE_S = 0.3
VEHICLE_STILL = (2e-3, 2e-3, 2e-3)   # m, m, rad after braking
HOLD_STILL_VEHICLE = (1e-3, 1e-3, 1e-3)
POSE, POSE_UNITS = ('x', 'y', 'yaw'), ('m', 'm', 'rad')


def _type(name):
    pkg, _, cls = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def plant_params(graph, config=None):
    """The plant's parameters for ``graph``: its table's defaults, then the config file's
    ``/**`` and plant sections (``config/GRAPH.yaml`` by default), validated."""
    from robolab_ros.launch.graph import (ALL_NODES, Graph, GraphNode, config_dir, load_config,
                                          parameter_table, resolve_parameters)
    plant = dc.PLANTS[graph]
    table = parameter_table(plant)
    path = config or os.path.join(config_dir(), f'{graph}.yaml')
    cfg = load_config(path)
    mine = {ALL_NODES: {k: v for k, v in cfg.get(ALL_NODES, {}).items() if k in table},
            plant: cfg.get(plant, {})}
    resolved = resolve_parameters(Graph(graph, (GraphNode(plant, plant=True),)), mine,
                                  tables={plant: table})[plant]
    params = {k: p.default for k, p in table.items()}
    params.update(resolved)
    return params


def _vehicle_urdf(name):
    from robolab_ros.robots import pybullet_data_path, resolve_urdf
    named = {'racecar': ('racecar', 'racecar.urdf'), 'husky': ('husky', 'husky.urdf')}
    if name in named:
        return os.path.join(pybullet_data_path(), *named[name])
    return resolve_urdf(name)


def expected_joints(graph, params):
    """(URDF path, the configured joint names in order, or for a vehicle the set of them)."""
    from robolab_ros.robots import resolve_urdf
    if graph == 'manipulator':
        return resolve_urdf(params['robot_description']), list(params['joints'])
    if graph == 'vehicle':
        names = (list(params['steering_joints']) + list(params['drive_joints'])
                 + list(params['free_joints']))
    else:
        names = list(params['left_joints']) + list(params['right_joints'])
    return _vehicle_urdf(params['robot_description']), names


def command_timeout(graph, params):
    return float(params['reference_timeout' if graph == 'vehicle' else 'command_timeout'])


def _policy(p):
    return p.name.lower()


class Recorder:
    """The checker's participant: a :class:`~robolab_ros.launch.harness.Monitor` (its own
    context, spun in a thread) that also reads endpoints and QoS off the graph."""

    def __init__(self, domain_id):
        from robolab_ros.launch.harness import Monitor
        self.monitor = Monitor(domain_id, name=f'_robolab_check_driver_{os.getpid()}',
                               discovery_range=os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                              'SUBNET'))
        self.node = self.monitor.node
        # Monitor stamps arrivals with time.monotonic(); the wall-clock check wants time.time()
        self.wall_offset = time.time() - time.monotonic()

    def endpoints(self, spec):
        own = self.node.get_name()
        infos = (self.node.get_publishers_info_by_topic(spec.topic) if spec.direction == 'out'
                 else self.node.get_subscriptions_info_by_topic(spec.topic))
        return [dc.Endpoint(i.node_name, i.topic_type, _policy(i.qos_profile.reliability),
                            _policy(i.qos_profile.durability))
                for i in infos if i.node_name != own]

    def discover(self, specs, wait):
        """{key: [Endpoint]} once every required topic has its endpoints (or after ``wait``
        s), then a short quiet time for the optional ones."""
        deadline = time.monotonic() + wait
        while True:
            found = {s.key: self.endpoints(s) for s in specs}
            if all(found[s.key] for s in specs if s.required) or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        time.sleep(0.3)   # endpoints trickle in after their participant
        return {s.key: self.endpoints(s) for s in specs}

    def record(self, spec, endpoints):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        best = any(e.reliability != 'reliable' for e in endpoints)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT if best
                         else ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self.monitor.record(_type(spec.msg_type), spec.topic, qos=qos)

    def unsubscribe(self, topics):
        topics = set(topics)
        for sub in list(self.node.subscriptions):
            if sub.topic_name in topics:
                self.node.destroy_subscription(sub)

    def timed(self, topic):
        """[(wall time of arrival, msg)]."""
        return [(t + self.wall_offset, m) for t, m in self.monitor.timed(topic)]

    def wall(self):
        return time.monotonic() + self.wall_offset

    def close(self):
        self.monitor.close()


# -- turning records into the core's arrays -------------------------------------------------

def joint_arrays(timed, order):
    """Arrays of JointState samples in ``order`` (by name): dict with t (stamps), a
    (arrivals), q, v, e (empty without messages), or None when a message lacks one of the
    names or a full array."""
    rows = []
    for a, m in timed:
        idx = {n: i for i, n in enumerate(m.name)}
        if any(n not in idx for n in order):
            return None
        k = [idx[n] for n in order]
        if len(m.position) != len(m.name) or len(m.velocity) != len(m.name):
            return None
        e = np.asarray(m.effort, float)[k] if len(m.effort) == len(m.name) else \
            np.full(len(order), np.nan)
        rows.append((_stamp(m), a, np.asarray(m.position, float)[k],
                     np.asarray(m.velocity, float)[k], e))
    if not rows:
        empty = np.empty((0, len(order)))
        return dict(t=np.empty(0), a=np.empty(0), q=empty, v=empty, e=empty)
    t, a, q, v, e = zip(*rows)
    return dict(t=np.array(t), a=np.array(a), q=np.array(q), v=np.array(v), e=np.array(e))


def odom_arrays(timed):
    from robolab_ros.ros.conversions import yaw
    rows = [(_stamp(m), a, m.pose.pose.position.x, m.pose.pose.position.y,
             yaw(m.pose.pose.orientation), m.twist.twist.linear.x, m.twist.twist.linear.y,
             m.twist.twist.angular.z) for a, m in timed]
    if not rows:
        rows = np.empty((0, 8))
    cols = np.array(rows).reshape(-1, 8).T
    keys = ('t', 'a', 'x', 'y', 'yaw', 'vx', 'vy', 'wz')
    out = dict(zip(keys, cols))
    out['pose'] = np.column_stack([out['x'], out['y'], np.unwrap(out['yaw'])])
    return out


# -- the passive checks -----------------------------------------------------------------------

def stamped_checks(spec, timed, clock, wall_tolerance):
    """present-independent checks of an ``out`` topic: rate, stamps, clock."""
    out = []
    if spec.key == 'clock':
        t = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in timed]
        out.append(dc.check_rate(spec.key, t, spec.rate, [a for a, _ in timed],
                                 minimum=spec.minimum_rate))
        out.append(dc.check_monotonic(spec.key, t))
        return out
    t = [_stamp(m) for _, m in timed]
    a = [a for a, _ in timed]
    if spec.rate is not None:
        out.append(dc.check_rate(spec.key, t, spec.rate, a, minimum=spec.minimum_rate))
    out.append(dc.check_monotonic(spec.key, t))
    cv = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in clock] if clock else None
    ca = [x for x, _ in clock] if clock else None
    out.append(dc.check_clock(spec.key, t, a, cv, ca, wall_tolerance))
    return out


def joint_state_checks(key, timed, urdf_path, expected, ordered):
    """names, order (``ordered``), arrays, limits, velocity, efforts of a JointState record."""
    urdf = dc.urdf_joints(urdf_path)
    uname = os.path.basename(urdf_path)
    names_seen = [tuple(m.name) for _, m in timed]
    out = [dc.check_joint_names(key, names_seen, expected, urdf, uname)]
    if not names_seen:
        return out
    names = names_seen[0]
    if ordered:
        out.append(dc.check_joint_order(key, names, expected))
    out.append(dc.check_arrays(
        key, [(len(m.position), len(m.velocity)) for _, m in timed], len(names),
        [bool(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity)))
         for _, m in timed]))
    order = list(expected) if sorted(names) == sorted(expected) else list(names)
    arr = joint_arrays(timed, order) if all(n in urdf for n in order) else None
    if arr is None:
        skip = 'positions not usable (names or array lengths wrong: see above)'
        out += [dc.Result(f'{key}.{w}', dc.SKIP, 'not measured', skip)
                for w in ('limits', 'velocity', 'efforts')]
        return out
    continuous = [n for n in order if urdf[n].type == 'continuous']
    out.append(dc.check_position_limits(key, order, arr['q'], urdf))
    out.append(dc.check_velocity_consistency(key, order, arr['t'], arr['q'], arr['v'],
                                             continuous))
    full = [len(m.effort) for _, m in timed]
    ok = np.array([n == len(m.name) for n, (_, m) in zip(full, timed)])
    out.append(dc.check_efforts(key, order, full, arr['e'][ok], urdf))
    return out


def odom_checks(key, timed):
    out = [dc.check_odom_frames(key, [(m.header.frame_id, m.child_frame_id) for _, m in timed])]
    o = odom_arrays(timed)
    out.append(dc.check_odom_twist(key, o['t'], o['x'], o['y'], o['yaw'], o['vx'], o['vy'],
                                   o['wz']))
    return out


# -- the checker --------------------------------------------------------------------------------

class DriverCheck:
    """One run of the checker over ``graph``'s plant-side topics."""

    def __init__(self, graph, params, rec, duration=5.0, wait=10.0, allow_motion=False,
                 timeout=None, wall_tolerance=dc.WALL_CLOCK_TOLERANCE_S, say=None):
        self.graph, self.p, self.rec = graph, params, rec
        self.duration, self.wait, self.allow_motion = duration, wait, allow_motion
        self.timeout = command_timeout(graph, params) if timeout is None else timeout
        self.wall_tolerance = wall_tolerance
        self.specs = dc.contract(graph, params)
        self.say = say or (lambda _line: None)
        self.urdf, self.expected = expected_joints(graph, params)

    def spec(self, key):
        return next(s for s in self.specs if s.key == key)

    def run(self):
        found = self.rec.discover(self.specs, self.wait)
        self.say('discovered ' + ', '.join(f'{s.topic} ({len(found[s.key])})'
                                           for s in self.specs))
        # Every topic the driver should publish is recorded, found or not: an optional one
        # (/clock) may be discovered only after the required ones, and a best-effort reader
        # matches any publisher. Presence and QoS are judged on the endpoints seen at the end
        # of the window, when discovery has had all of it.
        outs = [s for s in self.specs if s.direction == 'out']
        for s in outs:
            self.rec.record(s, found[s.key] or [dc.Endpoint('', s.msg_type, 'best_effort',
                                                            'volatile')])
        # the first message of each topic found (matching takes a moment), then the window
        deadline = time.monotonic() + self.wait
        while time.monotonic() < deadline and not all(
                self.rec.monitor.messages(s.topic) for s in outs if found[s.key]):
            time.sleep(0.05)
        for s in outs:
            self.rec.monitor.clear(s.topic)
        self.say(f'recording {", ".join(s.topic for s in outs)} for {self.duration:g} s')
        time.sleep(self.duration)
        passive = {s.key: self.rec.timed(s.topic) for s in outs}
        found = {s.key: self.rec.endpoints(s) for s in self.specs}
        results = []
        for s in self.specs:
            results += [dc.check_present(s, found[s.key]), dc.check_qos(s, found[s.key])]
        self.recorded = {k for k, v in passive.items() if v}
        results += self.passive_checks(passive)
        if self.allow_motion:
            # only the state topic and /clock from here: fewer callbacks on a loaded machine
            self.rec.unsubscribe(s.topic for s in outs if s.key in ('wrench',))
            results += self.active_checks(found)
        return results

    def passive_checks(self, rec):
        out = []
        clock = rec.get('clock') or None
        for s in self.specs:
            if s.direction != 'out':
                continue
            if not rec[s.key] and not s.required:
                continue             # an optional topic nobody publishes
            out += stamped_checks(s, rec[s.key], clock, self.wall_tolerance)
            if s.key == 'joint_states':
                out += joint_state_checks(s.key, rec[s.key], self.urdf, self.expected, True)
            elif s.key == 'vehicle_joint_states':
                out += joint_state_checks(s.key, rec[s.key], self.urdf, self.expected, False)
            elif s.key == 'odom':
                out += odom_checks(s.key, rec[s.key])
            elif s.key == 'wrench':
                frames = sorted({m.header.frame_id for _, m in rec[s.key]})
                ok = bool(frames) and all(frames)
                out.append(dc.Result('wrench.frame', dc.PASS if ok else dc.FAIL,
                                     f'header.frame_id {frames}',
                                     "the sensor's own frame (not empty)"))
        return out

    # -- active ----------------------------------------------------------------------------
    def active_checks(self, found):
        cmd = next(s for s in self.specs if s.direction == 'in')
        names = ('hold', 'wrong_length', 'nan', 'timeout')
        if not found[cmd.key]:
            return [dc.Result(f'active.{n}', dc.SKIP, 'not run',
                              f'nothing subscribes to {cmd.topic}') for n in names]
        state = 'joint_states' if self.graph == 'manipulator' else 'odom'
        if state not in self.recorded:
            return [dc.Result(f'active.{n}', dc.SKIP, 'not run', f'no {state} to watch')
                    for n in names]
        if self.graph == 'manipulator':
            if self.p['command_interface'] == 'effort':
                why = ('effort interface: a hold torque needs the robot\'s dynamics; run the '
                       'active checks on the position or velocity interface')
                return [dc.Result(f'active.{n}', dc.SKIP, 'not run', why) for n in names]
            return self._active_arm(cmd)
        return self._active_vehicle(cmd)

    def _publisher(self, cmd):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=1 if cmd.reliability == 'best_effort' else 10,
                         reliability=ReliabilityPolicy.BEST_EFFORT
                         if cmd.reliability == 'best_effort' else ReliabilityPolicy.RELIABLE)
        pub = self.rec.monitor.publisher(_type(cmd.msg_type), cmd.topic, qos=qos)
        self.rec.monitor.wait_subscribers(pub, self.wait)
        return pub

    def _stream(self, pub, make, seconds):
        """Publish ``make(i)`` at COMMAND_RATE_HZ for ``seconds``; (wall start, wall end)."""
        w0 = self.rec.wall()
        i = 0
        t_next = time.monotonic()
        end = t_next + seconds
        while time.monotonic() < end:
            pub.publish(make(i))
            i += 1
            t_next += 1.0 / COMMAND_RATE_HZ
            time.sleep(max(0.0, t_next - time.monotonic()))
        return w0, self.rec.wall()

    def _settle(self, topic, wall, cap=5.0):
        """Wait until wall time ``wall``, then until a message of ``topic`` has arrived
        after it (at most ``cap`` s more: a driver that stopped publishing sends none)."""
        time.sleep(max(0.0, wall - self.rec.wall()))
        deadline = time.monotonic() + cap
        while time.monotonic() < deadline:
            timed = self.rec.monitor.timed(topic)
            if timed and timed[-1][0] + self.rec.wall_offset > wall:
                return
            time.sleep(0.02)

    def _latest_stamp(self, topic):
        timed = self.rec.monitor.timed(topic)
        return _stamp(timed[-1][1]) if timed else None

    def _driver_time(self, topic):
        """The driver's graph time now, as the checker can know it: the latest stamp plus
        the wall time since it arrived (an upper bound when sim time runs slower)."""
        timed = self.rec.monitor.timed(topic)
        if not timed:
            return None
        arrival, msg = timed[-1]
        return _stamp(msg) + max(0.0, time.monotonic() - arrival)

    def _wait_graph_time(self, topic, t_until, cap):
        deadline = time.monotonic() + cap
        while time.monotonic() < deadline:
            t = self._latest_stamp(topic)
            if t is not None and t >= t_until:
                return
            time.sleep(0.05)

    def _active_arm(self, cmd):
        from std_msgs.msg import Float64MultiArray
        spec = self.spec('joint_states')
        topic, rate, n = spec.topic, spec.rate, len(self.expected)
        period = 1.0 / rate
        velocity = self.p['command_interface'] == 'velocity'
        pub = self._publisher(cmd)
        mon = self.rec.monitor

        def arrays():
            return joint_arrays(self.rec.timed(topic), self.expected)

        def msg(values):
            return Float64MultiArray(data=[float(x) for x in values])
        mon.clear(topic)
        time.sleep(0.2)
        now = arrays()
        if now is None or now['q'].shape[0] == 0:
            return [dc.Result('active.hold', dc.SKIP, 'not run',
                              'no joint states with the configured names')]
        q0 = now['q'][-10:].mean(axis=0)
        hold = np.zeros(n) if velocity else q0
        step = np.full(n, JOINT_STEP_RAD) if velocity else q0 + JOINT_STEP_RAD
        out = []
        self.say('active: hold')
        w0, w1 = self._stream(pub, lambda i: msg(hold), HOLD_S)
        self._settle(topic, w1 + AFTER_BAD_S)
        a = arrays()
        out.append(dc.check_still('active.hold', a['a'], a['t'], a['q'], w0, w1 + AFTER_BAD_S,
                                  q_ref=q0, period=period, columns=self.expected))
        for name, bad in (
                ('active.wrong_length', [step[:-1], np.append(step, step[-1])]),
                ('active.nan', [np.full(n, np.nan), np.where(np.arange(n) == 0, np.nan, step),
                                np.where(np.arange(n) == n - 1, np.inf, step)])):
            self.say(f'active: {name.split(".")[1]} commands')
            self._stream(pub, lambda i: msg(hold), REARM_S)
            w0, w1 = self._stream(pub, lambda i, bad=bad: msg(bad[i % len(bad)]), BAD_S)
            self._settle(topic, w1 + AFTER_BAD_S)
            a = arrays()
            what = 'wrong-length command' if 'length' in name else 'NaN/inf command'
            # motion from where the bad commands found the arm (a velocity-controlled arm
            # may creep under gravity between phases: each phase is judged on its own)
            out.append(dc.check_still(name, a['a'], a['t'], a['q'], w0, w1 + AFTER_BAD_S,
                                      period=period, what=what,
                                      columns=self.expected))
        self.say('active: move, then stop commanding')
        self._stream(pub, lambda i: msg(hold), REARM_S)
        mon.clear(topic)
        last = n - 1

        def moving(i):
            if velocity:
                return msg(np.where(np.arange(n) == last, JOINT_SPEED, 0.0))
            return msg(q0 + np.where(np.arange(n) == last, JOINT_SPEED * i / COMMAND_RATE_HZ,
                                     0.0))
        self._stream(pub, moving, MOVE_S)
        t_last = self._driver_time(topic)
        if t_last is None:
            return out + [dc.Result('active.timeout', dc.FAIL, 'no joint states during the '
                                    'motion', 'the driver keeps publishing')]
        self._wait_graph_time(topic, t_last + self.timeout + period + dc.LATENCY_ALLOWANCE_S
                              + WATCH_S + 0.1,
                              cap=10.0 * (self.timeout + WATCH_S + 1.0))
        a = arrays()
        out.append(dc.check_timeout_hold('active.timeout', a['t'], a['q'], t_last, self.timeout,
                                         period, WATCH_S, columns=self.expected))
        r = dc.check_velocity_consistency('active', self.expected, a['t'], a['q'], a['v'])
        out.append(r)
        return out

    def _active_vehicle(self, cmd):
        from geometry_msgs.msg import TwistStamped
        spec = self.spec('odom')
        topic, rate = spec.topic, spec.rate
        period = 1.0 / rate
        pub = self._publisher(cmd)
        mon = self.rec.monitor

        def arrays():
            return odom_arrays(self.rec.timed(topic))

        def msg(v, w):
            m = TwistStamped()
            t = self._latest_stamp(topic) or 0.0
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
            m.header.frame_id = 'base_link'
            m.twist.linear.x, m.twist.angular.z = float(v), float(w)
            return m
        mon.clear(topic)
        time.sleep(0.2)
        o = arrays()
        if o['t'].size == 0:
            return [dc.Result('active.hold', dc.SKIP, 'not run', 'no odometry')]
        p0 = o['pose'][-1]
        out = []
        self.say('active: hold')
        w0, w1 = self._stream(pub, lambda i: msg(0.0, 0.0), HOLD_S)
        self._settle(topic, w1 + AFTER_BAD_S)
        o = arrays()
        out.append(dc.check_still('active.hold', o['a'], o['t'], o['pose'], w0, w1 + AFTER_BAD_S,
                                  q_ref=p0, tol=HOLD_STILL_VEHICLE, period=period,
                                  what='zero-twist command', columns=POSE, units=POSE_UNITS))
        out.append(dc.Result('active.wrong_length', dc.SKIP, 'not run',
                             f'{cmd.msg_type} has fixed fields: no wrong-length command'))
        self.say('active: NaN commands')
        self._stream(pub, lambda i: msg(0.0, 0.0), REARM_S)
        bad = [(math.nan, 0.0), (DRIVE_SPEED, math.nan), (math.inf, math.nan)]
        w0, w1 = self._stream(pub, lambda i: msg(*bad[i % len(bad)]), BAD_S)
        self._settle(topic, w1 + AFTER_BAD_S)
        o = arrays()
        out.append(dc.check_still('active.nan', o['a'], o['t'], o['pose'], w0,
                                  w1 + AFTER_BAD_S, q_ref=p0, tol=HOLD_STILL_VEHICLE,
                                  period=period, what='NaN/inf command', columns=POSE,
                                  units=POSE_UNITS))
        self.say('active: drive, then stop commanding')
        mon.clear(topic)
        self._stream(pub, lambda i: msg(DRIVE_SPEED, 0.0), MOVE_S + 0.1)
        t_last = self._driver_time(topic)
        if t_last is None:
            return out + [dc.Result('active.timeout', dc.FAIL, 'no odometry during the drive',
                                    'the driver keeps publishing')]
        self._wait_graph_time(topic, t_last + self.timeout + period + dc.LATENCY_ALLOWANCE_S
                              + BRAKE_S + WATCH_S + 0.1,
                              cap=10.0 * (self.timeout + WATCH_S + 1.0))
        o = arrays()
        out.append(dc.check_timeout_hold('active.timeout', o['t'], o['pose'], t_last,
                                         self.timeout, period, WATCH_S, settle=BRAKE_S,
                                         tol=VEHICLE_STILL, action='brakes to a stop',
                                         columns=POSE, units=POSE_UNITS))
        out.append(dc.check_odom_twist('active', o['t'], o['x'], o['y'], o['yaw'], o['vx'],
                                       o['vy'], o['wz']))
        return out


def _parser():
    p = OneLineParser(prog='robolab check-driver',
                      description='check what serves the plant topics against INTERFACES.md')
    p.add_argument('graph', choices=dc.GRAPHS)
    p.add_argument('--json', action='store_true', help='one JSON object on stdout')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS domain (default: ROS_DOMAIN_ID, else 0)')
    p.add_argument('--duration', type=float, default=5.0,
                   help='seconds of passive recording (default 5)')
    p.add_argument('--allow-motion', action='store_true',
                   help='also command the robot: hold, bad commands, a small motion, silence')
    p.add_argument('--config', default=None,
                   help="parameters file with the plant's section (default config/GRAPH.yaml)")
    p.add_argument('--wait', type=float, default=10.0,
                   help='seconds to wait for the topics to be discovered (default 10)')
    p.add_argument('--interface', choices=('position', 'velocity', 'effort'), default=None,
                   help="manipulator: the driver's command interface (default: the config's)")
    p.add_argument('--command-timeout', type=float, default=None,
                   help="the driver's command timeout, s (default: the config's)")
    p.add_argument('--wall-tolerance', type=float, default=dc.WALL_CLOCK_TOLERANCE_S,
                   help='without /clock: allowed |stamp - wall clock|, s (default 0.25)')
    return p


def main(argv=None):
    args, code = parse(_parser(), sys.argv[1:] if argv is None else argv)
    if args is None:
        return code
    if args.duration <= 0 or args.wait < 0:
        print('robolab check-driver: error: --duration must be > 0 and --wait >= 0',
              file=sys.stderr)
        return 2
    try:
        params = plant_params(args.graph, args.config)
        if args.interface is not None:
            if args.graph != 'manipulator':
                raise InputError(f'--interface is for the manipulator; {args.graph} has one '
                                 'command topic')
            params['command_interface'] = args.interface
    except InputError as exc:
        print(f'robolab check-driver: error: {exc}', file=sys.stderr)
        return 2
    domain = args.domain_id if args.domain_id is not None else \
        int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    log = sys.stderr if args.json else sys.stdout

    t0 = time.monotonic()

    def say(line):
        print(f'[{time.monotonic() - t0:5.1f} s] {line}', file=log, flush=True)
    rec = Recorder(domain)
    try:
        check = DriverCheck(args.graph, params, rec, args.duration, args.wait,
                            args.allow_motion, args.command_timeout, args.wall_tolerance, say)
        say(f'check-driver {args.graph} on domain {domain}'
            + (' (with motion)' if args.allow_motion else ' (passive)'))
        results = check.run()
    finally:
        rec.close()
    bad = dc.failed(results)
    if args.json:
        print(json.dumps({'graph': args.graph, 'domain_id': domain,
                          'allow_motion': args.allow_motion, 'passed': not bad,
                          'failed': bad, 'results': [r.as_dict() for r in results]}))
    else:
        print(dc.format_results(results))
        print(f'{len(results)} checks: {len(results) - len(bad)} not failed, {len(bad)} '
              f'FAIL' + (f' ({", ".join(bad)})' if bad else ''))
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
