"""``/diagnostics`` of every node, after ROS's diagnostic_updater (INTERFACES.md, "Diagnostics").

Each node owns one :class:`NodeDiagnostics`. On its hot path the node only counts and times
(:meth:`RateCounter.count`, :class:`TickTimer` — a few hundred nanoseconds, no allocation);
once per second of wall time the updater turns the counts into one
``diagnostic_msgs/DiagnosticStatus`` (``name`` = the node's name, level OK / WARN / ERROR, a
one-line message) with key-values: input and output rates in Hz, tick compute time p50/p99 in
µs, late or skipped ticks, dropped inputs by reason, and whatever the node adds.

The summary a launcher prints at the end of a run is :func:`summary_line` of the last status
of each node.
"""

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.qos import DIAGNOSTICS_QOS
from robolab_ros.ros.topics import DIAGNOSTICS

OK, WARN, ERROR = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', DiagnosticStatus.STALE: 'STALE'}
PERIOD_S = 1.0


class RateCounter:
    """Events per second of wall time over the last diagnostics period."""

    def __init__(self):
        self.n = 0
        self.total = 0

    def count(self, k=1):
        self.n += k

    def take(self, seconds):
        rate = self.n / seconds if seconds > 0 else 0.0
        self.total += self.n
        self.n = 0
        return rate


class TickTimer:
    """Compute time of a callback: ``t0 = timer.start()`` ... ``timer.stop(t0)``; p50/p99 of the
    last period in µs (a fixed ring of samples, no allocation per tick)."""

    def __init__(self, capacity=4096):
        self._ns = np.zeros(capacity, dtype=np.int64)
        self._k = 0

    @staticmethod
    def start():
        return time.perf_counter_ns()

    def stop(self, t0):
        self._ns[self._k % self._ns.size] = time.perf_counter_ns() - t0
        self._k += 1

    def take(self):
        """(p50, p99) in µs of the samples since the last call, or None without samples."""
        n = min(self._k, self._ns.size)
        self._k = 0
        if n == 0:
            return None
        p50, p99 = np.percentile(self._ns[:n], (50, 99)) / 1e3
        return float(p50), float(p99)


class NodeDiagnostics:
    """The diagnostics of one node, published on ``/diagnostics`` once per wall second.

    Parameters
    ----------
    node : rclpy.node.Node
    report : callable() -> (level, message, dict) or None, optional
        Called once per period for the node's own verdict and key-values (numbers are
        formatted with ``:.4g``). Without it the level is OK and the message ``running``.
    timer : bool
        Publish from a wall-clock timer of the node (default). A node that does not spin an
        executor all the time (a plant's stepping loop) passes False and calls
        :meth:`maybe_publish` itself.
    """

    def __init__(self, node, report=None, timer=True):
        self.node = node
        self.report = report
        self.rates = {}
        self.timers = {}
        self.counts = {}
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._last = time.monotonic()
        self.last_status = None
        if timer:
            node.create_timer(PERIOD_S, self.publish,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- what nodes record -----------------------------------------------------------------
    def rate(self, name):
        """The counter reported as ``NAME rate (Hz)``."""
        return self.rates.setdefault(name, RateCounter())

    def tick_timer(self, name='tick'):
        """The timer reported as ``NAME p50 (us)`` and ``NAME p99 (us)``."""
        return self.timers.setdefault(name, TickTimer())

    def add(self, name, k=1):
        """Count an event (a late tick, a dropped input and why): ``NAME`` = the total so far."""
        self.counts[name] = self.counts.get(name, 0) + k

    # -- publishing ------------------------------------------------------------------------
    def maybe_publish(self, now=None):
        now = time.monotonic() if now is None else now
        if now - self._last >= PERIOD_S:
            self.publish()

    def publish(self):
        now = time.monotonic()
        seconds, self._last = now - self._last, now
        values = {}
        for name, counter in self.rates.items():
            values[f'{name} rate (Hz)'] = counter.take(seconds)
        for name, timer in self.timers.items():
            taken = timer.take()
            if taken is not None:
                values[f'{name} p50 (us)'], values[f'{name} p99 (us)'] = taken
        values.update(self.counts)
        level, message = OK, 'running'
        if self.report is not None:
            verdict = self.report()
            if verdict is not None:
                level, message, extra = verdict
                values.update(extra)
        status = DiagnosticStatus(level=level, name=self.node.get_name(), message=message,
                                  hardware_id=self.node.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.last_status = status
        self.pub.publish(msg)


def _fmt(v):
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f'{float(v):.4g}'
    return str(v)


def summary_line(status):
    """One line of a DiagnosticStatus: ``NODE LEVEL: message (key value, ...)``."""
    level = LEVEL_NAMES.get(status.level, str(status.level))
    kv = ', '.join(f'{v.key} {v.value}' for v in status.values)
    return f'{status.name} {level}: {status.message}' + (f' ({kv})' if kv else '')


class InputGaps:
    """Notices when a controller misses inputs: the interval between the stamps of the states
    it acts on, against the publisher's period.

    The period is the median of the last :attr:`WINDOW` intervals (the shortest one until
    there are that many): a driver that stamps with its wall clock jitters by a millisecond
    or more, and its shortest interval is far below its period. A state counts as skipped
    once the interval holds another period and a quarter.

    ``update(dt)`` returns the number of states skipped before this one (0 when on time);
    the total is the ``skipped NAME`` count of the node's diagnostics, and a throttled warning
    says so, so a controller never falls behind silently.

    States that go back in time (:meth:`went_back`) are ignored, unless they keep coming: a
    clock reset, or a single state stamped in the future (the fuzz's; a driver's bad stamp)
    that would otherwise make every later state look old and stop the controller for good.
    """

    WINDOW = 64
    BACK_RUN = 10     # states in a run that went back before the clock is re-anchored

    def __init__(self, diagnostics, logger, name='joint states'):
        self.diag = diagnostics
        self.logger = logger
        self.name = name
        self.period = None
        self.skipped_recent = 0
        self._next_warning = 0.0
        self._window = []
        self._median_known = False
        self._throttle = KindThrottle(1.0)
        self._run = None          # (stamp left behind, first, latest, count) of a run back

    def _estimate(self, dt):
        window = self._window
        window.append(dt)
        if len(window) == self.WINDOW:
            self.period = sorted(window)[self.WINDOW // 2]
            self._median_known = True
            window.clear()
        elif not self._median_known and (self.period is None or dt < self.period):
            self.period = dt

    def gap(self, dt, max_gap):
        """``(pause, dt_law)`` for an interval ``dt`` longer than ``max_gap`` s: the inputs
        stopped (a cut link, a stalled driver) and the plant held, so the trajectory's clock
        pauses by the gap less one period and the law steps one period (the motion resumes
        where it was, without the jump a 2 s step would make); else ``(0, dt)``. Counted
        and said once per gap."""
        if dt <= max_gap or self.period is None:
            return 0.0, dt
        self.diag.add(f'{self.name} gaps (trajectory paused)')
        self._throttle(self.logger.warn, f'no {self.name} for {dt:.3f} s (max_input_gap '
                       f'{max_gap:g} s): the plant held; the motion resumes where it was')
        return dt - self.period, self.period

    def went_back(self, t, last, max_gap):
        """A state stamped ``t`` s before ``last``, the latest acted on (a repeat, ``t ==
        last``, is not one). Such states are ignored; True once a run of them -- at least
        :attr:`BACK_RUN`, stamps increasing, with no state after ``last`` in between -- has
        advanced by ``max_gap`` s: the clock was reset, or ``last`` was stamped ahead of the
        clock (one bad stamp). The caller then re-anchors on ``t`` (acts on it as on a first
        state, its trajectory given up); counted as ``NAME clock re-anchored`` and said in a
        throttled warning. A stale copy among newer states never gets that far: each newer
        state ends the run."""
        if not t < last:
            return False
        run = self._run
        if run is None or run[0] != last or t <= run[2]:
            self._run = (last, t, t, 1)
            return False
        n = run[3] + 1
        if n < self.BACK_RUN or t - run[1] < max_gap:
            self._run = (last, run[1], t, n)
            return False
        self._run = None
        self.diag.add(f'{self.name} clock re-anchored')
        self._throttle(self.logger.warn, f'{self.name} went back in time: {n} states from '
                       f'{run[1]:.3f} s to {t:.3f} s, all before the one acted on last '
                       f'({last:.3f} s): the clock was reset or that state was stamped ahead; '
                       f'acting on the new time (any trajectory is given up, holding)')
        return True

    def update(self, dt):
        self._estimate(dt)
        skipped = int(dt / self.period + 0.25) - 1
        if skipped > 0:
            self.diag.add(f'skipped {self.name}', skipped)
            self.skipped_recent += skipped
            now = time.monotonic()
            if now >= self._next_warning:
                # throttled here: rclpy's own throttle inspects the call stack on every call
                self.logger.warn(f'skipped {self.skipped_recent} {self.name} since the last '
                                 f'warning (the latest came {dt * 1e3:.1f} ms after the one '
                                 f'before; period {self.period * 1e3:.1f} ms): falling behind '
                                 'or losing inputs')
                self.skipped_recent = 0
                self._next_warning = now + 1.0
        return max(skipped, 0)
