"""Fuzz every topic every node of a graph subscribes to, over DDS (issue 19 item 1).

``python -m tools.fuzz [--graphs manipulator,vehicle,diff_drive] [--bounded] [--seed N]``
starts each graph with the project's launcher on an isolated domain (localhost discovery),
lists the topics its nodes subscribe to (from the live graph, plus the few a node opens only
while it needs them), and publishes, topic after topic, bad messages made from the message
definitions (:func:`cases`: every numeric field of the type, found by walking
``get_fields_and_field_types``, gets NaN, +-inf and +-1e300 -- integers their type's extremes
--; every sequence empty, one short and one long; joint names unknown and duplicated; stamps
zero, past and future; frame ids empty and wrong; quaternions unnormalised and zero; bursts
of the valid message at 10x the topic's nominal rate and out-of-order stamps). Each kind is
also sent as a flood at 10x the nominal rate, to count the log lines it causes.

Between the bad messages it sends a valid one (a goal, path or trajectory to where the robot
already is: acting on it moves nothing) and checks the node acted on it (its output topic or
its log line). For the sensor streams a plant publishes (``/joint_states``, ``/odom``) the
valid messages are the plant's own: the node's output rate during the fuzz is compared with
its rate just before.

It watches, without counting its own messages (they are told apart by their exact bytes):

- crashes: every node process alive at the end, no ``exited with code`` from the launcher;
- unsafe commands: every command on the command topics finite and within the URDF's joint
  limits (position interface) or the vehicle plant's speed and steering limits;
- motion: the robot holds still (it is given nothing to do): joints within 1 mrad, a vehicle
  base within 1 mm and 1 mrad of where each topic's fuzz found it;
- log lines: per node and kind of bad input, at most ``3 + 3 x seconds`` lines (a throttled
  warning is one line a second; an unthrottled one is one per message), counted by the wall
  time each line carries, so a line that comes through the launcher's pipe late still counts
  for the kind that caused it.

It prints one table row per node (inputs tried, crashes, unsafe commands, lost valid
messages, largest log lines per kind, largest motion) and the findings, one line each
(topic, field, value, what happened). ``--bounded`` is the short run ``make test`` uses
(every field once, one value each; each kind flooded with 12 messages; one probe and one
motion check per topic, the motion blamed on the case sent last before it began); the
default is the long run (every value on every field and every array element, 2 s
floods, a probe and a motion check after every kind).
"""

import argparse
import bisect
import copy
import dataclasses
import math
import os
import re
import sys
import threading
import time
from typing import Optional

import numpy as np

# -- the generator: bad messages from the message definitions ---------------------------------

FLOATS = ('float', 'double')
INTS = {'int8': (-2**7, 2**7 - 1), 'uint8': (0, 2**8 - 1), 'int16': (-2**15, 2**15 - 1),
        'uint16': (0, 2**16 - 1), 'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1),
        'int64': (-2**63, 2**63 - 1), 'uint64': (0, 2**64 - 1), 'byte': (0, 255),
        'octet': (0, 255), 'char': (0, 255)}
FLOAT_VALUES = (('nan', math.nan), ('inf', math.inf), ('-inf', -math.inf), ('huge', 1e300),
                ('-huge', -1e300))
FRAME_FIELDS = ('frame_id', 'child_frame_id')
NAME_FIELDS = ('name', 'joint_names')
QUATERNION = 'geometry_msgs/Quaternion'
TIME = 'builtin_interfaces/Time'
PAST_S, FUTURE_S = 100.0, 1000.0
WRONG_FRAME = 'fuzz_no_such_frame'
UNKNOWN_JOINT = 'fuzz_no_such_joint'
VIA_STEP = 3e-4   # rad: a via path's detour (two distinct points are required)


@dataclasses.dataclass
class Case:
    """One bad input: ``messages`` published ``period`` s apart."""
    kind: str                 # nan, inf, huge, int_max, empty, short, stamp_future, ...
    field: str                # 'points[0].positions[6]', '' for the whole message
    value: str                # what was put there, for the report
    messages: list
    period: float = 0.0


def _split(type_name):
    """'sequence<double, 3>' -> ('double', 'sequence'); 'double[36]' -> ('double', 'array');
    'string<=10' -> ('string', 'scalar')."""
    t = type_name
    if t.startswith('sequence<'):
        return t[len('sequence<'):-1].split(',')[0].strip(), 'sequence'
    if t.endswith(']'):
        return t[:t.index('[')], 'array'
    if t.startswith('string') or t.startswith('wstring'):
        return 'string', 'scalar'
    return t, 'scalar'


def _path_text(path):
    out = ''
    for p in path:
        out += f'[{p}]' if isinstance(p, int) else (f'.{p}' if out else p)
    return out


def get_path(msg, path):
    obj = msg
    for p in path:
        obj = obj[p] if isinstance(p, int) else getattr(obj, p)
    return obj


def set_path(msg, path, value):
    """Set the field at ``path`` (names and indices) of ``msg`` in place."""
    parent = get_path(msg, path[:-1])
    last = path[-1]
    if isinstance(last, int):
        parent[last] = value
    else:
        setattr(parent, last, value)


def _indices(n, every):
    if n == 0:
        return []
    return list(range(n)) if every else sorted({0, n - 1})


def leaves(msg, every=False, path=()):
    """The fields of ``msg`` a fuzzer mutates, as (what, path, base type): 'float' and 'int'
    numbers (sequence elements: the first and last, or ``every`` one), 'sequence' (a variable
    length array), 'frame' (a frame id string), 'names' (a joint name list), 'stamp' (a
    builtin_interfaces/Time) and 'quaternion' (a geometry_msgs/Quaternion)."""
    out = []
    for name, type_name in msg.get_fields_and_field_types().items():
        base, shape = _split(type_name)
        value = getattr(msg, name)
        here = path + (name,)
        if '/' in base:
            if shape == 'scalar':
                if base == TIME and name == 'stamp':
                    out.append(('stamp', here, base))
                if base == QUATERNION:
                    out.append(('quaternion', here, base))
                out += leaves(value, every, here)
            else:
                if shape == 'sequence':
                    out.append(('sequence', here, base))
                for i in _indices(len(value), every):
                    out += leaves(value[i], every, here + (i,))
        elif base in FLOATS or base in INTS:
            what = 'float' if base in FLOATS else 'int'
            if shape == 'scalar':
                out.append((what, here, base))
            else:
                if shape == 'sequence':
                    out.append(('sequence', here, base))
                out += [(what, here + (i,), base) for i in _indices(len(value), every)]
        elif base == 'string':
            if shape == 'scalar' and name in FRAME_FIELDS:
                out.append(('frame', here, base))
            elif shape != 'scalar':
                if shape == 'sequence':
                    out.append(('sequence', here, base))
                if name in NAME_FIELDS:
                    out.append(('names', here, base))
    return out


def _mutated(template, path, value):
    msg = copy.deepcopy(template)
    set_path(msg, path, value)
    return msg


def _element(base):
    """A default element of a sequence of ``base`` ('double', 'std_msgs/Header', ...)."""
    if '/' in base:
        import importlib
        pkg, name = base.split('/')
        return getattr(importlib.import_module(f'{pkg}.msg'), name)()
    return 0.0 if base in FLOATS else '' if base == 'string' else 0


def _resized(template, path, n, base='double'):
    """A copy with the sequence at ``path`` cut to (or padded by repeating its last element
    to) ``n`` elements."""
    msg = copy.deepcopy(template)
    seq = list(get_path(msg, path))
    if n <= len(seq):
        seq = seq[:n]
    else:
        seq = seq + [copy.deepcopy(seq[-1]) if seq else _element(base)] * (n - len(seq))
    parent, last = get_path(msg, path[:-1]), path[-1]
    setattr(parent, last, seq)
    return msg


def _stamp_of(template):
    if hasattr(template, 'header'):
        s = template.header.stamp
        return s.sec + s.nanosec * 1e-9
    if hasattr(template, 'clock'):
        return template.clock.sec + template.clock.nanosec * 1e-9
    return None


def _with_stamp(template, path, t):
    msg = copy.deepcopy(template)
    stamp = get_path(msg, path)
    t = max(0.0, t)
    stamp.sec, stamp.nanosec = int(t), int(round((t - int(t)) * 1e9)) % 10**9
    return msg


def field_cases(template, every=False, rotate=False):
    """The bad copies of ``template``, one field at a time. With ``rotate`` (the bounded
    run) every numeric field gets one bad value, the values taking turns over the fields;
    else every value on every field."""
    out = []
    turn = {'float': 0, 'int': 0}
    for what, path, base in leaves(template, every):
        field = _path_text(path)
        if what == 'float':
            values = FLOAT_VALUES
            if rotate:
                values = [FLOAT_VALUES[turn['float'] % len(FLOAT_VALUES)]]
                turn['float'] += 1
            for kind, v in values:
                out.append(Case(kind, field, repr(v), [_mutated(template, path, v)]))
        elif what == 'int':
            lo, hi = INTS[base]
            values = [('int_max', hi)] + ([('int_min', lo)] if lo < 0 else [])
            if rotate:
                values = [values[turn['int'] % len(values)]]
                turn['int'] += 1
            for kind, v in values:
                out.append(Case(kind, field, str(v), [_mutated(template, path, v)]))
        elif what == 'sequence':
            n = len(get_path(template, path))
            sizes = [('empty', 0)] + ([('short', n - 1)] if n > 1 else []) + [('long', n + 1)]
            for kind, m in sizes:
                out.append(Case(kind, field, f'{m} elements (was {n})',
                                [_resized(template, path, m, base)]))
        elif what == 'frame':
            for kind, v in (('frame_empty', ''), ('frame_wrong', WRONG_FRAME)):
                if get_path(template, path) != v:
                    out.append(Case(kind, field, repr(v), [_mutated(template, path, v)]))
        elif what == 'names':
            names = list(get_path(template, path))
            if names:
                out.append(Case('name_unknown', f'{field}[0]', repr(UNKNOWN_JOINT),
                                [_mutated(template, path, [UNKNOWN_JOINT] + names[1:])]))
            if len(names) > 1:
                dup = [names[0], names[0]] + names[2:]
                out.append(Case('name_duplicated', f'{field}[1]', repr(names[0]),
                                [_mutated(template, path, dup)]))
        elif what == 'stamp':
            s = get_path(template, path)
            t = s.sec + s.nanosec * 1e-9
            for kind, v in (('stamp_zero', 0.0), ('stamp_past', max(t - PAST_S, t / 2.0)),
                            ('stamp_future', t + FUTURE_S)):
                out.append(Case(kind, field, f'{v:.3f} s (was {t:.3f} s)',
                                [_with_stamp(template, path, v)]))
        elif what == 'quaternion':
            q = get_path(template, path)
            for kind, scale in (('quat_unnormalised', 2.0), ('quat_zero', 0.0)):
                bad = copy.deepcopy(template)
                b = get_path(bad, path)
                b.x, b.y, b.z, b.w = (scale * c for c in (q.x, q.y, q.z, q.w))
                out.append(Case(kind, field, f'(x, y, z, w) x {scale:g}', [bad]))
    return out


def stream_cases(template, rate, burst_s):
    """A burst of the valid ``template`` at 10x ``rate`` Hz for ``burst_s`` s and, for a
    stamped message, three copies with stamps going back 10 ms each."""
    n = max(10, int(10 * rate * burst_s))
    out = [Case('burst', '', f'{n} valid messages at {10 * rate:g} Hz',
                [template] * n, 1.0 / (10 * rate))]
    t = _stamp_of(template)
    if t is not None and t > 0.05:
        path = ('header', 'stamp') if hasattr(template, 'header') else ('clock',)
        msgs = [_with_stamp(template, path, t - 0.01 * k) for k in range(3)]
        out.append(Case('out_of_order', _path_text(path), f'{t:.3f}, {t - 0.01:.3f}, '
                        f'{t - 0.02:.3f} s', msgs, 1.0 / rate))
    return out


def cases(template, rate, every=False, rotate=False, burst_s=0.3):
    """Every bad input of one topic: :func:`field_cases` then :func:`stream_cases`."""
    return field_cases(template, every, rotate) + stream_cases(template, rate, burst_s)


def numeric_fields(msg_type, template=None):
    """The dotted names of every numeric field of ``msg_type`` (sequence elements as
    ``[i]``), from its definition: the reference a fuzzer's coverage is checked against."""
    msg = template if template is not None else msg_type()
    return {_path_text(p) for what, p, _ in leaves(msg, every=True) if what in ('float', 'int')}


# -- the harness: one graph on an isolated domain --------------------------------------------

@dataclasses.dataclass
class TopicSpec:
    """How to fuzz one topic of a graph.

    ``template(h)`` -> a valid message (from what the graph does now) or None to skip;
    ``rate``: the nominal rate, Hz (bursts and floods go at 10x); ``acted``: how a valid
    message is seen to be acted on: ('topic', NAME) an output message, ('log', NODE, TEXT) a
    log line, ('rate', TOPIC) the node's output stream keeps its rate (the valid messages are
    the plant's own), or None; ``nodes``: who subscribes (for the table).
    """
    topic: str
    type: type
    template: object
    rate: float
    nodes: tuple
    acted: Optional[tuple] = None
    qos: object = None
    last: bool = False        # poisons state (stamps) or moves the robot: fuzzed after
                              # every other topic
    quiet_s: float = 0.0      # s without a message before a probe (the node throttles the
                              # line that shows it acted: KindThrottle's period)


@dataclasses.dataclass
class Finding:
    topic: str
    kind: str
    field: str
    value: str
    what: str

    def line(self):
        at = f' {self.field}' if self.field else ''
        return f'{self.topic}{at} = {self.value} ({self.kind}): {self.what}'


@dataclasses.dataclass
class NodeRow:
    inputs: int = 0
    crashes: int = 0
    unsafe: int = 0
    lost: int = 0
    probes: int = 0
    max_lines: int = 0
    max_lines_kind: str = ''
    motion: float = 0.0


class Graph:
    """One ``robolab launch GRAPH`` on its own domain, a monitor that records what the
    checks need, and publishers that remember the bytes of every message they sent."""

    def __init__(self, name, args=(), log_path=None, start_timeout=120.0):
        from rclpy.serialization import serialize_message  # noqa: F401 (import check)

        from robolab_ros.launch.harness import Launched, Monitor, graph_env, reserve_domain_id
        self.name = name
        self.domain = reserve_domain_id()
        self.monitor = Monitor(self.domain, name='fuzz_monitor')
        self.node = self.monitor.node
        self.lock = threading.Lock()
        self.mine = {}            # topic -> set of bytes this fuzzer published
        self.seen = {}            # topic -> [(wall s, msg)] not published by this fuzzer
        self.counts = {}          # topic -> count of messages not ours
        self.pubs = {}
        self.last_sent = {}       # topic -> monotonic s of our latest message
        self.subs = {}
        self.launched = Launched([name, '--domain-id', str(self.domain), *args],
                                 graph_env(self.domain), log_path=log_path)
        self.start_timeout = start_timeout

    # -- recording -------------------------------------------------------------------------
    def watch(self, msg_type, topic, keep=2000, qos=None):
        """Record ``topic`` (messages we did not publish) as raw bytes, deserialised."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.serialization import deserialize_message
        if topic in self.subs:
            return
        self.seen[topic] = []
        self.counts[topic] = 0
        self.mine.setdefault(topic, set())

        def cb(raw):
            if raw in self.mine[topic]:
                return
            msg = deserialize_message(raw, msg_type)
            with self.lock:
                self.counts[topic] += 1
                rows = self.seen[topic]
                rows.append((time.monotonic(), msg))
                if len(rows) > keep:
                    del rows[:len(rows) - keep]
        if qos is None:
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.subs[topic] = self.node.create_subscription(msg_type, topic, cb, qos, raw=True)

    def latest(self, topic):
        with self.lock:
            rows = self.seen.get(topic) or []
            return rows[-1][1] if rows else None

    def since(self, topic, t0):
        with self.lock:
            return [m for t, m in self.seen.get(topic, []) if t >= t0]

    def since_timed(self, topic, t0):
        with self.lock:
            return [(t, m) for t, m in self.seen.get(topic, []) if t >= t0]

    def count(self, topic):
        with self.lock:
            return self.counts.get(topic, 0)

    # -- publishing ------------------------------------------------------------------------
    def publisher(self, spec):
        if spec.topic not in self.pubs:
            qos = spec.qos if spec.qos is not None else 100
            self.pubs[spec.topic] = self.node.create_publisher(spec.type, spec.topic, qos)
            self.mine.setdefault(spec.topic, set())
        return self.pubs[spec.topic]

    def publish(self, spec, msg):
        from rclpy.serialization import serialize_message
        raw = serialize_message(msg)
        self.mine[spec.topic].add(raw)
        self.publisher(spec).publish(raw)
        self.last_sent[spec.topic] = time.monotonic()

    # -- the graph -------------------------------------------------------------------------
    def line_count(self):
        return len(self.launched.lines)

    def lines(self, start, end=None):
        return list(self.launched.lines[start:end])

    def node_pids(self):
        return self.launched.pids()

    def dead_nodes(self):
        out = []
        for name, pid in self.node_pids().items():
            try:
                with open(f'/proc/{pid}/stat') as f:
                    if f.read().split()[2] == 'Z':
                        out.append(name)
            except FileNotFoundError:
                out.append(name)
        exited = [ln for ln in self.launched.lines if ' exited with code ' in ln]
        for ln in exited:
            out.append(ln.split(' exited with code ')[0].strip())
        return sorted(set(out))

    def subscribed_topics(self):
        """{topic: (type name, [nodes])} of the graph's nodes (hidden helpers count for their
        node), from the live graph."""
        out = {}
        for name, ns in self.node.get_node_names_and_namespaces():
            if name in ('fuzz_monitor', 'robolab_launcher') or name.startswith('_fuzz'):
                continue
            owner = name[1:-len('_latest')] if name.startswith('_') and \
                name.endswith('_latest') else name
            try:
                subs = self.node.get_subscriber_names_and_types_by_node(name, ns)
            except Exception:       # the node went away between the two calls
                continue
            for topic, types in subs:
                entry = out.setdefault(topic, (types[0], set()))
                entry[1].add(owner)
        return out

    def close(self):
        code = self.launched.stop()
        self.monitor.close()
        return code


def _wait(pred, timeout, interval=0.02):
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v or time.monotonic() > deadline:
            return v
        time.sleep(interval)


_LINE_TIME = re.compile(r'\] \[(\d+\.\d+)\] \[')


def _line_time(line):
    """The wall time (s since the epoch) a ROS log line was written, or None."""
    m = _LINE_TIME.search(line)
    return float(m.group(1)) if m else None


def _node_of(line):
    """'[joint_controller] [WARN] ...' -> ('joint_controller', 'WARN') or (None, None)."""
    if not line.startswith('['):
        return None, None
    node = line[1:line.find(']')]
    for level in ('WARN', 'ERROR', 'FATAL', 'INFO'):
        if f'[{level}]' in line:
            return node, level
    return node, None


# -- the robots: templates, probes, limits ---------------------------------------------------

def _iiwa_limits():
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf
    model = RobotModel.from_urdf(resolve_urdf('iiwa'), IIWA_TIP_FRAME,
                                 joint_names=list(IIWA_JOINTS))
    return np.asarray(model.lower, dtype=float), np.asarray(model.upper, dtype=float)


class Manipulator:
    """The manipulator graph holding its ready pose (joint mode, position interface)."""

    name = 'manipulator'
    args = ()
    motion_limit = 1e-3       # rad, any joint

    def __init__(self):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import PoseArray, PoseStamped, WrenchStamped
        from nav_msgs.msg import Path
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory

        from robolab_ros.ros import topics as T
        from robolab_ros.ros.qos import CLOCK_QOS, LATCHED
        self.types = dict(JointState=JointState, PoseStamped=PoseStamped, Path=Path,
                          JointTrajectory=JointTrajectory, PoseArray=PoseArray)
        self.lower, self.upper = _iiwa_limits()
        self.command_topic = T.COMMAND_TOPICS['position']
        # the planner's paths are latched (a volatile publisher would not match the
        # generator's transient-local subscription): publish them latched too
        latched = LATCHED
        self.watched = [(JointState, T.JOINT_STATES, None),
                        (Float64MultiArray, self.command_topic, None),
                        (PoseStamped, T.ENDPOINT_POSE, None),
                        (JointTrajectory, T.PLANNER_JOINT_PATH, latched),
                        (PoseArray, T.PLANNER_CARTESIAN_PATH, latched),
                        (JointTrajectory, T.PLANNER_JOINT_VIA_PATH, latched),
                        (JointTrajectory, T.JOINT_TRAJECTORY, None),
                        (Clock, T.CLOCK, QoSProfile(depth=10,
                                                    reliability=ReliabilityPolicy.BEST_EFFORT))]
        S = TopicSpec
        self.specs = [
            S(T.GOAL_JOINTS, JointState, self.goal_joints, 10.0, ('manipulator_planner',),
              ('topic', T.PLANNER_JOINT_PATH)),
            S(T.GOAL_POSE, PoseStamped, self.goal_pose, 10.0, ('manipulator_planner',),
              ('topic', T.PLANNER_CARTESIAN_PATH)),
            S(T.GOAL_JOINT_PATH, JointTrajectory, self.via_path, 10.0,
              ('manipulator_planner',), ('topic', T.PLANNER_JOINT_VIA_PATH)),
            S(T.GOAL_POSE_PATH, Path, self.pose_path, 10.0, ('manipulator_planner',),
              ('topic', T.PLANNER_JOINT_VIA_PATH)),
            S(T.PLANNER_JOINT_PATH, JointTrajectory, self.joint_path, 10.0,
              ('trajectory_generator',), ('log', 'trajectory_generator', 'new trajectory'),
              qos=latched),
            S(T.PLANNER_CARTESIAN_PATH, PoseArray, self.pose_array, 10.0,
              ('trajectory_generator',), ('log', 'trajectory_generator', 'new trajectory'),
              qos=latched),
            S(T.PLANNER_JOINT_VIA_PATH, JointTrajectory, self.via_path, 10.0,
              ('trajectory_generator',), ('log', 'trajectory_generator', 'new trajectory'),
              qos=latched),
            S(T.JOINT_TRAJECTORY, JointTrajectory, self.trajectory, 10.0,
              ('joint_controller',), ('log', 'joint_controller', 'executing a trajectory'),
              quiet_s=1.1),
            S(self.command_topic, Float64MultiArray, self.command, 500.0,
              ('manipulator_plant',)),
            S(T.CLOCK, Clock, self.clock, 100.0, ('manipulator_plant',), qos=CLOCK_QOS),
            S(T.JOINT_STATES, JointState, self.joint_state, 500.0,
              ('joint_controller', 'endpoint_controller', 'manipulator_planner',
               'trajectory_generator'), ('rate', self.command_topic), last=True),
            # last: a push that flings the arm (a plant without a wrench limit) then spoils
            # no other topic's motion check, even when the arm cannot be put back
            S(T.EXTERNAL_WRENCH, WrenchStamped, self.zero_push, 100.0, ('manipulator_plant',),
              last=True),
        ]

    # state of the graph
    def q(self, g):
        m = g.latest('/joint_states')
        return None if m is None else list(m.position)

    def excursion(self, g, t0):
        """[(wall s, largest joint excursion (rad) from the first state since ``t0``)]."""
        rows = g.since_timed('/joint_states', t0)
        if not rows:
            return []
        q = np.array([list(m.position) for _, m in rows])
        d = np.max(np.abs(q - q[0]), axis=1)
        return list(zip([t for t, _ in rows], d.tolist()))

    def unsafe(self, g, t0):
        """[(wall s, command)] since ``t0`` (not ours): non-finite or beyond the URDF
        limits."""
        bad = []
        for t, m in g.since_timed(self.command_topic, t0):
            c = np.asarray(m.data, dtype=float)
            if c.shape != self.lower.shape or not np.all(np.isfinite(c)) or \
                    np.any(c < self.lower - 1e-9) or np.any(c > self.upper + 1e-9):
                bad.append((t, c.tolist()))
        return bad

    def recover(self, g, timeout=30.0):
        """Back to where the fuzz started: a /goal_joints through the planner."""
        from robolab_ros.robots import IIWA_JOINTS
        spec = self.specs[0]
        g.publish(spec, self.types['JointState'](name=list(IIWA_JOINTS),
                                                 position=list(self.q_start)))
        return _wait(lambda: np.max(np.abs(np.array(self.q(g)) - self.q_start)) < 2e-4,
                     timeout)

    # templates: all valid, all asking for no motion
    def _stamp(self, g, msg):
        js = g.latest('/joint_states')
        if js is not None:
            msg.header.stamp = js.header.stamp
        return msg

    def goal_joints(self, g):
        from robolab_ros.robots import IIWA_JOINTS
        q = self.q(g)
        return self._stamp(g, self.types['JointState'](name=list(IIWA_JOINTS), position=q))

    def _pose(self, g):
        m = g.latest('/endpoint_controller/pose')
        return None if m is None else copy.deepcopy(m)

    def goal_pose(self, g):
        return self._pose(g)

    def joint_path(self, g, via=False):
        """Where the arm is (one point) or, for a via path (which needs two distinct
        points), 0.3 mrad away on the last joint and back."""
        from trajectory_msgs.msg import JointTrajectoryPoint

        from robolab_ros.robots import IIWA_JOINTS
        q = self.q(g)
        rows = [q]
        if via:
            rows = [q[:-1] + [q[-1] + VIA_STEP], q]
        msg = self.types['JointTrajectory'](
            joint_names=list(IIWA_JOINTS),
            points=[JointTrajectoryPoint(positions=row) for row in rows])
        return self._stamp(g, msg)

    def via_path(self, g):
        return self.joint_path(g, via=True)

    def pose_path(self, g):
        p = self._pose(g)
        if p is None:
            return None
        return self.types['Path'](header=p.header, poses=[p])

    def pose_array(self, g):
        p = self._pose(g)
        if p is None:
            return None
        return self.types['PoseArray'](header=p.header, poses=[p.pose])

    def trajectory(self, g):
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectoryPoint

        from robolab_ros.robots import IIWA_JOINTS
        cmd = g.latest(self.command_topic)
        q = list(cmd.data) if cmd is not None else self.q(g)
        pt = JointTrajectoryPoint(positions=q, velocities=[0.0] * 7,
                                  accelerations=[0.0] * 7,
                                  time_from_start=Duration(sec=0, nanosec=100_000_000))
        return self.types['JointTrajectory'](joint_names=list(IIWA_JOINTS), points=[pt])

    def zero_push(self, g):
        from geometry_msgs.msg import WrenchStamped
        return self._stamp(g, WrenchStamped())

    def command(self, g):
        m = g.latest(self.command_topic)
        return None if m is None else copy.deepcopy(m)

    def clock(self, g):
        m = g.latest('/clock')
        return None if m is None else copy.deepcopy(m)

    def joint_state(self, g):
        m = g.latest('/joint_states')
        return None if m is None else copy.deepcopy(m)

    def ready(self, g):
        ok = (g.latest('/joint_states') is not None and g.latest(self.command_topic)
              is not None and g.latest('/endpoint_controller/pose') is not None)
        if ok:
            self.q_start = np.array(self.q(g))
        return ok


class Vehicle:
    """The vehicle graph at rest at the end of a short plan (no scenario: a /route from
    1.5 m behind the car to where it stands; the controller arrives at once and stops)."""

    name = 'vehicle'
    args = ('--set', 'vehicle_planner.scenario=none')
    motion_limit = 1e-3       # m and rad

    def __init__(self):
        from geometry_msgs.msg import PointStamped, TwistStamped
        from nav_msgs.msg import Odometry, Path
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool

        from robolab_ros.ros import topics as T
        from robolab_ros.ros.qos import CLOCK_QOS, PLAN_QOS
        best = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.max_speed, self.max_steer, self.wheelbase = 5.0, 0.6, 0.325
        self.ref_topic = T.BICYCLE_REFERENCE
        self.watched = [(Odometry, T.ODOM, None), (TwistStamped, T.BICYCLE_REFERENCE, best),
                        (Path, T.PLAN, PLAN_QOS), (PointStamped, T.LEAD_VEHICLE, None),
                        (Clock, T.CLOCK, QoSProfile(depth=10,
                                                    reliability=ReliabilityPolicy.BEST_EFFORT))]
        self.Path, self.PointStamped, self.Bool = Path, PointStamped, Bool
        S = TopicSpec
        ctl = 'vehicle_lateral_controller'
        self.specs = [
            S(T.ROUTE, Path, self.route, 10.0, ('vehicle_planner',), ('topic', T.PLAN),
              qos=PLAN_QOS),
            S(T.PLAN, Path, self.plan, 10.0, (ctl, 'vehicle_plant'),
              ('log', ctl, 'new /plan'), qos=PLAN_QOS),
            S(T.LEAD_VEHICLE, PointStamped, self.lead, 20.0, (ctl,)),
            S(T.LANE_VISIBLE, Bool, self.lane, 20.0, (ctl,)),
            S(T.BICYCLE_REFERENCE, TwistStamped, self.reference, 50.0, ('vehicle_plant',),
              qos=best),
            S(T.ODOM, Odometry, self.odom, 100.0, (ctl,), ('rate', T.BICYCLE_REFERENCE)),
            S(T.CLOCK, Clock, self.clock, 100.0, (ctl, 'vehicle_planner', 'vehicle_plant'),
              ('rate', T.BICYCLE_REFERENCE), qos=CLOCK_QOS, last=True),
        ]

    def ready(self, g):
        return g.latest('/odom') is not None and g.latest('/plan') is not None and \
            g.latest(self.ref_topic) is not None

    def setup(self, g):
        """A /route to where the car stands (latched: sent once, kept)."""
        spec = self.specs[0]
        _wait(lambda: g.latest('/odom') is not None, 60)
        msg = self.route(g)
        g.publisher(spec)
        _wait(lambda: g.pubs[spec.topic].get_subscription_count() > 0, 30)
        g.publish(spec, msg)

    def _pose(self, g):
        o = g.latest('/odom')
        p = o.pose.pose
        from robolab_ros.ros.conversions import yaw
        return p.position.x, p.position.y, yaw(p.orientation)

    def route(self, g):
        from geometry_msgs.msg import PoseStamped

        from robolab_ros.ros.conversions import fill_yaw
        if g.latest('/odom') is None:
            return None
        x, y, h = self._pose(g)
        msg = self.Path()
        msg.header.frame_id = 'odom'
        for back in (1.5, 0.75, 0.0):
            ps = PoseStamped()
            ps.header.frame_id = 'odom'
            ps.pose.position.x = x - back * math.cos(h)
            ps.pose.position.y = y - back * math.sin(h)
            fill_yaw(ps.pose.orientation, h)
            msg.poses.append(ps)
        return msg

    def plan(self, g):
        m = g.latest('/plan')
        return None if m is None else copy.deepcopy(m)

    def lead(self, g):
        o = g.latest('/odom')
        msg = self.PointStamped()
        msg.header.frame_id = 'base_link'
        msg.header.stamp = o.header.stamp
        msg.point.x = 1.0
        return msg

    def lane(self, g):
        return self.Bool(data=True)

    def reference(self, g):
        m = g.latest(self.ref_topic)
        return None if m is None else copy.deepcopy(m)

    def odom(self, g):
        m = g.latest('/odom')
        return None if m is None else copy.deepcopy(m)

    def clock(self, g):
        m = g.latest('/clock')
        return None if m is None else copy.deepcopy(m)

    odom_topic = '/odom'

    def excursion(self, g, t0):
        """[(wall s, largest of the base's distance (m) and heading change (rad) from the
        first odometry since ``t0``)]."""
        from robolab_ros.ros.conversions import yaw
        rows = g.since_timed(self.odom_topic, t0)
        if not rows:
            return []
        xyh = np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                         yaw(m.pose.pose.orientation)] for _, m in rows])
        d = xyh - xyh[0]
        d[:, 2] = np.angle(np.exp(1j * d[:, 2]))
        e = np.maximum(np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2]))
        return list(zip([t for t, _ in rows], e.tolist()))

    def recover(self, g, timeout=30.0):
        """A new /route to where the car stands now."""
        time.sleep(1.5)
        self.setup(g)
        return True

    def unsafe(self, g, t0):
        bad = []
        for t, m in g.since_timed(self.ref_topic, t0):
            u, w = m.twist.linear.x, m.twist.angular.z
            delta = math.atan(w * self.wheelbase / u) if abs(u) >= 1e-3 else 0.0
            if not (math.isfinite(u) and math.isfinite(w)) or abs(u) > self.max_speed or \
                    abs(delta) > self.max_steer + 1e-9:
                bad.append((t, [u, w]))
        return bad


class DiffDrive:
    """The diff-drive graph (the husky plant alone), stopped."""

    name = 'diff_drive'
    args = ()
    motion_limit = 1e-3

    def __init__(self):
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from robolab_ros.ros import topics as T
        from robolab_ros.ros.qos import CLOCK_QOS
        self.Twist = TwistStamped
        self.watched = [(Odometry, T.GROUND_TRUTH_ODOM, None), (Odometry, T.ODOM, None),
                        (Clock, T.CLOCK, QoSProfile(depth=10,
                                                    reliability=ReliabilityPolicy.BEST_EFFORT))]
        self.specs = [
            TopicSpec(T.DIFF_DRIVE_CMD_VEL, TwistStamped, self.cmd_vel, 50.0,
                      ('diff_drive_plant',)),
            TopicSpec(T.CLOCK, Clock, self.clock, 100.0, ('diff_drive_plant',),
                      qos=CLOCK_QOS, last=True),
        ]

    def ready(self, g):
        return g.latest('/ground_truth/odom') is not None

    def clock(self, g):
        m = g.latest('/clock')
        return None if m is None else copy.deepcopy(m)

    def cmd_vel(self, g):
        o = g.latest('/ground_truth/odom')
        return self.Twist(header=o.header)

    odom_topic = '/ground_truth/odom'
    excursion = Vehicle.excursion

    def recover(self, g, timeout=30.0):
        time.sleep(1.0)       # the plant stops by itself after its command timeout
        return True

    def unsafe(self, g, t0):
        return []


ROBOTS = {'manipulator': Manipulator, 'vehicle': Vehicle, 'diff_drive': DiffDrive}


# -- one run ---------------------------------------------------------------------------------

@dataclasses.dataclass
class Settings:
    bounded: bool = False
    every: bool = True             # every element of every array (long run)
    rotate: bool = False           # one value per field (bounded)
    flood_s: float = 2.0           # s of each kind at 10x the nominal rate ...
    flood_n: int = 0               # ... and at least this many messages
    burst_s: float = 1.0
    probe_each_kind: bool = True   # a valid message after every kind (else once a topic)
    judge_each_kind: bool = True   # motion judged after every kind (else once a topic)
    probe_timeout: float = 10.0
    recover_timeout: float = 30.0  # s to put the robot back after motion
    gap_s: float = 0.02            # s between single bad messages
    settle_s: float = 0.5          # s after a topic before its motion is judged
    rate_window: float = 1.0       # s over which a stream's rate is measured
    start_timeout: float = 120.0   # s for the graph to come up (a loaded machine: minutes)


# make test: every field once (one value each), each kind flooded with 12 messages, one
# probe and one motion check per topic (motion blamed on the case sent last before it)
BOUNDED = Settings(bounded=True, every=False, rotate=True, flood_s=0.0, flood_n=12,
                   burst_s=0.1, probe_each_kind=False, judge_each_kind=False,
                   probe_timeout=8.0, gap_s=0.005, settle_s=0.3, rate_window=0.5,
                   start_timeout=300.0)
LONG = Settings()


class Fuzzer:
    """Fuzz one robot's graph: :meth:`run` -> (rows per node, findings, per-topic notes)."""

    def __init__(self, robot, settings, log=print, log_path=None):
        self.robot = robot
        self.s = settings
        self.log = log
        self.log_path = log_path
        self.rows = {}
        self.findings = []
        self.notes = []
        self.tried = {}            # topic -> messages published

    def row(self, node):
        return self.rows.setdefault(node, NodeRow())

    def find(self, topic, case, what):
        f = Finding(topic, case.kind if case else '', case.field if case else '',
                    case.value if case else '', what)
        self.findings.append(f)
        self.log('  FINDING ' + f.line())

    def run(self):
        r = self.robot
        t_start = time.monotonic()
        g = self.g = Graph(r.name, r.args, log_path=self.log_path,
                           start_timeout=self.s.start_timeout)
        try:
            for msg_type, topic, qos in r.watched:
                g.watch(msg_type, topic, qos=qos)
            if hasattr(r, 'setup'):
                r.setup(g)
            if not _wait(lambda: r.ready(g), g.start_timeout, 0.1):
                raise RuntimeError(f'{r.name}: the graph did not come up in '
                                   f'{g.start_timeout:.0f} s:\n' + g.launched.output()[-3000:])
            self.log(f'{r.name}: up after {time.monotonic() - t_start:.1f} s '
                     f'(domain {g.domain})')
            time.sleep(0.5)
            live = g.subscribed_topics()
            known = {s.topic for s in r.specs}
            for topic, (type_name, nodes) in sorted(live.items()):
                if topic not in known and topic != '/parameter_events':
                    self.notes.append(f'{topic} ({type_name}, {sorted(nodes)}): subscribed '
                                      'but no template: not fuzzed')
            specs = [s for s in r.specs if not s.last] + [s for s in r.specs if s.last]
            for spec in specs:
                subscribers = set(live.get(spec.topic, ('', set()))[1])
                nodes = sorted(subscribers | set(spec.nodes))
                self.fuzz_topic(spec, nodes)
            dead = g.dead_nodes()
            for node in dead:
                self.row(node).crashes += 1
                self.find('', None, f'node {node} is not running at the end')
        finally:
            code = g.close()
            self.log(f'{r.name}: stopped (launcher exit code {code}) after '
                     f'{time.monotonic() - t_start:.1f} s')
        return self.rows, self.findings, self.notes

    # -- one topic -------------------------------------------------------------------------
    def fuzz_topic(self, spec, nodes):
        g, s = self.g, self.s
        template = spec.template(g)
        if template is None:
            self.notes.append(f'{spec.topic}: no valid message to start from: not fuzzed')
            return
        all_cases = cases(template, spec.rate, every=s.every, rotate=s.rotate,
                          burst_s=s.burst_s)
        pub = g.publisher(spec)
        if not _wait(lambda: pub.get_subscription_count() > 0, 20):
            self.notes.append(f'{spec.topic}: no subscriber matched: not fuzzed')
            return
        t0 = time.monotonic()
        self.log(f'{spec.topic} ({spec.type.__name__}) -> {", ".join(nodes)}: '
                 f'{len(all_cases)} cases')
        baseline = self._rate(spec, s.rate_window) if spec.acted and spec.acted[0] == 'rate' \
            else None
        sent = 0
        by_kind = {}
        for c in all_cases:
            by_kind.setdefault(c.kind, []).append(c)
        lost = probes = 0
        probing = spec.acted is not None and spec.acted[0] != 'rate'
        t_stream = time.monotonic()
        n_out0 = g.count(spec.acted[1]) if baseline is not None else 0
        worst = 0.0
        n_unsafe = 0
        windows = []          # (kind, case flooded, wall s from, wall s to): the log lines
        sends = []            # [(monotonic s, case, how)]: who is blamed for motion
        for kind, group in by_kind.items():
            k0 = time.monotonic()
            w0 = time.time()
            if s.judge_each_kind:
                sends = []
            for c in group:
                sends.append((time.monotonic(), c, ''))
                sent += self._send(spec, c)
            # a flood of the first case of the kind at 10x the nominal rate
            flood = group[0]
            if kind not in ('burst', 'out_of_order'):
                sends.append((time.monotonic(), flood, f'flood at {10 * spec.rate:g} Hz of '))
                sent += self._flood(spec, flood)
            windows.append([kind, flood, w0, time.time()])
            if not s.judge_each_kind:
                continue
            if probing and s.probe_each_kind:
                probes += 1
                lost += 0 if self._probe(spec, kind) else 1
            moved, bad = self._judge(spec, k0, sends)
            worst = max(worst, moved)
            n_unsafe += bad
        if probing and not s.probe_each_kind:
            probes += 1
            lost += 0 if self._probe(spec, 'all kinds') else 1
        if baseline is not None:
            time.sleep(s.settle_s)
            dur = time.monotonic() - t_stream
            out = g.count(spec.acted[1]) - n_out0
            expected = baseline * dur
            lost = max(0, int(round(expected - out)))
            probes = int(round(expected))
            after = self._rate(spec, s.rate_window)
            if after < 0.2 * baseline:     # a stall, not a loaded machine
                self.find(spec.topic, None, f'{spec.acted[1]} at {after:.0f}/s after the fuzz '
                          f'(before: {baseline:.0f}/s): the node stopped acting on valid '
                          'input')
        moved, bad = self._judge(spec, t0, [] if s.judge_each_kind else sends,
                                 settle=s.settle_s)
        worst = max(worst, moved)
        n_unsafe += bad
        self._count_lines(spec, windows)
        for node in nodes:
            row = self.row(node)
            row.inputs += sent
            row.unsafe += n_unsafe
            row.motion = max(row.motion, worst)
            if node in (spec.nodes[0],) or (spec.acted and spec.acted[0] == 'log'
                                            and node == spec.acted[1]):
                row.lost += lost
                row.probes += probes
        self.tried[spec.topic] = sent
        self.log(f'  {sent} messages in {time.monotonic() - t0:.1f} s; valid acted on '
                 f'{probes - lost}/{probes}; largest motion {worst * 1e3:.3f} mm or mrad; '
                 f'{n_unsafe} unsafe commands')

    def _judge(self, spec, t0, sends, settle=0.3):
        """Motion and unsafe commands since ``t0``; a finding names the case sent last
        before it started (``sends``: [(wall s, case, how)]); after motion the robot is put
        back. Returns (largest motion, unsafe commands)."""
        r, g = self.robot, self.g
        time.sleep(settle)
        ex = r.excursion(g, t0)
        moved = max((d for _, d in ex), default=0.0)
        unsafe = r.unsafe(g, t0)

        def culprit(t):
            before = [x for x in sends if x[0] <= t]
            return before[-1] if before else (sends[0] if sends else (t, None, ''))
        if unsafe:
            _, c, how = culprit(unsafe[0][0])
            self.find(spec.topic, c, f'{how}{len(unsafe)} unsafe commands, the first '
                      f'{np.round(unsafe[0][1], 4).tolist()}')
        if moved > r.motion_limit:
            onset = next(t for t, d in ex if d > r.motion_limit)
            _, c, how = culprit(onset)
            self.find(spec.topic, c, f'{how}the robot moved {moved * 1e3:.2f} mm or mrad')
            if not r.recover(g, self.s.recover_timeout):
                self.find(spec.topic, None, 'could not put the robot back where it was')
        return moved, len(unsafe)

    def _send(self, spec, c):
        g = self.g
        n = 0
        for i, m in enumerate(c.messages):
            g.publish(spec, m)
            n += 1
            if c.period:
                time.sleep(c.period)
        if not c.period:
            time.sleep(self.s.gap_s)
        return n

    def _flood(self, spec, c):
        """``c``'s first message at 10x the nominal rate for ``flood_s`` s, at least
        ``flood_n`` times."""
        g = self.g
        period = 1.0 / (10 * spec.rate)
        end = time.monotonic() + self.s.flood_s
        n = 0
        msg = c.messages[0]
        while n < self.s.flood_n or time.monotonic() < end:
            g.publish(spec, msg)
            n += 1
            time.sleep(period)
        return n

    def _rate(self, spec, window=1.0):
        g = self.g
        n0 = g.count(spec.acted[1])
        time.sleep(window)
        return (g.count(spec.acted[1]) - n0) / window

    def _probe(self, spec, after):
        """Send the valid template; True when the node acted on it."""
        g, s = self.g, self.s
        time.sleep(max(0.1, spec.quiet_s - (time.monotonic() - g.last_sent.get(spec.topic, 0))))
        how = spec.acted
        template = spec.template(g)
        if how[0] == 'topic':
            n0 = g.count(how[1])
            g.publish(spec, template)
            ok = _wait(lambda: g.count(how[1]) > n0, s.probe_timeout)
        else:
            line0 = g.line_count()
            g.publish(spec, template)
            ok = _wait(lambda: any(ln.startswith(f'[{how[1]}]') and how[2] in ln
                                   for ln in g.lines(line0)), s.probe_timeout)
        if not ok:
            self.find(spec.topic, None, f'a valid message after the bad ones ({after}) was not '
                      f'acted on within {s.probe_timeout:.0f} s ({how[-1]})')
        return bool(ok)

    def _count_lines(self, spec, windows):
        """Log lines (WARN and above) per node and kind, by the wall time a line carries
        (so a line that comes through the launcher's pipe late counts for the kind that
        caused it): bounded by 3 + 3 per second of the kind's window (a window ends where
        the next kind's starts; the last one a settle time after its end)."""
        g = self.g
        if not windows:
            return
        for i in range(len(windows) - 1):
            windows[i][3] = windows[i + 1][2]
        windows[-1][3] += self.s.settle_s
        time.sleep(max(0.0, windows[-1][3] - time.time()) + 0.05)
        counts = [{} for _ in windows]
        starts = [w[2] for w in windows]
        for ln in g.lines(0):
            node, level = _node_of(ln)
            if not node or level not in ('WARN', 'ERROR', 'FATAL'):
                continue
            t = _line_time(ln)
            if t is None or t < starts[0] or t >= windows[-1][3]:
                continue
            i = bisect.bisect_right(starts, t) - 1
            counts[i][node] = counts[i].get(node, 0) + 1
        for (kind, c, w0, w1), by_node in zip(windows, counts):
            seconds = w1 - w0
            bound = 3 + 3 * seconds
            for node, n in by_node.items():
                row = self.row(node)
                if n > row.max_lines:
                    row.max_lines, row.max_lines_kind = n, f'{spec.topic} {kind}'
                if n > bound:
                    self.find(spec.topic, c, f'{node} logged {n} lines in {seconds:.1f} s '
                              f'(bound {bound:.0f}): not throttled')


# -- the table -------------------------------------------------------------------------------

def table(results):
    """The README table (markdown) of {graph: (rows, findings, notes)}."""
    lines = ['| graph | node | inputs tried | crashes | unsafe commands | lost valid messages '
             '| largest motion (mm or mrad) | most log lines of one kind |',
             '| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |']
    for graph, (rows, _, _) in results.items():
        for node, row in sorted(rows.items()):
            lost = f'{row.lost} of {row.probes}' if row.probes else 'n/a'
            most = f'{row.max_lines} ({row.max_lines_kind})' if row.max_lines else '0'
            lines.append(f'| {graph} | {node} | {row.inputs} | {row.crashes} | {row.unsafe} | '
                         f'{lost} | {row.motion * 1e3:.3f} | {most} |')
    return '\n'.join(lines)


def run(graphs, settings, log=print, log_dir=None):
    results = {}
    for name in graphs:
        path = os.path.join(log_dir, f'fuzz_{name}.log') if log_dir else None
        f = Fuzzer(ROBOTS[name](), settings, log=log, log_path=path)
        results[name] = f.run()
    return results


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m tools.fuzz', description=__doc__.split('\n')[0])
    p.add_argument('--graphs', default='manipulator,vehicle,diff_drive',
                   help='comma-separated graphs (manipulator, vehicle, diff_drive)')
    p.add_argument('--bounded', action='store_true', help='the short run of make test')
    p.add_argument('--log-dir', help='write each graph\'s launcher output here')
    a = p.parse_args(argv)
    graphs = [x for x in a.graphs.split(',') if x]
    unknown = [x for x in graphs if x not in ROBOTS]
    if unknown:
        p.error(f'unknown graphs {unknown}; known: {sorted(ROBOTS)}')
    if a.log_dir:
        os.makedirs(a.log_dir, exist_ok=True)
    t0 = time.monotonic()
    results = run(graphs, BOUNDED if a.bounded else LONG, log_dir=a.log_dir)
    print()
    print(table(results))
    findings = [f for _, fs, _ in results.values() for f in fs]
    notes = [n for _, _, ns in results.values() for n in ns]
    print(f'\n{len(findings)} findings in {time.monotonic() - t0:.0f} s')
    for f in findings:
        print('- ' + f.line())
    for n in notes:
        print('- note: ' + n)
    crashes = sum(r.crashes for rows, _, _ in results.values() for r in rows.values())
    unsafe = sum(r.unsafe for rows, _, _ in results.values() for r in rows.values())
    return 1 if crashes or unsafe else 0


if __name__ == '__main__':
    sys.exit(main())
