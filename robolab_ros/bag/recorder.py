"""``bag record``: raw subscriptions written to a rosbag2 bag as the messages arrive.

The recorder is one rclpy node spun by the project's spin helper
(:func:`robolab_ros.ros.runtime.spin`). Every ~0.5 s (steady clock) it lists the graph's
topics and subscribes to each selected topic that has a publisher, with the QoS that matches
all of its publishers (:func:`robolab_ros.bag.qos.adapt_request_to_offers`); the publishers'
profiles go into ``offered_qos_profiles``. Subscriptions are raw (``raw=True``): the callback
gets the CDR bytes and writes them, stamped with the node clock's receive time, without
deserializing. Under ``use_sim_time`` the node clock is sim time; a recorded ``/clock`` message
is stamped with the time it carries (the node's own /clock subscription may see it later), and
a message arriving before the node clock has any time gets the last recorded /clock time.

An explicitly named topic is looked for every 50 ms until it has a publisher (``-p`` paces
only ``--all`` / ``--regex``), so it is recorded from within a few tenths of a second of its
publisher's appearance. A topic whose type is given in advance (``--type TOPIC=TYPE``, or
:func:`record_command`'s ``types``, which the launcher fills from the graph's topic table)
is subscribed at start, before any publisher exists, with the QoS the spec names (default
reliable, volatile); DDS then matches it the moment the publisher is discovered, and nothing
waits for the next look at the graph. When the publishers turn out to offer an incompatible
QoS (or all are transient local), and nothing has been received yet, the subscription is
made again with the QoS :func:`robolab_ros.bag.qos.adapt_request_to_offers` chooses.

The recorder applies the project's Fast DDS profile (:mod:`robolab_ros.dds`) before its
participant exists, unless the user set a profiles file.

The open file is flushed to the disk every 0.5 s (:data:`robolab_ros.bag.storage.FLUSH_PERIOD_S`):
a recorder killed with SIGKILL loses at most the messages of the last flush period, and
``robolab bag reindex BAG`` makes the rest readable. A write that fails (disk full) stops the
recording with one ``error:`` line naming the file and the cause, exit code 1.

SIGINT and SIGTERM only shut the rclpy context down (no ``KeyboardInterrupt`` that could land
in the middle of a write); the spin loop returns, the bag is closed and metadata.yaml written,
and the per-topic received and written counts are printed. This is what a launcher relies on:
start ``python -m robolab_ros.bag record -o BAG --all``, stop it with SIGINT or SIGTERM.
"""

import re
import signal
import struct
import sys
import threading
from dataclasses import dataclass, replace

from robolab_ros.bag.catalog import MessageCatalog
from robolab_ros.bag.errors import BagError
from robolab_ros.bag.storage import BagWriter, check_storage

DISCOVERY_PERIOD_S = 0.5
FAST_DISCOVERY_PERIOD_S = 0.05  # while an explicitly named topic has no publisher yet
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
QOS_WORDS = {'reliable': ('reliable', True), 'best_effort': ('reliable', False),
             'volatile': ('transient_local', False), 'transient_local': ('transient_local', True)}


@dataclass(frozen=True)
class TypedTopic:
    """A topic to subscribe to before its publisher exists: name, type and requested QoS.

    The spec form (``--type``) is ``TOPIC=pkg/msg/Type[@QOS[,QOS]]`` with QOS words
    ``reliable`` (default) or ``best_effort``, ``volatile`` (default) or ``transient_local``,
    e.g. ``/clock=rosgraph_msgs/msg/Clock@best_effort`` or
    ``/plan=nav_msgs/msg/Path@reliable,transient_local``.
    """

    name: str
    msgtype: str
    reliable: bool = True
    transient_local: bool = False

    def spec(self):
        """The ``--type`` text of this topic (round-trips through :func:`parse_type_spec`)."""
        qos = ['reliable' if self.reliable else 'best_effort',
               'transient_local' if self.transient_local else 'volatile']
        return f'{self.name}={self.msgtype}@{",".join(qos)}'


def parse_type_spec(text):
    """``'TOPIC=pkg/msg/Type[@QOS,...]'`` -> :class:`TypedTopic`, or raise :class:`BagError`."""
    from robolab_ros.bag.catalog import split_type_name

    topic, sep, rest = str(text).partition('=')
    if not sep or not topic.strip() or not rest.strip():
        raise BagError(f'--type {text!r} is not of the form TOPIC=pkg/msg/Type[@QOS,...]')
    msgtype, _, qos = rest.partition('@')
    pkg, kind, name = split_type_name(msgtype.strip())
    fields = {'reliable': True, 'transient_local': False}
    for word in filter(None, (w.strip() for w in qos.split(','))):
        if word not in QOS_WORDS:
            raise BagError(f'--type {text!r}: unknown QoS {word!r}; use '
                           f'{", ".join(QOS_WORDS)}')
        key, value = QOS_WORDS[word]
        fields[key] = value
    return TypedTopic(normalize_topic(topic), f'{pkg}/{kind}/{name}', **fields)


def typed_topics(types):
    """:class:`TypedTopic` tuple from specs, TypedTopics, or a mapping.

    A mapping is ``{topic: 'pkg/msg/Type'}`` or ``{topic: ('pkg/msg/Type', 'QOS', ...)}``,
    e.g. a graph's topic table: ``{'/clock': ('rosgraph_msgs/msg/Clock', 'best_effort'),
    '/joint_states': 'sensor_msgs/msg/JointState'}``.
    """
    if not types:
        return ()
    if isinstance(types, dict):
        items = []
        for topic, value in types.items():
            msgtype, *qos = (value,) if isinstance(value, str) else tuple(value)
            items.append(f'{topic}={msgtype}' + (f'@{",".join(qos)}' if qos else ''))
        types = items
    out = [t if isinstance(t, TypedTopic) else parse_type_spec(t) for t in types]
    names = [t.name for t in out]
    if len(set(names)) != len(names):
        raise BagError(f'--type names a topic twice: {names}')
    return tuple(out)


@dataclass(frozen=True)
class RecordOptions:
    """What ``bag record`` records, where, and how it splits the bag.

    Attributes
    ----------
    output : str
        Bag directory to create (must not exist).
    topics : tuple of str
        Topic names to record (exact).
    all_topics : bool
        Record every topic, including those appearing later (hidden ``/_…`` ones only with
        ``include_hidden``).
    regex : str
        Also record topics whose name matches this regular expression (``re.search``).
    exclude : str
        Never record topics matching this regular expression (``re.search``).
    storage : {'mcap', 'sqlite3'}
    max_bag_size : int
        Split into a new file after this many bytes; 0 = never.
    max_bag_duration : float
        Split into a new file after this many seconds of bag time; 0 = never.
    use_sim_time : bool
        Stamp messages with the ``/clock`` time instead of the system clock.
    include_hidden : bool
        Let ``all_topics`` / ``regex`` select hidden topics too.
    polling_interval : float
        Seconds between two looks at the graph for new topics (steady clock).
    types : tuple of TypedTopic
        Topics (recorded like explicitly named ones) subscribed at start, before their
        publishers exist (:func:`typed_topics`).
    """

    output: str
    topics: tuple = ()
    all_topics: bool = False
    regex: str = ''
    exclude: str = ''
    storage: str = 'mcap'
    max_bag_size: int = 0
    max_bag_duration: float = 0.0
    use_sim_time: bool = False
    include_hidden: bool = False
    polling_interval: float = DISCOVERY_PERIOD_S
    types: tuple = ()


def normalize_topic(name):
    """``name`` with a leading slash (``'joint_states'`` -> ``'/joint_states'``)."""
    name = str(name).strip()
    if not name or name == '/':
        raise BagError(f'topic name {name!r} is empty')
    return name if name.startswith('/') else '/' + name


def is_hidden(name):
    """True for a hidden topic: one of its name tokens starts with ``_``."""
    return any(token.startswith('_') for token in name.split('/') if token)


class TopicSelector:
    """Which topic names a recording wants (exact names, ``--all``, ``--regex``, ``--exclude``)."""

    def __init__(self, topics=(), all_topics=False, regex='', exclude='', include_hidden=False):
        self.explicit = tuple(dict.fromkeys(normalize_topic(t) for t in topics))
        self.all_topics = bool(all_topics)
        self.include_hidden = bool(include_hidden)
        self.regex = _compile('--regex', regex)
        self.exclude = _compile('--exclude', exclude)
        if not (self.explicit or self.all_topics or self.regex):
            raise BagError('nothing to record: name topics, or give --all or --regex')

    def wants(self, name):
        """True when topic ``name`` is to be recorded."""
        if self.exclude is not None and self.exclude.search(name):
            return False
        if name in self.explicit:
            return True
        if is_hidden(name) and not self.include_hidden:
            return False
        return self.all_topics or (self.regex is not None and bool(self.regex.search(name)))


def _compile(option, pattern):
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise BagError(f'{option} {pattern!r} is not a regular expression: {exc}') from None


def clock_message_ns(data, default=0):
    """The time (ns) a serialized ``rosgraph_msgs/Clock`` carries; ``default`` if malformed.

    CDR: a 4-byte encapsulation header (byte 1 is 1 for little endian), then ``int32 sec``,
    ``uint32 nanosec``.
    """
    if len(data) < 12:
        return default
    sec, nsec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


def record(options, out=None):
    """Record until SIGINT/SIGTERM (or a fatal error); return the exit code (0 = clean).

    On close it prints, per topic, the messages received and written. Raises
    :class:`BagError` for bad options before anything is created.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from robolab_ros.bag.recorder_node import RecorderNode
    from robolab_ros.ros.runtime import spin

    from robolab_ros.dds import apply_profile

    out = out or sys.stdout
    check_storage(options.storage)
    if options.max_bag_duration < 0 or options.max_bag_size < 0:
        raise BagError('--max-bag-size and --max-bag-duration must be >= 0')
    if not options.polling_interval > 0:
        raise BagError(f'--polling-interval must be > 0 ms; got {options.polling_interval * 1e3}')
    types = typed_topics(options.types)
    options = replace(options, types=types)
    selector = TopicSelector(tuple(options.topics) + tuple(t.name for t in types),
                             options.all_topics, options.regex, options.exclude,
                             options.include_hidden)
    writer = BagWriter(options.output, options.storage, options.max_bag_size,
                       int(round(options.max_bag_duration * 1e9)))
    catalog = MessageCatalog()
    apply_profile()  # before this process's first participant (robolab_ros/dds.py)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    previous = _install_stop_handlers(context)
    node = None
    try:
        writer.open()
        print(f'recording to {writer.path} ({options.storage}); SIGINT or SIGTERM closes the '
              'bag', file=out, flush=True)
        node = RecorderNode(options, selector, writer, catalog, context, out)
        try:
            spin(node)
        except ExternalShutdownException:
            pass
    finally:
        close_error = None
        try:
            files = writer.close()
        except BagError as exc:  # the disk is full: the message says which file, what to do
            close_error = str(exc)
            files = list(writer.files)
        except Exception as exc:  # noqa: BLE001 - say so, keep finished files
            close_error = f'closing {writer.path} failed ({type(exc).__name__}: {exc}); ' \
                          f'its finished files are kept'
            files = list(writer.files)
            writer.abort()
        if node is not None:
            _print_summary(out, writer, node, files, selector)
            node.destroy_node()
        context.try_shutdown()
        _restore_handlers(previous)
    failure = close_error or (node.failure if node is not None else None)
    if failure:
        print(f'error: {failure}', file=out, flush=True)
        return 1
    return 0


def record_command(output, topics=(), all_topics=False, regex='', exclude='', storage='mcap',
                   use_sim_time=False, max_bag_size=0, max_bag_duration=0.0,
                   polling_interval=None, python=None, types=None):
    """The argv that records to ``output`` in a subprocess (what a launcher starts).

    ``types`` names topics whose type is known in advance (see :func:`typed_topics`: a
    mapping ``{topic: 'pkg/msg/Type'}`` or ``{topic: ('pkg/msg/Type', 'best_effort', ...)}``,
    e.g. the graph's topic table): the recorder subscribes to them at start, before their
    publishers exist, so it receives from the first message DDS can deliver; they are recorded
    whether or not ``all_topics`` is set.

    Stop the process with SIGINT or SIGTERM; it closes the bag, prints the per-topic counts and
    exits 0 (1 after a recording error, 2 for bad arguments).
    """
    argv = [python or sys.executable, '-m', 'robolab_ros.bag', 'record', '-o', str(output)]
    argv += [normalize_topic(t) for t in topics]
    argv += ['--all'] if all_topics else []
    argv += ['--regex', regex] if regex else []
    argv += ['--exclude', exclude] if exclude else []
    argv += ['--storage', storage]
    argv += ['--use-sim-time'] if use_sim_time else []
    argv += ['--max-bag-size', str(int(max_bag_size))] if max_bag_size else []
    argv += ['--max-bag-duration', repr(float(max_bag_duration))] if max_bag_duration else []
    if polling_interval is not None:
        argv += ['--polling-interval', repr(float(polling_interval) * 1e3)]
    for typed in typed_topics(types):
        argv += ['--type', typed.spec()]
    return argv


def _print_summary(out, writer, node, files, selector):
    if writer.failure is None:
        print(f'bag closed: {writer.path} ({writer.storage}, {len(files)} file'
              f'{"s" if len(files) != 1 else ""}, {writer.message_count} messages)', file=out)
    else:
        print(f'bag not closed: {writer.path} ({writer.storage}, {len(files)} finished file'
              f'{"s" if len(files) != 1 else ""}; the open file stays as last flushed)',
              file=out)
    for topic, received, written in zip(writer.topics, node.received, node.written):
        print(f'  {topic.name}: received {received}, written {written}', file=out)
    if node.unclocked:
        print(f'  warning: {node.unclocked} messages arrived before the first /clock and are '
              'stamped 0', file=out)
    recorded = {t.name for t in writer.topics}
    for name in selector.explicit:
        if name not in recorded:
            print(f'  {name}: not recorded (no publisher seen)', file=out)
    out.flush()


def _install_stop_handlers(context):
    """SIGINT and SIGTERM shut ``context`` down (main thread only); returns the old handlers."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, lambda *_: context.try_shutdown())
    return previous


def _restore_handlers(previous):
    for sig, handler in previous.items():
        signal.signal(sig, handler)
