"""The one place that decides how every node spins (DESIGN.md, "Facts measured").

EventsExecutor measured best here (p50 0.27 ms vs 0.34 ms, 4-5x less CPU than
SingleThreadedExecutor), but in this rclpy build its ``spin()`` with no timeout busy-loops,
runs no callbacks and ignores SIGTERM; ``spin_once(timeout_sec=...)`` in a loop works. Change
the executor here and every node follows.
"""

import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from robolab_ros.errors import InputError

try:
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover - older rclpy
    from rclpy.executors import SingleThreadedExecutor as _Executor

SPIN_TIMEOUT_S = 0.1


def preload_type_support():
    """Load, with this module, the type support rclpy otherwise loads inside the first
    ``create_node`` of a process: its parameter and type-description services' and the
    messages every node uses (rosidl_generator_py pulls in rosidl_parser and lark on the
    way, ~70 modules). Measured here: node + subscription creation ~75-110 ms of CPU
    without, 15-20 ms with, so a new subscriber matches and gets its first message that
    much sooner after its node is created (issue 12); the process pays the same once, at
    import."""
    from rcl_interfaces import msg as rcl_msg, srv as rcl_srv
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from type_description_interfaces.srv import GetTypeDescription

    for cls in (rcl_srv.DescribeParameters, rcl_srv.GetParameterTypes, rcl_srv.GetParameters,
                rcl_srv.ListParameters, rcl_srv.SetParameters, rcl_srv.SetParametersAtomically,
                GetTypeDescription, rcl_msg.ParameterEvent, rcl_msg.Log, Clock, JointState):
        cls.__class__.__import_type_support__()


preload_type_support()


def _guard_clock_callback():
    """Make rclpy's TimeSource drop a /clock message it cannot hold instead of raising.

    ``Time.from_msg`` raises ValueError for a negative ``sec`` (or a ``nanosec`` of 1e9 or
    more): inside rclpy's own /clock callback that exception ended every node on sim time
    (the fuzz of issue 19, a /clock with sec = -2**31). Patched once, at import, before any
    node subscribes; a dropped message leaves the clock at its last valid time, with one
    warning a second on stderr."""
    from rclpy.time_source import TimeSource

    original = TimeSource.clock_callback
    if getattr(original, '_robolab_guarded', False):
        return
    last_warning = [0.0]

    def clock_callback(self, msg):
        c = msg.clock
        if c.sec < 0 or not 0 <= c.nanosec < 1_000_000_000:
            now = time.monotonic()
            if now - last_warning[0] >= 1.0:
                last_warning[0] = now
                print(f'dropped /clock: sec {c.sec}, nanosec {c.nanosec} is not a time '
                      '(sec must be >= 0, nanosec in [0, 1e9)); the clock stays where it was',
                      file=sys.stderr, flush=True)
            return
        original(self, msg)

    clock_callback._robolab_guarded = True
    TimeSource.clock_callback = clock_callback


_guard_clock_callback()

# Set by SIGINT/SIGTERM (see run_node): loops end between callbacks, then the context is
# shut down, so no callback ever publishes into a dead context.
_STOP = threading.Event()


def running(context):
    """True until shutdown or a stop signal: the condition of every spin or stepping loop."""
    return rclpy.ok(context=context) and not _STOP.is_set()


def make_executor(context=None):
    """A new executor of the measured-best kind."""
    return _Executor(context=context) if context is not None else _Executor()


def spin(node, executor=None):
    """Spin ``node`` until shutdown, with the EventsExecutor timeout trap handled."""
    executor = executor or make_executor(node.context)
    executor.add_node(node)
    while running(node.context):
        try:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        except Exception:
            if running(node.context):
                raise
            return  # a callback interrupted by shutdown (Ctrl-C) is not an error


def run_node(node_factory, args=None, spin_fn=spin):
    """``main`` of every node, as on Jazzy (demo_nodes_py ``talker.py``).

    ``spin_fn(node)`` runs until shutdown (default :func:`spin`; a plant passes its own
    stepping loop, ending when :func:`running` turns false). SIGINT and SIGTERM only set a
    stop flag; the loop ends between callbacks and the context is shut down after it (rclpy's
    own SIGINT handler would raise KeyboardInterrupt inside whichever callback runs, and an
    early shutdown makes a running callback's publish fail: both logged as FATAL), so Ctrl-C
    is a clean exit 0. A parameter that fails validation stops the node with
    one line and exit code 2. A callback exception propagates and the process exits
    non-zero, never 0.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: _STOP.set())
    node = None
    code = 0
    try:
        node = node_factory()
        apply_thread_priority(node)
        spin_fn(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InputError, ParameterException, InvalidParameterTypeException) as exc:
        print(f'{getattr(node_factory, "__name__", "node")}: {exc}', file=sys.stderr, flush=True)
        code = 2
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except Exception:
        if not _STOP.is_set():
            raise
        # stopped while still starting up: a clean exit
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def apply_thread_priority(node):
    """ros2_control's ``thread_priority`` convention: a node that declares the parameter with
    a value in 1..99 runs its process (every thread, DDS's included; threads started later
    inherit it) under SCHED_FIFO at that priority (real-time scheduling:
    it preempts every normal process when a message wakes it); 0 leaves normal scheduling.
    Where the system does not permit it, one warning says so and the node runs on."""
    if not node.has_parameter('thread_priority'):
        return
    prio = node.get_parameter('thread_priority').value
    if not prio:
        return
    if node.has_parameter('lockstep') and node.get_parameter('lockstep').value:
        # a lock-step plant steps as fast as its controllers answer: under SCHED_FIFO that
        # loop would starve every normal process of the machine
        node.get_logger().info(f'thread_priority {prio} not applied: lock-step runs as fast '
                               'as it can, not in real time')
        return
    try:
        # every thread of the process, not only this one: Fast DDS's receive threads take a
        # message first and wake this one (measured side by side at load 8, endpoint force
        # mode: answered 0.91-0.94 with the main thread alone, 0.98-0.995 with all threads)
        for tid in os.listdir('/proc/self/task'):
            try:
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(prio))
            except ProcessLookupError:
                pass                          # a thread that ended meanwhile
    except OSError as exc:
        node.get_logger().warn(f'thread_priority {prio}: SCHED_FIFO not permitted ({exc}); '
                               'running with normal scheduling')
        return
    node.get_logger().info(f'SCHED_FIFO priority {prio}')


def main_exit(code):
    """Exit the process with ``code`` (console_scripts entry points call this)."""
    sys.exit(code)
