"""Discovery probe processes for test_discovery.py and bench/bench_discovery.py.

    python discovery_probe.py pub  TOPIC [--rate HZ] [--count N]   JointState at HZ
    python discovery_probe.py idle                       one participant with one idle node
    python discovery_probe.py sub  TOPIC [--timeout S]   first-message delay of a new node
    python discovery_probe.py listen TOPIC:TYPE:QOS ...  one line per message received

``pub`` publishes a 7-joint ``sensor_msgs/JointState`` as ``/joint_states`` is published
(reliable or ``--qos best_effort``, volatile, keep last 10) from the moment its publisher
exists, without waiting for subscribers, until SIGINT/SIGTERM or ``--count`` messages;
``header.stamp`` is the monotonic publish time (ns), ``position[0]`` the message index. It
prints ``ready created_ns=T`` (monotonic ns at publisher creation) and ``published N`` at the
end. ``idle`` prints ``ready`` once its node exists (it stands for the other processes of a
graph, which take participant slots on the domain). ``sub`` takes the monotonic time just
before it creates its node, after the imports every node of this package has done (among them
:func:`robolab_ros.ros.runtime.preload_type_support`; the DDS participant is created with the
first node), subscribes as a controller does (reliable, depth 100) and prints one JSON line
``{"delay": S, "setup": S, "after_setup": S}``: the seconds from node creation to the first
message (``null`` after ``--timeout``), the part spent creating the node and the subscription
(rclpy's own work in this process: parameter services, rosout, type support), and the rest
(discovery and delivery); exit code 0 when a message came.

The processes take the environment as they find it (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``FASTRTPS_DEFAULT_PROFILES_FILE``): the caller decides
the DDS set-up under test.
"""

import argparse
import json
import signal
import sys
import threading
import time


def _qos(depth):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _stop_event():
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def pub(topic, rate, count=0, qos='reliable'):
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    stop = _stop_event()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('discovery_probe_pub')
    profile = _qos(10)
    if qos == 'best_effort':
        from rclpy.qos import ReliabilityPolicy

        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    publisher = node.create_publisher(JointState, topic, profile)
    created = time.monotonic_ns()
    msg = JointState(name=[f'j{k}' for k in range(7)], position=[0.0] * 7,
                     velocity=[0.0] * 7, effort=[0.0] * 7)
    print(f'ready created_ns={created}', flush=True)
    period, t_next, i = 1.0 / rate, time.monotonic(), 0
    while not stop.is_set() and (not count or i < count):
        now = time.monotonic_ns()  # header.stamp = monotonic publish time, position[0] = index
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        msg.position[0] = float(i)
        publisher.publish(msg)
        i += 1
        t_next += period
        stop.wait(max(0.0, t_next - time.monotonic()))
    print(f'published {i}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def idle():
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = _stop_event()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('discovery_probe_idle')
    print('ready', flush=True)
    stop.wait()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def sub(topic, timeout):
    import rclpy
    import rclpy.node  # noqa: F401 - imported before the clock starts, as a node's module does
    import robolab_ros.ros.runtime  # noqa: F401 - as every node of this package (its preload)
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    first = []
    t0 = time.monotonic()
    node = rclpy.create_node('discovery_probe_sub')
    node.create_subscription(JointState, topic,
                             lambda _m: first or first.append(time.monotonic()), _qos(100))
    t_sub = time.monotonic()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not first and time.monotonic() - t0 < timeout:
        executor.spin_once(timeout_sec=0.01)
    print(json.dumps({'delay': first[0] - t0 if first else None,
                      'setup': t_sub - t0,
                      'after_setup': first[0] - t_sub if first else None}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if first else 1


def listen(specs):
    """Raw subscriptions (depth 1000) on ``TOPIC:pkg/msg/Type:QOS`` specs; one line per message.

    QOS is ``reliable`` or ``best_effort``. Prints ``ready`` once subscribed, then
    ``msg TOPIC`` for every message, until SIGINT/SIGTERM.
    """
    import importlib

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    stop = _stop_event()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('discovery_probe_listener')
    for spec in specs:
        topic, msgtype, qos = spec.rsplit(':', 2)
        pkg, kind, name = msgtype.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
        reliability = (ReliabilityPolicy.BEST_EFFORT if qos == 'best_effort'
                       else ReliabilityPolicy.RELIABLE)
        node.create_subscription(cls, topic,
                                 lambda _d, t=topic: print(f'msg {t}', flush=True),
                                 QoSProfile(depth=1000, reliability=reliability), raw=True)
    print('ready', flush=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument('role', choices=('pub', 'sub', 'idle', 'listen'))
    parser.add_argument('topic', nargs='*', default=['/joint_states'],
                        help='the topic (listen: TOPIC:TYPE:QOS specs)')
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--timeout', type=float, default=10.0)
    parser.add_argument('--count', type=int, default=0, help='pub: stop after COUNT messages')
    parser.add_argument('--qos', choices=('reliable', 'best_effort'), default='reliable',
                        help='pub: reliability of the publisher')
    args = parser.parse_args(argv)
    if args.role == 'listen':
        return listen(args.topic)
    if args.role == 'pub':
        return pub(args.topic[0], args.rate, args.count, args.qos)
    if args.role == 'idle':
        return idle()
    return sub(args.topic[0], args.timeout)


if __name__ == '__main__':
    sys.exit(main())
