"""endpoint_controller: endpoint position and force control of the arm (L3.4-3.7).

On every ``/joint_states`` (the control rate) it computes the measured endpoint pose (FK) and
publishes it on ``/endpoint_controller/pose``, in every mode. In the endpoint modes it also
runs one law of :mod:`robolab_ros.control.endpoint_control` and publishes the command on the
forward-command topic of its ``command_interface``:

==================  ==================================  =========================
``mode``            position / velocity interface       effort interface
==================  ==================================  =========================
joint               (no command: the joint controller commands the plant)
endpoint_position   (3.4) qd = J^+_DLS (xd_r + Kp e)    (3.5) impedance + tau_dyn
endpoint_force      (3.7) xd = K_F (F_r - F_m)          (3.6) F = F_r + K_F (F_r - F_m)
==================  ==================================  =========================

Inputs: ``/endpoint_controller/trajectory`` (trajectory_msgs/MultiDOFJointTrajectory of the
endpoint in ``base_frame``: ``transforms[0]``, optional ``velocities[0]`` and
``accelerations[0]`` per point; it starts at ``header.stamp``, or on receipt when the stamp
is zero; before any trajectory the controller holds the pose it measured first);
``/endpoint_controller/wrench_reference`` (geometry_msgs/WrenchStamped: the wrench the
endpoint should exert on the environment, in ``base_frame`` or, with that ``frame_id``, in
the tip frame); ``/force_torque_sensor_broadcaster/wrench`` (the wrist sensor: the wrench the
environment exerts on the tool, in the sensor frame named by ``header.frame_id``).

Diagnostics, in the endpoint modes: ``/endpoint_controller/reference`` (PoseStamped, the
sampled reference pose) and ``/endpoint_controller/wrench`` (WrenchStamped, F_m: the
measured wrench the endpoint exerts on the environment, base frame, about the endpoint),
both at the control rate. In joint mode the node only computes and publishes the pose, and
only while ``/endpoint_controller/pose`` has a subscriber (it follows ``/joint_states`` from
the moment one matches).

Safety: in ``endpoint_force`` mode a sensor reading older than ``wrench_timeout`` s (or none
yet) turns the force axes into position axes holding the present pose, with a throttled
warning, so a lost sensor never makes the arm push blindly.
"""

import sys

import numpy as np
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from robolab_ros import rotations
from robolab_ros.control.endpoint_control import (DYNAMICS, INTERFACES, MODES,
                                                  NULL_SPACE_TASKS, CartesianReference,
                                                  EndpointControlParams, EndpointController,
                                                  EndpointTrajectory, TimedTrajectory,
                                                  wrench_on_environment)
from robolab_ros.errors import InputError
from robolab_ros.manipulator.inverses import DLSParams
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.nodes.params import (Param, ParameterError, declare_all, finite_list,
                                      non_negative, one_of, positive, priority)
from robolab_ros.nodes.joint_states import JointStateReader
from robolab_ros.nodes.runtime import run_node
from robolab_ros.ros.diagnostics import OK, WARN, InputGaps, NodeDiagnostics
from robolab_ros.ros.topics import COMMAND_TOPICS, JOINT_STATES
from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf

TRAJECTORY_TOPIC = '/endpoint_controller/trajectory'
WRENCH_REFERENCE_TOPIC = '/endpoint_controller/wrench_reference'
POSE_TOPIC = '/endpoint_controller/pose'
REFERENCE_TOPIC = '/endpoint_controller/reference'
MEASURED_WRENCH_TOPIC = '/endpoint_controller/wrench'
FT_TOPIC = '/force_torque_sensor_broadcaster/wrench'
READY = [0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]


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
    'kp': Param([10.0] * 6, 'Kp of (3.4)/(4.15) per axis x y z rx ry rz, 1/s',
                _non_negative_list(6)),
    'stiffness': Param([1000.0, 1000.0, 1000.0, 5.0, 5.0, 5.0],
                       'impedance K (6.7), N/m and N m/rad', _non_negative_list(6)),
    'damping': Param([60.0, 60.0, 60.0, 0.1, 0.1, 0.1], 'impedance D (6.7), N s/m and '
                     'N m s/rad', _non_negative_list(6)),
    'force_gain': Param([1.0] * 6, 'K_F of (3.6) (torque law), dimensionless',
                        _non_negative_list(6)),
    'force_admittance': Param([0.002, 0.002, 0.002, 0.02, 0.02, 0.02],
                              'K_F of (3.7) (velocity law), m/(N s) and rad/(N m s)',
                              _non_negative_list(6)),
    'force_damping': Param([60.0, 60.0, 60.0, 0.1, 0.1, 0.1],
                           'D_F on the force axes of (3.6), N s/m and N m s/rad',
                           _non_negative_list(6)),
    'force_axes': Param([False, False, True, False, False, False],
                        'axes x y z rx ry rz (base frame) under force control; the others '
                        'follow the reference pose', _bools(6)),
    'dynamics': Param('full', "tau_dyn of (6.6) in the torque laws: 'none', 'gravity' or "
                      "'full' (M qdd_r + C qd + G)", one_of(*DYNAMICS)),
    'null_space_task': Param('posture', 'secondary task of the redundant DoF: '
                             + ', '.join(NULL_SPACE_TASKS), one_of(*NULL_SPACE_TASKS)),
    'null_space_gain': Param(1.0, 'k_N of the kinematic null space (5.1), 1/s', non_negative),
    'null_space_stiffness': Param(10.0, 'K_N of the dynamic null space (6.12), 1/s^2 (times '
                                  'M)', non_negative),
    'null_space_damping': Param(5.0, 'D_N of the dynamic null space, 1/s (times M)',
                                non_negative),
    'posture': Param(list(READY), "target of the 'posture' task, rad", finite_list()),
    'max_joint_velocity': Param([1.5] * 7, 'joint speed limit, rad/s', finite_list()),
    'max_joint_acceleration': Param([30.0] * 7, 'joint acceleration limit of the velocity '
                                    'laws, rad/s^2', finite_list()),
    'max_linear_speed': Param(0.5, 'commanded endpoint speed limit, m/s', positive),
    'max_angular_speed': Param(1.0, 'commanded endpoint angular speed limit, rad/s', positive),
    'max_force': Param(50.0, 'commanded endpoint force limit (torque laws), N', positive),
    'max_torque': Param(2.0, 'commanded endpoint moment limit (torque laws), N m; the wrist '
                        '(0.001 kg m^2) chatters under larger moments near singularities',
                        positive),
    'max_command_lead': Param(0.02, 'position interface: command minus measured position '
                              'limit, rad', positive),
    'speed_limit_damping': Param(50.0, 'torque laws: joint-speed brake beyond 0.8 '
                                 'max_joint_velocity, 1/s (times M)', non_negative),
    'dls_epsilon': Param(0.05, 'DLS: damping starts below this smallest singular value',
                         positive),
    'dls_lambda_max': Param(0.01, 'DLS: damping at the singularity (4.13)', positive),
    'wrench_timeout': Param(0.2, 'force mode: F/T readings older than this (s of sim time) '
                            'are stale', positive),
}


def _fill_pose(msg, T, stamp):
    """Write transform ``T`` (4, 4) and ``stamp`` into PoseStamped ``msg`` in place."""
    msg.header.stamp = stamp
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = T[:3, 3].tolist()
    o.w, o.x, o.y, o.z = rotations.quat_from_matrix(T[:3, :3]).tolist()
    return msg


def _vec3(v):
    return [v.x, v.y, v.z]


def trajectory_from_msg(msg):
    """(times (N,), poses (N, 4, 4), twists or None, accels or None) of a
    MultiDOFJointTrajectory; raises InputError naming the field and value."""
    if not msg.points:
        raise InputError('points is empty; expected at least one point')
    times, poses, twists, accels = [], [], [], []
    for k, pt in enumerate(msg.points):
        if not pt.transforms:
            raise InputError(f'points[{k}].transforms is empty; expected the endpoint pose')
        tf = pt.transforms[0]
        q = np.array([tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z])
        p = np.array(_vec3(tf.translation))
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(p))):
            raise InputError(f'points[{k}].transforms[0] is not finite: translation '
                             f'{p.tolist()}, rotation (w, x, y, z) {q.tolist()}')
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-3:
            raise InputError(f'points[{k}].transforms[0].rotation has norm {norm:.6g}; '
                             f'expected a unit quaternion')
        poses.append(rotations.make_transform(rotations.quat_to_matrix(q / norm), p))
        times.append(pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9)
        if pt.velocities:
            v = pt.velocities[0]
            twists.append(_vec3(v.linear) + _vec3(v.angular))
        if pt.accelerations:
            a = pt.accelerations[0]
            accels.append(_vec3(a.linear) + _vec3(a.angular))
    n = len(poses)
    for name, rows in (('velocities', twists), ('accelerations', accels)):
        if rows and len(rows) != n:
            raise InputError(f'{len(rows)} of {n} points have {name}; give them on every '
                             f'point or on none')
    return (np.array(times), np.array(poses), np.array(twists) if twists else None,
            np.array(accels) if accels else None)


def trajectory_to_msg(times, poses, twists=None, accels=None, t_start=0.0,
                      frame=IIWA_BASE_FRAME):
    """The MultiDOFJointTrajectory of timed endpoint points (the inverse of
    :func:`trajectory_from_msg`); ``t_start`` (s, sim time) goes to ``header.stamp`` (0: start
    on receipt)."""
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(t_start * 1e9)), 10**9)
    msg.joint_names = ['endpoint']
    for k, t in enumerate(times):
        T = poses[k]
        pt = MultiDOFJointTrajectoryPoint()
        tf = Transform()
        tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in T[:3, 3])
        x, y, z, w = rotations.quat_to_xyzw(rotations.quat_from_matrix(T[:3, :3]))
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = (float(x), float(y),
                                                                       float(z), float(w))
        pt.transforms = [tf]
        for rows, field in ((twists, 'velocities'), (accels, 'accelerations')):
            if rows is not None:
                tw = Twist()
                tw.linear.x, tw.linear.y, tw.linear.z = (float(c) for c in rows[k][:3])
                tw.angular.x, tw.angular.y, tw.angular.z = (float(c) for c in rows[k][3:])
                setattr(pt, field, [tw])
        pt.time_from_start.sec, pt.time_from_start.nanosec = divmod(int(round(t * 1e9)), 10**9)
        msg.points.append(pt)
    return msg


class EndpointControllerNode(Node):
    def __init__(self):
        super().__init__('endpoint_controller')
        self.p = p = declare_all(self, PARAMETERS)
        self.joints = list(p.joints)
        n = len(self.joints)
        for name in ('posture', 'max_joint_velocity', 'max_joint_acceleration'):
            if len(getattr(p, name)) != n:
                raise ParameterError(f'parameter {name!r} has {len(getattr(p, name))} values; '
                                     f'expected {n} (one per joint)')
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints, tool_offset=p.tool_offset)
        torque = p.command_interface == 'effort'
        try:
            params = EndpointControlParams(
                mode=p.mode, interface=p.command_interface, kp=p.kp, stiffness=p.stiffness,
                damping=p.damping, force_gain=p.force_gain if torque else p.force_admittance,
                force_damping=p.force_damping, force_axes=p.force_axes, posture=p.posture,
                max_joint_velocity=p.max_joint_velocity,
                max_joint_acceleration=p.max_joint_acceleration, dynamics=p.dynamics,
                null_space_task=p.null_space_task, null_space_gain=p.null_space_gain,
                null_space_stiffness=p.null_space_stiffness,
                null_space_damping=p.null_space_damping, max_linear_speed=p.max_linear_speed,
                max_angular_speed=p.max_angular_speed, max_force=p.max_force,
                max_torque=p.max_torque, max_command_lead=p.max_command_lead,
                speed_limit_damping=p.speed_limit_damping,
                dls=DLSParams(p.dls_epsilon, p.dls_lambda_max))
        except InputError as exc:
            raise ParameterError(f'endpoint controller parameters: {exc}') from None
        self.ctrl = EndpointController(self.model, params)
        # a copy that holds every axis in position: used when the F/T reading is stale
        self.ctrl_hold = EndpointController(self.model, EndpointControlParams(
            **{**params.__dict__, 'mode': 'endpoint_position'}))
        self.commanding = p.mode != 'joint'
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.last_stamp = None
        self.trajectory = None        # TimedTrajectory
        self.pending = None           # a trajectory message that came before the first state
        self.hold = None              # CartesianReference held without a trajectory
        self.wrench_ref = np.zeros(6)
        self.ft = None                # (stamp s, frame, force (3,), torque (3,))
        self.stale_hold = None        # reference frozen while the F/T reading is stale
        self.q_last = None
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
        self.command = Float64MultiArray()
        self.cmd_pub = None
        self.state_sub = None
        if self.commanding:
            self.pose_pub = self.create_publisher(PoseStamped, POSE_TOPIC, 10)
            self._follow_states(True)
        else:
            # joint mode only measures: follow /joint_states only while someone subscribes
            # to the pose (a recorder, a probe), so an idle graph does not pay 500 Hz for it
            self.pose_pub = self.create_publisher(
                PoseStamped, POSE_TOPIC, 10,
                event_callbacks=PublisherEventCallbacks(matched=self._on_pose_matched))
        if self.commanding:
            # joint mode only measures: no sensor, trajectory or reference inputs (the plant
            # publishes the wrist wrench only while someone listens)
            self.ref_pub = self.create_publisher(PoseStamped, REFERENCE_TOPIC, 10)
            self.wrench_pub = self.create_publisher(WrenchStamped, MEASURED_WRENCH_TOPIC, 10)
            self.cmd_pub = self.create_publisher(Float64MultiArray,
                                                 COMMAND_TOPICS[p.command_interface], 10)
            self.create_subscription(MultiDOFJointTrajectory, TRAJECTORY_TOPIC,
                                     self._on_trajectory, 10)
            self.create_subscription(WrenchStamped, WRENCH_REFERENCE_TOPIC,
                                     self._on_wrench_ref, 10)
            self.create_subscription(WrenchStamped, FT_TOPIC, self._on_ft, 1)
        law = params.law
        self.get_logger().info(
            f'mode {p.mode}, {p.command_interface} interface'
            + (f', law ({law})' if law else ', measuring only (joint mode)')
            + f', null space {p.null_space_task}, dynamics {p.dynamics}')

    def _report(self):
        if not self.commanding:
            if self.state_sub is None:
                return OK, 'joint mode: idle (no subscriber to the pose)', {}
            if self.last_stamp is None:
                return WARN, 'no /joint_states yet', {}
            return OK, 'joint mode: measuring the endpoint pose', {}
        if self.last_stamp is None:
            return WARN, 'no /joint_states yet', {}
        extra = {}
        if self.p.mode == 'endpoint_force':
            extra['force reading'] = 'stale' if self.stale_hold is not None else 'fresh'
        doing = 'following a trajectory' if self.trajectory is not None else 'holding the pose'
        level = WARN if self.stale_hold is not None else OK
        return level, f'{self.p.mode}, {self.p.command_interface} interface, {doing}', extra

    # -- inputs ----------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        frame = msg.header.frame_id
        if frame not in ('', self.p.base_frame):
            self.get_logger().error(f'rejected {TRAJECTORY_TOPIC}: header.frame_id {frame!r}; '
                                    f'expected {self.p.base_frame!r}')
            return
        try:
            times, poses, twists, accels = trajectory_from_msg(msg)
            traj = EndpointTrajectory(times, poses, twists, accels)
        except InputError as exc:
            self.get_logger().error(f'rejected {TRAJECTORY_TOPIC}: {exc}')
            return
        if self.last_stamp is None:
            self.pending = (msg, traj)
            return
        self._start(msg, traj)

    def _start(self, msg, traj):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        t0 = stamp if stamp > 0 else self.last_stamp
        current = self._reference(t0 if t0 > self.last_stamp else self.last_stamp)
        self.trajectory = TimedTrajectory(traj, t0, start_reference=current)
        self.stale_hold = None
        self.get_logger().info(f'new endpoint trajectory: {len(traj.times)} points, '
                               f'{traj.duration:.3f} s, starts at t = {t0:.3f} s')

    def _on_wrench_ref(self, msg):
        w = msg.wrench
        F = np.array(_vec3(w.force) + _vec3(w.torque))
        if not np.all(np.isfinite(F)):
            self.get_logger().error(f'rejected {WRENCH_REFERENCE_TOPIC}: non-finite wrench '
                                    f'{F.tolist()}')
            return
        frame = msg.header.frame_id
        if frame in ('', self.p.base_frame):
            self.wrench_ref = F
        elif frame == self.p.tip_frame and self.q_last is not None:
            R = self.model.fk(self.q_last)[:3, :3]
            self.wrench_ref = np.concatenate([R @ F[:3], R @ F[3:]])
        else:
            self.get_logger().error(f'rejected {WRENCH_REFERENCE_TOPIC}: header.frame_id '
                                    f'{frame!r}; expected {self.p.base_frame!r} or '
                                    f'{self.p.tip_frame!r}')
            return
        self.get_logger().info(f'wrench reference {np.round(self.wrench_ref, 3).tolist()} '
                               f'(base frame)')

    def _on_ft(self, msg):
        w = msg.wrench
        f, m = np.array(_vec3(w.force)), np.array(_vec3(w.torque))
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m))):
            self.get_logger().warn(f'dropped {FT_TOPIC}: non-finite wrench {f.tolist()} '
                                   f'{m.tolist()}', throttle_duration_sec=1.0)
            return
        frame = msg.header.frame_id
        try:
            self.model.frame_id(frame)
        except InputError:
            self.get_logger().warn(f'dropped {FT_TOPIC}: header.frame_id {frame!r} is not a '
                                   f'frame of the robot model', throttle_duration_sec=1.0)
            return
        self.ft = (msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, frame, f, m)

    # -- the tick --------------------------------------------------------------------------
    def _reference(self, t):
        if self.stale_hold is not None:
            return self.stale_hold
        if self.trajectory is not None:
            return self.trajectory.sample(t)
        return self.hold

    def _measured_wrench(self, q, T, t):
        if self.ft is None:
            return None
        stamp, frame, f, m = self.ft
        if t - stamp > self.p.wrench_timeout:
            return None
        return wrench_on_environment(self.model.frame_pose(q, frame), T[:3, 3], f, m)

    def _follow_states(self, follow):
        if follow and self.state_sub is None:
            # depth 1: a control tick always uses the newest state (a late tick skips the
            # states it missed instead of queueing delay)
            self.state_sub = self.create_subscription(JointState, JOINT_STATES,
                                                      self._on_state, 1)
        elif not follow and self.state_sub is not None:
            self.destroy_subscription(self.state_sub)
            self.state_sub = None
            self.last_stamp = None

    def _on_pose_matched(self, info):
        self._follow_states(info.current_count > 0)

    def _on_state(self, msg):
        t0 = self.tick_timer.start()
        self.rate_in.count()
        self._tick(msg)
        self.tick_timer.stop(t0)

    def _tick(self, msg):
        state = self.reader.read(msg)
        if state is None:
            self.diag.add('dropped joint states (malformed)')
            return
        t, q, qd = state
        first = self.last_stamp is None
        if not first and t <= self.last_stamp:
            return
        dt = None if first else t - self.last_stamp
        self.last_stamp = t
        self.q_last = q
        if first:
            self.hold = CartesianReference.hold(self.model.fk(q))
            if self.pending is not None:
                self._start(*self.pending)
                self.pending = None
        if not self.commanding:          # joint mode: measure and publish the pose, no more
            self.pose_pub.publish(_fill_pose(self.pose_msg, self.model.fk(q), msg.header.stamp))
            self.ticks += 1
            return
        T = self.model.fk(q)
        ref = self._reference(t)
        ctrl = self.ctrl
        F_m = self._measured_wrench(q, T, t)
        if self.p.mode == 'endpoint_force' and F_m is None:
            if self.stale_hold is None:
                self.stale_hold = CartesianReference.hold(T)
                self.ctrl_hold.q_command = self.ctrl.q_command
                self.ctrl_hold.qdot_command = self.ctrl.qdot_command
            self.get_logger().warn(f'no force/torque reading on {FT_TOPIC} for '
                                   f'{self.p.wrench_timeout} s: holding the present pose',
                                   throttle_duration_sec=1.0)
            ref, ctrl = self.stale_hold, self.ctrl_hold
        elif self.stale_hold is not None and F_m is not None:
            self.ctrl.q_command = self.ctrl_hold.q_command
            self.ctrl.qdot_command = self.ctrl_hold.qdot_command
            self.stale_hold = None
            self.hold = CartesianReference.hold(T)
            if self.trajectory is not None and self.trajectory.finished(t):
                self.trajectory = None
            ref = self._reference(t)
        stamp = msg.header.stamp
        if dt is None:
            out_T = T
        else:
            self.gaps.update(dt)
            # the law acts on the measured interval between states, not the nominal period
            out = ctrl.update(q, qd, dt, ref, self.wrench_ref, F_m)
            out_T = out.T
            if out.command is not None:
                self.command.data = out.command.tolist()
                self.cmd_pub.publish(self.command)
                self.rate_out.count()
                if out.limited:
                    self.get_logger().info(f'limited this tick: {", ".join(out.limited)} '
                                           f'(DLS lambda {out.damping:.4g}, sigma_min '
                                           f'{out.sigma_min:.4g})', throttle_duration_sec=1.0)
        self.pose_pub.publish(_fill_pose(self.pose_msg, out_T, stamp))
        # the two diagnostic topics only while someone listens (a bag, a plot): each publish
        # costs ~100 us of CPU on this machine
        if self.ref_pub.get_subscription_count():
            self.ref_pub.publish(_fill_pose(self.ref_msg, ref.T, stamp))
        if F_m is not None and self.wrench_pub.get_subscription_count():
            wm = self.wrench_msg
            wm.header.stamp = stamp
            f, m = wm.wrench.force, wm.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = F_m.tolist()
            self.wrench_pub.publish(wm)
        self.ticks += 1


def main(args=None):
    return run_node(EndpointControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
