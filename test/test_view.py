"""``robolab view`` over real DDS and a real WebSocket, read by a plain client.

The graph: ``robolab run manipulator_plant`` (PyBullet iiwa, /joint_states at 500 Hz, /clock,
/diagnostics) and this test's own participant (the harness's Monitor), which moves the arm
with position commands, publishes a known ``/odom`` sequence and a latched ``/route``, and
subscribes to ``/joint_states`` as a plain rclpy subscriber. ``robolab view --port 0`` runs as
its own process on the same isolated domain (LOCALHOST discovery) and prints the port it got.

The client is the ``websockets`` package speaking Foxglove's WebSocket protocol (subprotocol
``foxglove.sdk.v1``): it checks the advertisements (encoding ``cdr``, ``ros2msg`` schemas
holding the installed ``.msg`` fields), decodes the CDR payloads with rclpy against what the
rclpy subscriber received (and their count over the same stamps), decodes ``/tf``
(foxglove.FrameTransforms, protobuf, with the descriptor set the server advertises) and
compares the arm's link transforms with pinocchio's forward kinematics of the same
JointState, computed here from the URDF directly, and fetches the meshes the served robot
description names.
"""

import base64
import contextlib
import json
import math
import os
import struct
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

from robolab_ros.launch.harness import Monitor, graph_env
from robolab_ros.robots import IIWA_READY, iiwa_urdf_path
from support import reserve_domain_id, start, stop, wait_for

pytestmark = pytest.mark.graph

SUBPROTOCOL = 'foxglove.sdk.v1'
ODOM_PERIOD_S = 0.02
# within the plant's max_position_step (0.5 rad) of the ready pose: a farther jump is refused
TARGET = [q + d for q, d in zip(IIWA_READY, (0.4, -0.2, 0.3, 0.4, -0.3, 0.2, 0.45))]


class Client:
    """A Foxglove WebSocket client: advertisements, subscriptions and every binary frame,
    collected by a reader thread."""

    def __init__(self, port):
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(
            connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], max_size=None))
        self.lock = threading.Lock()
        self.channels = {}        # id -> advertised channel (dict)
        self.removed = set()
        self.server_info = None
        self.data = {}            # subscription id -> [(log time ns, payload bytes)]
        self.assets = {}          # request id -> (status, error, data)
        self._next = 0
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        try:
            for m in self.ws:
                with self.lock:
                    if isinstance(m, str):
                        op = json.loads(m)
                        if op['op'] == 'serverInfo':
                            self.server_info = op
                        elif op['op'] == 'advertise':
                            self.channels.update({c['id']: c for c in op['channels']})
                        elif op['op'] == 'unadvertise':
                            self.removed.update(op['channelIds'])
                    elif m[0] == 1:
                        sub, log_time = struct.unpack_from('<IQ', m, 1)
                        self.data.setdefault(sub, []).append((log_time, bytes(m[13:])))
                    elif m[0] == 4:
                        rid, status, n = struct.unpack_from('<IBI', m, 1)
                        self.assets[rid] = (status, m[10:10 + n].decode(), bytes(m[10 + n:]))
        except Exception:  # noqa: BLE001 - the connection closed
            pass

    def channel(self, topic):
        with self.lock:
            found = [c for i, c in self.channels.items()
                     if c['topic'] == topic and i not in self.removed]
        return found[0] if found else None

    def wait_channel(self, topic, timeout=60.0):
        c = wait_for(lambda: self.channel(topic), timeout)
        assert c is not None, f'{topic} not advertised; advertised: {self.topics()}'
        return c

    def topics(self):
        with self.lock:
            return sorted(c['topic'] for i, c in self.channels.items() if i not in self.removed)

    def subscribe(self, topic):
        """Subscribe to ``topic``'s channel; returns the subscription id."""
        c = self.wait_channel(topic)
        with self.lock:
            self._next += 1
            sid = self._next
            self.data[sid] = []
        self.ws.send(json.dumps({'op': 'subscribe',
                                 'subscriptions': [{'id': sid, 'channelId': c['id']}]}))
        return sid

    def received(self, sid):
        with self.lock:
            return list(self.data[sid])

    def wait_count(self, sid, n, timeout):
        got = wait_for(lambda: len(self.received(sid)) >= n, timeout, interval=0.2)
        assert got, f'only {len(self.received(sid))} of {n} messages in {timeout} s'
        return self.received(sid)

    def fetch(self, uri, timeout=30.0):
        with self.lock:
            self._next += 1
            rid = self._next
        self.ws.send(json.dumps({'op': 'fetchAsset', 'uri': uri, 'requestId': rid}))
        assert wait_for(lambda: rid in self.assets, timeout), f'no answer for {uri}'
        return self.assets[rid]

    def close(self):
        self._stack.close()
        self.thread.join(5.0)


def _expected_odom(k):
    """The k-th /odom this test publishes: (stamp (sec, nanosec), position, yaw)."""
    t_ns = 1_000_000_000 + k * 20_000_000
    return divmod(t_ns, 1_000_000_000), (0.01 * k, -0.005 * k, 0.0), 0.02 * k


@pytest.fixture(scope='module')
def graph():
    from nav_msgs.msg import Odometry, Path
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from robolab_ros.ros.qos import PLAN_QOS

    domain = reserve_domain_id()
    env = graph_env(domain)
    monitor = Monitor(domain, name='view_test_monitor')
    monitor.record(JointState, '/joint_states')
    procs = []
    try:
        route = Path()
        route.header.frame_id = 'odom'
        for i in range(5):
            p = PoseStamped()
            p.pose.position.x, p.pose.position.y = float(i), 0.5 * i
            p.pose.orientation.w = 1.0
            route.poses.append(p)
        route_pub = monitor.publisher(Path, '/route', qos=PLAN_QOS)
        route_pub.publish(route)
        odom_pub = monitor.publisher(Odometry, '/odom')
        cmd_pub = monitor.publisher(Float64MultiArray, '/forward_position_controller/commands')
        counter = [0]
        target = [list(IIWA_READY)]        # the arm's position command; tests change it

        def tick():
            k = counter[0]
            counter[0] += 1
            (sec, nsec), (x, y, z), yaw = _expected_odom(k)
            msg = Odometry()
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
            msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
            msg.pose.pose.orientation.z = math.sin(yaw / 2)
            msg.pose.pose.orientation.w = math.cos(yaw / 2)
            odom_pub.publish(msg)
            cmd_pub.publish(Float64MultiArray(data=list(target[0])))
        monitor.node.create_timer(ODOM_PERIOD_S, tick)

        procs.append(start(['python', '-m', 'robolab_ros.cli', 'run', 'manipulator_plant'],
                           env))
        view = start(['python', '-m', 'robolab_ros.cli', 'view', '--port', '0',
                      '--discovery-period', '0.5'], env)
        procs.append(view)
        lines = []

        def read():
            for line in view.stdout:
                lines.append(line)
        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        port = wait_for(lambda: next((int(x.rsplit(':', 1)[1].split()[0]) for x in lines
                                      if 'ws://127.0.0.1:' in x), None), 60)
        assert port, ''.join(lines)
        yield {'port': port, 'monitor': monitor, 'route': route, 'lines': lines,
               'target': target}
    finally:
        codes = []
        for proc in reversed(procs):
            code, _ = stop(proc)
            codes.append(code)
        monitor.close()
    assert codes == [0, 0], codes          # view, plant: both stop cleanly on SIGINT


@pytest.fixture
def client(graph):
    c = Client(graph['port'])
    yield c
    c.close()


def _graph_topics(monitor):
    """{topic: type} of the topics that have a publisher other than the view."""
    out = {}
    for name, types in monitor.node.get_topic_names_and_types():
        pubs = [e for e in monitor.node.get_publishers_info_by_topic(name)
                if not e.node_name.startswith('robolab_view')]
        if pubs and '/_' not in name:
            out[name] = types[0]
    return out


PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def _msg_fields(msgtype):
    """The field lines of the installed ``.msg`` file of ``pkg/msg/Name``, a type of the same
    package written ``pkg/Type`` (as rosbags, and the MCAP schema, qualify it)."""
    pkg, _, name = msgtype.split('/')
    path = os.path.join(sys.prefix, 'share', pkg, 'msg', f'{name}.msg')
    lines = []
    with open(path) as f:
        for raw in f:
            words = raw.split('#', 1)[0].split()
            if not words:
                continue
            base = words[0].split('[')[0].split('<=')[0]
            if '/' not in base and base not in PRIMITIVES:
                words[0] = f'{pkg}/{words[0]}'
            lines.append(' '.join(words))
    return lines


def test_every_graph_topic_is_advertised_with_its_ros2msg_schema(graph, client):
    info = wait_for(lambda: client.server_info, 10)
    assert info and 'assets' in info['capabilities'], info
    wanted = ('/joint_states', '/clock', '/diagnostics', '/odom', '/route',
              '/forward_position_controller/commands')
    assert wait_for(lambda: set(wanted) <= set(_graph_topics(graph['monitor'])), 60)
    topics = _graph_topics(graph['monitor'])
    assert wait_for(lambda: set(topics) <= set(client.topics()), 60), \
        (sorted(topics), client.topics())
    for name, msgtype in topics.items():
        c = client.channel(name)
        assert (c['encoding'], c['schemaEncoding'], c['schemaName']) == \
            ('cdr', 'ros2msg', msgtype), c
        schema = [' '.join(line.split()) for line in c['schema'].splitlines()]
        for field in _msg_fields(msgtype):
            assert field in schema, (name, field)
    # nested definitions follow, as rosbag2 writes them
    assert 'MSG: std_msgs/Header' in client.channel('/joint_states')['schema']
    odom = client.channel('/odom')['schema']
    for nested in ('std_msgs/Header', 'geometry_msgs/PoseWithCovariance',
                   'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Quaternion'):
        assert f'MSG: {nested}' in odom
    tf = client.channel('/tf')
    assert (tf['encoding'], tf['schemaEncoding'], tf['schemaName']) == \
        ('protobuf', 'protobuf', 'foxglove.FrameTransforms')
    desc = client.channel('/robot_description')
    assert (desc['encoding'], desc['schemaName']) == ('cdr', 'std_msgs/msg/String')


def test_payloads_are_what_rclpy_receives_at_the_full_rate(graph, client):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    monitor = graph['monitor']
    sid = client.subscribe('/joint_states')
    client.wait_count(sid, 1, 60)
    start_wall = time.time_ns()
    got = client.wait_count(sid, 2500, 120)        # ~5 s at 500 Hz
    time.sleep(0.5)                                 # let the rclpy side catch up too
    ws = {}
    for log_time, payload in got:
        msg = deserialize_message(payload, JointState)
        ws[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = (log_time, msg)
    rc = {(m.header.stamp.sec, m.header.stamp.nanosec): m
          for m in monitor.messages('/joint_states')}
    lo = max(min(ws), min(rc))
    hi = min(max(ws), max(rc))
    ws_in = [k for k in ws if lo <= k <= hi]
    rc_in = [k for k in rc if lo <= k <= hi]
    assert len(rc_in) >= 2000, len(rc_in)
    assert len(ws_in) >= 0.99 * len(rc_in), (len(ws_in), len(rc_in))
    common = set(ws_in) & set(rc_in)
    assert len(common) >= 0.99 * len(rc_in)
    for k in common:
        assert ws[k][1] == rc[k], k
    # log time: the view's receive time, wall clock in ns, in arrival order
    log_times = [t for t, _ in got]
    assert log_times == sorted(log_times)
    assert start_wall - 120e9 < log_times[-1] < time.time_ns() + 1e9


def test_odom_payloads_are_the_published_messages(graph, client):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    sid = client.subscribe('/odom')
    got = client.wait_count(sid, 50, 60)
    for _, payload in got:
        msg = deserialize_message(payload, Odometry)
        sec, nsec = msg.header.stamp.sec, msg.header.stamp.nanosec
        k = round(((sec - 1) * 1e9 + nsec) / 20e6)
        (esec, ensec), (x, y, _), yaw = _expected_odom(k)
        assert (sec, nsec) == (esec, ensec)
        assert (msg.pose.pose.position.x, msg.pose.pose.position.y) == (x, y)
        assert msg.pose.pose.orientation.z == math.sin(yaw / 2)
        assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')


def _protobuf_class(channel):
    """The message class of a protobuf channel, from the descriptor set it advertises."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel['schema']))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel['schemaName']))


def _urdf_joints(path):
    """{child link: parent link} of the URDF's joints, read from the XML."""
    root = ET.parse(path).getroot()
    return {j.find('child').get('link'): j.find('parent').get('link')
            for j in root.iter('joint')}


def _matrix(tf):
    T = np.eye(4)
    r = tf.rotation
    T[:3, :3] = pin.Quaternion(r.w, r.x, r.y, r.z).matrix()
    T[:3, 3] = tf.translation.x, tf.translation.y, tf.translation.z
    return T


def test_arm_link_transforms_are_pinocchio_forward_kinematics(graph, client):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    path = iiwa_urdf_path()
    parents = _urdf_joints(path)
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    FrameTransforms = _protobuf_class(client.wait_channel('/tf'))
    tf_sid = client.subscribe('/tf')
    js_sid = client.subscribe('/joint_states')
    client.wait_count(js_sid, 1, 60)
    graph['target'][0] = TARGET                   # move the arm while transforms arrive

    def arm_messages():
        out = []
        for _, payload in client.received(tf_sid):
            msg = FrameTransforms.FromString(payload)
            if msg.transforms and msg.transforms[0].parent_frame_id != 'odom':
                out.append(msg)
        return out

    def states():
        return {(m.header.stamp.sec, m.header.stamp.nanosec): m
                for m in (deserialize_message(p, JointState)
                          for _, p in client.received(js_sid))}
    # /tf at the default --tf-rate (60 Hz): ~6 s of the arm moving to TARGET
    moved = wait_for(lambda: len(arm_messages()) >= 300, 120, interval=0.5)
    assert moved, len(arm_messages())
    js = states()
    checked, qs = 0, []
    for msg in arm_messages():
        stamp = msg.transforms[0].timestamp
        state = js.get((stamp.seconds, stamp.nanos))
        if state is None:
            continue
        q = pin.neutral(model)
        for name, value in zip(state.name, state.position):
            q[model.joints[model.getJointId(name)].idx_q] = value
        qs.append(q.copy())
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pairs = {(t.parent_frame_id, t.child_frame_id) for t in msg.transforms}
        assert pairs == {(p, c) for c, p in parents.items()}, pairs
        for t in msg.transforms:
            assert (t.timestamp.seconds, t.timestamp.nanos) == (stamp.seconds, stamp.nanos)
            oMp = data.oMf[model.getFrameId(t.parent_frame_id)]
            oMc = data.oMf[model.getFrameId(t.child_frame_id)]
            expected = (oMp.inverse() * oMc).homogeneous
            np.testing.assert_allclose(_matrix(t), expected, atol=1e-9, rtol=0)
        checked += 1
    assert checked >= 100, checked
    spread = np.ptp(np.array(qs), axis=0)
    assert spread.max() > 0.1, spread          # transforms of a moving arm, not one pose


def test_odom_transform_is_the_published_pose(graph, client):
    FrameTransforms = _protobuf_class(client.wait_channel('/tf'))
    sid = client.subscribe('/tf')

    def odom():
        out = []
        for _, payload in client.received(sid):
            msg = FrameTransforms.FromString(payload)
            out += [t for t in msg.transforms if t.parent_frame_id == 'odom']
        return out
    assert wait_for(lambda: len(odom()) >= 50, 60, interval=0.2), len(odom())
    for t in odom():
        assert t.child_frame_id == 'base_link'
        k = round(((t.timestamp.seconds - 1) * 1e9 + t.timestamp.nanos) / 20e6)
        (sec, nsec), (x, y, z), yaw = _expected_odom(k)
        assert (t.timestamp.seconds, t.timestamp.nanos) == (sec, nsec)
        assert (t.translation.x, t.translation.y, t.translation.z) == pytest.approx((x, y, z),
                                                                                    abs=1e-12)
        assert (t.rotation.x, t.rotation.y) == (0.0, 0.0)
        assert (t.rotation.z, t.rotation.w) == pytest.approx(
            (math.sin(yaw / 2), math.cos(yaw / 2)), abs=1e-12)


def test_robot_description_and_its_meshes_are_served(graph, client):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    sid = client.subscribe('/robot_description')
    (_, payload), = client.wait_count(sid, 1, 30)[:1]
    urdf = ET.fromstring(deserialize_message(payload, String).data)
    here = os.path.dirname(iiwa_urdf_path())
    original = ET.parse(iiwa_urdf_path()).getroot()
    assert [link.get('name') for link in urdf.iter('link')] == \
        [link.get('name') for link in original.iter('link')]
    meshes = [m.get('filename') for m in urdf.iter('mesh')]
    assert meshes == [f'package://kuka_iiwa/{m.get("filename")}' for m in original.iter('mesh')]
    for uri in sorted(set(meshes)):
        status, error, body = client.fetch(uri)
        with open(os.path.join(here, uri.removeprefix('package://kuka_iiwa/')), 'rb') as f:
            assert (status, body) == (0, f.read()), (uri, error)
    status, error, _ = client.fetch('package://kuka_iiwa/../../../../etc/passwd')
    assert status == 1 and error, error


def test_a_latched_topic_reaches_every_client_that_subscribes(graph, client):
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message

    sid = client.subscribe('/route')
    (_, first), = client.wait_count(sid, 1, 30)[:1]
    assert deserialize_message(first, Path) == graph['route']
    later = Client(graph['port'])
    try:
        sid2 = later.subscribe('/route')
        (_, again), = later.wait_count(sid2, 1, 30)[:1]
        assert deserialize_message(again, Path) == graph['route']
    finally:
        later.close()


def test_a_topic_that_loses_its_publisher_is_unadvertised(graph, client):
    from std_msgs.msg import String

    monitor = graph['monitor']
    pub = monitor.publisher(String, '/view_test/short_lived')
    c = client.wait_channel('/view_test/short_lived')
    monitor.node.destroy_publisher(pub)
    assert wait_for(lambda: c['id'] in client.removed, 60), client.topics()
    assert any('unadvertised /view_test/short_lived' in line for line in graph['lines'])


def test_bad_command_lines_are_one_line_and_exit_2():
    for args, fragment in ((['nosuch'], "'nosuch' is neither a graph"),
                           (['--port', '70000'], '--port 70000'),
                           (['--robot-description', '/no/such.urdf'], 'no such URDF file')):
        r = subprocess.run([sys.executable, '-m', 'robolab_ros.cli', 'view', *args],
                           capture_output=True, text=True, timeout=60,
                           env=graph_env(reserve_domain_id()))
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and fragment in lines[0], (args, r.stderr)


# the message types of the topics the layouts plot (INTERFACES.md, README's topic tables)
LAYOUT_TYPES = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/endpoint_controller/pose': 'geometry_msgs/msg/PoseStamped',
    '/endpoint_controller/reference': 'geometry_msgs/msg/PoseStamped',
    '/force_torque_sensor_broadcaster/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/endpoint_controller/wrench_reference': 'geometry_msgs/msg/WrenchStamped',
    '/manipulator_planner/cartesian_path': 'geometry_msgs/msg/PoseArray',
    '/odom': 'nav_msgs/msg/Odometry',
    '/plan': 'nav_msgs/msg/Path',
    '/route': 'nav_msgs/msg/Path',
    '/vehicle_lateral_controller/diagnostics': 'std_msgs/msg/Float64MultiArray',
    '/vehicle_lateral_controller/mode': 'std_msgs/msg/String',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/rosout': 'rcl_interfaces/msg/Log',
    '/robot_description': 'std_msgs/msg/String',
}


def _field_exists(msgtype, fields):
    """True when the dotted ``fields`` (indices stripped) name a field chain of ``msgtype``."""
    from robolab_ros.bag.catalog import import_message_type

    cls = import_message_type(msgtype)
    for name in fields:
        types = cls.get_fields_and_field_types()
        if name not in types:
            return False
        t = types[name].split('<')[-1].rstrip('>') if types[name].startswith('sequence') \
            else types[name].split('[')[0]
        if '/' in t:
            pkg, nm = t.split('/')
            cls = import_message_type(f'{pkg}/msg/{nm}')
    return True


def _layout_refs(node, out):
    """(topic, [fields]) of every topic key and FoxQL path in a layout's JSON."""
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ('topics',) and isinstance(value, dict):
                out += [(t, []) for t in value]
            elif key in ('value', 'topic', 'topicToRender') and isinstance(value, str) \
                    and value.startswith('/'):
                topic, _, rest = value.partition('.')
                fields = [f.split('[')[0] for f in rest.split('.')] if rest else []
                out.append((topic, fields))
            else:
                _layout_refs(value, out)
    elif isinstance(node, list):
        for item in node:
            _layout_refs(item, out)
    return out


def test_shipped_layouts_are_current_and_name_real_fields():
    from robolab_ros.launch.graph import config_dir
    from robolab_ros.robots import IIWA_JOINTS
    from robolab_ros.vehicle.lateral_loop import DIAGNOSTICS_LAYOUT
    from robolab_ros.view.layouts import LAYOUTS, layout_json

    for graph in LAYOUTS:
        with open(os.path.join(config_dir(), f'foxglove_{graph}.json')) as f:
            text = f.read()
        assert text == layout_json(graph), f'config/foxglove_{graph}.json is stale: run ' \
                                           'python -m robolab_ros.view.layouts'
        refs = _layout_refs(json.loads(text), [])
        assert refs
        for topic, fields in refs:
            assert topic in LAYOUT_TYPES, (graph, topic)
            assert _field_exists(LAYOUT_TYPES[topic], fields), (graph, topic, fields)
    manip = json.dumps(json.loads(open(os.path.join(config_dir(),
                                                    'foxglove_manipulator.json')).read()))
    assert all(f'"/joint_states.position[{i}]"' in manip for i in range(len(IIWA_JOINTS)))
    vehicle = open(os.path.join(config_dir(), 'foxglove_vehicle.json')).read()
    for name in ('y_e', 'psi_e', 'delta', 'speed_cmd', 'u'):
        i = DIAGNOSTICS_LAYOUT.index(name)
        assert f'/vehicle_lateral_controller/diagnostics.data[{i}]' in vehicle, name
