"""trajectory_generator: times the planner's paths and commands the controllers (L8).

Subscribes

- ``/manipulator_planner/joint_path`` (trajectory_msgs/JointTrajectory): untimed joint
  waypoints (positions only; ``time_from_start`` is ignored; a subset of the joints is
  allowed, the others keep their commanded position);
- ``/manipulator_planner/cartesian_path`` (geometry_msgs/PoseArray in ``base_frame``):
  straight lines from the commanded endpoint pose through each pose;
- ``/joint_states``: the graph's time (the stamps) and the measured position.

Publishes, for every accepted path,

- ``/joint_trajectory_controller/joint_trajectory`` (trajectory_msgs/JointTrajectory):
  positions, velocities and accelerations every ``point_period`` s, first point at
  ``time_from_start = 0``, ``header.stamp`` = the plan's start on the graph clock;
- ``/endpoint_controller/trajectory`` (trajectory_msgs/MultiDOFJointTrajectory, one "joint"
  named after the endpoint frame, ``header.frame_id`` = ``base_frame``): the endpoint's
  transform in the base frame, its twist and twist rate (linear m/s, m/s^2; angular rad/s,
  rad/s^2, base-frame axes) at the same times.

A new path while moving is planned from the commanded state (position, velocity,
acceleration) at ``replan_lead_time`` s after the latest joint state and stamped with that
time, so the controller (which lets a trajectory stamped in the future wait for its stamp)
switches exactly where the two agree. If the planning took longer than the lead, the plan is
redone with twice the lead (up to four times). The math is
:mod:`robolab_ros.trajectories.generation`.
"""

import sys

import numpy as np
from geometry_msgs.msg import PoseArray, Transform, Twist
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import (JointTrajectory, JointTrajectoryPoint,
                                 MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint)

from robolab_ros import rotations
from robolab_ros.errors import InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.nodes.params import (Param, ParameterError, declare_all, finite_list, one_of,
                                      positive)
from robolab_ros.nodes.joint_states import JointStateReader
from robolab_ros.nodes.runtime import run_node
from robolab_ros.ros.diagnostics import OK, NodeDiagnostics
from robolab_ros.ros.latest import LatestMessage
from robolab_ros.ros.qos import LATCHED
from robolab_ros.ros.topics import (ENDPOINT_TRAJECTORY, JOINT_STATES, JOINT_TRAJECTORY,
                                    PLANNER_CARTESIAN_PATH, PLANNER_JOINT_PATH)
from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf
from robolab_ros.trajectories.generation import (PROFILES, GeneratorLimits,
                                                 TrajectoryGenerator)
from robolab_ros.trajectories.planning import PlanRejected, joint_path_waypoints

PARAMETERS = {
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint frame of the URDF'),
    'tool_offset': Param([0.0, 0.0, 0.0], 'endpoint position in tip_frame, m',
                         finite_list(3)),
    'base_frame': Param(IIWA_BASE_FRAME, 'frame of the Cartesian paths and trajectories'),
    'joints': Param(list(IIWA_JOINTS), 'joint names, in trajectory order'),
    'profile': Param('scurve', 'profile of rest-to-rest moves and of the lines',
                     one_of(*PROFILES)),
    'max_velocity': Param([1.0] * 7, 'joint speed limit per joint, rad/s', finite_list()),
    'max_acceleration': Param([2.0] * 7, 'joint acceleration limit per joint, rad/s^2',
                              finite_list()),
    'max_jerk': Param([10.0] * 7, 'joint jerk limit per joint, rad/s^3', finite_list()),
    'linear_velocity': Param(0.2, 'endpoint speed along a line, m/s', positive),
    'linear_acceleration': Param(0.5, 'endpoint acceleration along a line, m/s^2', positive),
    'linear_jerk': Param(5.0, 'endpoint jerk along a line, m/s^3', positive),
    'angular_velocity': Param(0.5, 'endpoint angular speed, rad/s', positive),
    'angular_acceleration': Param(1.0, 'endpoint angular acceleration, rad/s^2', positive),
    'angular_jerk': Param(10.0, 'endpoint angular jerk, rad/s^3', positive),
    'point_period': Param(0.01, 'time between published trajectory points, s', positive),
    'ik_period': Param(0.01, 'time between IK samples along a line, s', positive),
    'max_jump': Param(0.2, 'largest joint change between IK samples, rad', positive),
    'replan_lead_time': Param(0.2, 'a plan starts this long after the latest joint state, s '
                              '(covers planning and delivery)', positive),
    'resync_tolerance': Param(0.1, 'plan from the measured position when it is farther than '
                              'this from the commanded one, rad', positive),
}

MAX_ATTEMPTS = 4
BUSY_PERIOD_S = 0.005  # wall s between looks at the newest joint state while a path is handled
RESEND_PERIOD = 0.05  # s of sim time between copies of a trajectory before its start


def _time_msg(t):
    sec = int(np.floor(t))
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return sec, nsec


class TrajectoryGeneratorNode(Node):
    def __init__(self):
        super().__init__('trajectory_generator')
        self.p = p = declare_all(self, PARAMETERS)
        self.joints = list(p.joints)
        n = len(self.joints)
        for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
            v = getattr(p, name)
            if len(v) != n or min(v) <= 0:
                raise ParameterError(f'parameter {name!r} = {v} is invalid; allowed: {n} '
                                     'values > 0 (one per joint)')
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints,
                                          tool_offset=p.tool_offset if any(p.tool_offset)
                                          else None)
        limits = GeneratorLimits(
            p.max_velocity, p.max_acceleration, p.max_jerk,
            (p.linear_velocity, p.linear_acceleration, p.linear_jerk),
            (p.angular_velocity, p.angular_acceleration, p.angular_jerk))
        self.gen = TrajectoryGenerator(self.model, limits, p.profile, ik_period=p.ik_period,
                                       max_jump=p.max_jump,
                                       resync_tolerance=p.resync_tolerance)
        self.endpoint_name = p.tip_frame + ('_tool' if any(p.tool_offset) else '')
        self.t = None          # latest joint-state stamp, s
        self.q = None          # latest measured position, rad
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.resend = None     # (t_start, t_sent, JointTrajectory, MultiDOFJointTrajectory)
        self.request = None    # (kind, payload): the latest path, until it is published
        self.lead = p.replan_lead_time
        self.attempts = 0
        self.ready = None      # a plan waiting for its hand-over time check
        self.waiting_logged = False
        self.jtc_pub = self.create_publisher(JointTrajectory, JOINT_TRAJECTORY, 10)
        self.ep_pub = self.create_publisher(MultiDOFJointTrajectory, ENDPOINT_TRAJECTORY, 10)
        # the newest joint state is read when needed: between paths no Python runs for the
        # 500 Hz stream; while a path is handled a wall timer looks at the newest state
        # every BUSY_PERIOD_S. The subscription stays open: the hand-over timing works on
        # the newest stamp, and a subscription made per path can take longer to match than
        # the 0.2 s lead on a loaded machine (seen in CI)
        self.state = LatestMessage(self, JointState, JOINT_STATES)
        self.state.open()
        self.busy_timer = None
        self.diag = NodeDiagnostics(self, report=self._report)
        self.create_subscription(JointTrajectory, PLANNER_JOINT_PATH, self._on_joint_path,
                                 LATCHED)
        self.create_subscription(PoseArray, PLANNER_CARTESIAN_PATH, self._on_cartesian_path,
                                 LATCHED)

    # -- inputs ----------------------------------------------------------------------------
    def _on_joint_path(self, msg):
        names = list(msg.joint_names)
        try:
            unknown = [x for x in names if x not in self.joints]
            if not names or unknown or len(set(names)) != len(names):
                raise PlanRejected(f'joint_names {names}: expected distinct names from '
                                   f'{self.joints}')
            if not msg.points:
                raise PlanRejected('joint path has no points')
            rows = []
            for i, pt in enumerate(msg.points):
                pos = np.asarray(pt.positions, dtype=float)
                if pos.size != len(names) or not np.all(np.isfinite(pos)):
                    raise PlanRejected(f'point #{i} positions {pos.tolist()}: expected '
                                       f'{len(names)} finite values')
                rows.append(pos)
        except PlanRejected as exc:
            self.get_logger().error(f'rejected joint path: {exc}', throttle_duration_sec=1.0)
            return
        self._new_request(('joints', (names, np.array(rows))))

    def _on_cartesian_path(self, msg):
        frame = msg.header.frame_id
        try:
            if frame not in ('', self.p.base_frame):
                raise PlanRejected(f"header.frame_id {frame!r}: expected '{self.p.base_frame}'")
            if not msg.poses:
                raise PlanRejected('Cartesian path has no poses')
            poses = []
            for i, ps in enumerate(msg.poses):
                p = [ps.position.x, ps.position.y, ps.position.z]
                o = ps.orientation
                quat = np.array([o.w, o.x, o.y, o.z])
                if not (np.all(np.isfinite(p)) and np.all(np.isfinite(quat))) or \
                        abs(np.linalg.norm(quat) - 1.0) > rotations.QUAT_UNIT_TOL:
                    raise PlanRejected(f'pose #{i}: position {p} m, orientation (w, x, y, z) '
                                       f'{quat.tolist()}: expected finite values and a unit '
                                       'quaternion')
                R = rotations.quat_to_matrix(quat / np.linalg.norm(quat))
                poses.append(rotations.make_transform(R, p))
        except PlanRejected as exc:
            self.get_logger().error(f'rejected Cartesian path: {exc}', throttle_duration_sec=1.0)
            return
        self._new_request(('poses', poses))

    def _report(self):
        if self.request is not None or self.ready is not None:
            return OK, 'planning a path', {}
        if self.resend is not None:
            return OK, 'sending a trajectory until it starts', {}
        return OK, 'idle', {}

    # (the first joint state is read with the first path: between paths nothing runs here)

    def _busy(self):
        return (self.t is None or self.request is not None or self.ready is not None
                or self.resend is not None)

    def _poll(self):
        """Busy tick: act on the newest joint state; the timer ends when nothing is left."""
        msg = self.state.take()
        if msg is not None:
            self._on_state(msg)
        if not self._busy() and self.busy_timer is not None:
            self.destroy_timer(self.busy_timer)
            self.busy_timer = None

    def _new_request(self, request):
        msg = self.state.take()
        if msg is not None:
            self._decode(msg)
        self.request, self.ready = request, None
        self.lead, self.attempts = self.p.replan_lead_time, 0
        self._try_plan()
        if self._busy() and self.busy_timer is None:
            self.busy_timer = self.create_timer(BUSY_PERIOD_S, self._poll,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _decode(self, msg):
        """Joint state -> self.t, self.q; False if it does not fit the joints."""
        state = self.reader.read(msg, velocity=False)
        if state is None:
            return False
        t, q, _ = state
        if self.t is None:
            self.gen.start_state(t, q)   # sets the rest position
        self.t, self.q = t, q
        return True

    def _on_state(self, msg):
        if not self._decode(msg):
            return
        self._resend()
        if self.ready is not None:
            self._hand_over()
        elif self.request is not None:
            self._try_plan()

    # -- planning --------------------------------------------------------------------------
    def _try_plan(self):
        if self.t is None:
            return    # planned on the first joint state
        if self.jtc_pub.get_subscription_count() == 0:
            if not self.waiting_logged:
                self.get_logger().info(f'waiting for a subscriber of {JOINT_TRAJECTORY}')
                self.waiting_logged = True
            return
        kind, payload = self.request
        t_start = self.t + self.lead
        try:
            if kind == 'joints':
                names, rows = payload
                q_cmd = self.gen.start_state(t_start, self.q, self.t)[0]
                waypoints = joint_path_waypoints(names, rows, self.joints, q_cmd)
                plan = self.gen.plan_joints(t_start, self.q, waypoints, self.t)
            else:
                plan = self.gen.plan_poses(t_start, self.q, payload, self.t)
        except (PlanRejected, InputError) as exc:
            self.get_logger().error(f'rejected path, the current motion continues: {exc}')
            self.request = None
            return
        self.ready = plan

    def _hand_over(self):
        """Publish the ready plan if its start is still ahead of the graph clock."""
        plan = self.ready
        margin = 0.03    # s: the joint states queued while planning lag the clock
        if self.t + margin < plan.t_start:
            self.gen.accept(plan)
            self._publish(plan)
            self.get_logger().info(f'new trajectory: {plan.description}, starting at '
                                   f't = {plan.t_start:.3f} s')
            self.request = self.ready = None
            return
        self.attempts += 1
        self.ready = None
        if self.attempts >= MAX_ATTEMPTS:
            self.get_logger().error(f'planning took longer than {self.lead:.3f} s {self.attempts} '
                                    'times; the path is dropped, the current motion continues')
            self.request = None
            return
        self.lead *= 2.0
        self._try_plan()

    # -- outputs ---------------------------------------------------------------------------
    def _publish(self, plan):
        sec, nsec = _time_msg(plan.t_start)
        period = self.p.point_period
        t, q, qd, qdd = plan.joint_points(period)
        jt = JointTrajectory()
        jt.header.stamp.sec, jt.header.stamp.nanosec = sec, nsec
        jt.joint_names = self.joints
        for k in range(t.size):
            pt = JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                                      accelerations=[] if qdd is None else qdd[k].tolist())
            pt.time_from_start.sec, pt.time_from_start.nanosec = _time_msg(t[k])
            jt.points.append(pt)
        t, T, tw, twd = plan.endpoint_points(self.model, period)
        md = MultiDOFJointTrajectory()
        md.header.stamp.sec, md.header.stamp.nanosec = sec, nsec
        md.header.frame_id = self.p.base_frame
        md.joint_names = [self.endpoint_name]
        for k in range(t.size):
            x, y, z, w = rotations.quat_to_xyzw(rotations.quat_from_matrix(T[k, :3, :3]))
            tf = Transform()
            tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in
                                                                    T[k, :3, 3])
            tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = (float(x), float(y),
                                                                          float(z), float(w))
            pt = MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[_twist(tw[k])],
                                              accelerations=[_twist(twd[k])])
            pt.time_from_start.sec, pt.time_from_start.nanosec = _time_msg(t[k])
            md.points.append(pt)
        self.jtc_pub.publish(jt)
        self.ep_pub.publish(md)
        self.resend = (plan.t_start, self.t, jt, md)

    def _resend(self):
        """Send the latest trajectories again every RESEND_PERIOD s until shortly before
        they start. A matched subscription count is no proof that the controllers have
        matched (a bag recorder counts too; seen in a recorded demo run: both controllers
        missed the one copy), and a copy that arrives before the stamped start replaces
        the waiting trajectory with itself."""
        if self.resend is None:
            return
        t_start, t_sent, jt, md = self.resend
        if self.t >= t_start - RESEND_PERIOD:
            self.resend = None
        elif self.t - t_sent >= RESEND_PERIOD:
            self.jtc_pub.publish(jt)
            self.ep_pub.publish(md)
            self.resend = (t_start, self.t, jt, md)


def _twist(v):
    tw = Twist()
    tw.linear.x, tw.linear.y, tw.linear.z = (float(x) for x in v[:3])
    tw.angular.x, tw.angular.y, tw.angular.z = (float(x) for x in v[3:])
    return tw


def main(args=None):
    return run_node(TrajectoryGeneratorNode, args)


if __name__ == '__main__':
    sys.exit(main())
