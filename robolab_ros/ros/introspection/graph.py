"""The command-line tools' own DDS participant: a hidden node that looks at the ROS graph.

As ros2cli's ``DirectNode`` (no daemon here): each command starts one participant on the
environment's ``ROS_DOMAIN_ID`` / ``ROS_AUTOMATIC_DISCOVERY_RANGE`` with the project's Fast
DDS profile (``dds.py``: 100 ms announcements, so discovery takes ~0.1-0.5 s instead of up to
3 s), waits until the graph it sees stops changing, and answers from it. It works against any
ROS 2 Jazzy graph on the domain, not only robolab_ros nodes.

The node is named ``_robolab_cli_<pid>``: the leading underscore hides it from node lists, as
ros2cli's ``_ros2cli_<pid>`` is.
"""

import os
import signal
import threading
import time

from robolab_ros.dds import apply_profile
from robolab_ros.errors import InputError

SPIN_S = 0.05


class IntrospectionError(InputError):
    """What a command reports as its one error line (exit code 2)."""


def is_hidden_name(name):
    """True for ROS hidden names: any token of the name starts with '_'."""
    return any(token.startswith('_') for token in name.split('/') if token)


def full_node_name(name, namespace):
    return namespace.rstrip('/') + '/' + name


def absolute_node_name(name):
    """'/name' for 'name' (as ros2cli's get_absolute_node_name)."""
    return name if name.startswith('/') else '/' + name


class GraphNode:
    """``with GraphNode() as g:`` a hidden rclpy node in its own context, spun on demand.

    SIGINT and SIGTERM set :attr:`stop` (a ``threading.Event``), so a long-running verb
    (echo, hz, pub) ends between callbacks with exit code 0, as Ctrl-C ends ``ros2 topic``.
    """

    def __init__(self, name=None):
        apply_profile()  # before the participant is created
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.stop = threading.Event()
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, lambda *_: self.stop.set())
        self.node = rclpy.create_node(name or f'_robolab_cli_{os.getpid()}',
                                      context=self.context, start_parameter_services=False,
                                      enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.started = time.monotonic()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    # -- spinning --------------------------------------------------------------------------
    def running(self):
        return not self.stop.is_set() and self.context.ok()

    def spin(self, seconds):
        """Run callbacks for ``seconds`` (or until a stop signal)."""
        deadline = time.monotonic() + seconds
        while self.running() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(SPIN_S, max(deadline - time.monotonic(),
                                                                0.0)))

    def spin_until(self, pred, timeout):
        """Spin until ``pred()`` is truthy or ``timeout`` s pass; return ``pred()``."""
        deadline = time.monotonic() + timeout
        while self.running() and not pred() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=SPIN_S)
        return pred()

    def _graph_snapshot(self):
        n = self.node
        return (sorted(n.get_node_names_and_namespaces()),
                sorted((t, tuple(ty)) for t, ty in n.get_topic_names_and_types()),
                sorted((t, tuple(ty)) for t, ty in n.get_service_names_and_types()))

    def settle(self, min_s=0.5, quiet_s=0.3, max_s=5.0):
        """Wait for discovery: at least ``min_s`` after start, then until the graph has not
        changed for ``quiet_s`` (endpoints trickle in after their participant), at most
        ``max_s``. While no other node has appeared yet it keeps waiting (up to ``max_s``):
        on a loaded machine the first participant can take more than a second to show."""
        deadline = self.started + max_s
        last, since = None, time.monotonic()
        own = self.node.get_name()
        while self.running() and time.monotonic() < deadline:
            snap = self._graph_snapshot()
            now = time.monotonic()
            if snap != last:
                last, since = snap, now
            elif now - self.started >= min_s and now - since >= quiet_s and \
                    any(name != own for name, _ in snap[0]):
                return
            self.executor.spin_once(timeout_sec=SPIN_S)

    # -- the graph -------------------------------------------------------------------------
    def topics(self, include_hidden=False):
        """[(name, [types])] sorted by name."""
        return sorted((t, list(ty)) for t, ty in self.node.get_topic_names_and_types()
                      if include_hidden or not is_hidden_name(t))

    def expand(self, topic):
        """The full name of ``topic`` ('chatter' -> '/chatter'), or IntrospectionError."""
        from rclpy.expand_topic_name import expand_topic_name
        from rclpy.validate_full_topic_name import validate_full_topic_name

        try:
            name = expand_topic_name(topic, self.node.get_name(), self.node.get_namespace())
            validate_full_topic_name(name)
        except Exception as exc:  # noqa: BLE001 - rclpy raises several kinds for bad names
            raise IntrospectionError(f'invalid topic name {topic!r}: {exc}') from None
        return name

    def topic_types(self, topic, wait=2.0):
        """(full name, types) of ``topic``, waiting up to ``wait`` s for it to be discovered;
        an unknown topic raises IntrospectionError listing the known ones."""
        name = self.expand(topic)

        def found():
            return dict(self.node.get_topic_names_and_types()).get(name)
        types = self.spin_until(found, wait)
        if not types:
            known = ', '.join(t for t, _ in self.topics()) or 'none'
            raise IntrospectionError(f'unknown topic {name!r}; known topics: {known}')
        return name, list(types)

    def nodes(self, include_hidden=False):
        """Sorted full names of the nodes on the domain."""
        return sorted(full_node_name(n, ns)
                      for n, ns in self.node.get_node_names_and_namespaces()
                      if include_hidden or not n.startswith('_'))

    def find_node(self, name, wait=2.0):
        """(name, namespace) of node ``name``, waiting up to ``wait`` s; else an error that
        lists the known nodes."""
        full = absolute_node_name(name)

        def found():
            for n, ns in self.node.get_node_names_and_namespaces():
                if full_node_name(n, ns) == full:
                    return n, ns
            return None
        hit = self.spin_until(found, wait)
        if hit is None:
            raise IntrospectionError(f'node {full!r} not found; known nodes: '
                                     f'{", ".join(self.nodes()) or "none"}')
        return hit

    def call(self, srv_type, service, request, timeout=5.0):
        """Call ``service`` and return the response, or raise IntrospectionError."""
        client = self.node.create_client(srv_type, service)
        try:
            if not self.spin_until(client.service_is_ready, timeout):
                raise IntrospectionError(f'service {service!r} is not available '
                                         f'(waited {timeout:g} s)')
            future = client.call_async(request)
            self.spin_until(future.done, timeout)
            if not future.done():
                raise IntrospectionError(f'service {service!r} did not answer in {timeout:g} s')
            if future.exception() is not None:
                raise IntrospectionError(f'service {service!r} failed: {future.exception()}')
            return future.result()
        finally:
            self.node.destroy_client(client)
