"""manipulator_plant: a PyBullet arm standing in for a ros2_control robot.

Mirrors joint_state_broadcaster + forward_command_controller + force_torque_sensor_broadcaster
(INTERFACES.md):

- steps PyBullet (DIRECT mode) at a fixed ``time_step`` and publishes ``/clock`` from its own
  step count, every step; ``/joint_states`` (position, velocity, effort = torque actually
  applied) and the wrist wrench at ``publish_rate`` Hz of sim time;
- listens on the command topic of its ``command_interface`` only, with the motors of the
  notes (§3.3):

  * position (§3.3.1, position-controlled motor, I = K (q_c - q_m) (3.3)): PyBullet's constraint
    motor servoes every joint to the commanded angle with the URDF's effort limit as its
    maximum torque, so a push on the arm is rigidly opposed (it gives way only where the
    push needs more than the effort limit);
  * velocity: the same motors servo the commanded joint velocities;
  * effort (§3.3.2, torque-controlled motor): the default motors are disabled, the commanded
    torques act, and so do gravity and every push: the arm moves when pushed unless the
    controller holds it.

  With ``motor_loop: finite`` the motors are the loops of the notes with finite gains, as a
  real arm's are (:meth:`ManipulatorSim._build_motor_loops`): the position (velocity) servo
  (3.3) is a PD (P) of bandwidth ``servo_bandwidth`` per joint, so the arm gives way under
  gravity and pushes by K^-1 tau instead of being held rigidly; the torque-controlled motor's
  current loop (3.4) makes the applied torque lag the command (``current_loop_bandwidth``);
  every motor torque saturates at ``motor_torque_fraction`` of the effort limit, and
  ``/joint_states`` effort is the torque the loops apply.

- ``/force_torque_sensor_broadcaster/wrench`` (geometry_msgs/WrenchStamped): a wrist
  force/torque sensor in the frame of link ``ft_sensor_frame`` (``header.frame_id``), about
  that frame's origin. Sign convention: **the wrench the environment exerts on the tool** (on
  the sensor link and every link after it), as a real sensor reports it after gravity
  compensation and bias removal: no weight or inertia of the tool, only contacts and pushes.
  Resting on a table below, the force reads +z in the base frame's axes (the table pushes
  the tool up). Computed from the contact points (normal force and both friction
  directions) of those links with the world and from the ``/external_wrench`` push, averaged
  over the physics steps of one publish period (the sensor's anti-alias filter);
- ``/external_wrench`` (geometry_msgs/WrenchStamped, force and torque in the world = base
  frame, ``frame_id`` '', 'world' or the base link): a push applied at the endpoint (origin
  of ``tip_frame`` plus ``tool_offset``) on every physics step while messages keep coming,
  dropped ``external_wrench_timeout`` s of sim time after the last one;
- ``contact_surface``: a fixed box (a wall or a table) whose pose, size, contact stiffness,
  damping and friction are parameters (PyBullet's soft contact, ``changeDynamics(
  contactStiffness=, contactDamping=)``); off by default;
- ``lockstep`` (a test mode, off by default): after each ``/joint_states`` the plant waits,
  up to ``lockstep_timeout`` s of wall time, for the command that answers it, so metrics do
  not depend on how loaded the machine is; a missed answer frees the plant until the next
  command (a dead controller never stalls it);
- safety: a command with NaN/inf or the wrong length is dropped with a throttled warning and
  the last valid command stays; after ``command_timeout`` s of sim time without a valid
  command it holds the current position (effort mode: gravity-compensated PD hold,
  G(q) + M(q) (hold_kp e - hold_kd qd), from PyBullet's own inverse dynamics). These are
  the rules of :class:`robolab_ros.ros.driver.CommandGuard`, the driver base class's, with
  its envelope (:class:`~robolab_ros.ros.driver.JointEnvelope`): commands clipped to the
  URDF's position, velocity or effort limits (a throttled warning naming joint, field and
  value), a position command more than ``max_position_step`` from the measured position
  refused, velocity and effort commands slowed near the position limits from the measured
  state so that no joint runs through one (PyBullet also caps each joint's speed at the
  URDF velocity limit); /diagnostics counts dropped, refused and clipped commands.

Start of a graph (INTERFACES.md): with ``ready_subscribers`` (the launcher fills it in) sim
time stays at 0 until each listed node subscribes to ``/joint_states``; then the state at
t = 0 goes out, and once every reliable subscriber has acknowledged it (both sides matched)
the physics starts, or after ``ready_timeout`` s with one line naming who is missing.

``real_time_factor`` paces the loop against the wall clock (1.0 = real time, 0 = as fast as
possible). The URDF is loaded with URDF_USE_INERTIA_FROM_FILE and link/joint damping set to
zero, so M(q), G(q) agree with pinocchio on the same file (DESIGN.md).

The physics is :class:`ManipulatorSim` (no ROS): the node only converts messages, so the
same plant runs in-process for benchmarks and tuning.
"""

import random
import sys
import time

import numpy as np
import pybullet
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.ros.cdr import JointStateWriter, read_float64_array
from robolab_ros.ros.driver import (CommandGuard, JointEnvelope, missing_subscribers,
                                    urdf_limits, wait_until_ready)
from robolab_ros.ros.params import ParameterError, declare_all
from robolab_ros.ros.runtime import run_node, running
from robolab_ros.robots import resolve_urdf
from robolab_ros.ros.diagnostics import OK, WARN, NodeDiagnostics
from robolab_ros.ros.qos import CLOCK_QOS
from robolab_ros.ros.topics import (CLOCK, COMMAND_TOPICS, EXTERNAL_WRENCH, FORCE_TORQUE,
                                    JOINT_STATES)
from sim_nodes.common import Bound, spin_plant
from sim_nodes.parameters import MANIPULATOR_PLANT

PARAMETERS = MANIPULATOR_PLANT
MAX_LAG_S = 0.01  # wall s behind schedule before the plant stops catching up
READY_ACK_TIMEOUT_S = 2.0  # wall s for the subscribers to acknowledge the state at t = 0
WORLD_FRAMES = ('', 'world')
BRAKE_HORIZON = 4  # physics steps: the envelope lands a joint on its limit over about this
BRAKE_MARGIN = 2e-3  # rad inside the limits where the state-dependent limits aim


class ManipulatorSim:
    """The PyBullet world of the plant: arm, motors, contact surface, F/T sensor, pushes.

    Parameters
    ----------
    p : namespace
        Values of :data:`sim_nodes.parameters.MANIPULATOR_PLANT`.
    warn : callable(str), optional
        Where warnings go (the node's logger).
    """

    def __init__(self, p, warn=print):
        self.p = p
        self.warn = warn
        self.interface = p.command_interface
        self._build()
        self.step_count = 0
        self._q_seen = (-1, None)    # (step, positions) of the last state read
        self.hold_q = self.read_state()[0].copy()
        self.command = None          # last valid command (np.ndarray), None before the first
        self.target = None           # the command after the state-dependent limits
        self.guard = CommandGuard(len(self.joints), p.command_timeout, 0.0, self.envelope)
        self._next_check = 0         # step of the next state-dependent limit check
        self.limited_steps = 0       # steps on which those limits changed the command
        self.push = None             # (force (3,), torque (3,), step received), world frame
        self._ft_sum = np.zeros(6)
        self._ft_count = 0

    # -- set-up ----------------------------------------------------------------------------
    def _build(self):
        p = self.p
        urdf = resolve_urdf(p.robot_description)
        n = len(p.joints)
        if len(p.initial_positions) != n:
            raise ParameterError(
                f"parameter 'initial_positions' has {len(p.initial_positions)} values; "
                f"expected {n} (one per entry of 'joints')")
        self.client = pybullet.connect(pybullet.DIRECT)
        pb = self.pb = Bound(self.client)
        pb.setGravity(0, 0, -9.81)
        pb.setTimeStep(p.time_step)
        flags = pybullet.URDF_USE_INERTIA_FROM_FILE
        if p.tool_tip_radius > 0:
            urdf = _with_tool_tip(urdf, p.tip_frame, p.tool_offset, p.tool_tip_radius)
        self.robot = pb.loadURDF(urdf, useFixedBase=True, flags=flags)
        self.base_frame = pb.getBodyInfo(self.robot)[0].decode()
        joints, links, parents = {}, {}, {}
        for j in range(pb.getNumJoints(self.robot)):
            info = pb.getJointInfo(self.robot, j)
            joints[info[1].decode()] = (j, info)
            links[info[12].decode()] = j
            parents[j] = info[16]
        missing = [name for name in p.joints if name not in joints]
        if missing:
            raise ParameterError(f"parameter 'joints': {missing} not in {urdf}; the URDF has "
                                 f"{sorted(joints)}")
        for name in ('tip_frame', 'ft_sensor_frame'):
            if getattr(p, name) not in links:
                raise ParameterError(f'parameter {name!r} = {getattr(p, name)!r} is not a '
                                     f'moving link of {urdf}; links are {sorted(links)}')
        self.joints = list(p.joints)
        self.idx = [joints[name][0] for name in self.joints]
        self.effort_limit = np.array([joints[name][1][10] for name in self.joints])
        self.effort_limit[self.effort_limit <= 0] = 1e3  # URDFs without limits: generous cap
        self.tip_link = links[p.tip_frame]
        self.tool_offset = np.array(p.tool_offset, dtype=float)
        self.sensor_link = links[p.ft_sensor_frame]
        self.sensor_frame = p.ft_sensor_frame
        self.sensed_links = {j for j in parents if self._descends(j, self.sensor_link, parents)}
        for link in range(-1, pb.getNumJoints(self.robot)):
            pb.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0)
        for j, q0 in zip(self.idx, p.initial_positions):
            pb.resetJointState(self.robot, j, q0, 0.0)
        self.finite = p.motor_loop == 'finite'
        if self.interface == 'effort' or self.finite:
            # Disable the default velocity motors so commanded torques and gravity act.
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.VELOCITY_CONTROL,
                                         forces=[0.0] * n)
        self._build_motor_loops(n)
        self.applied = np.zeros(n)
        self._torques = [0.0] * n
        self._zeros = [0.0] * n
        self._position_gains = [p.position_gain] * n
        self._velocity_gains = [p.velocity_gain] * n
        self._forces = self.effort_limit.tolist()
        self._motors_dirty = True
        self.surface = self._build_surface() if p.contact_surface else None
        self.envelope = self._build_envelope(urdf)

    def _build_envelope(self, urdf):
        """The safety envelope (:class:`robolab_ros.ros.driver.JointEnvelope`): the URDF's
        limits; as braking deceleration half the effort limit over M_jj at
        ``initial_positions`` (the rest is left for gravity and the other joints), as brake
        gain half the deadbeat one, M_jj / time_step (stable while M_jj stays above a quarter
        of that value), and a landing horizon of BRAKE_HORIZON steps (slower than the brake)
        on a soft limit BRAKE_MARGIN inside the URDF's. PyBullet clamps each joint's speed
        at the URDF velocity limit too (``maxJointVelocity``), so no joint reaches its
        braking zone sooner than :meth:`JointEnvelope.quiet_periods` says."""
        p = self.p
        lower, upper, velocity, effort = urdf_limits(urdf, self.joints)
        m = self.mass_diagonal
        for j, v in zip(self.idx, velocity):
            if np.isfinite(v) and v > 0:
                self.pb.changeDynamics(self.robot, j, maxJointVelocity=float(v))
        return JointEnvelope(self.joints, lower, upper, velocity, effort, self.interface,
                             p.max_position_step,
                             deceleration=0.5 * self.effort_limit / m,
                             brake_gain=0.5 * m / p.time_step, horizon=BRAKE_HORIZON,
                             margin=BRAKE_MARGIN)

    def _build_motor_loops(self, n):
        """Gains of the finite motor loops (``motor_loop: finite``), per joint.

        The servo of a position-controlled motor (3.3) is a PD on the joint: stiffness
        K_j = M_jj omega_s^2 and damping D_j = 2 zeta M_jj omega_s, with M_jj the diagonal of
        the mass matrix at ``initial_positions``, so every joint has the bandwidth
        ``servo_bandwidth``; a velocity-controlled one is the P of D_j on the velocity error.
        The current loop of a torque-controlled motor (3.4) makes the motor torque follow the
        command as a first-order lag of bandwidth ``current_loop_bandwidth``, exact over one
        step. Every motor torque saturates at ``motor_torque_fraction`` of the URDF's effort
        limit.
        """
        p, pb = self.p, self.pb
        movable = [j for j in range(pb.getNumJoints(self.robot))
                   if pb.getJointInfo(self.robot, j)[2] != pybullet.JOINT_FIXED]
        q_all = [s[0] for s in pb.getJointStates(self.robot, movable)]
        m = np.array(pb.calculateMassMatrix(self.robot, q_all))
        m_diag = np.array([m[k, k] for k in (movable.index(j) for j in self.idx)])
        self.mass_diagonal = m_diag
        w, zeta = p.servo_bandwidth, p.servo_damping_ratio
        self.servo_stiffness = m_diag * w * w
        self.servo_damping = 2.0 * zeta * m_diag * w
        self.current_alpha = 1.0 - np.exp(-p.current_loop_bandwidth * p.time_step)
        self.motor_limit = self.effort_limit * p.motor_torque_fraction
        self.motor_torque = np.zeros(n)      # what the finite loops apply, N m

    @staticmethod
    def _descends(j, root, parents):
        while j != -1:
            if j == root:
                return True
            j = parents[j]
        return False

    def _build_surface(self):
        p, pb = self.p, self.pb
        half = [float(x) for x in p.surface_half_extents]
        if min(half) <= 0:
            raise ParameterError(f"parameter 'surface_half_extents' = {half} is invalid; "
                                 f"allowed: three lengths > 0 m")
        orn = pybullet.getQuaternionFromEuler(p.surface_rpy)
        col = pb.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = pb.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                   rgbaColor=[0.6, 0.6, 0.7, 1.0])
        body = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col,
                                  baseVisualShapeIndex=vis, basePosition=p.surface_position,
                                  baseOrientation=orn)
        pb.changeDynamics(body, -1, contactStiffness=p.surface_stiffness,
                          contactDamping=p.surface_damping, lateralFriction=p.surface_friction)
        return body

    # -- state -----------------------------------------------------------------------------
    def read_state(self):
        """(q, qd, tau) now, as arrays: positions (rad), velocities (rad/s), motor torques."""
        q, v, tau = self.read_state_lists()
        return np.array(q), np.array(v), np.array(tau)

    def read_state_lists(self):
        """:meth:`read_state` as three plain lists (cheaper when they go into a message)."""
        states = self.pb.getJointStates(self.robot, self.idx)
        q = [s[0] for s in states]
        self._q_seen = (self.step_count, q)
        return q, [s[1] for s in states], [s[3] for s in states]

    def measured_positions(self):
        """q now (rad); the state already read at this step when there is one."""
        k, q = self._q_seen
        return np.array(q) if k == self.step_count else self.read_state()[0]

    @property
    def holding(self):
        """True while the plant holds position (before the first valid command, after a
        timeout)."""
        return self.guard.holding

    def link_pose(self, link):
        """(position (3,), rotation (3, 3)) of a link's URDF frame in the world."""
        ls = self.pb.getLinkState(self.robot, link, computeForwardKinematics=True)
        R = np.array(pybullet.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
        return np.array(ls[4]), R

    def endpoint_position(self):
        pos, R = self.link_pose(self.tip_link)
        return pos + R @ self.tool_offset

    # -- inputs ----------------------------------------------------------------------------
    def set_command(self, data):
        """Take a command under the contract's rules and the envelope
        (:class:`~robolab_ros.ros.driver.CommandGuard`): returns None when it was taken
        (``guard.clipped`` says whether it was clipped to the limits), or the reason it was
        dropped (``guard.kind`` 'malformed') or refused (``guard.kind`` 'refused': a position
        jump beyond ``max_position_step``); then the last valid command stays."""
        guard = self.guard
        q = self.measured_positions() if self.envelope.max_step != np.inf else None
        data = guard.check(data, self.step_count * self.p.time_step, q)
        if data is None:
            return guard.reason
        # the state-dependent limits (velocity, effort) act from the next check on: far
        # from the limits no command can bring a joint to one before it (quiet_periods)
        self.command = self.target = data
        self._motors_dirty = True
        if self.interface == 'effort':
            self.applied = data
            self._torques = data.tolist()
        return None

    def set_external_wrench(self, force, torque):
        """Push the endpoint with ``force`` (N) and ``torque`` (N m), world frame, from now
        until ``external_wrench_timeout`` s after the last call; returns None or the reason
        it was dropped."""
        f = np.asarray(force, dtype=float)
        m = np.asarray(torque, dtype=float)
        if f.shape != (3,) or m.shape != (3,) or not (np.all(np.isfinite(f))
                                                     and np.all(np.isfinite(m))):
            return f'non-finite or malformed wrench force {f.tolist()} torque {m.tolist()}'
        f_max = self.p.max_external_force
        if np.linalg.norm(f) > f_max or np.linalg.norm(m) > 0.1 * f_max:
            # a test input, not a command: beyond the bound it is a mistake (1e300 N flung
            # the arm 6 rad in the fuzz), not a push to simulate
            return (f'force {f.tolist()} N / torque {m.tolist()} N m beyond max_external_force '
                    f'{f_max:g} N ({0.1 * f_max:g} N m)')
        self.push = (f, m, self.step_count)
        return None

    def _active_push(self):
        if self.push is None:
            return None
        f, m, k = self.push
        if (self.step_count - k) * self.p.time_step > self.p.external_wrench_timeout:
            self.push = None
            return None
        return f, m

    # -- motors ----------------------------------------------------------------------------
    def _apply(self):
        """Set the motors for the coming step. Position and velocity targets persist in
        PyBullet, so they are sent only when they change; torques are sent every step."""
        pb, p, guard = self.pb, self.p, self.guard
        guard.timeout = p.command_timeout                    # a live parameter
        if guard.timed_out(self.step_count * p.time_step):
            self.hold_q = self.read_state()[0]
            self._motors_dirty = True
            self.warn(f'no valid command for {p.command_timeout} s: holding position')
        state = None
        if self.step_count >= self._next_check and not guard.holding and \
                self.interface != 'position':
            states = pb.getJointStates(self.robot, self.idx)
            state = (np.array([s[0] for s in states]), np.array([s[1] for s in states]),
                     np.array([s[3] for s in states]))
            self._enforce(state[0], state[1])
        if self.finite:
            return self._apply_finite(state)
        if self.interface == 'effort':
            if self.holding:
                # Gravity-compensated PD hold, weighted by the mass matrix so that the
                # light wrist joints stay stable at a 1 ms step.
                q, v, _ = self.read_state()
                self.applied = np.clip(self._effort_hold(q, v), -self.effort_limit,
                                       self.effort_limit)
                self._torques = self.applied.tolist()
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.TORQUE_CONTROL,
                                         forces=self._torques)
            return
        if not self._motors_dirty:
            return
        self._motors_dirty = False
        if self.holding or self.interface == 'position':
            # the position-controlled motor (3.3): PyBullet's servo turns q_c - q_m into torque
            target = self.hold_q if self.holding else self.command
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.POSITION_CONTROL,
                                         targetPositions=target.tolist(),
                                         targetVelocities=self._zeros,
                                         positionGains=self._position_gains,
                                         velocityGains=self._velocity_gains,
                                         forces=self._forces)
        else:
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.VELOCITY_CONTROL,
                                         targetVelocities=self.target.tolist(),
                                         velocityGains=self._velocity_gains,
                                         forces=self._forces)

    def _enforce(self, q, v):
        """The envelope's state-dependent limits on a velocity or effort command
        (:meth:`JointEnvelope.limit`); far from every limit, the next check waits for as
        many steps as no joint can reach its braking zone in."""
        target, quiet = self.envelope.limit_and_quiet(self.command, q, v, self.p.time_step)
        self._next_check = self.step_count + max(quiet, 1)
        if quiet == 0 and (target != self.command).any():
            self.limited_steps += 1
        if target is self.target or not (target != self.target).any():
            return
        self.target = target
        self._motors_dirty = True
        if self.interface == 'effort':
            self.applied = target
            self._torques = target.tolist()

    def _effort_hold(self, q, v):
        """Effort-mode hold: gravity-compensated PD weighted by the mass matrix."""
        p, pb = self.p, self.pb
        qs = q.tolist()
        g = np.array(pb.calculateInverseDynamics(self.robot, qs, self._zeros, self._zeros))
        m = np.array(pb.calculateMassMatrix(self.robot, qs))
        return g + m @ (p.hold_kp * (self.hold_q - q) - p.hold_kd * v)

    def _apply_finite(self, state=None):
        """The motor loops of §3.3 with finite gains: torques, every step."""
        q, v, _ = self.read_state() if state is None else state
        if self.interface == 'effort':
            if self.holding:
                self.applied = np.clip(self._effort_hold(q, v), -self.effort_limit,
                                       self.effort_limit)
            # (3.4): the current loop I = K (tau_c - tau_m) settles the motor torque on the
            # command as a first-order lag (bandwidth current_loop_bandwidth)
            tau = self.motor_torque + self.current_alpha * (self.applied - self.motor_torque)
        elif self.holding or self.interface == 'position':
            # (3.3): I = K (q_c - q_m), with the motor's damping on the measured velocity
            target = self.hold_q if self.holding else self.command
            tau = self.servo_stiffness * (target - q) - self.servo_damping * v
        else:
            tau = self.servo_damping * (self.target - v)
        self.motor_torque = np.clip(tau, -self.motor_limit, self.motor_limit)
        self.pb.setJointMotorControlArray(self.robot, self.idx, pybullet.TORQUE_CONTROL,
                                          forces=self.motor_torque.tolist())

    # -- the step --------------------------------------------------------------------------
    def step(self):
        """One physics step: motors, push, step, then the sensor reading of that step."""
        self._apply()
        push = self._active_push()
        if push is not None:
            f, m = push
            point = self.endpoint_position()
            self.pb.applyExternalForce(self.robot, self.tip_link, f.tolist(), point.tolist(),
                                       pybullet.WORLD_FRAME)
            if np.any(m):
                self.pb.applyExternalTorque(self.robot, self.tip_link, m.tolist(),
                                            pybullet.WORLD_FRAME)
        self.pb.stepSimulation()
        self.step_count += 1
        if self.surface is not None or push is not None:
            self._ft_sum += self.sensor_wrench(push)
        self._ft_count += 1

    def sensor_wrench(self, push=None):
        """The wrench on the tool this step, sensor frame, about its origin: [f; m], N, N m.

        Contacts of the sensed links with any other body, plus the endpoint push."""
        if self.surface is None and push is None:
            return np.zeros(6)        # nothing but the arm in the world: no contact
        p_s, R = self.link_pose(self.sensor_link)
        f = np.zeros(3)
        m = np.zeros(3)
        for c in self.pb.getContactPoints(bodyA=self.robot):
            if c[2] == self.robot or c[3] not in self.sensed_links:
                continue
            # force on body A (the robot): normal along contactNormalOnB (B -> A) and the
            # two friction directions, as Bullet applies the impulses to A
            fc = (c[9] * np.array(c[7]) + c[10] * np.array(c[11])
                  + c[12] * np.array(c[13]))
            f += fc
            m += np.cross(np.array(c[5]) - p_s, fc)
        if push is not None:
            fp, mp = push
            f += fp
            m += mp + np.cross(self.endpoint_position() - p_s, fp)
        return np.concatenate([R.T @ f, R.T @ m])

    def take_sensor_mean(self):
        """Mean sensor wrench over the steps since the last call (sensor frame)."""
        w = self._ft_sum / max(self._ft_count, 1)
        self._ft_sum[:] = 0.0
        self._ft_count = 0
        return w

    def in_contact(self):
        """Number of contact points between the sensed links and other bodies."""
        return sum(1 for c in self.pb.getContactPoints(bodyA=self.robot)
                   if c[2] != self.robot and c[3] in self.sensed_links)

    def close(self):
        try:
            pybullet.disconnect(self.client)
        except Exception:  # already disconnected
            pass


class ManipulatorPlant(Node):
    """PyBullet manipulator behind the forward command controller topics.

    The stepping loop polls the command subscription itself before every physics step (no
    executor wake-up per message); everything else (pushes, parameter services) is spun at
    20 Hz of wall time. The wrist wrench is published only while someone subscribes to it
    (every message costs the publisher ~50-100 us of CPU here, subscribed or not).
    """

    SPIN_PERIOD_S = 0.05

    def __init__(self, **node_kwargs):
        super().__init__('manipulator_plant', **node_kwargs)
        self.p = declare_all(self, PARAMETERS)
        self.sim = ManipulatorSim(self.p, warn=self.get_logger().warn)
        self.interface = self.p.command_interface
        self.joints = self.sim.joints
        self.publish_every = _steps_per(self.p.publish_rate, self.p.time_step, 'publish_rate')
        self.clock_every = _steps_per(self.p.clock_rate, self.p.time_step, 'clock_rate')
        self.step_ns = int(round(self.p.time_step * 1e9))
        self.answered = False        # a command came since the last /joint_states
        self.engaged = False         # lockstep: a controller is answering
        self.answers = AnswerStats()
        self.rng = random.Random(self.p.drop_seed)

        self.clock_pub = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        self.js_pub = self.create_publisher(JointState, JOINT_STATES, 10)
        self.ft_pub = self.create_publisher(WrenchStamped, FORCE_TORQUE, 10)
        # commands and states as CDR bytes (ros/cdr.py): no Python message per period
        # both are read by the stepping loop itself (_take_all); the executor that spins the
        # rest at 20 Hz is a wait-set one (main): the EventsExecutor queued one event per
        # 500 Hz command and handled one per spin, a queue (and memory) without end
        self.cmd_sub = self.create_subscription(
            Float64MultiArray, COMMAND_TOPICS[self.interface], self._on_command, 10, raw=True)
        self.push_sub = self.create_subscription(WrenchStamped, EXTERNAL_WRENCH, self._on_push,
                                                 10)
        self.diag = NodeDiagnostics(self, report=self._report, timer=False)
        self.rate_states = self.diag.rate('joint_states out')
        self.rate_commands = self.diag.rate('commands in')
        self.step_timer = self.diag.tick_timer('step')
        # messages are filled in place (names and frame are set once)
        self.clock_msg = Clock()
        self.js_writer = JointStateWriter(self.joints)
        self.ft_msg = WrenchStamped()
        self.ft_msg.header.frame_id = self.sim.sensor_frame
        surface = 'no contact surface'
        if self.sim.surface is not None:
            surface = (f'contact surface at {list(self.p.surface_position)} (half extents '
                       f'{list(self.p.surface_half_extents)}, {self.p.surface_stiffness} N/m)')
        modes = ', lockstep' if self.p.lockstep else ''
        if self.p.drop_joint_states:
            modes += f', dropping {self.p.drop_joint_states:.0%} of /joint_states at random'
        self.get_logger().info(
            f'{len(self.joints)} joints, {self.interface} interface, step {self.p.time_step} s, '
            f'/joint_states every {self.publish_every} steps, /clock every {self.clock_every}, '
            f'rtf {self.p.real_time_factor}{modes}, {surface}')

    @property
    def step_count(self):
        return self.sim.step_count

    # -- inputs ----------------------------------------------------------------------------
    def _on_command(self, raw, source_ns=None):
        self.answered = self.engaged = True
        guard = self.sim.guard
        reason = self.sim.set_command(read_float64_array(raw))
        if reason is not None:
            if guard.kind == 'refused':
                self.get_logger().warn(f'refused command (holding the last valid one): '
                                       f'{reason}', throttle_duration_sec=1.0)
            else:
                self.get_logger().warn(f'dropped command: {reason}', throttle_duration_sec=1.0)
            return
        if guard.clipped is not None:
            self.get_logger().warn(guard.clipped, throttle_duration_sec=1.0)
        self.rate_commands.count()
        self.answers.answer(self.sim.step_count, source_ns)

    def _poll_commands(self):
        """Take every command waiting in the subscription's queue (the newest one wins)."""
        for raw, info in _take_all(self.cmd_sub):
            self._on_command(raw, info.get('source_timestamp'))

    def _poll_pushes(self):
        for msg, _ in _take_all(self.push_sub):
            self._on_push(msg)

    def _on_push(self, msg):
        frame = msg.header.frame_id
        if frame not in WORLD_FRAMES + (self.sim.base_frame,):
            self.get_logger().warn(
                f"dropped /external_wrench: header.frame_id {frame!r}; expected the world "
                f"frame ('', 'world' or {self.sim.base_frame!r})", throttle_duration_sec=1.0)
            return
        f, m = msg.wrench.force, msg.wrench.torque
        reason = self.sim.set_external_wrench([f.x, f.y, f.z], [m.x, m.y, m.z])
        if reason is not None:
            self.get_logger().warn(f'dropped /external_wrench: {reason}',
                                   throttle_duration_sec=1.0)

    # -- loop ------------------------------------------------------------------------------
    def stamp(self):
        return divmod(self.sim.step_count * self.step_ns, 1_000_000_000)

    def publish_clock(self):
        c = self.clock_msg.clock
        c.sec, c.nanosec = self.stamp()
        self.clock_pub.publish(self.clock_msg)

    def step(self):
        """One physics step; publish /clock (and /joint_states with the wrench) when due."""
        t0 = self.step_timer.start()
        self.sim.step()
        k = self.sim.step_count
        if k % self.clock_every == 0:
            self.publish_clock()
        if k % self.publish_every == 0:
            self._poll_commands()    # an answer to the previous state that came in the burst
            self._poll_pushes()
            w = self.sim.take_sensor_mean()
            if not (self.p.drop_joint_states and self.rng.random() < self.p.drop_joint_states):
                self.publish_state()
            if self.ft_pub.get_subscription_count() == 0:
                return self.step_timer.stop(t0)
            sec, nsec = self.stamp()
            ft = self.ft_msg
            ft.header.stamp.sec, ft.header.stamp.nanosec = sec, nsec
            f, m = ft.wrench.force, ft.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = w.tolist()
            self.ft_pub.publish(ft)
        self.step_timer.stop(t0)

    def publish_state(self):
        q, v, measured_effort = self.sim.read_state_lists()
        sec, nanosec = self.stamp()
        sim = self.sim
        effort = (sim.motor_torque if sim.finite else
                  sim.applied if self.interface == 'effort' else measured_effort)
        raw = self.js_writer.encode(sec, nanosec, q, v, effort)
        self.answered = False
        self.answers.state(self.sim.step_count, time.time_ns())
        self.js_pub.publish(raw)
        self.rate_states.count()

    def loop(self, executor, keep_going=lambda: True):
        """Step until shutdown (or ``keep_going()`` is false), paced by ``real_time_factor``.

        Each publish period is one burst of physics steps that ends with ``/joint_states`` at
        sim time ``t_k``; the loop then sleeps until wall time ``t_k`` and starts the next
        burst with the newest command. So sim time runs at most one period ahead of wall
        time, never behind it waiting for a controller, and a command that arrives within one
        period of the state it answers acts from that state's time on (as it would in a
        ros2_control cycle: read, update, write), a later one a period later.
        """
        rtf = self.p.real_time_factor
        wall_per_step = self.p.time_step / rtf if rtf > 0 else 0.0
        self.publish_clock()
        self._wait_until_ready(executor, keep_going)
        t0 = time.monotonic()
        next_spin = t0
        while running(self.context) and keep_going():
            now = time.monotonic()
            if now >= next_spin:
                executor.spin_once(timeout_sec=0.0)
                self.diag.maybe_publish(now)
                next_spin = now + self.SPIN_PERIOD_S
            self._poll_commands()
            self.step()
            if self.p.lockstep and self.engaged and self.sim.step_count % self.publish_every == 0:
                self._wait_for_answer(executor)
                t0 = time.monotonic() - self.sim.step_count * wall_per_step
            if wall_per_step and self.sim.step_count % self.publish_every == 0:
                # the steps of one publish period run as a burst, then the loop sleeps until
                # the wall time of the state it just published: the controllers have one
                # period to answer it before the next burst uses the newest command
                ahead = t0 + self.sim.step_count * wall_per_step - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -MAX_LAG_S:
                    # behind schedule (the process was not scheduled): no catching up in a
                    # rush of states the controllers could not answer; sim time slows down
                    t0 -= ahead
                    self.diag.add('late periods (sim time slowed down)')

    def missing_subscribers(self):
        """The nodes of ``ready_subscribers`` that do not subscribe to /joint_states yet."""
        return missing_subscribers(self, self.js_pub, self.p.ready_subscribers)

    def _wait_until_ready(self, executor, keep_going):
        wait_until_ready(self, executor, keep_going, READY_ACK_TIMEOUT_S)

    def _wait_for_answer(self, executor):
        deadline = time.monotonic() + self.p.lockstep_timeout
        while (not self.answered and running(self.context)
               and (left := deadline - time.monotonic()) > 0):
            self._poll_commands()
            if not self.answered:
                executor.spin_once(timeout_sec=min(left, 0.001))
        if not self.answered and running(self.context):
            self.engaged = False
            self.get_logger().warn(f'lockstep: no command within {self.p.lockstep_timeout} s '
                                   f'of wall time; running free until the next one',
                                   throttle_duration_sec=5.0)

    def _report(self):
        a = self.answers.take()
        extra = {'answered fraction': a['fraction'], 'answered': a['answered'],
                 'joint states': a['states'], 'sim time (s)': self.sim.step_count *
                 self.p.time_step, 'holding': self.sim.holding, **self.sim.guard.counts(),
                 'limited near a position limit (steps)': self.sim.limited_steps}
        if a['latency'] is not None:
            extra['answer latency p50 (us)'], extra['answer latency p99 (us)'] = a['latency']
        if a['states'] == 0 or a['answered'] == 0:
            return OK, 'no controller answering' if not self.sim.holding else \
                'holding position (no valid command)', extra
        level = OK if a['fraction'] >= 0.995 else WARN
        return level, (f"{a['fraction']:.1%} of {a['states']} joint states answered before "
                       f"the next"), extra

    def destroy_node(self):
        self.sim.close()
        super().destroy_node()


class AnswerStats:
    """How the controllers keep up: of the published joint states, the fraction that got a
    fresh command before the next one, and the wall-clock latency from a state's
    publication to the command that answers it (the command's DDS source timestamp)."""

    def __init__(self):
        self.pending = False
        self.state_ns = 0
        self.states = self.answered = 0
        self.total_states = self.total_answered = 0
        self.latencies = []

    def state(self, step, wall_ns):
        if self.pending:
            self.states += 1          # the previous state went unanswered
        self.pending = True
        self.state_ns = wall_ns

    def answer(self, step, source_ns):
        if not self.pending:
            return                    # a second command for the same state
        self.pending = False
        self.states += 1
        self.answered += 1
        if source_ns:
            self.latencies.append(source_ns - self.state_ns)

    def take(self):
        """The figures since the last call (and the running totals)."""
        self.total_states += self.states
        self.total_answered += self.answered
        lat = None
        if self.latencies:
            p50, p99 = np.percentile(self.latencies, (50, 99)) / 1e3
            lat = (float(p50), float(p99))
        out = dict(states=self.states, answered=self.answered,
                   fraction=self.answered / self.states if self.states else 0.0, latency=lat)
        self.states = self.answered = 0
        self.latencies = []
        return out


def _steps_per(rate, time_step, name):
    """Physics steps per message at ``rate`` Hz of sim time (at least one)."""
    every = int(round(1.0 / (rate * time_step)))
    if every < 1:
        raise ParameterError(f"parameter {name!r} = {rate} Hz is faster than the physics step "
                             f"({1.0 / time_step:g} Hz); allowed: up to {1.0 / time_step:g}")
    return every


def _with_tool_tip(urdf, tip_link, offset, radius):
    """A copy of ``urdf`` (in a temporary directory) with a massless collision sphere fixed to
    ``tip_link`` at ``offset``; loaded with URDF_MERGE_FIXED_LINKS it becomes part of the tip
    link's collision shape and changes no mass or inertia (mesh paths made absolute)."""
    import os
    import tempfile
    import xml.etree.ElementTree as ET

    tree = ET.parse(urdf)
    root = tree.getroot()
    if tip_link not in [link.get('name') for link in root.findall('link')]:
        raise ParameterError(f"parameter 'tip_frame' = {tip_link!r} is not a link of {urdf}")
    here = os.path.dirname(os.path.abspath(urdf))
    for mesh in root.iter('mesh'):
        fn = mesh.get('filename', '')
        if fn and '://' not in fn and not os.path.isabs(fn):
            mesh.set('filename', os.path.join(here, fn))
    xyz = ' '.join(f'{float(x):.9g}' for x in offset)
    link = ET.SubElement(root, 'link', name='robolab_tool_tip')
    inertial = ET.SubElement(link, 'inertial')
    ET.SubElement(inertial, 'mass', value='0')
    ET.SubElement(inertial, 'inertia', ixx='0', ixy='0', ixz='0', iyy='0', iyz='0', izz='0')
    col = ET.SubElement(link, 'collision')
    ET.SubElement(col, 'origin', xyz=xyz, rpy='0 0 0')
    ET.SubElement(ET.SubElement(col, 'geometry'), 'sphere', radius=f'{float(radius):.9g}')
    joint = ET.SubElement(root, 'joint', name='robolab_tool_tip_joint', type='fixed')
    ET.SubElement(joint, 'parent', link=tip_link)
    ET.SubElement(joint, 'child', link='robolab_tool_tip')
    ET.SubElement(joint, 'origin', xyz='0 0 0', rpy='0 0 0')
    out = os.path.join(tempfile.mkdtemp(prefix='robolab_plant_'), os.path.basename(urdf))
    tree.write(out)
    return out


def _take_all(sub):
    """Every (message, info) waiting in subscription ``sub``, taken without an executor."""
    while True:
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        yield taken


def main(args=None):
    # a wait-set executor for the 20 Hz spins of parameter services and pushes: one per
    # spin is all it needs, and unlike the EventsExecutor it keeps no queue of the commands
    # the loop takes itself (~150 B each: the plant grew ~280 MB an hour)
    from rclpy.executors import SingleThreadedExecutor
    return run_node(ManipulatorPlant, args,
                    spin_fn=lambda node: spin_plant(node, SingleThreadedExecutor))


if __name__ == '__main__':
    sys.exit(main())
