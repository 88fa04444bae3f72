"""The rclpy node of ``bag record`` (:mod:`robolab_ros.bag.recorder` imports it only when it
records, so that rclpy is loaded only then).

Discovery, subscription with the QoS the publishers offer, pre-subscribed ``--type`` topics,
and the raw callback that stamps and writes each message: see the module docstring of
:mod:`robolab_ros.bag.recorder` for the behaviour.
"""

import os
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from robolab_ros.bag import qos as bag_qos
from robolab_ros.bag.catalog import import_message_type
from robolab_ros.bag.errors import BagError
from robolab_ros.bag.recorder import CLOCK_TYPE, FAST_DISCOVERY_PERIOD_S, clock_message_ns


def _qos_profile(request):
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=request.depth,
        reliability=(ReliabilityPolicy.RELIABLE if request.reliable
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if request.transient_local
                    else DurabilityPolicy.VOLATILE))


def _type_hash(endpoint):
    text = str(getattr(endpoint, 'topic_type_hash', ''))
    return text if text.startswith('RIHS01_') else ''


class RecorderNode(Node):
    """Subscribes raw to the selected topics and writes every message to ``writer``.

    Parameters
    ----------
    options : RecordOptions
        What to record and how (:class:`robolab_ros.bag.recorder.RecordOptions`, its
        ``types`` already parsed).
    selector : TopicSelector
        Which topic names are wanted.
    writer : BagWriter
        The open bag.
    catalog : MessageCatalog
        Message definitions and type hashes for the bag's topics.
    context : rclpy.Context
        The context the node lives in; :meth:`fail` shuts it down.
    out : file
        Where progress and warnings are printed.
    """

    def __init__(self, options, selector, writer, catalog, context, out):
        super().__init__(f'robolab_bag_recorder_{os.getpid()}', context=context,
                         enable_rosout=False, start_parameter_services=False,
                         parameter_overrides=[Parameter('use_sim_time',
                                                        value=options.use_sim_time)])
        self._options = options
        self._selector = selector
        self._writer = writer
        self._catalog = catalog
        self._out = out
        self.received = []
        self.written = []
        self.requests = []
        self.failure = None
        self.last_clock_ns = 0
        self.unclocked = 0
        self._recording = {}  # topic -> subscription
        self._slots = {}  # topic -> [bag topic id, or None until the bag has the topic]
        self._pre = {}  # topic -> TypedTopic, while no publisher of it has been seen
        self._pre_requests = {}  # topic -> the Request it was pre-subscribed with
        self._skipped = set()
        self._seen_publishers = set()
        self._waiting_noted = False
        self._clock = self.get_clock()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        for typed in self._options.types:
            self._subscribe_typed(typed)
        self.create_timer(self._options.polling_interval, self.discover, clock=steady)
        # what arrived reaches the disk within a flush period even when messages pause
        self.create_timer(self._writer.flush_period_s, self.flush, clock=steady)
        self._fast = None
        if self._waiting():
            self._fast = self.create_timer(min(FAST_DISCOVERY_PERIOD_S,
                                               self._options.polling_interval),
                                           self.discover, clock=steady)
        self.discover()

    def _own(self, endpoint):
        return (endpoint.node_name == self.get_name()
                and endpoint.node_namespace == self.get_namespace())

    def _waiting(self):
        return [t for t in self._selector.explicit if t not in self._recording
                and t not in self._skipped]

    def discover(self):
        """Subscribe to selected topics that now have publishers (rosbag2's discovery)."""
        if self.failure is not None or not self.context.ok():
            return
        try:
            self._discover()
        except BagError as exc:
            self.fail(str(exc))
        except Exception as exc:  # noqa: BLE001 - a shutdown race must not lose the bag
            if self.context.ok():
                self.fail(f'topic discovery failed: {type(exc).__name__}: {exc}')

    def _discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self._skipped or not self._selector.wants(name):
                continue
            publishers = [e for e in self.get_publishers_info_by_topic(name)
                          if not self._own(e)]
            if name in self._pre:
                if publishers:
                    self._first_publishers(name, types, publishers)
            elif name in self._recording:
                self._check_late_publishers(name, publishers)
            elif publishers:
                self._subscribe(name, types, publishers)
        waiting = self._waiting()
        if waiting and not self._waiting_noted:
            self._waiting_noted = True
            print(f'waiting for publishers on {", ".join(waiting)}', file=self._out, flush=True)
        if not waiting and self._fast is not None:
            self._fast.cancel()  # (not destroyed from inside its own callback)
            self._fast = None

    def _subscribe(self, name, types, publishers):
        explicit = name in self._selector.explicit
        if len(types) != 1:
            self._skip(name, f'topic {name} has several types {types}; not recorded',
                       explicit)
            return
        msgtype = types[0]
        try:
            cls = import_message_type(msgtype)
        except BagError as exc:
            self._skip(name, f'topic {name}: {exc}', explicit)
            return
        offers = [bag_qos.qos_from_endpoint(e.qos_profile) for e in publishers]
        request, warnings = bag_qos.adapt_request_to_offers(offers)
        for text in warnings:
            print(f'warning: {name}: {text}', file=self._out, flush=True)
        slot = [None]
        if not self._add_to_bag(name, msgtype, publishers, request, slot, explicit):
            return
        self._recording[name] = self.create_subscription(
            cls, name, self._callback(slot, msgtype), _qos_profile(request), raw=True)
        self._seen_publishers.update((name, bytes(e.endpoint_gid)) for e in publishers)
        print(f'recording {name} [{msgtype}] ({bag_qos.describe(request)})', file=self._out,
              flush=True)

    def _add_to_bag(self, name, msgtype, publishers, request, slot, explicit=True):
        """Add ``name`` to the bag (definition, offered QoS); True when it is there."""
        try:
            msgdef, rihs01 = self._catalog.definition(
                msgtype, _type_hash(publishers[0]) if publishers else '')
        except BagError as exc:
            self._skip(name, f'topic {name}: {exc}', explicit)
            return False
        offers = ([bag_qos.qos_from_endpoint(e.qos_profile) for e in publishers]
                  or [bag_qos.qos_from_request(request)])
        slot[0] = self._writer.add_topic(name, msgtype, msgdef, rihs01, offers)
        self.received.append(0)
        self.written.append(0)
        self.requests.append(request)
        self._slots[name] = slot
        return True

    def _subscribe_typed(self, typed):
        """Subscribe to a topic whose type is known, before any publisher exists."""
        try:
            cls = import_message_type(typed.msgtype)
            self._catalog.definition(typed.msgtype)  # fail now, not at the first message
        except BagError as exc:
            self._skip(typed.name, f'topic {typed.name}: {exc}', True)
            return
        request = bag_qos.Request(typed.reliable, typed.transient_local,
                                  bag_qos.RECORD_DEPTH)
        slot = [None]
        self._pre[typed.name] = typed
        self._recording[typed.name] = self.create_subscription(
            cls, typed.name, self._callback(slot, typed.msgtype, typed, request),
            _qos_profile(request), raw=True)
        self._slots[typed.name] = slot
        self._pre_requests[typed.name] = request
        print(f'recording {typed.name} [{typed.msgtype}] ({bag_qos.describe(request)}), '
              'subscribed before its publishers appear', file=self._out, flush=True)

    def _first_publishers(self, name, types, publishers):
        """The first publishers of a pre-subscribed topic: check type, QoS; bag it."""
        typed = self._pre.pop(name)
        request = self._pre_requests[name]
        if typed.msgtype not in types:
            self.fail(f'topic {name} has type {", ".join(types)}; --type said '
                      f'{typed.msgtype}')
            return
        slot = self._slots[name]
        offers = [bag_qos.qos_from_endpoint(e.qos_profile) for e in publishers]
        adapted, warnings = bag_qos.adapt_request_to_offers(offers)
        unmatched = [o for o in offers if not bag_qos.compatible(request, o)]
        latch = adapted.transient_local and not request.transient_local
        received = self.received[slot[0]] if slot[0] is not None else 0
        if (unmatched or latch) and not received:
            for text in warnings:
                print(f'warning: {name}: {text}', file=self._out, flush=True)
            self.destroy_subscription(self._recording.pop(name))
            request = adapted
            self._recording[name] = self.create_subscription(
                import_message_type(typed.msgtype), name,
                self._callback(slot, typed.msgtype), _qos_profile(request), raw=True)
            print(f'recording {name} [{typed.msgtype}] ({bag_qos.describe(request)}): '
                  'subscribed again with the QoS its publishers offer', file=self._out,
                  flush=True)
        elif unmatched:
            print(f'warning: {name}: {len(unmatched)} publisher(s) offer a QoS this '
                  f'recording ({bag_qos.describe(request)}) cannot receive; their '
                  'messages are missed', file=self._out, flush=True)
        if slot[0] is None:
            if not self._add_to_bag(name, typed.msgtype, publishers, request, slot):
                return
        else:  # the first message came first: the bag has the topic; record the offers
            self._writer.topics[slot[0]].offered_qos[:] = offers
            self.requests[slot[0]] = request
        self._seen_publishers.update((name, bytes(e.endpoint_gid)) for e in publishers)

    def _skip(self, name, text, explicit):
        self._skipped.add(name)
        if explicit:
            self.fail(text)
        else:
            print(f'warning: {text}; skipping it', file=self._out, flush=True)

    def _check_late_publishers(self, name, publishers):
        topic_id = self._slots[name][0]
        if topic_id is None:
            return
        request = self.requests[topic_id]
        for e in publishers:
            key = (name, bytes(e.endpoint_gid))
            if key in self._seen_publishers:
                continue
            self._seen_publishers.add(key)
            if not bag_qos.compatible(request, bag_qos.qos_from_endpoint(e.qos_profile)):
                print(f'warning: {name}: new publisher {e.node_namespace.rstrip("/")}/'
                      f'{e.node_name} offers a QoS this recording ('
                      f'{bag_qos.describe(request)}) cannot receive; its messages are '
                      'missed', file=self._out, flush=True)

    def _callback(self, slot, msgtype, typed=None, request=None):
        clock, received, written, write = self._clock, self.received, self.written, \
            self._writer.write
        sim = self._options.use_sim_time
        is_clock = msgtype == CLOCK_TYPE
        # without sim time the node clock is the system clock: read it directly (2 us less)
        now_ns = (lambda: clock.now().nanoseconds) if sim else time.time_ns

        def on_message(data):
            topic_id = slot[0]
            if topic_id is None:  # a pre-subscribed topic's first message
                topic_id = self._first_message(typed, request, slot)
                if topic_id is None:
                    return
            received[topic_id] += 1
            stamp = now_ns()
            if sim:
                if is_clock:  # a /clock message is stamped with the time it announces
                    stamp = self.last_clock_ns = clock_message_ns(data, stamp)
                elif stamp == 0:  # the node clock has not seen /clock yet
                    stamp = self.last_clock_ns
                    self.unclocked += stamp == 0
            try:
                write(topic_id, stamp, data)
            except BagError as exc:  # the disk is full, or an I/O error: says which file
                self.fail(str(exc))
                return
            except Exception as exc:  # noqa: BLE001 - reported, bag closed
                self.fail(f'writing {self._writer.topics[topic_id].name} failed: '
                          f'{type(exc).__name__}: {exc}')
                return
            written[topic_id] += 1
        return on_message

    def _first_message(self, typed, request, slot):
        """Put a pre-subscribed topic in the bag when its first message beats discovery."""
        publishers = [e for e in self.get_publishers_info_by_topic(typed.name)
                      if not self._own(e)]
        try:
            if not self._add_to_bag(typed.name, typed.msgtype, publishers, request, slot):
                return None
        except BagError as exc:  # the writer failed (disk full) before this topic came
            self.fail(str(exc))
            return None
        return slot[0]

    def flush(self):
        """Write what the open file holds in memory to the disk (a steady timer)."""
        if self.failure is not None or not self.context.ok():
            return
        try:
            self._writer.flush()
        except BagError as exc:
            self.fail(str(exc))

    def fail(self, text):
        """Stop recording because of ``text`` (the bag is still closed cleanly)."""
        if self.failure is None:
            self.failure = text
        self.context.try_shutdown()
