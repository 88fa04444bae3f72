"""The newest message of a topic, read when needed instead of handled on arrival.

A planner needs the arm's joint state only when a goal comes, but ``/joint_states`` arrives
500 times a second: a normal subscription would run a Python callback for every one (~14 %
of a core here), and even a subscription nobody spins costs its process the DDS deliveries
(~3 %). :class:`LatestMessage` subscribes only while the node needs the topic
(:meth:`open` ... :meth:`close`), with a KEEP_LAST depth-1 subscription that no executor
spins (it belongs to a hidden helper node of the same context), so DDS keeps only the newest
sample and nothing runs in Python until :meth:`take` reads it.
"""

import math
import time

from rclpy.qos import QoSProfile, ReliabilityPolicy

POLL_S = 0.002


def helper_node(node):
    """The hidden helper node of ``node`` (created on first use, one per node): it holds the
    subscriptions of this module, and no executor spins it. Named ``_<node>_latest`` (a
    leading underscore hides it from node listings, as ROS 2 does for hidden nodes);
    ``use_global_arguments=False``, so a command-line remap of ``__node`` does not rename it
    too."""
    helper = getattr(node, '_robolab_latest_helper', None)
    if helper is None:
        from rclpy.node import Node
        helper = Node(f'_{node.get_name()}_latest', namespace=node.get_namespace(),
                      context=node.context, start_parameter_services=False,
                      use_global_arguments=False, enable_rosout=False)
        node._robolab_latest_helper = helper
    return helper


class LatestMessage:
    """``LatestMessage(node, JointState, '/joint_states')``: ``take(wait)`` -> the newest
    message or None.

    The helper node is named ``_<node>_latest`` (a leading underscore hides it from node
    listings, as ROS 2 does for hidden nodes).
    """

    def __init__(self, node, msg_type, topic, reliability=ReliabilityPolicy.RELIABLE):
        self._node = helper_node(node)
        self._type, self._topic = msg_type, topic
        self._qos = QoSProfile(depth=1, reliability=reliability)
        self._sub = None
        self._last = None
        self._fresh = False
        self._taken_at = None    # time.monotonic() when the newest message was taken
        self._count = 0          # messages taken (the newest of each take counts once)

    @property
    def fresh(self):
        """True once a message has arrived since the subscription was (re)opened: until
        then :meth:`take` can only give the last message of an earlier opening."""
        return self._fresh

    @property
    def is_open(self):
        return self._sub is not None

    def open(self):
        """Subscribe (matching takes a few ms between participants that know each other)."""
        if self._sub is None:
            self._fresh = False
            self._sub = self._node.create_subscription(self._type, self._topic,
                                                       lambda _msg: None, self._qos)

    def close(self):
        """Unsubscribe: the publisher stops sending here; the last message is kept."""
        if self._sub is not None:
            self._node.destroy_subscription(self._sub)
            self._sub = None

    def take(self, wait=0.0):
        """The newest message published since :meth:`open` (opening if needed), waiting up
        to ``wait`` s of wall time for a first one; else the last one read before, or None."""
        self.open()
        deadline = time.monotonic() + wait
        fresh = None
        while True:
            while True:
                with self._sub.handle:
                    taken = self._sub.handle.take_message(self._sub.msg_type, self._sub.raw)
                if taken is None:
                    break
                fresh = taken[0]
            if fresh is not None or time.monotonic() >= deadline:
                break
            time.sleep(POLL_S)
        if fresh is not None:
            self._last = fresh
            self._fresh = True
            self._taken_at = time.monotonic()
            self._count += 1
        return self._last

    def take_new(self):
        """The newest message if one arrived since the last take, else None."""
        before = self._count
        msg = self.take()
        return msg if self._count != before else None

    def age(self):
        """Wall seconds since the newest message was taken (inf before the first): how
        stale :meth:`take`'s answer is when nothing newer came (a cut or congested link).
        Exact to the caller's polling period."""
        return math.inf if self._taken_at is None else time.monotonic() - self._taken_at

    def destroy(self):
        self._node.destroy_subscription(self.sub)

