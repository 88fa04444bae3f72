"""manipulator_planner: goals in, checked paths out for the trajectory generator (L8).

Subscribes

- ``/goal_pose`` (geometry_msgs/PoseStamped, ``frame_id`` = ``base_frame`` or empty), with
  ``pose_interpolation: cartesian`` (the default): the goal is checked with IK, then the
  straight line from the current endpoint pose by IK at every sample; when the line leaves
  the workspace a retreat via point is tried (:mod:`robolab_ros.trajectories.planning`).
  Published as a geometry_msgs/PoseArray on ``/manipulator_planner/cartesian_path`` (the via
  pose if any, then the goal, in ``base_frame``): straight lines from wherever the endpoint is
  commanded through each pose. With ``pose_interpolation: joint``: IK at the goal, seeded
  with the current position (:func:`~robolab_ros.trajectories.planning.plan_joint_space`),
  published as a one-point joint path like a ``/goal_joints`` goal: the generator's
  synchronised joint profile, the endpoint on a curve;
- ``/goal_joint_path`` (trajectory_msgs/JointTrajectory: ``joint_names``, a subset of the
  joints allowed, and points with positions; ``time_from_start`` ignored): every point is
  checked as a ``/goal_joints`` goal (joints not named keep their current position) and the
  full waypoints go out on ``/manipulator_planner/joint_via_path`` (JointTrajectory,
  positions only): passed through without stopping;
- ``/goal_pose_path`` (nav_msgs/Path of poses in ``base_frame``): IK at every pose, each seeded
  with the solution at the pose before
  (:func:`~robolab_ros.trajectories.planning.ik_waypoints`), published as joint waypoints on
  ``/manipulator_planner/joint_via_path``: the arm passes every pose without stopping, on a
  joint-space spline between them;
- ``/goal_joints`` (sensor_msgs/JointState: names and positions, a subset of the joints
  allowed): names, NaN and joint limits are checked; published as a
  trajectory_msgs/JointTrajectory on ``/manipulator_planner/joint_path`` with one point
  (positions only, ``time_from_start`` 0: untimed);
- ``/joint_states``: the current position, the start of a Cartesian plan.

A rejected goal is one error line naming what is wrong (the same rejection repeated: one
line a second, :class:`~robolab_ros.ros.log_throttle.KindThrottle`); nothing is published, so
the current motion continues. A goal that arrives before the first joint state or before the
trajectory generator has subscribed waits (the latest one) and goes out then.
"""

import sys

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from robolab_ros.errors import InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.ros.params import (Param, declare_all, finite_list, non_negative, one_of,
                                    positive)
from robolab_ros.ros.joint_states import JointStateReader
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import OK, WARN, NodeDiagnostics
from robolab_ros.ros.latest import LatestMessage
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.qos import LATCHED
from robolab_ros.ros.topics import (GOAL_JOINT_PATH, GOAL_JOINTS, GOAL_POSE, GOAL_POSE_PATH,
                                    JOINT_STATES, PLANNER_CARTESIAN_PATH, PLANNER_JOINT_PATH,
                                    PLANNER_JOINT_VIA_PATH)
from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf
from robolab_ros.trajectories.planning import (POSE_INTERPOLATIONS, PlanRejected,
                                               check_joint_goal, ik_waypoints,
                                               joint_path_waypoints, plan_cartesian,
                                               plan_joint_space)

RETRY_PERIOD_S = 0.05    # wall s between retries of a goal that waits
STATE_WAIT_S = 0.5       # wall s a goal waits for a fresh /joint_states after subscribing

# via-point goals (INTERFACES.md names no topic for them; README "Via points") and the
# planner's via paths for the trajectory generator

PARAMETERS = {
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint frame of the URDF'),
    'tool_offset': Param([0.0, 0.0, 0.0], 'endpoint position in tip_frame, m',
                         finite_list(3)),
    'base_frame': Param(IIWA_BASE_FRAME, 'frame of the goals and paths'),
    'joints': Param(list(IIWA_JOINTS), 'joint names'),
    'path_step': Param(0.01, 'largest distance between IK checks along a line, m', positive),
    'path_angle_step': Param(0.05, 'largest rotation between IK checks along a line, rad',
                             positive),
    'max_jump': Param(0.2, 'largest joint change between IK checks, rad (more: the line '
                      'leaves the workspace)', positive),
    'ik_tol': Param(1e-4, 'IK tolerance of the checks, m and rad', positive),
    'goal_seeds': Param(8, 'random IK seeds for the goal reachability check',
                        non_negative),
    'pose_interpolation': Param('cartesian', "how a /goal_pose is planned: 'cartesian' (the "
                                "straight line, IK at every sample) or 'joint' (IK at the goal, "
                                'a synchronised joint profile)', one_of(*POSE_INTERPOLATIONS),
                                live=True),
}


class ManipulatorPlanner(Node):
    def __init__(self):
        super().__init__('manipulator_planner')
        self.p = p = declare_all(self, PARAMETERS)
        self.joints = list(p.joints)
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints,
                                          tool_offset=p.tool_offset if any(p.tool_offset)
                                          else None)
        self.q = None
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.pending = None    # a goal message waiting for the first joint state
        self.outgoing = None   # (publisher, msg) waiting for the generator to subscribe
        self.waiting_logged = False
        # a rejection is one line; the same one repeated (a script at 1 kHz) one a second
        self.rejections = KindThrottle()
        self.joint_pub = self.create_publisher(JointTrajectory, PLANNER_JOINT_PATH, LATCHED)
        self.cart_pub = self.create_publisher(PoseArray, PLANNER_CARTESIAN_PATH, LATCHED)
        self.via_pub = self.create_publisher(JointTrajectory, PLANNER_JOINT_VIA_PATH, LATCHED)
        # the newest joint state is read when a goal needs it: between goals the planner
        # does not even subscribe to the 500 Hz stream
        self.state = LatestMessage(self, JointState, JOINT_STATES)
        self.retry_timer = None   # runs while a goal waits for a state or for the generator
        self.diag = NodeDiagnostics(self, report=self._report)
        self.create_subscription(PoseStamped, GOAL_POSE, self._on_goal_pose, 10)
        self.create_subscription(JointState, GOAL_JOINTS, self._on_goal_joints, 10)
        self.create_subscription(JointTrajectory, GOAL_JOINT_PATH, self._on_goal_joint_path, 10)
        self.create_subscription(Path, GOAL_POSE_PATH, self._on_goal_pose_path, 10)

    def _report(self):
        if self.pending is not None:
            return WARN, 'a goal waits for the first /joint_states', {}
        if self.outgoing is not None:
            return WARN, 'a path waits for the trajectory generator to subscribe', {}
        return OK, 'idle' if self.q is None else 'ready', {}

    def _refresh(self):
        """Decode the newest joint state into ``self.q``."""
        msg = self.state.take(wait=STATE_WAIT_S)
        if msg is not None:
            state = self.reader.read(msg, velocity=False)
            if state is not None:
                self.q = state[1]

    def _retry_later(self):
        if self.retry_timer is None:
            self.retry_timer = self.create_timer(RETRY_PERIOD_S, self._retry,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _retry(self):
        self._refresh()
        if self.q is not None and self.pending is not None:
            handler, goal = self.pending
            self.pending = None
            handler(goal)
        if self.q is not None and self.outgoing is not None:
            self._send(*self.outgoing)
        if self.pending is None and self.outgoing is None:
            self.destroy_timer(self.retry_timer)
            self.retry_timer = None
            self.state.close()

    def _done(self):
        """A goal was handled: unsubscribe unless one still waits."""
        if self.pending is None and self.outgoing is None:
            self.state.close()

    def _send(self, pub, msg):
        if pub.get_subscription_count() == 0:
            if not self.waiting_logged:
                self.get_logger().info(f'waiting for the trajectory generator to subscribe to '
                                       f'{pub.topic_name}')
                self.waiting_logged = True
            self.outgoing = (pub, msg)
            self._retry_later()
            return
        pub.publish(msg)
        self.outgoing = None

    def _goal(self, handler, msg, topic, plan):
        """Plan one goal message with ``plan(msg) -> (publisher, message, log line)`` once a
        joint state is known; a rejection (InputError, PlanRejected included) is one error
        line naming ``topic``, and nothing is published."""
        self._refresh()
        if self.q is None:
            self.pending = (handler, msg)
            self._retry_later()
            return
        try:
            pub, out, text = plan(msg)
        except InputError as exc:
            self.rejections(self.get_logger().error, f'rejected {topic}: {exc}')
            return self._done()
        self.get_logger().info(text)
        self._send(pub, out)
        self._done()

    def _check_frame(self, frame, field='header.frame_id'):
        if frame not in ('', self.p.base_frame):
            raise PlanRejected(f"{field} is {frame!r}; goals are in '{self.p.base_frame}'")

    def _joint_message(self, stamp, names, rows):
        out = JointTrajectory()
        out.header.stamp = stamp
        out.joint_names = list(names)
        out.points = [JointTrajectoryPoint(positions=[float(x) for x in row]) for row in rows]
        return out

    def _on_goal_joints(self, msg):
        self._goal(self._on_goal_joints, msg, GOAL_JOINTS, self._plan_goal_joints)

    def _plan_goal_joints(self, msg):
        names, pos = check_joint_goal(msg.name, msg.position, self.joints,
                                      self.model.lower, self.model.upper)
        return (self.joint_pub, self._joint_message(msg.header.stamp, names, [pos]),
                f'joint goal {dict(zip(names, np.round(pos, 4).tolist()))}')

    def _on_goal_pose(self, msg):
        self._goal(self._on_goal_pose, msg, GOAL_POSE, self._plan_goal_pose)

    def _plan_goal_pose(self, msg):
        self._check_frame(msg.header.frame_id)
        T_goal = conversions.pose_matrix(msg.pose, 'pose')
        if self.p.pose_interpolation == 'joint':
            q_goal, text = plan_joint_space(self.model, self.q, T_goal,
                                            seeds=self.p.goal_seeds)
            return (self.joint_pub, self._joint_message(msg.header.stamp, self.joints,
                                                        [q_goal]), f'pose goal: {text}')
        plan = plan_cartesian(self.model, self.q, T_goal, step=self.p.path_step,
                              angle_step=self.p.path_angle_step, max_jump=self.p.max_jump,
                              ik_tol=self.p.ik_tol, goal_seeds=self.p.goal_seeds)
        out = PoseArray()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.p.base_frame
        out.poses = [conversions.pose_msg(T) for T in plan.poses]
        return self.cart_pub, out, f'pose goal: {plan.message}'

    def _on_goal_joint_path(self, msg):
        self._goal(self._on_goal_joint_path, msg, GOAL_JOINT_PATH, self._plan_goal_joint_path)

    def _plan_goal_joint_path(self, msg):
        if not msg.points:
            raise PlanRejected('joint path has no points')
        rows = []
        for i, pt in enumerate(msg.points):
            try:
                names, pos = check_joint_goal(msg.joint_names, pt.positions, self.joints,
                                              self.model.lower, self.model.upper)
            except PlanRejected as exc:
                raise PlanRejected(f'points[{i}]: {exc}') from exc
            rows.append(pos)
        waypoints = joint_path_waypoints(names, rows, self.joints, self.q)
        return (self.via_pub, self._joint_message(msg.header.stamp, self.joints, waypoints),
                f'joint via path through {len(waypoints)} waypoint(s)')

    def _on_goal_pose_path(self, msg):
        self._goal(self._on_goal_pose_path, msg, GOAL_POSE_PATH, self._plan_goal_pose_path)

    def _plan_goal_pose_path(self, msg):
        if not msg.poses:
            raise PlanRejected('pose path has no poses')
        self._check_frame(msg.header.frame_id)
        poses = []
        for i, ps in enumerate(msg.poses):
            self._check_frame(ps.header.frame_id, f'poses[{i}].header.frame_id')
            poses.append(conversions.pose_matrix(ps.pose, f'poses[{i}].pose'))
        waypoints = ik_waypoints(self.model, self.q, poses, seeds=self.p.goal_seeds)
        return (self.via_pub, self._joint_message(msg.header.stamp, self.joints, waypoints),
                f'pose via path through {len(poses)} pose(s), IK at each pose')


def main(args=None):
    return run_node(ManipulatorPlanner, args)


if __name__ == '__main__':
    sys.exit(main())
