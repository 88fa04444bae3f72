"""One way to run a graph from another process and look at it: the demo, the benchmarks and
the graph tests all use it.

A run is four steps:

1. ``Launched(['manipulator', '--set', ...], graph_env(domain))`` starts ``robolab launch``
   in a process group of its own on an isolated domain, and collects its output;
2. a :class:`Monitor` (its own rclpy context, spun in a thread) records topics and
   publishes goals on that domain;
3. :func:`drive` calls the scenario's step function until it says the run is done, the
   launch ends or the wall-time budget is spent;
4. :meth:`Launched.stop` ends the graph (SIGINT to the launcher, then SIGKILL of the
   group) and returns its exit code; evaluating the recorded messages is then a pure
   function of the data.

Processes are stopped by the group this module created, never by name.
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time

from robolab_ros.launch.domains import reserve_domain_id

__all__ = ['graph_env', 'reserve_domain_id', 'Monitor', 'Launched', 'drive', 'stamp',
           'start_process', 'stop_process', 'pid_alive']


def graph_env(domain_id, discovery_range='LOCALHOST', **extra):
    """The environment of an isolated graph: its own ``ROS_DOMAIN_ID``, discovery on this
    host only (unless the run is about networks), the project's fast-discovery DDS profile
    (as ``robolab launch`` gives its nodes), one BLAS thread, unbuffered output."""
    from robolab_ros.dds import apply_profile
    env = apply_profile(dict(os.environ))
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range,
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    env.update({k: str(v) for k, v in extra.items()})
    return env


def start_process(args, env, capture=True, **kw):
    """Start ``args`` (a list; ``python`` means this interpreter) in a process group of its
    own; with ``capture`` its output is a text pipe (:func:`stop_process` returns it)."""
    if args[0] == 'python':
        args = [sys.executable] + list(args[1:])
    out = subprocess.PIPE if capture else subprocess.DEVNULL
    return subprocess.Popen(args, env=env, start_new_session=True, stdout=out,
                            stderr=subprocess.STDOUT, text=True, **kw)


def stop_process(proc, timeout=5.0):
    """Stop the process group of ``proc``: SIGINT, then SIGTERM, then SIGKILL, each given
    ``timeout`` s. Returns (exit code, the output not read yet, '' without a pipe)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            continue
    out = proc.stdout.read() if proc.stdout else ''
    return proc.returncode, out


def pid_alive(pid):
    """True while process ``pid`` runs (a zombie, dead but not reaped, does not)."""
    try:
        os.kill(pid, 0)
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except (ProcessLookupError, FileNotFoundError):
        return False


def stamp(msg):
    """A stamped message's header time, s."""
    from robolab_ros.ros.conversions import seconds
    return seconds(msg.header.stamp)


class Monitor:
    """An rclpy participant of its own on ``domain_id``: record topics, publish, query the
    graph. Spun in a background thread; :meth:`close` ends it."""

    def __init__(self, domain_id, name='graph_monitor', discovery_range='LOCALHOST'):
        import rclpy

        from robolab_ros.ros.runtime import make_executor
        from robolab_ros.dds import apply_profile
        # the participant reads the discovery range and the DDS profile from this process's
        # environment: without the profile it would announce itself every 3 s only
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
        apply_profile()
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

    def record(self, msg_type, topic, depth=1000, best_effort=False, qos=None):
        """Keep every message on ``topic`` as (wall time, msg) in ``received[topic]``."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.received[topic] = []
        if qos is None:
            qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT
                             if best_effort else ReliabilityPolicy.RELIABLE)

        def cb(msg):
            with self.lock:
                self.received[topic].append((time.monotonic(), msg))
        self.node.create_subscription(msg_type, topic, cb, qos)

    def messages(self, topic):
        with self.lock:
            return [m for _, m in self.received[topic]]

    def timed(self, topic):
        """[(wall time of receipt, msg)] of a recorded topic."""
        with self.lock:
            return list(self.received[topic])

    def clear(self, topic):
        with self.lock:
            self.received[topic] = []

    def publisher(self, msg_type, topic, depth=10, qos=None):
        return self.node.create_publisher(msg_type, topic, qos if qos is not None else depth)

    def wait_subscribers(self, pub, timeout=10.0):
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        return pub.get_subscription_count() > 0

    def subscribed(self, topic, node_name):
        """True when the node named ``node_name`` subscribes to ``topic`` (by name: a bag
        recorder subscribes to every topic too)."""
        return any(i.node_name == node_name
                   for i in self.node.get_subscriptions_info_by_topic(topic))

    def close(self):
        self._run = False
        self.thread.join(2.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


class Launched:
    """``robolab launch ARGS`` in a process group of its own; its output is collected line by
    line (and written to ``log_path`` when given). ``prefix`` runs it under another command
    (``['ip', 'netns', 'exec', 'hostA']``: on another simulated host); ``command`` replaces
    ``robolab launch`` (any program whose output is read the same way)."""

    def __init__(self, args, env, log_path=None, prefix=(), command=None):
        command = command or [sys.executable, '-m', 'robolab_ros.cli', 'launch']
        self.proc = subprocess.Popen([*prefix, *command, *args],
                                     env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1,
                                     start_new_session=True)
        self.lines = []
        self.stamped = []    # (time.monotonic() at receipt, line), as ``lines``
        self.log = open(log_path, 'w') if log_path else None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            self.stamped.append((time.monotonic(), line.rstrip('\n')))
            self.lines.append(line.rstrip('\n'))
            if self.log:
                self.log.write(line)
                self.log.flush()

    def running(self):
        return self.proc.poll() is None

    def output(self):
        return '\n'.join(self.lines)

    def pids(self):
        """{node: pid} from the launcher's ``started NODE pid=PID`` lines."""
        found = {}
        for line in list(self.lines):
            m = re.match(r'^started (\S+) pid=(\d+)$', line)
            if m:
                found[m.group(1)] = int(m.group(2))
        return found

    def pid_history(self, node):
        """Every pid ``node`` was started with, in order (a respawned node has several)."""
        return [int(m.group(1)) for line in list(self.lines)
                if (m := re.match(rf'^started {re.escape(node)} pid=(\d+)$', line))]

    def line_time(self, fragment, nth=1):
        """``time.monotonic()`` when the ``nth`` line holding ``fragment`` arrived, or None."""
        hits = [t for t, line in list(self.stamped) if fragment in line]
        return hits[nth - 1] if len(hits) >= nth else None

    def wait_line(self, fragment, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(fragment in line for line in list(self.lines)):
                return True
            time.sleep(0.05)
        return False

    def wait(self, timeout):
        """The launcher's exit code, or None if it still runs after ``timeout`` s."""
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def interrupt(self, timeout=10.0):
        """SIGINT to the launcher (as Ctrl-C); its exit code (None if it hung)."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
        return self.wait(timeout)

    def stop(self, timeout=15.0):
        """End the run: SIGINT to the launcher, then SIGKILL of every group it left; returns
        the launcher's exit code (-9 when it had to be killed)."""
        code = self.interrupt(timeout)
        if code is None:
            self.kill()
            code = self.proc.wait()
        self.thread.join(2.0)
        if self.log:
            self.log.close()
            self.log = None
        return code

    def kill(self):
        for pgid in [self.proc.pid] + list(self.pids().values()):
            try:
                os.killpg(pgid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def drive(launched, step, timeout, period=0.02):
    """Call ``step()`` every ``period`` s until it returns True (the scenario is done), the
    launch ends, or ``timeout`` s of wall time pass. Returns True when ``step`` finished."""
    deadline = time.monotonic() + timeout
    while launched.running() and time.monotonic() < deadline:
        if step():
            return True
        time.sleep(period)
    return False
