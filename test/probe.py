"""An in-test rclpy participant on an isolated domain: subscribe, record, publish.

The probe owns its own ``rclpy.Context`` (so several tests in one process never share one)
and spins it in a background thread through the project's executor helper.
"""

import os
import threading
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from robolab_ros.nodes.runtime import make_executor


class Probe:
    def __init__(self, domain_id, name='test_probe'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = make_executor(self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.received = {}
        self._run = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self._run and self.ctx.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def record(self, msg_type, topic, depth=1000, best_effort=False):
        """Keep every message on ``topic`` as (wall_time, msg) in ``self.received[topic]``."""
        self.received[topic] = []
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT
                         if best_effort else ReliabilityPolicy.RELIABLE)

        def cb(msg):
            with self.lock:
                self.received[topic].append((time.monotonic(), msg))
        self.node.create_subscription(msg_type, topic, cb, qos)

    def messages(self, topic):
        with self.lock:
            return [m for _, m in self.received[topic]]

    def clear(self, topic):
        with self.lock:
            self.received[topic] = []

    def publisher(self, msg_type, topic, depth=10):
        return self.node.create_publisher(msg_type, topic, depth)

    def wait_subscribers(self, pub, timeout=10.0):
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        return pub.get_subscription_count() > 0

    def close(self):
        self._run = False
        self.thread.join(2.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


class Launched:
    """``robolab launch ...`` as a subprocess in its own process group, output collected."""

    def __init__(self, args, env):
        import re
        import subprocess
        import sys
        self._re = re
        self.proc = subprocess.Popen([sys.executable, '-m', 'robolab_ros.cli', 'launch', *args],
                                     env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1,
                                     start_new_session=True)
        self.lines = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def output(self):
        return '\n'.join(self.lines)

    def pids(self):
        """{node: pid} from the launcher's ``started NODE pid=PID`` lines."""
        found = {}
        for line in list(self.lines):
            m = self._re.match(r'^started (\S+) pid=(\d+)$', line)
            if m:
                found[m.group(1)] = int(m.group(2))
        return found

    def wait_line(self, fragment, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(fragment in line for line in list(self.lines)):
                return True
            time.sleep(0.05)
        return False

    def interrupt(self, timeout=10.0):
        """SIGINT to the launcher (as Ctrl-C); returns its exit code (None if it hung)."""
        import signal
        import subprocess
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def kill(self):
        import signal
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        for pid in self.pids().values():
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
