"""``robolab topic list | info | echo | hz | pub``: ros2topic's verbs and output shapes.

Each verb takes a :class:`~robolab_ros.ros.introspection.graph.GraphNode` and writes what
``ros2 topic VERB`` prints (ros2cli ``ros2topic/verb/*.py``, Jazzy):

- ``list``: one name per line, ``-t`` adds `` [pkg/msg/Type]``;
- ``info``: ``Type:``, ``Publisher count:``, ``Subscription count:``; ``-v`` adds each
  endpoint (node, type, hash, GID, QoS) as rclpy's ``TopicEndpointInfo`` prints it;
- ``echo``: each message as block YAML followed by ``---``; ``--field a.b`` one field (a
  plain value prints as Python prints it, as ros2 does), ``--csv`` one line per message;
- ``hz``: every second ``average rate: R`` and ``min: …s max: …s std dev: …s window: N``
  over the last ``--window`` intervals (wall time, as ``ros2 topic hz`` without sim time);
- ``pub``: ``publisher: beginning loop``, then ``publishing #N: <repr>`` per message.

QoS as ros2cli chooses it: a subscriber offers best effort / volatile (sensor data, depth 5)
and asks for reliable or transient local when every publisher offers it; a publisher is
reliable and transient local when a subscriber asks for that (``/route``, ``/plan``).
"""

import math
import sys
import time
from collections import deque

import yaml

from robolab_ros.ros.introspection.convert import (DEFAULT_TRUNCATE_LENGTH, FieldError, get_field,
                                               is_message, message_to_csv, message_to_yaml,
                                               set_message_fields, type_string)
from robolab_ros.ros.introspection.graph import IntrospectionError

DEFAULT_WINDOW_SIZE = 10000  # ros2 topic hz's default


def get_message(type_name):
    """The class of 'pkg/msg/Name' (or 'pkg/Name'), or IntrospectionError naming it."""
    from robolab_ros.bag.catalog import import_message_type
    from robolab_ros.bag.errors import BagError
    try:
        return import_message_type(type_name)
    except BagError as exc:
        raise IntrospectionError(str(exc)) from None


def list_topics(g, show_types=False, count=False, include_hidden=False, out=sys.stdout):
    g.settle()
    topics = g.topics(include_hidden)
    if count:
        print(len(topics), file=out)
        return
    for name, types in topics:
        print(f'{name} [{", ".join(types)}]' if show_types else name, file=out)


def info(g, topic, verbose=False, out=sys.stdout):
    name, types = g.topic_types(topic)
    g.settle(min_s=0.0)  # every endpoint of the topic, not only the first discovered
    end = '\n\n' if verbose else '\n'
    print(f'Type: {types[0] if len(types) == 1 else types}', end=end, file=out)
    pubs = g.node.get_publishers_info_by_topic(name)
    subs = g.node.get_subscriptions_info_by_topic(name)
    print(f'Publisher count: {len(pubs)}', end=end, file=out)
    for endpoint in pubs if verbose else ():
        print(endpoint, end=end, file=out)
    print(f'Subscription count: {len(subs)}', end=end, file=out)
    for endpoint in subs if verbose else ():
        print(endpoint, end=end, file=out)


def subscriber_qos(g, topic):
    """ros2cli's choice: sensor-data QoS, reliable / transient local if every publisher is."""
    from rclpy.qos import (DurabilityPolicy, ReliabilityPolicy, qos_profile_sensor_data,
                           QoSProfile)
    qos = QoSProfile(history=qos_profile_sensor_data.history,
                     depth=qos_profile_sensor_data.depth,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
    pubs = g.node.get_publishers_info_by_topic(topic)
    if pubs and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs):
        qos.reliability = ReliabilityPolicy.RELIABLE
    if pubs and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def _resolve(g, topic, type_name, wait):
    """(name, class) of ``topic``. Without ``type_name`` the topic must be on the graph (an
    unknown one is an error listing the known ones); with it the topic may not exist yet (as
    ``ros2 topic echo TOPIC TYPE``), but if it does its type must be ``type_name``."""
    if type_name is None:
        name, types = g.topic_types(topic, wait)
        if len(types) > 1:
            raise IntrospectionError(f'topic {name!r} has more than one type: '
                                     f'{", ".join(types)}; name the one to use')
        return name, get_message(types[0])
    cls = get_message(type_name)
    try:
        name, types = g.topic_types(topic, wait=0.5)
    except IntrospectionError:
        return g.expand(topic), cls
    if type_string(cls) not in types:
        raise IntrospectionError(f'topic {name!r} has type {", ".join(types)}, not '
                                 f'{type_string(cls)}')
    return name, cls


def echo(g, topic, type_name=None, once=False, field=None, csv=False,
         truncate_length=DEFAULT_TRUNCATE_LENGTH, timeout=None, wait=2.0, out=sys.stdout):
    """Print messages of ``topic`` until Ctrl-C (``once``: the first; ``timeout``: s)."""
    name, cls = _resolve(g, topic, type_name, wait)
    if field is not None:
        get_field(cls(), field)  # a bad path fails now, naming the valid fields
    received = 0

    def callback(msg):
        nonlocal received
        value = get_field(msg, field) if field is not None else msg
        if not is_message(value):
            text = f'{value}\n---'
        elif csv:
            text = message_to_csv(value, truncate_length)
        else:
            text = message_to_yaml(value, truncate_length) + '---'
        print(text, file=out, flush=True)
        received += 1

    g.node.create_subscription(cls, name, callback, subscriber_qos(g, name))
    g.spin_until(lambda: once and received > 0, math.inf if timeout is None else timeout)


class RateMeter:
    """``ros2 topic hz``'s statistics: intervals between arrivals, last ``window`` kept.

    >>> m = RateMeter(window=3)
    >>> for t in (0.0, 0.1, 0.3, 0.4, 0.5):
    ...     m.arrive(t)
    >>> rate, dmin, dmax, std, n = m.stats()
    >>> round(rate, 3), round(dmin, 3), round(dmax, 3), n
    (7.5, 0.1, 0.2, 3)
    """

    def __init__(self, window=DEFAULT_WINDOW_SIZE):
        self.intervals = deque(maxlen=window)
        self.last = None

    def arrive(self, t):
        if self.last is not None and t >= self.last:
            self.intervals.append(t - self.last)
        self.last = t

    def stats(self):
        """(rate Hz, min s, max s, std dev s, window) or None before two arrivals."""
        n = len(self.intervals)
        if not n:
            return None
        mean = sum(self.intervals) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        return (1.0 / mean if mean > 0 else 0.0, min(self.intervals), max(self.intervals),
                std, n)


def format_hz(stats):
    rate, dmin, dmax, std, n = stats
    return (f'average rate: {rate:.3f}\n'
            f'\tmin: {dmin:.3f}s max: {dmax:.3f}s std dev: {std:.5f}s window: {n}')


def hz(g, topic, window=DEFAULT_WINDOW_SIZE, duration=None, wait=2.0, out=sys.stdout):
    """Print the receive rate of ``topic`` every second (of new messages) until Ctrl-C."""
    name, cls = _resolve(g, topic, None, wait)
    meter = RateMeter(window)
    # raw: the rate needs arrival times only, not deserialized messages
    g.node.create_subscription(cls, name, lambda _: meter.arrive(time.monotonic()),
                               subscriber_qos(g, name), raw=True)
    end = math.inf if duration is None else time.monotonic() + duration
    printed_at = None
    while g.running() and time.monotonic() < end:
        g.spin(0.05)
        if meter.last is None or not meter.intervals:
            continue
        if printed_at is None:
            printed_at = meter.last  # as ros2: the first report a second after the start
        elif meter.last >= printed_at + 1.0:
            print(format_hz(meter.stats()), file=out, flush=True)
            printed_at = meter.last


def parse_values(text):
    """The YAML of ``topic pub`` as a dict, or IntrospectionError saying what is wrong."""
    try:
        values = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        problem = ' '.join(str(getattr(exc, 'problem', '') or exc).split())
        mark = getattr(exc, 'problem_mark', None)
        where = f' at column {mark.column + 1}' if mark is not None else ''
        raise IntrospectionError(f'values {text!r} are not valid YAML: {problem}{where}') \
            from None
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise IntrospectionError(f'values {text!r} must be a YAML mapping of field names, '
                                 f'e.g. "{{data: 1.0}}"')
    return values


def build_message(type_name, text):
    """A message of ``type_name`` filled from the YAML ``text``."""
    cls = get_message(type_name)
    msg = cls()
    try:
        set_message_fields(msg, parse_values(text))
    except FieldError as exc:
        raise IntrospectionError(f'{type_string(cls)}: {exc}') from None
    return msg


def publisher_qos(g, topic):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    subs = g.node.get_subscriptions_info_by_topic(topic)
    if any(s.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for s in subs):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def pub(g, topic, type_name, values, rate=1.0, times=0, wait_matching=None, print_nth=1,
        keep_alive=0.1, out=sys.stdout):
    """Publish the message ``values`` (YAML) at ``rate`` Hz, ``times`` times (0 = forever).

    As ``ros2 topic pub``: with ``times`` set it first waits for ``wait_matching`` (default 1)
    matched subscriptions, so a single message is not sent into the void.
    """
    if not rate > 0:
        raise IntrospectionError(f'--rate {rate}: expected a rate in Hz > 0')
    msg = build_message(type_name, values)
    name = g.expand(topic)
    g.settle(min_s=0.3, quiet_s=0.2, max_s=3.0)
    types = dict(g.node.get_topic_names_and_types()).get(name)
    if types and type_string(msg) not in types:
        raise IntrospectionError(f'topic {name!r} has type {", ".join(types)}, not '
                                 f'{type_string(msg)}')
    publisher = g.node.create_publisher(type(msg), name, publisher_qos(g, name))
    if wait_matching is None:
        wait_matching = 1 if times else 0
    if wait_matching:
        print(f'Waiting for at least {wait_matching} matching subscription(s)...', file=out,
              flush=True)
        g.spin_until(lambda: publisher.get_subscription_count() >= wait_matching, math.inf)
    print('publisher: beginning loop', file=out, flush=True)
    count = 0
    period = 1.0 / rate
    next_t = time.monotonic()
    while g.running() and (times == 0 or count < times):
        g.spin(max(0.0, next_t - time.monotonic()))
        if not g.running():
            break
        count += 1
        if print_nth and count % print_nth == 0:
            print(f'publishing #{count}: {msg!r}\n', file=out, flush=True)
        publisher.publish(msg)
        next_t += period
    if count and g.running():
        from rclpy.duration import Duration
        publisher.wait_for_all_acked(Duration(seconds=2.0))
        g.spin(keep_alive)
