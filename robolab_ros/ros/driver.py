"""A joint-level driver behind the forward command controller topics: the contract's safety
rules written once (INTERFACES.md), for a vendor SDK, the mock plant and any stand-in.

What a driver does, as ros2_control's joint_state_broadcaster and forward_command_controller
do on a real arm:

- publishes ``/joint_states`` (names in ``joints`` order, position, velocity, effort) at
  ``publish_rate`` Hz, stamped with :meth:`JointDriver.now_ns`;
- takes the commands of its ``command_interface`` (std_msgs/Float64MultiArray, one value per
  joint) and hands every valid one to :meth:`JointDriver.write`; a command with NaN/inf or
  the wrong length is dropped with one warning a second, naming the value, and the last
  valid command stays (:class:`CommandGuard`);
- keeps every command inside the URDF limits of ``robot_description``
  (:class:`JointEnvelope`, as ros2_control's joint_limits do): clipped to the position,
  velocity or effort limits with one warning a second naming the joint, the field and the
  value; a position command more than ``max_position_step`` from the measured position is
  refused (the last valid command stays); velocity and effort commands are limited every
  period by the measured state so that no joint runs through a position limit;
- after ``command_timeout`` s without a valid command it calls :meth:`JointDriver.hold` once
  (the arm holds where it is) and stays there until the next valid command;
- publishes its status on ``/diagnostics`` at 1 Hz: rates, dropped, refused and clipped
  commands, holding.

A subclass implements three calls for its SDK: ``read() -> (q, qd, effort)`` in ``joints``
order, ``write(command)`` and ``hold()``. ``sim_nodes/mock_plant.py`` (ideal integration)
and ``sim_nodes/example_driver.py`` (a made-up vendor SDK, the template) are two.
"""

import math
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.errors import InputError
from robolab_ros.ros.cdr import JointStateWriter, read_float64_array
from robolab_ros.ros.diagnostics import OK, WARN, NodeDiagnostics
from robolab_ros.ros.params import (Param, ParameterError, declare_all, one_of,
                                    positive, priority)
from robolab_ros.ros.topics import COMMAND_TOPICS, JOINT_STATES
from robolab_ros.robots import IIWA_JOINTS

PARAMETERS = {
    'joints': Param(list(IIWA_JOINTS), 'joint names; order of /joint_states and commands'),
    'publish_rate': Param(500.0, '/joint_states rate, Hz', positive),
    'command_interface': Param('position', 'which command topic the driver obeys',
                               one_of('position', 'velocity', 'effort')),
    'command_timeout': Param(0.5, 's without a valid command before holding', positive,
                             live=True),
    'thread_priority': Param(0, 'SCHED_FIFO priority of the process, 1..99 (ros2_control '
                             "convention); 0 = normal scheduling", priority),
    'robot_description': Param('iiwa', "URDF whose <limit>s bound the commands: 'iiwa', "
                               "'planar_2dof' or a file path"),
    'max_position_step': Param(0.5, 'position interface: a command farther than this from '
                               'the measured position is refused (rad)', positive),
}


def absent_subscribers(present, wanted):
    """The names of ``wanted`` (a trailing '*' is a prefix) with no node in ``present`` (the
    node names subscribing to a topic; a node's hidden ``_NAME_latest`` helper counts for
    NAME, :mod:`robolab_ros.ros.latest`)."""
    present = list(present)
    present += [n[1:-len('_latest')] for n in present
                if n.startswith('_') and n.endswith('_latest')]
    return [n for n in wanted if n and
            not any(p == n or (n.endswith('*') and p.startswith(n[:-1])) for p in present)]


def missing_subscribers(node, publisher, wanted):
    """The nodes of ``wanted`` that do not subscribe to /joint_states yet;
    ``['(discovered, not matched yet)']`` while they are all seen but ``publisher`` has not
    matched them all."""
    wanted = [n for n in wanted if n]
    missing = absent_subscribers(
        (i.node_name for i in node.get_subscriptions_info_by_topic(JOINT_STATES)), wanted)
    if not missing and publisher.get_subscription_count() < len(wanted):
        missing = ['(discovered, not matched yet)']
    return missing


def wait_until_ready(node, executor, keep_going=lambda: True, ack_timeout=2.0):
    """INTERFACES.md "Start of a graph", for a simulated plant: hold sim time at 0 until every
    node of ``node.p.ready_subscribers`` has subscribed to /joint_states, or
    ``node.p.ready_timeout`` s of wall time passed. ``node`` has ``js_pub``,
    ``publish_state()`` (the state at t = 0) and ``publish_clock()``."""
    from rclpy.duration import Duration

    from robolab_ros.ros.runtime import running
    p = node.p
    if not any(p.ready_subscribers):
        return
    log = node.get_logger()
    t_start = time.monotonic()
    deadline = t_start + p.ready_timeout
    while running(node.context) and keep_going():
        missing = missing_subscribers(node, node.js_pub, p.ready_subscribers)
        if not missing:
            # The plant sees its own side of each match; a reader takes data only once it
            # has matched the plant's writer too, which can come later (a recorder lost the
            # first states without this). The state at t = 0, acknowledged by every reliable
            # reader, proves both sides.
            node.publish_state()
            if not node.js_pub.wait_for_all_acked(Duration(seconds=ack_timeout)):
                log.warn('not every /joint_states subscriber acknowledged the state at t = 0 '
                         f'within {ack_timeout} s')
            log.info(f'graph ready after {time.monotonic() - t_start:.2f} s of wall time: sim '
                     'time starts')
            return
        if time.monotonic() > deadline:
            log.warn(f'graph not ready after {p.ready_timeout} s: no /joint_states '
                     f'subscription from {missing}; starting anyway')
            return
        node.publish_clock()
        # a fixed 20 ms wall period: spin_once returns at every event (and a plant may run
        # under SCHED_FIFO), so waiting on it alone made this loop a busy one that starved the
        # nodes still starting (8711 /clock messages in 20 s, seen)
        executor.spin_once(timeout_sec=0.0)
        time.sleep(0.02)


# -- the safety envelope ---------------------------------------------------------------------

UNITS = {'position': 'rad', 'velocity': 'rad/s', 'effort': 'N m'}


def urdf_limits(urdf, joints):
    """(lower, upper, velocity, effort) arrays of ``joints`` (in that order) from the URDF
    file ``urdf``: inf where the URDF has no limit (a continuous joint's position; a velocity
    or effort of 0, which ros2_control's joint_limits_urdf also reads as none)."""
    from robolab_ros.driver_check import urdf_joints
    found = urdf_joints(urdf)
    missing = [j for j in joints if j not in found]
    if missing:
        raise ParameterError(f"parameter 'joints': {missing} not movable joints of {urdf}; "
                             f'it has {sorted(found)}')
    lim = [found[j] for j in joints]
    return tuple(np.array([getattr(x, f) for x in lim], dtype=float)
                 for f in ('lower', 'upper', 'velocity', 'effort'))


class JointEnvelope:
    """The safety envelope of joint commands (issue 19): whatever sends them, the joints stay
    inside their URDF limits. No ROS; one instance per command interface.

    Per command (:meth:`saturate`, :meth:`refuse_step`; precomputed arrays, no loop over the
    joints), as ros2_control's joint_limits (JointSaturationLimiter) saturate a command:

    - clipped to the limits of its field: positions to [lower, upper], velocities to
      +-velocity, efforts to +-effort; :attr:`note` names the joint, field and value;
    - position interface: a command farther than ``max_position_step`` rad from the measured
      position (after the clip) is refused (the caller holds its last valid command).

    With the measured state, every period (:meth:`limit`), as ros2_control's limiters use the
    actual position:

    - velocity: into the band that stops each joint at its position limits,
      v_hi = min(velocity, (upper - q) / (h dt), sqrt(2 a (upper - q))) and v_lo likewise
      (a = ``deceleration`` per joint, rad/s^2, h = ``horizon`` periods; a = inf, h = 1:
      ros2_control's (upper - q) / dt); past a limit v_hi < 0 drives the joint back (the
      band aims ``margin`` rad inside the limits, as soft limits lie inside the hard ones);
    - effort: with ``brake_gain`` k (N m s/rad per joint), JointSoftLimiter's rule in the
      braking zone (where the band above is below the velocity limit: within the stopping
      distance of a limit): k (v_lo - v) <= tau <= k (v_hi - v), clamped to +-effort -- a
      brake that lands the joint on its limit; without it JointSaturationLimiter's rule: no
      effort outward at or past a position limit, or beyond the velocity limit.

    :meth:`quiet_periods` says for how many periods of ``dt`` no joint can reach its braking
    zone (at its velocity limit), so a plant need not read its state every step far from
    the limits.
    """

    def __init__(self, names, lower, upper, velocity, effort, interface,
                 max_position_step=math.inf, deceleration=None, brake_gain=None,
                 horizon=1.0, margin=0.0):
        if interface not in UNITS:
            raise ParameterError(f"parameter 'command_interface' = {interface!r}; allowed: "
                                 f'{sorted(UNITS)}')
        n = len(names)
        self.names = list(names)

        def arr(v, fill):
            a = np.full(n, fill, dtype=float) if v is None else np.array(v, dtype=float)
            if a.shape != (n,):
                raise ParameterError(f'joint limits: {a.size} values for {n} joints')
            return a
        self.lower, self.upper = arr(lower, -math.inf), arr(upper, math.inf)
        v, e = arr(velocity, math.inf), arr(effort, math.inf)
        self.velocity = np.where(v > 0, v, math.inf)
        self.effort = np.where(e > 0, e, math.inf)
        self.interface, self.unit = interface, UNITS[interface]
        self.lo, self.hi = {'position': (self.lower, self.upper),
                            'velocity': (-self.velocity, self.velocity),
                            'effort': (-self.effort, self.effort)}[interface]
        if not (max_position_step > 0):
            raise ParameterError(f"parameter 'max_position_step' = {max_position_step}; "
                                 'allowed: > 0 rad (.inf: no step check)')
        self.max_step = float(max_position_step) if interface == 'position' else math.inf
        self.deceleration = arr(deceleration, math.inf)
        # 2 a, finite (1e300 for none): sqrt(2 a d) is 0 at d = 0, never inf * 0 = NaN
        self._a2 = np.minimum(2.0 * self.deceleration, 1e300)
        self.brake_gain = None if brake_gain is None else arr(brake_gain, 0.0)
        self.horizon = float(horizon)
        self.margin = float(margin)
        with np.errstate(invalid='ignore', divide='ignore'):
            zone = self.velocity ** 2 / (2.0 * self.deceleration)
        # stopping distance from the velocity limit (0 when either is unlimited)
        self.stop_distance = np.where(np.isfinite(zone), zone, 0.0)
        self.note = None
        self._dt = None
        # inside(): |x - mid| <= half is False for NaN and +-inf too (half is finite)
        lo = np.where(np.isfinite(self.lo), self.lo, -1e300)
        hi = np.where(np.isfinite(self.hi), self.hi, 1e300)
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)

    # -- per command -----------------------------------------------------------------------
    def inside(self, command):
        """True when every value of ``command`` is finite and within the limits of its field
        (the common case, in one pass)."""
        return bool((np.abs(command - self._mid) <= self._half).all())

    def saturate(self, command):
        """``command`` clipped to the limits of its field; :attr:`note` says what was clipped
        (None: nothing)."""
        out = np.minimum(np.maximum(command, self.lo), self.hi)
        self.note = None if not (out != command).any() else self._note(command, out)
        return out

    def _note(self, command, out):
        k = int(np.argmax(np.abs(out - command)))
        more = int(np.count_nonzero(out != command)) - 1
        side = 'upper' if command[k] > out[k] else 'lower'
        return (f'{self.interface} command of {self.names[k]} = {command[k]:.6g} {self.unit} '
                f'clipped to its {side} limit {out[k]:.6g} {self.unit}'
                + (f' (and {more} more joints)' if more > 0 else ''))

    def refuse_step(self, command, q):
        """Position interface: None when every joint of ``command`` is within
        ``max_position_step`` of the measured ``q``, else the reason it is refused."""
        if q is None or self.max_step == math.inf:
            return None
        d = np.abs(command - q)
        if not d.max() > self.max_step:
            return None
        k = int(np.argmax(d))
        return (f'position command of {self.names[k]} = {command[k]:.6g} rad is {d[k]:.4g} '
                f'rad from its measured position {q[k]:.6g} rad, more than max_position_step '
                f'{self.max_step:g} rad')

    # -- with the measured state -----------------------------------------------------------
    # Both sides of every joint at once, as 2n vectors [upper side; lower side] (q -> -q on
    # the lower side), so that a check costs a dozen numpy calls, not one per joint.
    def _stacked(self, dt):
        if dt != self._dt:
            big = 1e300                     # finite stand-in for "no limit": no inf * 0
            t = self.horizon * dt
            vel = np.minimum(self.velocity, big)
            self._dt, self._inv_t = dt, 1.0 / t
            self._bounds = np.minimum(np.concatenate((self.upper - self.margin,
                                                      -(self.lower + self.margin))), big)
            self._vel2 = np.tile(vel, 2)
            self._a2x = np.tile(self._a2, 2)
            self._reach2 = np.tile(self.stop_distance + vel * t, 2)
            self._inv_run2 = 1.0 / (self._vel2 * dt)        # periods per rad at the limit
            self._e2 = np.tile(np.minimum(self.effort, big), 2)
            self._k2 = None if self.brake_gain is None else np.tile(self.brake_gain, 2)
        return self

    def _band(self, q, dt):
        """(d, band): distances to the (soft) limits and the speed allowed towards each,
        [upper side; lower side]."""
        s = self._stacked(dt)
        d = s._bounds - np.concatenate((q, -q))
        band = np.minimum(np.minimum(s._vel2, d * s._inv_t),
                          np.sqrt(s._a2x * np.maximum(d, 0.0)))
        return d, band

    def velocity_band(self, q, dt):
        """(v_lo, v_hi), rad/s: the velocities that stop each joint at its limits (above)."""
        n = len(self.names)
        band = self._band(q, dt)[1]
        return -band[n:], band[:n]

    def _quiet(self, d):
        periods = float(((d - self._reach2) * self._inv_run2).min())
        return int(min(periods, 1e9)) if periods > 0 else 0

    def quiet_periods(self, q, dt):
        """How many periods of ``dt`` pass before any joint, at its velocity limit, can enter
        its braking zone (0: one is in it)."""
        return self._quiet(self._band(q, dt)[0])

    def limit(self, command, q, v, dt):
        """The command of a velocity or effort interface with the state-dependent rules
        (above) applied, for the coming period ``dt`` s; position commands unchanged."""
        return self.limit_and_quiet(command, q, v, dt)[0]

    def limit_and_quiet(self, command, q, v, dt):
        """(:meth:`limit`, :meth:`quiet_periods`) in one pass."""
        if self.interface == 'position':
            return command, 0
        n = len(self.names)
        d, band = self._band(q, dt)
        quiet = self._quiet(d)
        if self.interface == 'velocity':
            return np.minimum(np.maximum(command, -band[n:]), band[:n]), quiet
        if self._k2 is None:                 # JointSaturationLimiter's rule
            hi = np.where(((q >= self.upper) & (v >= 0)) | (v > self.velocity), 0.0, self.effort)
            lo = np.where(((q <= self.lower) & (v <= 0)) | (v < -self.velocity), 0.0,
                          -self.effort)
            return np.minimum(np.maximum(command, lo), hi), quiet
        # JointSoftLimiter's rule where the band binds (below the velocity limit): the effort
        # towards a limit at most k (band - speed towards it); elsewhere the static clip
        e2 = self._e2
        r = np.minimum(np.maximum(self._k2 * (band - np.concatenate((v, -v))), -e2), e2)
        r = np.where(band < self._vel2, r, e2)
        return np.minimum(np.maximum(command, -r[n:]), r[:n]), quiet


class CommandGuard:
    """The contract's rules for commands, without ROS: ``check(data, now, q)`` -> the command
    as a float array, or None (dropped: :attr:`reason` says why, :attr:`kind` is
    'malformed' or 'refused'); ``timed_out(now)`` -> True once when ``timeout`` s passed since
    the last valid command (or since the start).

    With an ``envelope`` (:class:`JointEnvelope`) a well-formed command is also clipped to the
    limits (accepted; :attr:`clipped` is the note, else None) and, on the position interface,
    refused when it jumps more than ``max_position_step`` from the measured position ``q``.
    A refused command is not valid: it does not reset the timeout. :meth:`counts` are the
    totals for /diagnostics."""

    def __init__(self, n, timeout, now=0.0, envelope=None):
        self.n = n
        self.timeout = timeout
        self.envelope = envelope
        self.last_valid = now
        self.holding = True           # until the first valid command
        self._told = True             # the start counts as held: no timeout before it
        self.reason = self.kind = self.clipped = None
        self.n_malformed = self.n_refused = self.n_clipped = 0

    def check(self, data, now, q=None):
        data = np.asarray(data, dtype=float)
        if data.shape != (self.n,):
            self.reason = (f'size of input data ({data.size}) is not matching the expected '
                           f'size ({self.n})')
            return self._drop('malformed')
        env = self.envelope
        self.clipped = None
        if env is None or not env.inside(data):
            if not np.isfinite(data).all():
                self.reason = f'non-finite values {data.tolist()}'
                return self._drop('malformed')
            if env is not None:
                data = env.saturate(data)
                self.clipped = env.note
        if env is not None:
            refusal = env.refuse_step(data, q)
            if refusal is not None:
                self.reason = refusal
                return self._drop('refused')
            if self.clipped is not None:
                self.n_clipped += 1
        self.last_valid = now
        self.holding = self._told = False
        return data

    def _drop(self, kind):
        self.kind = kind
        self.clipped = None
        if kind == 'malformed':
            self.n_malformed += 1
        else:
            self.n_refused += 1
        return None

    def timed_out(self, now):
        if self._told or now - self.last_valid <= self.timeout:
            return False
        self._told = self.holding = True
        return True

    def counts(self):
        """Totals for /diagnostics, by what happened to the command."""
        return {'dropped commands (malformed)': self.n_malformed,
                'refused commands (position step)': self.n_refused,
                'clipped commands (beyond limits)': self.n_clipped}


class JointDriver(Node):
    """Base class of a joint-level driver node: subclass, implement :meth:`read`,
    :meth:`write` and :meth:`hold`, and call :meth:`run` (``run_node(MyDriver, spin_fn=
    lambda node: node.run())``)."""

    def __init__(self, name, parameters=PARAMETERS, **node_kwargs):
        super().__init__(name, **node_kwargs)
        self.p = declare_all(self, parameters)
        self.joints = list(self.p.joints)
        self.period = 1.0 / self.p.publish_rate
        self.envelope = self.make_envelope()
        self.guard = CommandGuard(len(self.joints), self.p.command_timeout, self.now(),
                                  self.envelope)
        self.state = None             # (q, qd, effort) of the last read()
        self.command = None           # the last valid command (after the clip)
        self.written = None           # the command last handed to write()
        self.js_pub = self.create_publisher(JointState, JOINT_STATES, 10)
        # polled by the loop before each period (:meth:`poll_commands`); the executor, spun
        # between periods for the parameter services, may hand one over too
        self.cmd_sub = self.create_subscription(
            Float64MultiArray, COMMAND_TOPICS[self.p.command_interface], self.on_command, 10,
            raw=True)
        self.js_writer = JointStateWriter(self.joints)
        self.diag = NodeDiagnostics(self, report=self._report, timer=False)
        self.rate_states = self.diag.rate('joint_states out')
        self.rate_commands = self.diag.rate('commands in')

    # -- what a subclass implements ---------------------------------------------------------
    def read(self):
        """(q, qd, effort) now, each of len(joints), in ``joints`` order."""
        raise NotImplementedError

    def write(self, command):
        """Send a valid command (float array of len(joints)) to the robot."""
        raise NotImplementedError

    def hold(self):
        """No valid command for ``command_timeout`` s: make the robot hold where it is."""
        raise NotImplementedError

    def now(self):
        """Time of the driver's clock, s (the stamps of /joint_states); wall time here."""
        return time.time()

    def make_envelope(self):
        """The :class:`JointEnvelope` of the commands: the ``<limit>``s of the URDF
        ``robot_description`` for ``joints`` and ``max_position_step``. A subclass that knows
        its arm's dynamics may pass ``deceleration`` and ``brake_gain`` too."""
        from robolab_ros.robots import resolve_urdf
        limits = urdf_limits(resolve_urdf(self.p.robot_description), self.joints)
        return JointEnvelope(self.joints, *limits, self.p.command_interface,
                             self.p.max_position_step)

    def tick(self):
        """One period before the state is read (a simulated robot advances here)."""

    # -- the loop ----------------------------------------------------------------------------
    def poll_commands(self):
        """Take every waiting command; each valid one is written (the newest wins)."""
        sub = self.cmd_sub
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return
            self.on_command(taken[0])

    def on_command(self, raw):
        """A command's bytes: clipped to the envelope and written when valid, else dropped
        or refused with one warning a second."""
        guard = self.guard
        q = None
        if self.envelope.interface == 'position':
            q = (self.state or self.read())[0]
        command = guard.check(read_float64_array(raw), self.now(), q)
        if command is None:
            if guard.kind == 'refused':
                self.get_logger().warn(f'refused command (holding the last valid one): '
                                       f'{guard.reason}', throttle_duration_sec=1.0)
            else:
                self.get_logger().warn(f'dropped command: {guard.reason}',
                                       throttle_duration_sec=1.0)
            return
        if guard.clipped is not None:
            self.get_logger().warn(guard.clipped, throttle_duration_sec=1.0)
        self.rate_commands.count()
        self.command = command
        self._write(command)

    def _write(self, command):
        """Velocity and effort commands go through the state-dependent limits first."""
        if self.envelope.interface != 'position' and self.state is not None:
            q, qd, _ = self.state
            command = self.envelope.limit(command, np.asarray(q, float),
                                          np.asarray(qd, float), self.period)
        self.written = command
        self.write(command)

    def enforce(self):
        """Once a period, while a velocity or effort command acts: the state-dependent
        limits with the state just read (a joint nearing a limit is slowed as it comes);
        rewritten only when they change the command."""
        if (self.guard.holding or self.envelope.interface == 'position'
                or self.written is None):
            return
        q, qd, _ = self.state
        limited = self.envelope.limit(self.command, np.asarray(q, float),
                                      np.asarray(qd, float), self.period)
        if not np.array_equal(limited, self.written):
            self.written = limited
            self.write(limited)

    def publish_state(self):
        q, qd, effort = self.state = self.read()
        sec, nanosec = divmod(int(round(self.now() * 1e9)), 1_000_000_000)
        self.js_pub.publish(self.js_writer.encode(sec, nanosec, q, qd, effort))
        self.rate_states.count()

    def cycle(self):
        """One period: commands, the timeout rule, the robot's period, the state."""
        self.poll_commands()
        self.guard.timeout = self.p.command_timeout          # a live parameter
        if self.guard.timed_out(self.now()):
            self.get_logger().warn(f'no valid command for {self.guard.timeout} s: holding '
                                   'position')
            self.hold()
        self.tick()
        self.publish_state()
        self.enforce()

    def run(self, executor=None, keep_going=lambda: True):
        """Cycle every ``1 / publish_rate`` s of wall time until shutdown; parameter
        services and diagnostics are spun between cycles."""
        from robolab_ros.ros.runtime import make_executor, running
        if executor is None:
            executor = make_executor(self.context)
            executor.add_node(self)
        start, k = time.monotonic(), 0
        while running(self.context) and keep_going():
            self.cycle()
            executor.spin_once(timeout_sec=0.0)
            self.diag.maybe_publish(time.monotonic())
            k += 1
            ahead = start + k * self.period - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
            else:   # late: the missed periods are skipped, never run in a catch-up burst
                k += math.ceil(-ahead / self.period)
                self.diag.add('late periods (skipped)')

    def _report(self):
        extra = {'holding': self.guard.holding, **self.guard.counts()}
        if self.guard.holding:
            return OK, 'holding position (no valid command)', extra
        age = self.now() - self.guard.last_valid
        if math.isfinite(age) and age > self.period * 10:
            return WARN, f'last valid command {age:.3f} s ago', extra
        return OK, f'{self.p.command_interface} commands', extra


# -- a car-like driver behind the bicycle steering controller's reference ----------------------

RACECAR_JOINTS = ('left_steering_hinge_joint', 'right_steering_hinge_joint',
                  'left_rear_wheel_joint', 'right_rear_wheel_joint',
                  'left_front_wheel_joint', 'right_front_wheel_joint')

VEHICLE_PARAMETERS = {
    'joints': Param(list(RACECAR_JOINTS), 'joint names of /vehicle/joint_states, in the order '
                    'read_joints() gives them (steering hinges and wheels)'),
    'wheelbase': Param(0.325, 'L of delta = atan(omega L / v), m', positive),
    'max_steer': Param(0.6, 'bicycle steering limit, rad (larger references are clipped, '
                       'logged)', positive),
    'max_speed': Param(5.0, 'speed limit, m/s (larger references are clipped, logged)',
                       positive),
    'odom_rate': Param(100.0, '/odom and /vehicle/joint_states rate, Hz', positive),
    'reference_timeout': Param(1.0, 's without a valid reference before braking', positive),
    'thread_priority': Param(0, 'SCHED_FIFO priority of the process, 1..99 (ros2_control '
                             "convention); 0 = normal scheduling", priority),
}
V_MIN = 1e-3   # m/s: below this the yaw rate carries no steering information
# A reference beyond ten times a limit is refused, not clipped: it is no eager controller but
# a corrupt or mis-scaled message (mm/s sent as m/s, degrees as radians), and clipping it would
# still drive at the limit until the reference timeout (the long fuzz: 2-6 m).
IMPLAUSIBLE = 10.0


def check_plausible(field, value, limit, unit):
    """Raise :class:`InputError` naming ``field`` when ``|value|`` exceeds :data:`IMPLAUSIBLE`
    times ``limit`` (a finite ``value``)."""
    if abs(value) > IMPLAUSIBLE * limit:
        raise InputError(f'{field} = {value:.6g} {unit} is beyond {IMPLAUSIBLE:g} x the limit '
                         f'({limit:g} {unit}): refused, not clipped')


def bicycle_command(u, omega, last_steer, wheelbase, max_speed, max_steer, v_min=V_MIN):
    """A finite bicycle_steering_controller reference (``linear.x`` u m/s, ``angular.z``
    omega rad/s of the rear-axle centre) -> (speed m/s, steering angle rad, notes).

    delta = atan(omega L / u) (INTERFACES.md "Vehicle"); below ``v_min`` the yaw rate says
    nothing about the steering and ``last_steer`` stays. |u| > ``max_speed`` and |delta| >
    ``max_steer`` are clipped; ``notes`` has a line for each clip ('speed', 'steer'). Raises
    :class:`InputError` for an implausible reference (:data:`IMPLAUSIBLE`): |u| beyond ten
    times ``max_speed``, or a yaw rate asking tan(delta) beyond ten times tan(``max_steer``).
    """
    check_plausible('linear.x', u, max_speed, 'm/s')
    if abs(u) >= v_min and max_steer < math.pi / 2:
        check_plausible('angular.z', omega, abs(u) * math.tan(max_steer) / wheelbase,
                        f'rad/s at linear.x = {u:.3f} m/s')
    notes = {}
    if abs(u) > max_speed:
        notes['speed'] = f'reference linear.x = {u:.3f} m/s clipped to +-{max_speed} m/s'
        u = math.copysign(max_speed, u)
    steer = math.atan(omega * wheelbase / u) if abs(u) >= v_min else last_steer
    if abs(steer) > max_steer:
        notes['steer'] = (f'reference steering atan(omega L / u) = {steer:.3f} rad (angular.z = '
                          f'{omega:.3f} rad/s at {u:.3f} m/s) clipped to +-{max_steer} rad')
        steer = math.copysign(max_steer, steer)
    return u, steer, notes


class VehicleDriver(Node):
    """Base class of a car-like driver behind ``/bicycle_steering_controller/reference``, as
    ros2_controllers' bicycle_steering_controller stands on a real car (INTERFACES.md
    "Vehicle"): subclass, implement :meth:`read`, :meth:`read_joints`, :meth:`write` and
    :meth:`brake`, and call :meth:`run`.

    What it does once for every driver:

    - takes the reference (TwistStamped, best effort, depth 1): a non-finite ``linear.x`` or
      ``angular.z`` is dropped with one warning a second naming the values, and the last
      valid reference stays (:class:`CommandGuard`); a valid one becomes a speed and a
      steering angle (:func:`bicycle_command`: delta = atan(omega L / v), clipped to
      ``max_speed`` / ``max_steer`` with one warning a second) handed to :meth:`write`;
    - braked from the start until the first valid reference, and after
      ``reference_timeout`` s without one it calls :meth:`brake` once (the car brakes to a
      stop) and stays braked until the next valid reference;
    - publishes ``/odom`` (nav_msgs/Odometry: base_link in ``odom``, the twist in base_link)
      and ``/vehicle/joint_states`` at ``odom_rate`` with one stamp from :meth:`now`,
      reliable depth 10, and ``/diagnostics`` at 1 Hz.

    ``wheelbase`` comes from the parameter of that name; a subclass without it (one that
    reads its geometry from a URDF) sets ``self.wheelbase`` in its ``__init__``.
    """

    def __init__(self, name, parameters=VEHICLE_PARAMETERS, joints=None, **node_kwargs):
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from robolab_ros.ros.topics import BICYCLE_REFERENCE, ODOM, VEHICLE_JOINT_STATES
        super().__init__(name, **node_kwargs)
        self.p = declare_all(self, parameters)
        self.joint_names = list(self.p.joints if joints is None else joints)
        self.wheelbase = getattr(self.p, 'wheelbase', None)
        self.period = 1.0 / self.p.odom_rate
        self.guard = CommandGuard(2, self.p.reference_timeout, self.now())
        self.speed = self.steer = 0.0          # the last valid reference, as written
        self.odom_pub = self.create_publisher(Odometry, ODOM, 10)
        self.js_pub = self.create_publisher(JointState, VEHICLE_JOINT_STATES, 10)
        self.odom_msg, self.js_msg = Odometry(), JointState(name=self.joint_names)
        self.odom_msg.header.frame_id, self.odom_msg.child_frame_id = 'odom', 'base_link'
        # polled by the loop before each period (:meth:`poll_references`)
        self.ref_sub = self.create_subscription(
            TwistStamped, BICYCLE_REFERENCE, self.on_reference,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.diag = NodeDiagnostics(self, report=self._report, timer=False)
        self.rate_states = self.diag.rate('odom out')
        self.rate_references = self.diag.rate('references in')

    # -- what a subclass implements ---------------------------------------------------------
    def read(self):
        """(x m, y m, yaw rad) of base_link in odom and its twist in base_link (v_x m/s,
        v_y m/s, yaw rate rad/s) now: a tuple of six floats."""
        raise NotImplementedError

    def read_joints(self):
        """(q, qd, effort) of ``joints`` now, each of len(joints)."""
        raise NotImplementedError

    def write(self, speed, steer):
        """Drive at ``speed`` (m/s of the rear-axle centre) with the bicycle steering angle
        ``steer`` (rad, left +), both within the limits."""
        raise NotImplementedError

    def brake(self):
        """No valid reference for ``reference_timeout`` s: brake to a stop."""
        raise NotImplementedError

    def now(self):
        """Time of the driver's clock, s (the stamps); wall time here."""
        return time.time()

    def tick(self):
        """One period before the state is read (a simulated car advances here)."""

    # -- the loop ----------------------------------------------------------------------------
    def poll_references(self):
        """Take every waiting reference; each valid one is written (the newest wins)."""
        sub = self.ref_sub
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, False)
            if taken is None:
                return
            self.on_reference(taken[0])

    def on_reference(self, msg):
        u, omega = msg.twist.linear.x, msg.twist.angular.z
        braked = self.guard.holding
        if math.isfinite(u) and math.isfinite(omega):
            try:
                speed, steer, notes = bicycle_command(u, omega, self.steer, self.wheelbase,
                                                      self.p.max_speed, self.p.max_steer)
            except InputError as exc:   # not valid: the last valid reference stays
                self.diag.add('refused references (implausible)')
                self.get_logger().warn(f'refused reference: {exc}', throttle_duration_sec=1.0)
                return
        if self.guard.check([u, omega], self.now()) is None:
            self.diag.add('dropped references (non-finite)')
            self.get_logger().warn(f'dropped reference: non-finite linear.x = {u}, angular.z = '
                                   f'{omega}', throttle_duration_sec=1.0)
            return
        self.rate_references.count()
        if 'speed' in notes:
            self.diag.add('clipped references (speed)')
            self.get_logger().warn(notes['speed'], throttle_duration_sec=1.0)
        if 'steer' in notes:
            self.diag.add('clipped references (steering)')
            self.get_logger().warn(notes['steer'], throttle_duration_sec=1.0)
        if braked:
            self.get_logger().info('reference received: driving')
        self.speed, self.steer = speed, steer
        self.write(speed, steer)

    def publish_state(self):
        x, y, yaw, vx, vy, wz = self.read()
        sec, nanosec = divmod(int(round(self.now() * 1e9)), 1_000_000_000)
        m = self.odom_msg
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        pose, twist = m.pose.pose, m.twist.twist
        pose.position.x, pose.position.y = float(x), float(y)
        pose.orientation.z, pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
        twist.linear.x, twist.linear.y, twist.angular.z = float(vx), float(vy), float(wz)
        self.odom_pub.publish(m)
        q, qd, effort = self.read_joints()
        j = self.js_msg
        j.header.stamp.sec, j.header.stamp.nanosec = sec, nanosec
        j.position = [float(v) for v in q]
        j.velocity = [float(v) for v in qd]
        j.effort = [float(v) for v in effort]
        self.js_pub.publish(j)
        self.rate_states.count()

    def cycle(self):
        """One period: references, the timeout rule, the car's period, the state."""
        self.poll_references()
        if self.guard.timed_out(self.now()):
            self.get_logger().warn(f'no valid reference for {self.guard.timeout} s: braking '
                                   'to a stop')
            self.brake()
        self.tick()
        self.publish_state()

    # the same loop as the arm's: cycle() every period of wall time, missed periods skipped
    run = JointDriver.run

    def _report(self):
        extra = {'braking': self.guard.holding, 'speed (m/s)': self.speed,
                 'steering (rad)': self.steer}
        if self.guard.holding:
            return OK, 'braked (no valid reference)', extra
        age = self.now() - self.guard.last_valid
        if math.isfinite(age) and age > 0.25:
            return WARN, f'last valid reference {age:.3f} s ago', extra
        return OK, 'driving', extra
