"""endpoint_controller: endpoint position and force control of the arm (§3.4-§3.7).

On every ``/joint_states`` (the control rate) it computes the measured endpoint pose (FK) and
publishes it on ``/endpoint_controller/pose``, in every mode. In the endpoint modes it also
runs one law of :mod:`robolab_ros.control.endpoint_control` and publishes the command on the
forward-command topic of its ``command_interface``:

==================  ==================================  =========================
``mode``            position / velocity interface       effort interface
==================  ==================================  =========================
joint               (no command: the joint controller commands the plant)
endpoint_position   §3.4 qd = J^+_DLS (xd_r + Kp e)     §3.5 impedance + tau_dyn
endpoint_force      §3.7 xd = K_F (F_r - F_m)           §3.6 F = F_r + K_F (F_r - F_m)
==================  ==================================  =========================

Inputs: ``/endpoint_controller/trajectory`` (trajectory_msgs/MultiDOFJointTrajectory of the
endpoint in ``base_frame``: ``transforms[0]``, optional ``velocities[0]`` and
``accelerations[0]`` per point; it starts at ``header.stamp``, or on receipt when the stamp
is zero; before any trajectory the controller holds the pose it measured first);
``/endpoint_controller/wrench_reference`` (geometry_msgs/WrenchStamped: the wrench the
endpoint should exert on the environment, in ``base_frame`` or, with that ``frame_id``, in
the tip frame); ``/force_torque_sensor_broadcaster/wrench`` (the wrist sensor: the wrench the
environment exerts on the tool, in the sensor frame named by ``header.frame_id``), or,
with ``wrench_source: joint_torques``, no sensor: F_m is estimated from the ``effort`` of each
``/joint_states`` (the motors' torques), F = J^-T (tau - C(q, qd) qd - G(q)) (4.9), and the
node does not subscribe to the sensor (see
:func:`~robolab_ros.control.endpoint_loop.check_wrench_source` for the command interfaces
that allows).

Diagnostics, in the endpoint modes: ``/endpoint_controller/reference`` (PoseStamped, the
sampled reference pose) and ``/endpoint_controller/wrench`` (WrenchStamped, F_m: the
measured wrench the endpoint exerts on the environment, base frame, about the endpoint),
both at the control rate. In joint mode the node only computes and publishes the pose, and
only while ``/endpoint_controller/pose`` has a subscriber (it follows ``/joint_states`` from
the moment one matches).

Safety: in ``endpoint_force`` mode a sensor reading (or a joint-torque estimate: a state
with valid efforts) older than ``wrench_timeout`` s (or none yet) turns the force axes into
position axes holding the present pose, with a throttled warning, so a lost sensor never
makes the arm push blindly.
"""

import dataclasses
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from robolab_ros.control.endpoint_control import (DYNAMICS, INTERFACES, LAW_SECTIONS, MODES,
                                                  NULL_SPACE_TASKS, EndpointControlParams)
from robolab_ros.control.endpoint_loop import (WRENCH_SOURCES, EndpointLoop,
                                               check_wrench_source)
from robolab_ros.errors import InputError
from robolab_ros.manipulator.inverses import DLSParams
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.ros.cdr import Float64ArrayWriter
from robolab_ros.ros.joint_states import JointStateReader
from robolab_ros.ros.params import (Param, ParameterError, declare_all, finite_list,
                                      non_negative, one_of, positive, priority)
from robolab_ros.ros.runtime import run_node
from robolab_ros.robots import (IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_READY, IIWA_TIP_FRAME,
                                resolve_urdf)
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import OK, WARN, InputGaps, NodeDiagnostics
from robolab_ros.ros.latest import LatestMessage
from robolab_ros.ros.topics import (COMMAND_TOPICS, ENDPOINT_POSE, ENDPOINT_REFERENCE,
                                    ENDPOINT_TRAJECTORY, ENDPOINT_WRENCH, FORCE_TORQUE,
                                    JOINT_STATES, WRENCH_REFERENCE)
from robolab_ros.trajectories.endpoint import EndpointTrajectory


def _bools(length):
    def check(v):
        ok = len(v) == length and all(isinstance(x, bool) for x in v)
        return None if ok else f'a list of {length} booleans'
    return check


def _non_negative_list(length):
    def check(v):
        bad = finite_list(length)(v)
        if bad is None and any(x < 0 for x in v):
            return f'a list of {length} finite numbers >= 0'
        return bad
    return check


PARAMETERS = {
    'thread_priority': Param(0, 'SCHED_FIFO priority of the process, 1..99 (ros2_control '
                             "convention); 0 = normal scheduling", priority),
    'mode': Param('joint', "which controller commands the plant: 'joint' (the joint "
                  "controller; this node only measures), 'endpoint_position', 'endpoint_force'",
                  one_of(*MODES)),
    'command_interface': Param('position', 'command topic to publish on (the plant\'s motor '
                               'type: position/velocity = position-controlled, effort = '
                               'torque-controlled)', one_of(*INTERFACES)),
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'joints': Param(list(IIWA_JOINTS), 'joint names, in command order'),
    'base_frame': Param(IIWA_BASE_FRAME, 'frame of trajectories, references and the pose'),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint link of the URDF'),
    'tool_offset': Param([0.0, 0.0, 0.0], 'endpoint in the tip frame, m', finite_list(3)),
    'kp': Param([10.0] * 6, 'Kp of (3.8)/(4.15) per axis x y z rx ry rz, 1/s',
                _non_negative_list(6), live=True),
    'stiffness': Param([1000.0, 1000.0, 1000.0, 5.0, 5.0, 5.0],
                       'impedance K (6.7), N/m and N m/rad', _non_negative_list(6), live=True),
    'damping': Param([60.0, 60.0, 60.0, 0.1, 0.1, 0.1], 'impedance D (6.7), N s/m and '
                     'N m s/rad', _non_negative_list(6), live=True),
    'force_gain': Param([1.0] * 6, 'K_F of (3.13) (torque law), dimensionless',
                        _non_negative_list(6), live=True),
    'force_admittance': Param([0.002, 0.002, 0.002, 0.02, 0.02, 0.02],
                              'K_F of (3.16) (velocity law), m/(N s) and rad/(N m s)',
                              _non_negative_list(6), live=True),
    'force_damping': Param([60.0, 60.0, 60.0, 0.1, 0.1, 0.1],
                           'D_F on the force axes of (3.13), N s/m and N m s/rad',
                           _non_negative_list(6), live=True),
    'force_axes': Param([False, False, True, False, False, False],
                        'axes x y z rx ry rz (base frame) under force control; the others '
                        'follow the reference pose', _bools(6)),
    'dynamics': Param('full', "tau_dyn of (6.6) in the torque laws: 'none', 'gravity' or "
                      "'full' (M qdd_r + C qd + G)", one_of(*DYNAMICS)),
    'null_space_task': Param('posture', 'secondary task of the redundant DoF: '
                             + ', '.join(NULL_SPACE_TASKS), one_of(*NULL_SPACE_TASKS)),
    'null_space_gain': Param(1.0, 'k_N of the kinematic null space (5.1), 1/s', non_negative,
                             live=True),
    'null_space_stiffness': Param(10.0, 'K_N of the dynamic null space (6.12), 1/s^2 (times '
                                  'M)', non_negative, live=True),
    'null_space_damping': Param(5.0, 'D_N of the dynamic null space, 1/s (times M)',
                                non_negative, live=True),
    'posture': Param(list(IIWA_READY), "target of the 'posture' task, rad", finite_list(),
                     live=True),
    'max_joint_velocity': Param([1.5] * 7, 'joint speed limit, rad/s', finite_list(), live=True),
    'max_joint_acceleration': Param([30.0] * 7, 'joint acceleration limit of the velocity '
                                    'laws, rad/s^2', finite_list(), live=True),
    'max_linear_speed': Param(0.5, 'commanded endpoint speed limit, m/s', positive, live=True),
    'max_angular_speed': Param(1.0, 'commanded endpoint angular speed limit, rad/s', positive,
                               live=True),
    'max_force': Param(50.0, 'commanded endpoint force limit (torque laws), N', positive,
                       live=True),
    'max_torque': Param(2.0, 'commanded endpoint moment limit (torque laws), N m; the wrist '
                        '(0.001 kg m^2) chatters under larger moments near singularities',
                        positive, live=True),
    'max_command_lead': Param(0.02, 'position interface: command minus measured position '
                              'limit, rad', positive, live=True),
    'speed_limit_damping': Param(50.0, 'torque laws: joint-speed brake beyond 0.8 '
                                 'max_joint_velocity, 1/s (times M)', non_negative, live=True),
    'dls_epsilon': Param(0.05, 'DLS: damping starts below this smallest singular value',
                         positive, live=True),
    'dls_lambda_max': Param(0.01, 'DLS: damping at the singularity (4.13)', positive, live=True),
    'max_input_gap': Param(0.25, 's of sim time between two joint states beyond which the '
                           'inputs count as stopped (a cut link, a stalled driver; the plant '
                           'holds after its command_timeout): the trajectory resumes where '
                           'it was instead of jumping ahead', positive, live=True),
    'wrench_timeout': Param(0.2, 'force mode: F/T readings (or joint-torque estimates) older '
                            'than this (s of sim time) are stale', positive, live=True),
    'wrench_source': Param('sensor', "where the measured wrench F_m comes from: 'sensor' (the "
                           "wrist F/T sensor) or 'joint_torques' (F = J^-T (tau - C qd - G) "
                           "(4.9) from the /joint_states effort; not with the effort or "
                           "position interface)", one_of(*WRENCH_SOURCES)),
}


def check_parameters(p):
    """The cross-checks of the parameters, at start and on every live change."""
    n = len(p.joints)
    for name in ('posture', 'max_joint_velocity', 'max_joint_acceleration'):
        if len(getattr(p, name)) != n:
            raise ParameterError(f'parameter {name!r} has {len(getattr(p, name))} values; '
                                 f'expected {n} (one per joint)')
    try:
        check_wrench_source(p.wrench_source, p.command_interface)
    except InputError as exc:
        raise ParameterError(f'parameter {"wrench_source"!r} = {p.wrench_source!r} is '
                             f'invalid: {exc}') from None


def control_params(p, base=None):
    """EndpointControlParams of the parameters; with ``base`` (the running controller's)
    ``dataclasses.replace`` of it with the tunable fields, so its validation runs again.
    Raises ParameterError with the reason."""
    torque = p.command_interface == 'effort'
    tunable = dict(
        kp=p.kp, stiffness=p.stiffness, damping=p.damping,
        force_gain=p.force_gain if torque else p.force_admittance,
        force_damping=p.force_damping, posture=p.posture,
        max_joint_velocity=p.max_joint_velocity,
        max_joint_acceleration=p.max_joint_acceleration, null_space_gain=p.null_space_gain,
        null_space_stiffness=p.null_space_stiffness,
        null_space_damping=p.null_space_damping, max_linear_speed=p.max_linear_speed,
        max_angular_speed=p.max_angular_speed, max_force=p.max_force,
        max_torque=p.max_torque, max_command_lead=p.max_command_lead,
        speed_limit_damping=p.speed_limit_damping)
    try:
        dls = DLSParams(p.dls_epsilon, p.dls_lambda_max)
        if base is not None:
            return dataclasses.replace(base, dls=dls, **tunable)
        return EndpointControlParams(
            mode=p.mode, interface=p.command_interface, force_axes=p.force_axes,
            dynamics=p.dynamics, null_space_task=p.null_space_task, dls=dls, **tunable)
    except InputError as exc:
        raise ParameterError(f'endpoint controller parameters: {exc}') from None


class EndpointControllerNode(Node):
    def __init__(self):
        super().__init__('endpoint_controller')
        self.p = p = declare_all(self, PARAMETERS, apply=self._apply)
        self.joints = list(p.joints)
        check_parameters(p)
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints, tool_offset=p.tool_offset)
        params = control_params(p)
        self.loop = EndpointLoop(self.model, params, p.wrench_timeout, p.wrench_source)
        self.from_torques = p.wrench_source == 'joint_torques'
        self.commanding = p.mode != 'joint'
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.last_stamp = None        # joint mode: the latest state measured
        self.ticks = 0
        self.diag = NodeDiagnostics(self, report=self._report)
        self.gaps = InputGaps(self.diag, self.get_logger())
        self.rate_in = self.diag.rate('joint_states in')
        self.rate_out = self.diag.rate('commands out')
        self.tick_timer = self.diag.tick_timer('tick')
        # messages filled in place every tick
        self.pose_msg = PoseStamped()
        self.pose_msg.header.frame_id = p.base_frame
        self.ref_msg = PoseStamped()
        self.ref_msg.header.frame_id = p.base_frame
        self.wrench_msg = WrenchStamped()
        self.wrench_msg.header.frame_id = p.base_frame
        self.command = Float64ArrayWriter(len(self.joints))
        self._stamp = Time()           # the stamp of the state a tick acts on
        self.last_wall = None          # monotonic wall time of the latest state acted on
        self.cmd_pub = None
        self.state_sub = None
        if self.commanding:
            self.pose_pub = self.create_publisher(PoseStamped, ENDPOINT_POSE, 10)
            self._follow_states(True)
        else:
            # joint mode only measures: follow /joint_states only while someone subscribes
            # to the pose (a recorder, a probe), so an idle graph does not pay 500 Hz for it
            self.pose_pub = self.create_publisher(
                PoseStamped, ENDPOINT_POSE, 10,
                event_callbacks=PublisherEventCallbacks(matched=self._on_pose_matched))
        if self.commanding:
            # joint mode only measures: no sensor, trajectory or reference inputs (the plant
            # publishes the wrist wrench only while someone listens)
            self.ref_pub = self.create_publisher(PoseStamped, ENDPOINT_REFERENCE, 10)
            self.wrench_pub = self.create_publisher(WrenchStamped, ENDPOINT_WRENCH, 10)
            self.cmd_pub = self.create_publisher(Float64MultiArray,
                                                 COMMAND_TOPICS[p.command_interface], 10)
            self.create_subscription(MultiDOFJointTrajectory, ENDPOINT_TRAJECTORY,
                                     self._on_trajectory, 10)
            self.create_subscription(WrenchStamped, WRENCH_REFERENCE,
                                     self._on_wrench_ref, 10)
            # the wrist reading is taken with each joint state, not handled on arrival: no
            # executor wake-up and no Python per 500 Hz sensor message; with the joint-torque
            # estimate there is no sensor to follow (and the plant skips publishing it)
            self.ft_latest = None
            if not self.from_torques:
                self.ft_latest = LatestMessage(self, WrenchStamped, FORCE_TORQUE)
                self.ft_latest.open()
            self.ft_taken = None
        law = params.law
        self.get_logger().info(
            f'mode {p.mode}, {p.command_interface} interface'
            + (f', law {law} ({LAW_SECTIONS[law]})' if law else ', measuring only (joint mode)')
            + f', null space {p.null_space_task}, dynamics {p.dynamics}'
            + (f', wrench from {p.wrench_source}' if p.mode == 'endpoint_force' else ''))

    def _apply(self, new, changes):
        """Live tuning (ros/params.py): the start checks, a new EndpointControlParams by
        ``dataclasses.replace`` (its validation runs), handed to the loop's controllers
        without resetting their command state; from the next tick on."""
        check_parameters(new)
        params = control_params(new, self.loop.params)
        try:
            self.loop.set_params(params, new.wrench_timeout)
        except InputError as exc:
            raise ParameterError(f'endpoint controller parameters: {exc}') from None

    def _report(self):
        if not self.commanding:
            if self.state_sub is None:
                return OK, 'joint mode: idle (no subscriber to the pose)', {}
            if self.last_stamp is None:
                return WARN, 'no /joint_states yet', {}
            return OK, 'joint mode: measuring the endpoint pose', {}
        if self.loop.last_t is None:
            return WARN, 'no /joint_states yet', {}
        age = time.monotonic() - self.last_wall
        if age > self.p.max_input_gap:
            return WARN, f'no /joint_states for {age:.1f} s (stale input)', {}
        extra = {}
        if self.p.mode == 'endpoint_force':
            extra['force reading'] = 'stale' if self.loop.sensor_stale else 'fresh'
            extra['wrench source'] = self.p.wrench_source
        level = WARN if self.loop.sensor_stale else OK
        return (level, f'{self.p.mode}, {self.p.command_interface} interface, '
                f'{self.loop.status()}', extra)

    # -- inputs ----------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        frame = msg.header.frame_id
        try:
            if frame not in ('', self.p.base_frame):
                raise InputError(f'header.frame_id {frame!r}; expected {self.p.base_frame!r}')
            traj = EndpointTrajectory(*conversions.endpoint_trajectory_arrays(msg))
        except InputError as exc:
            self.get_logger().error(f'rejected {ENDPOINT_TRAJECTORY}: {exc}')
            return
        t0 = self.loop.start_trajectory(traj, conversions.seconds(msg.header.stamp))
        when = 'with the first joint state' if t0 is None else f'at t = {t0:.3f} s'
        self.get_logger().info(f'new endpoint trajectory: {len(traj.times)} points, '
                               f'{traj.duration:.3f} s, starts {when}')

    def _on_wrench_ref(self, msg):
        frame = {'': 'base', self.p.base_frame: 'base', self.p.tip_frame: 'tip'}.get(
            msg.header.frame_id)
        try:
            if frame is None:
                raise InputError(f'header.frame_id {msg.header.frame_id!r}; expected '
                                 f'{self.p.base_frame!r} or {self.p.tip_frame!r}')
            F = self.loop.set_wrench_reference(np.concatenate(
                conversions.wrench_arrays(msg.wrench)), frame)
        except InputError as exc:
            self.get_logger().error(f'rejected {WRENCH_REFERENCE}: {exc}')
            return
        self.get_logger().info(f'wrench reference {np.round(F, 3).tolist()} (base frame)')

    def _effort(self, tau):
        """The state's efforts (N m, ``joints`` order, from the reader), or None (with a
        throttled warning naming the field) when they are missing, short or not finite."""
        if tau is not None and np.isfinite(tau).all():
            return tau
        self.diag.add('joint states without valid effort')
        self.get_logger().warn(f'{JOINT_STATES} effort '
                               f'{"missing or short" if tau is None else tau.tolist()}: '
                               f'expected {len(self.joints)} finite torques (N m) for the '
                               f'joint-torque wrench estimate', throttle_duration_sec=1.0)
        return None

    def _on_ft(self, msg):
        try:
            self.loop.set_sensor_reading(conversions.seconds(msg.header.stamp),
                                         msg.header.frame_id,
                                         *conversions.wrench_arrays(msg.wrench))
        except InputError as exc:
            self.get_logger().warn(f'dropped {FORCE_TORQUE}: {exc}', throttle_duration_sec=1.0)

    # -- the tick --------------------------------------------------------------------------
    def _follow_states(self, follow):
        if follow and self.state_sub is None:
            # depth 1: a control tick always uses the newest state (a late tick skips the
            # states it missed instead of queueing delay)
            # raw: the state is read from its CDR bytes (ros/cdr.py), no Python message
            self.state_sub = self.create_subscription(JointState, JOINT_STATES,
                                                      self._on_state, 1, raw=True)
        elif not follow and self.state_sub is not None:
            self.destroy_subscription(self.state_sub)
            self.state_sub = None
            self.last_stamp = None

    def _on_pose_matched(self, info):
        self._follow_states(info.current_count > 0)

    def _on_state(self, raw):
        t0 = self.tick_timer.start()
        self.rate_in.count()
        self._tick(raw)
        self.tick_timer.stop(t0)

    def _tick(self, raw):
        state = self.reader.read_raw(raw, effort=True)
        if state is None:
            self.diag.add('dropped joint states (malformed)')
            return
        t, q, qd, tau = state
        stamp = self._stamp
        stamp.sec, stamp.nanosec = conversions.sec_nsec(t)
        if not self.commanding:          # joint mode: measure and publish the pose, no more
            if self.last_stamp is None or t > self.last_stamp or \
                    self.gaps.went_back(t, self.last_stamp, self.p.max_input_gap):
                self.last_stamp = t
                self.pose_msg.header.stamp = stamp
                conversions.fill_pose(self.pose_msg.pose, self.model.fk(q))
                self.pose_pub.publish(self.pose_msg)
                self.ticks += 1
            return
        effort = None
        if self.ft_latest is not None:
            ft = self.ft_latest.take()
            if ft is not None and ft is not self.ft_taken:
                self.ft_taken = ft
                self._on_ft(ft)
        elif self.p.mode == 'endpoint_force' or self.wrench_pub.get_subscription_count():
            effort = self._effort(tau)            # F_m from the joint torques (4.9)
        last = self.loop.last_t
        law_dt = None
        pause = 0.0
        if last is not None and t > last:
            pause, law_dt = self.gaps.gap(t - last, self.p.max_input_gap)
            self.loop.pause(pause)
        elif last is not None and self.gaps.went_back(t, last, self.p.max_input_gap):
            self.loop.restart_clock()      # this state is taken as a first one
        self.last_wall = time.monotonic()
        tick = self.loop.update(t, q, qd, effort, dt=law_dt)
        if tick is None:
            return
        if tick.sensor_lost or self.loop.sensor_stale:
            what = (f'valid effort on {JOINT_STATES}' if self.from_torques else
                    f'force/torque reading on {FORCE_TORQUE}')
            self.get_logger().warn(f'no {what} for {self.p.wrench_timeout} s: holding the '
                                   f'present pose', throttle_duration_sec=1.0)
        out = tick.command
        if out is not None:
            if not pause:
                self.gaps.update(t - last)   # a gap (or a jump ahead) is not skipped states
            if out.command is not None:
                self.cmd_pub.publish(self.command.encode(out.command))
                self.rate_out.count()
                if out.limited:
                    self.get_logger().info(f'limited this tick: {", ".join(out.limited)} '
                                           f'(DLS lambda {out.damping:.4g}, sigma_min '
                                           f'{out.sigma_min:.4g})', throttle_duration_sec=1.0)
        self.pose_msg.header.stamp = stamp
        conversions.fill_pose(self.pose_msg.pose, tick.T)
        self.pose_pub.publish(self.pose_msg)
        # the two diagnostic topics only while someone listens (a bag, a plot): each publish
        # costs ~100 us of CPU on this machine
        if self.ref_pub.get_subscription_count():
            self.ref_msg.header.stamp = stamp
            conversions.fill_pose(self.ref_msg.pose, tick.reference.T)
            self.ref_pub.publish(self.ref_msg)
        if tick.wrench is not None and self.wrench_pub.get_subscription_count():
            wm = self.wrench_msg
            wm.header.stamp = stamp
            conversions.fill_wrench(wm.wrench, tick.wrench[:3], tick.wrench[3:])
            self.wrench_pub.publish(wm)
        self.ticks += 1


def main(args=None):
    return run_node(EndpointControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
