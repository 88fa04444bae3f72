"""``bag play``: a bag's serialized messages republished with their recorded timing.

Every selected topic gets a publisher of its recorded type with the QoS its recorded
publishers offered (:func:`robolab_ros.bag.qos.adapt_offer_to_recorded`: reliability and
durability replayed, so transient-local topics are latched again). Messages are published as
the CDR bytes stored in the bag (``Publisher.publish(bytes)`` publishes raw in rclpy), at
``wall0 + (t - t_start) / rate``. Before the first message the player waits, up to
``wait_for_subscribers`` seconds, until each of its publishers has a matched subscription, so
a listener started first misses nothing (the player applies the project's Fast DDS profile,
:mod:`robolab_ros.dds`, so it discovers a running listener within about 0.1 s).
``/clock`` (``rosgraph_msgs/Clock``) is published at ``clock_hz`` with the bag time when
asked. The player exits at the end of the bag unless
looping, after its reliable publishers' messages are acknowledged.

Publishing needs no executor (DDS delivers from its own threads), so the player does not spin.
"""

import os
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass

from robolab_ros.bag import qos as bag_qos
from robolab_ros.bag.catalog import import_message_type
from robolab_ros.bag.errors import BagError
from robolab_ros.bag.recorder import normalize_topic
from robolab_ros.bag.reindex import check_storage_files
from robolab_ros.bag.storage import open_reader, read_metadata

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
DEFAULT_CLOCK_HZ = 40.0  # rosbag2's --clock default
MAX_SLEEP_S = 0.05  # sleep in slices so SIGINT/SIGTERM stop playback promptly
ACK_TIMEOUT_S = 5.0
SETTLE_S = 0.2  # after the writers matched, for the readers to match them too (measured: the
# first messages of a reliable writer otherwise arrive late in a burst, a best-effort
# writer's are lost)


@dataclass(frozen=True)
class PlayOptions:
    """How ``bag play`` replays a bag.

    Attributes
    ----------
    bag : str
        Bag directory.
    rate : float
        Playback speed factor (> 0); 2 plays twice as fast.
    loop : bool
        Start over at the end, until stopped.
    topics : tuple of str
        Replay only these topics (exact names); empty = all.
    exclude : str
        Do not replay topics matching this regular expression (``re.search``).
    start_offset : float
        Start this many seconds (bag time) after the bag's first message.
    clock_hz : float
        Publish ``/clock`` from the bag time at this rate in Hz (wall time); 0 = no clock.
    remap : tuple of (str, str)
        ``(from, to)`` topic renames applied to the replayed topics.
    wait_for_subscribers : float
        Seconds to wait before the first message for every replayed topic to have a matched
        subscriber; 0 = do not wait.
    """

    bag: str
    rate: float = 1.0
    loop: bool = False
    topics: tuple = ()
    exclude: str = ''
    start_offset: float = 0.0
    clock_hz: float = 0.0
    remap: tuple = ()
    wait_for_subscribers: float = 2.0


@dataclass(frozen=True)
class ReplayTopic:
    """One replayed topic: bag connection(s), output name, type class and QoS request."""

    name: str
    output: str
    msgtype: str
    connections: tuple
    request: bag_qos.Request
    recorded_qos: object
    msg_class: object


def parse_remap(text):
    """``'FROM:=TO'`` -> ``('/FROM', '/TO')`` or raise BagError."""
    src, sep, dst = str(text).partition(':=')
    if not sep or not src.strip() or not dst.strip():
        raise BagError(f'--remap {text!r} is not of the form FROM:=TO')
    return normalize_topic(src), normalize_topic(dst)


def check_play_options(options):
    """Raise :class:`BagError` for a bad rate, offset, clock rate or wait time."""
    for name, value, ok in (('--rate', options.rate, options.rate > 0),
                            ('--start-offset', options.start_offset, options.start_offset >= 0),
                            ('--clock', options.clock_hz, options.clock_hz >= 0),
                            ('--wait-for-subscribers', options.wait_for_subscribers,
                             options.wait_for_subscribers >= 0)):
        if not ok or value != value:
            raise BagError(f'{name} must be {"> 0" if name == "--rate" else ">= 0"}; '
                           f'got {value}')


def plan_playback(reader, options):
    """The topics to replay: selection, remapping, resolved types and QoS (no rclpy needed).

    Raises :class:`BagError` for an unknown ``--topics`` name, a bad ``--exclude`` or remap, or
    a message type that is not available (before anything is published).
    """
    by_topic = {}
    for conn in reader.connections:
        by_topic.setdefault(conn.topic, []).append(conn)
    wanted = tuple(dict.fromkeys(normalize_topic(t) for t in options.topics))
    unknown = [t for t in wanted if t not in by_topic]
    if unknown:
        raise BagError(f'topic(s) {", ".join(unknown)} not in bag {options.bag} (it has '
                       f'{", ".join(sorted(by_topic)) or "no topics"})')
    try:
        exclude = re.compile(options.exclude) if options.exclude else None
    except re.error as exc:
        raise BagError(f'--exclude {options.exclude!r} is not a regular expression: '
                       f'{exc}') from None
    remap = dict(parse_remap(r) if isinstance(r, str) else r for r in options.remap)
    plan = []
    for name in sorted(by_topic):
        if (wanted and name not in wanted) or (exclude is not None and exclude.search(name)):
            continue
        if options.clock_hz and name == CLOCK_TOPIC:
            continue  # the player's own /clock replaces the recorded one
        conns = tuple(by_topic[name])
        types = {c.msgtype for c in conns}
        if len(types) != 1:
            raise BagError(f'topic {name} has several types in the bag: {sorted(types)}')
        msgtype = types.pop()
        offers = [q for c in conns for q in c.ext.offered_qos_profiles]
        request, recorded = bag_qos.adapt_offer_to_recorded(offers)
        plan.append(ReplayTopic(name, remap.get(name, name), msgtype, conns, request,
                                recorded, import_message_type(msgtype)))
    outputs = [t.output for t in plan]
    if len(set(outputs)) != len(outputs):
        raise BagError(f'--remap maps two topics onto one: {outputs}')
    return plan


def _profile(request, recorded):
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

    kw = {}
    if recorded is not None:
        kw = dict(deadline=Duration(nanoseconds=bag_qos.qos_time_ns(recorded.deadline)),
                  lifespan=Duration(nanoseconds=bag_qos.qos_time_ns(recorded.lifespan)),
                  liveliness=LivelinessPolicy(recorded.liveliness.value),
                  liveliness_lease_duration=Duration(
                      nanoseconds=bag_qos.qos_time_ns(recorded.liveliness_lease_duration)))
        if kw['liveliness'] in (LivelinessPolicy.UNKNOWN,):
            kw['liveliness'] = LivelinessPolicy.SYSTEM_DEFAULT
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=request.depth,
                      reliability=(ReliabilityPolicy.RELIABLE if request.reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if request.transient_local
                                  else DurabilityPolicy.VOLATILE), **kw)


class _Stop:
    """A flag SIGINT/SIGTERM set (installed only in the main thread)."""

    def __init__(self):
        self.flag = False
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, self._set)

    def _set(self, *_):
        self.flag = True

    def restore(self):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


def play(options, out=None):
    """Replay ``options.bag``; return the exit code (0 at the end of the bag or when stopped).

    Raises :class:`BagError` for a missing/corrupt bag, bad options or an unavailable type,
    before publishing anything. Prints the messages published per topic.
    """
    out = out or sys.stdout
    check_play_options(options)
    check_storage_files(options.bag, read_metadata(options.bag))  # a damaged file: one error
    reader = open_reader(options.bag)
    try:
        if reader.message_count and options.start_offset * 1e9 >= reader.duration:
            raise BagError(f'--start-offset {options.start_offset:g} s is at or past the end '
                           f'of the bag ({(reader.duration - 1) / 1e9:.3f} s long)')
        plan = plan_playback(reader, options)
        if not plan:
            raise BagError(f'nothing to play: no topic of {options.bag} is selected')
        if options.clock_hz and any(c.topic == CLOCK_TOPIC for c in reader.connections):
            print(f"{CLOCK_TOPIC} from the bag is not replayed: --clock publishes it",
                  file=out, flush=True)
        return _play(reader, plan, options, out)
    finally:
        reader.close()


def _play(reader, plan, options, out):
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from robolab_ros.dds import apply_profile

    apply_profile()  # before this process's first participant (robolab_ros/dds.py)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    stop = _Stop()
    node = None
    try:
        node = rclpy.create_node(f'robolab_bag_player_{os.getpid()}', context=context,
                                 start_parameter_services=False)
        pubs = {}
        for topic in plan:
            profile = _profile(topic.request, topic.recorded_qos)
            for conn in topic.connections:
                pubs[conn.id] = node.create_publisher(topic.msg_class, topic.output, profile)
        clock_pub = None
        if options.clock_hz:
            from rclpy.qos import QoSProfile
            from rosgraph_msgs.msg import Clock

            clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=1))
        waited = _wait_for_subscribers(plan, pubs, clock_pub, options, stop, out)
        if waited and options.wait_for_subscribers > 0:
            time.sleep(SETTLE_S)
        counts = {t.output: 0 for t in plan}
        names = {c.id: t.output for t in plan for c in t.connections}
        loops = 0
        try:
            while not stop.flag:
                before = sum(counts.values())
                loops += _play_once(reader, plan, options, pubs, names, counts, clock_pub, stop)
                if not options.loop or sum(counts.values()) == before:
                    break  # the end, or nothing to loop over
        except Exception as exc:  # noqa: BLE001 - a storage defect found mid-bag
            total = sum(counts.values())
            raise BagError(f'reading bag {options.bag} failed after {total} published '
                           f'messages ({type(exc).__name__}: {exc})') from None
        deadline = time.monotonic() + ACK_TIMEOUT_S  # for all publishers together
        for pub in pubs.values():
            pub.wait_for_all_acked(_duration(max(0.0, deadline - time.monotonic())))
        state = 'stopped' if stop.flag else 'done'
        print(f'playback {state}: {sum(counts.values())} messages published'
              + (f' in {loops} complete loops' if options.loop else ''), file=out)
        for name, count in counts.items():
            print(f'  {name}: {count}', file=out)
        out.flush()
        return 0
    finally:
        stop.restore()
        if node is not None:
            node.destroy_node()
        context.try_shutdown()


def _duration(seconds):
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))


def _wait_for_subscribers(plan, pubs, clock_pub, options, stop, out):
    """Wait until every publisher has a matched subscription; True if all matched.

    The test is each publisher's matched-subscription count (DDS publication-matched status,
    ``Publisher.get_subscription_count``), polled every 10 ms: it returns as soon as the last
    topic is matched, and never sleeps a fixed time. Topics still unmatched at the deadline
    are named in one line.
    """
    waiting = list(pubs.values()) + ([clock_pub] if clock_pub is not None else [])
    deadline = time.monotonic() + options.wait_for_subscribers
    while True:
        missing = [p for p in waiting if p.get_subscription_count() == 0]
        if not missing or stop.flag or time.monotonic() >= deadline:
            break
        time.sleep(0.01)
    if missing and options.wait_for_subscribers > 0:
        print(f'no subscriber after {options.wait_for_subscribers:g} s on '
              f'{", ".join(sorted({p.topic_name for p in missing}))}; playing anyway',
              file=out, flush=True)
    return not missing


def _play_once(reader, plan, options, pubs, names, counts, clock_pub, stop):
    """One pass over the bag from the start offset, with timing and optional /clock.

    Returns True when the pass reached the end of the bag (False when stopped).
    """
    connections = [c for t in plan for c in t.connections]
    first = reader.start_time + int(round(options.start_offset * 1e9))
    rate = float(options.rate)
    wall0 = time.monotonic_ns()
    tick_ns = int(1e9 / options.clock_hz) if options.clock_hz else 0
    next_tick = wall0
    if clock_pub is not None:
        from rosgraph_msgs.msg import Clock

        make_clock = Clock
    for conn, stamp, data in reader.messages(connections=connections, start=first):
        due = wall0 + int((stamp - first) / rate)
        while True:
            if stop.flag:
                return False
            now = time.monotonic_ns()
            if tick_ns and next_tick <= now:
                msg = make_clock()  # the bag time now, never ahead of the due message
                msg.clock.sec, msg.clock.nanosec = divmod(
                    min(first + int((now - wall0) * rate), stamp), 1_000_000_000)
                clock_pub.publish(msg)
                next_tick = max(next_tick + tick_ns, now + tick_ns // 2)
                continue
            if now >= due:
                break
            wake = min(due, next_tick) if tick_ns else due
            time.sleep(min((wake - now) / 1e9, MAX_SLEEP_S))
        pubs[conn.id].publish(bytes(data))
        counts[names[conn.id]] += 1
    return True
