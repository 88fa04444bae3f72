"""The newest message of a topic, read when needed instead of handled on arrival.

A planner needs the arm's joint state only when a goal comes, but ``/joint_states`` arrives
500 times a second: a normal subscription would run a Python callback for every one (~14 %
of a core). :class:`LatestMessage` keeps a KEEP_LAST depth-1 subscription that no executor
spins (it belongs to a hidden helper node of the same context), so DDS stores only the newest
sample and nothing runs in Python until :meth:`take` reads it.
"""

from rclpy.qos import QoSProfile, ReliabilityPolicy


class LatestMessage:
    """``LatestMessage(node, JointState, '/joint_states').take()`` -> the newest message or None.

    The helper node is named ``_<node>_latest`` (a leading underscore hides it from node
    listings, as ROS 2 does for hidden nodes).
    """

    def __init__(self, node, msg_type, topic, reliability=ReliabilityPolicy.RELIABLE):
        from rclpy.node import Node

        # use_global_arguments=False: a command-line remap of __node must not rename it
        self._node = Node(f'_{node.get_name()}_latest', namespace=node.get_namespace(),
                          context=node.context, start_parameter_services=False,
                          use_global_arguments=False, enable_rosout=False)
        qos = QoSProfile(depth=1, reliability=reliability)
        self._sub = self._node.create_subscription(msg_type, topic, lambda _msg: None, qos)
        self._last = None

    def take(self):
        """The newest message published so far (kept from earlier calls), or None."""
        sub = self._sub
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return self._last
            self._last = taken[0]

    def publisher_count(self):
        return self._sub.get_publisher_count() if hasattr(self._sub, 'get_publisher_count') \
            else self._node.count_publishers(self._sub.topic_name)

    def destroy(self):
        self._node.destroy_node()
