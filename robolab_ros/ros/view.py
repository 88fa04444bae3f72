"""``robolab view [GRAPH] [TOPIC ...] [--port 8765]``: the running graph, live, in Foxglove.

A Foxglove WebSocket server (foxglove-sdk; clients connect with subprotocol
``foxglove.sdk.v1``) and one rclpy node that

- discovers the graph's topics (at start, then every ``--discovery-period`` s) and advertises
  each as a channel with encoding ``cdr`` and a ``ros2msg`` schema: the type's ``.msg``
  definition with its dependencies, as rosbag2 writes it to MCAP (the bag recorder's
  :class:`~robolab_ros.bag.catalog.MessageCatalog`); a channel whose topic has lost every
  publisher is unadvertised;
- subscribes to a topic (raw, with the QoS its publishers offer, rosbag2's rule) only while
  a client subscribes to its channel, and forwards every message's CDR bytes unchanged with
  its receive time (wall clock, ns) as log time;
- publishes ``/tf`` (foxglove.FrameTransforms): the arm's link transforms, from
  ``/joint_states`` and the URDF by pinocchio (:class:`robolab_ros.view.frames.LinkTransforms`),
  stamped with the JointState's header stamp, at most ``--tf-rate`` (60) per second; and
  ``odom -> base_link`` from ``/odom`` (the Odometry's ``header.frame_id`` ->
  ``child_frame_id``);
- serves ``/robot_description`` (std_msgs/String, the URDF with ``package://`` mesh URIs) and
  the meshes themselves (the asset handler), so the 3D panel draws the robot; a channel
  whose ROS topic is transient local (``/plan``, ``/route``) sends its last message to every
  client that subscribes later, as a latched topic would.

GRAPH (``manipulator``, ``vehicle``, ...) picks the URDF from ``config/GRAPH.yaml`` (the
nodes' ``robot_description``; ``--robot-description`` overrides it, default ``iiwa``) and
names the layout to load (``config/foxglove_GRAPH.json``). TOPICs restrict what is forwarded
(default: every topic); ``/tf`` still follows ``/joint_states`` and ``/odom``.

Network: the server listens on 127.0.0.1 (this host only) unless ``--host`` says otherwise
(then it prints a warning: there is no authentication). It is read-only: it advertises no
capability but ``assets`` (the meshes of the served URDF, files inside its directory only),
so a client can subscribe and fetch meshes, and the server refuses client publishing
(``clientPublish``), parameters, services and the connection graph. Its ROS node serves no
parameter services.

Errors: a bad command line, an unknown graph or an unusable URDF or port: one line, exit 2.
Ctrl-C or SIGTERM: the server stops, exit 0.
"""

import os
import sys
import threading
import time
from dataclasses import dataclass

import foxglove
from foxglove import Channel, Schema
from foxglove.channels import FrameTransformsChannel
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from robolab_ros.argparsing import OneLineParser, parse
from robolab_ros.bag import qos as bag_qos
from robolab_ros.bag.catalog import MessageCatalog, import_message_type
from robolab_ros.bag.errors import BagError
# the recorder's subscription profile and publisher type hash: the view subscribes as it does
from robolab_ros.bag.recorder_node import _qos_profile, _type_hash
from robolab_ros.errors import InputError
from robolab_ros.ros import topics

TF_TOPIC = '/tf'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'
STRING_TYPE = 'std_msgs/msg/String'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
DEFAULT_PORT = 8765
DEFAULT_HOST = '127.0.0.1'
# the only capability the server advertises (foxglove-sdk adds it for the asset handler):
# none of clientPublish, parameters, services, connectionGraph -- read-only
CAPABILITIES = []
# /tf from /joint_states at most this often (wall time): a 3D view draws at <= 60 frames/s,
# and one /tf per 500 Hz JointState measured 40 % of a core against 14 % at 60 Hz
DEFAULT_TF_RATE = 60.0
SUBSCRIPTION_CHECK_S = 0.1  # how often client subscriptions are turned into ROS ones
LOST_AFTER = 2  # discoveries without a publisher before a channel is unadvertised


@dataclass(frozen=True)
class ViewOptions:
    """What ``robolab view`` serves (see the module docstring)."""

    port: int = DEFAULT_PORT
    host: str = DEFAULT_HOST
    topics: tuple = ()            # forwarded ROS topics; () = all
    robot_description: str = 'iiwa'   # 'iiwa', 'planar_2dof', a URDF path, or '' for none
    tf_rate: float = DEFAULT_TF_RATE  # max /tf messages per second from /joint_states; 0 = all
    discovery_period: float = 1.0
    graph: str = ''


class _Topic:
    """One discovered ROS topic: its channel (None when not forwarded), subscription and
    the hooks that turn its messages into /tf."""

    def __init__(self, name, msgtype, cls, channel, latched):
        self.name = name
        self.msgtype = msgtype
        self.cls = cls
        self.channel = channel
        self.latched = latched
        self.last = None              # (raw, log time) of a transient-local topic
        self.subscription = None
        self.hooks = []               # (wanted() -> bool, callback(raw, log_time))
        self.missing = 0              # discoveries in a row without a publisher
        self.received = 0

    def wanted(self):
        return ((self.channel is not None and self.channel.has_sinks())
                or any(wanted() for wanted, _ in self.hooks))


class _Listener:
    """foxglove-sdk's server listener: remembers which channels got a new subscriber (called
    on the server's thread; the node reads the set on its own)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.subscribed = set()

    def on_subscribe(self, client, channel):
        with self.lock:
            self.subscribed.add(channel.id)

    def on_unsubscribe(self, client, channel):
        pass                      # the node sees it in has_sinks()

    def take(self):
        with self.lock:
            ids, self.subscribed = self.subscribed, set()
        return ids


class ViewNode(Node):
    """The ROS side of ``robolab view``: discovery, raw forwarding, /tf, the description.

    Parameters
    ----------
    options : ViewOptions
    out : file
        Where the server address and each advertised topic are printed.
    """

    def __init__(self, options, out=sys.stdout):
        super().__init__(f'robolab_view_{os.getpid()}', enable_rosout=False,
                         start_parameter_services=False)
        self.options = options
        self._out = out
        self._catalog = MessageCatalog()
        self._topics = {}
        self._skipped = set()
        self._listener = _Listener()
        self._links = self._assets = self._description = None
        if options.robot_description:
            self._load_description(options.robot_description)
        try:
            self.server = foxglove.start_server(
                name='robolab view', host=options.host, port=options.port,
                capabilities=CAPABILITIES, services=None, server_listener=self._listener,
                asset_handler=self._assets, supported_encodings=['cdr'])
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise InputError(f'cannot serve on {options.host}:{options.port}: {exc}') from None
        self.tf = FrameTransformsChannel(TF_TOPIC)
        self._description_channel = None
        self._tf_period_ns = int(1e9 / options.tf_rate) if options.tf_rate > 0 else 0
        self._tf_last_ns = 0
        self._warned = set()
        self._say(f'robolab view: Foxglove WebSocket server on ws://{options.host}:'
                  f'{self.server.port}' + (f' (layout config/foxglove_{options.graph}.json)'
                                           if options.graph else ''))
        if not _loopback(options.host):
            self._say(f'robolab view: warning: listening on {options.host}, not only this '
                      'host: anyone who reaches this port sees every forwarded topic (no '
                      'authentication, no encryption; read-only)')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(options.discovery_period, self.discover, clock=steady)
        self.create_timer(SUBSCRIPTION_CHECK_S, self.update_subscriptions, clock=steady)
        self.discover()

    # -- set-up ---------------------------------------------------------------------------
    def _load_description(self, name):
        from robolab_ros.robots import resolve_urdf
        from robolab_ros.view.description import MeshAssets, robot_description
        from robolab_ros.view.frames import LinkTransforms

        path = resolve_urdf(name)
        self._links = LinkTransforms.from_urdf(path)
        text, package = robot_description(path)
        self._assets = MeshAssets(os.path.dirname(path), package)
        from std_msgs.msg import String
        self._description = serialize_message(String(data=text))

    def _say(self, line):
        print(line, file=self._out, flush=True)

    def _warn_once(self, key, line):
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warn(line)

    def _forwarded(self, name):
        return not self.options.topics or name in self.options.topics

    def _schema(self, msgtype, type_hash=''):
        msgdef, _ = self._catalog.definition(msgtype, type_hash)
        return Schema(name=msgtype, encoding='ros2msg', data=msgdef.encode())

    # -- discovery ------------------------------------------------------------------------
    def discover(self):
        """Advertise topics that now have publishers; unadvertise those that lost them."""
        if not self.context.ok():
            return
        present = set()
        for name, types in self.get_topic_names_and_types():
            if '/_' in name:                       # hidden topics, as ros2 topic list
                continue
            publishers = self._publishers_of(name)
            if not publishers:
                continue
            present.add(name)
            if name not in self._topics and name not in self._skipped:
                self._add(name, types, publishers)
        for name, topic in list(self._topics.items()):
            topic.missing = 0 if name in present else topic.missing + 1
            if topic.missing >= LOST_AFTER:
                self._remove(topic)

    def _publishers_of(self, name):
        """The publishers of ``name`` other than this node (its /parameter_events)."""
        return [e for e in self.get_publishers_info_by_topic(name)
                if (e.node_name, e.node_namespace) != (self.get_name(), self.get_namespace())]

    def _add(self, name, types, publishers):
        wanted = self._forwarded(name) or name in (topics.JOINT_STATES, topics.ODOM)
        if not wanted:
            return
        if name in (TF_TOPIC, ROBOT_DESCRIPTION_TOPIC) and self._links is not None:
            self._skipped.add(name)
            self._say(f'not forwarded: {name} (robolab view publishes its own)')
            return
        if len(types) != 1:
            self._skipped.add(name)
            self._say(f'not forwarded: {name} has several types {types}')
            return
        msgtype = types[0]
        try:
            cls = import_message_type(msgtype)
            schema = self._schema(msgtype, _type_hash(publishers[0]))
        except BagError as exc:
            self._skipped.add(name)
            self._say(f'not forwarded: {name}: {exc}')
            return
        offers = [bag_qos.qos_from_endpoint(e.qos_profile) for e in publishers]
        latched = bag_qos.adapt_request_to_offers(offers)[0].transient_local
        channel = None
        if self._forwarded(name):
            channel = Channel(name, message_encoding='cdr', schema=schema)
        topic = _Topic(name, msgtype, cls, channel, latched)
        if name == topics.JOINT_STATES and msgtype == JOINT_STATE_TYPE and self._links:
            topic.hooks.append((self.tf.has_sinks, self._joint_states_hook(cls)))
            self._advertise_description()
        elif name == topics.ODOM and msgtype == ODOMETRY_TYPE:
            topic.hooks.append((self.tf.has_sinks, self._odom_hook(cls)))
        self._topics[name] = topic
        if channel is not None:
            self._say(f'advertised {name} [{msgtype}]')

    def _remove(self, topic):
        if topic.subscription is not None:
            self.destroy_subscription(topic.subscription)
        if topic.channel is not None:
            topic.channel.close()
            self._say(f'unadvertised {topic.name} (no publisher)')
        del self._topics[topic.name]

    def _advertise_description(self):
        if self._description_channel is None:
            self._description_channel = Channel(ROBOT_DESCRIPTION_TOPIC, message_encoding='cdr',
                                                schema=self._schema(STRING_TYPE))
            self._say(f'advertised {ROBOT_DESCRIPTION_TOPIC} [{STRING_TYPE}] '
                      f'(the URDF, meshes served)')

    # -- subscriptions --------------------------------------------------------------------
    def update_subscriptions(self):
        """A ROS subscription for each topic a client wants (directly or through /tf), none
        for the others; the last message of latched channels to their new subscribers."""
        if not self.context.ok():
            return
        for topic in list(self._topics.values()):
            wanted = topic.wanted()
            if wanted and topic.subscription is None:
                self._subscribe(topic)
            elif not wanted and topic.subscription is not None:
                self.destroy_subscription(topic.subscription)
                topic.subscription = None
        new = self._listener.take()
        if not new:
            return
        now = time.time_ns()
        if self._description_channel is not None and self._description_channel.id() in new:
            self._description_channel.log(self._description, log_time=now)
        for topic in self._topics.values():
            if topic.last is not None and topic.channel.id() in new:
                topic.channel.log(topic.last[0], log_time=topic.last[1])

    def _subscribe(self, topic):
        publishers = self._publishers_of(topic.name)
        offers = [bag_qos.qos_from_endpoint(e.qos_profile) for e in publishers]
        request, warnings = bag_qos.adapt_request_to_offers(offers)
        for text in warnings:
            self._warn_once((topic.name, text), f'{topic.name}: {text}')
        channel, hooks = topic.channel, topic.hooks
        keep = request.transient_local and channel is not None

        def callback(raw):
            now = time.time_ns()
            topic.received += 1
            if channel is not None:
                channel.log(raw, log_time=now)
                if keep:
                    topic.last = (raw, now)
            for wanted, hook in hooks:
                if wanted():
                    hook(raw, now)
        topic.subscription = self.create_subscription(topic.cls, topic.name, callback,
                                                      _qos_profile(request), raw=True)

    # -- /tf ------------------------------------------------------------------------------
    def _joint_states_hook(self, cls):
        from robolab_ros.view.frames import timestamp

        links = self._links

        def hook(raw, now):
            if self._tf_period_ns and now - self._tf_last_ns < self._tf_period_ns:
                return
            msg = deserialize_message(raw, cls)
            try:
                q, unknown = links.positions(msg.name, msg.position)
            except InputError as exc:
                self.get_logger().warn(f'{topics.JOINT_STATES}: {exc}; no /tf for it',
                                       throttle_duration_sec=1.0)
                return
            if unknown:
                self._warn_once('unknown joints', f'{topics.JOINT_STATES}: joints {unknown} '
                                'are not in the robot description; ignored')
            stamp = timestamp(msg.header.stamp.sec, msg.header.stamp.nanosec)
            self.tf.log(links.frame_transforms(q, stamp), log_time=now)
            self._tf_last_ns = now
        return hook

    def _odom_hook(self, cls):
        from foxglove.messages import FrameTransforms

        from robolab_ros.view.frames import pose_transform, timestamp

        def hook(raw, now):
            msg = deserialize_message(raw, cls)
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            try:
                ft = pose_transform(msg.header.frame_id or 'odom',
                                    msg.child_frame_id or 'base_link', (p.x, p.y, p.z),
                                    (o.x, o.y, o.z, o.w),
                                    timestamp(msg.header.stamp.sec, msg.header.stamp.nanosec))
            except InputError as exc:
                self.get_logger().warn(f'{topics.ODOM}: {exc}; no /tf for it',
                                       throttle_duration_sec=1.0)
                return
            self.tf.log(FrameTransforms(transforms=[ft]), log_time=now)
        return hook

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def _loopback(host):
    """True when ``host`` (a listening address) accepts connections from this host only."""
    import ipaddress
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


# -- command line -------------------------------------------------------------------------
def build_parser(prog='robolab view'):
    p = OneLineParser(prog=prog, description='A live Foxglove WebSocket bridge of the running '
                                             "graph's topics (ros2msg schemas, CDR payloads), "
                                             "the arm's /tf and the robot description.")
    p.add_argument('names', nargs='*', metavar='[GRAPH] TOPIC',
                   help='a graph (picks its URDF and layout), then topics to forward '
                        '(default all)')
    p.add_argument('--port', type=int, default=DEFAULT_PORT,
                   help=f'WebSocket port (default {DEFAULT_PORT}; 0 picks a free one)')
    p.add_argument('--host', default=DEFAULT_HOST,
                   help=f'address to listen on (default {DEFAULT_HOST}, this host only; '
                        '0.0.0.0 for every host that reaches this one: no authentication)')
    p.add_argument('--robot-description', default=None, metavar='URDF',
                   help="'iiwa', 'planar_2dof', a URDF path, or 'none' (default: the "
                        "graph's, else iiwa)")
    p.add_argument('--tf-rate', type=float, default=DEFAULT_TF_RATE, metavar='HZ',
                   help='at most this many /tf messages per second from /joint_states '
                        f'(default {DEFAULT_TF_RATE:g}; 0: one per message)')
    p.add_argument('--discovery-period', type=float, default=1.0, metavar='S',
                   help='seconds between topic discoveries (default 1)')
    return p


def _graph_description(graph):
    """The arm's ``robot_description`` in config/GRAPH.yaml (its ``manipulator_plant``'s;
    '' for a graph without an arm)."""
    from robolab_ros.launch.graph import LaunchError, config_dir, load_config
    try:
        config = load_config(os.path.join(config_dir(), f'{graph}.yaml'))
    except LaunchError:
        return ''
    return str(config.get('manipulator_plant', {}).get('robot_description', ''))


def options_from_args(argv):
    """``(ViewOptions, None)`` or ``(None, exit code)`` after printing the one error line."""
    from robolab_ros.launch import GRAPHS

    prog = 'robolab view'
    args, code = parse(build_parser(prog), argv)
    if args is None:
        return None, code
    names = list(args.names)
    graph = names.pop(0) if names and not names[0].startswith('/') else ''
    bad = [n for n in names if not n.startswith('/')]
    if graph and graph not in GRAPHS:
        bad.insert(0, graph)
    if bad:
        print(f'{prog}: error: {bad[0]!r} is neither a graph ({", ".join(GRAPHS)}, first) '
              'nor a topic (/name)', file=sys.stderr)
        return None, 2
    if not 0 <= args.port <= 65535:
        print(f'{prog}: error: --port {args.port}: expected 0..65535', file=sys.stderr)
        return None, 2
    if args.tf_rate < 0 or not args.discovery_period > 0:
        print(f'{prog}: error: --tf-rate must be >= 0 and --discovery-period > 0; got '
              f'{args.tf_rate}, {args.discovery_period}', file=sys.stderr)
        return None, 2
    description = args.robot_description
    if description is None:
        description = _graph_description(graph) if graph else 'iiwa'
    elif description == 'none':
        description = ''
    return ViewOptions(port=args.port, host=args.host, topics=tuple(names),
                       robot_description=description, tf_rate=args.tf_rate,
                       discovery_period=args.discovery_period, graph=graph), None


def main(argv=None):
    """``robolab view``: serve until Ctrl-C / SIGTERM; exit code."""
    from robolab_ros.dds import apply_profile
    from robolab_ros.ros.runtime import run_node

    argv = sys.argv[1:] if argv is None else list(argv)
    options, code = options_from_args(argv)
    if options is None:
        return code
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    apply_profile()

    def view():
        return ViewNode(options)
    view.__name__ = 'robolab view'
    return run_node(view, args=[])


if __name__ == '__main__':
    sys.exit(main())
