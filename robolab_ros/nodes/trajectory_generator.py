"""trajectory_generator: times the planner's paths and commands the controllers (L8).

Subscribes

- ``/manipulator_planner/joint_path`` (trajectory_msgs/JointTrajectory): untimed joint
  waypoints (positions only; ``time_from_start`` is ignored; a subset of the joints is
  allowed, the others keep their commanded position);
- ``/manipulator_planner/cartesian_path`` (geometry_msgs/PoseArray in ``base_frame``):
  straight lines from the commanded endpoint pose through each pose;
- ``/manipulator_planner/joint_via_path`` (trajectory_msgs/JointTrajectory, positions only):
  via points passed without stopping, at rest at the last: from rest, the quintic spline
  through every waypoint within the velocity, acceleration, jerk and position limits
  (:func:`robolab_ros.trajectories.via.timed_via_spline`; a moving start first comes to rest);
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
import time

import numpy as np
from geometry_msgs.msg import PoseArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory

from robolab_ros.errors import InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.ros.params import (Param, ParameterError, declare_all, finite_list, one_of,
                                      positive)
from robolab_ros.ros.joint_states import JointStateReader
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import OK, NodeDiagnostics
from robolab_ros.ros.latest import LatestMessage
from robolab_ros.ros.qos import LATCHED
from robolab_ros.ros.topics import (ENDPOINT_TRAJECTORY, JOINT_STATES, JOINT_TRAJECTORY,
                                    PLANNER_CARTESIAN_PATH, PLANNER_JOINT_PATH,
                                    PLANNER_JOINT_VIA_PATH)
from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf
from robolab_ros.trajectories.generation import (PROFILES, GeneratorLimits,
                                                 TrajectoryGenerator)
from robolab_ros.trajectories.hand_over import HandOver, JointPath, PosePath
from robolab_ros.trajectories.planning import PlanRejected

PARAMETERS = {
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint frame of the URDF'),
    'tool_offset': Param([0.0, 0.0, 0.0], 'endpoint position in tip_frame, m',
                         finite_list(3)),
    'base_frame': Param(IIWA_BASE_FRAME, 'frame of the Cartesian paths and trajectories'),
    'joints': Param(list(IIWA_JOINTS), 'joint names, in trajectory order'),
    'profile': Param('scurve', 'profile of rest-to-rest moves and of the lines',
                     one_of(*PROFILES)),
    'max_velocity': Param([1.0] * 7, 'joint speed limit per joint, rad/s', finite_list(),
                          live=True),
    'max_acceleration': Param([2.0] * 7, 'joint acceleration limit per joint, rad/s^2',
                              finite_list(), live=True),
    'max_jerk': Param([10.0] * 7, 'joint jerk limit per joint, rad/s^3', finite_list(), live=True),
    'linear_velocity': Param(0.2, 'endpoint speed along a line, m/s', positive, live=True),
    'linear_acceleration': Param(0.5, 'endpoint acceleration along a line, m/s^2', positive,
                                 live=True),
    'linear_jerk': Param(5.0, 'endpoint jerk along a line, m/s^3', positive, live=True),
    'angular_velocity': Param(0.5, 'endpoint angular speed, rad/s', positive, live=True),
    'angular_acceleration': Param(1.0, 'endpoint angular acceleration, rad/s^2', positive,
                                  live=True),
    'angular_jerk': Param(10.0, 'endpoint angular jerk, rad/s^3', positive, live=True),
    'point_period': Param(0.01, 'time between published trajectory points, s', positive),
    'ik_period': Param(0.01, 'time between IK samples along a line, s', positive),
    'max_jump': Param(0.2, 'largest joint change between IK samples, rad', positive),
    'replan_lead_time': Param(0.2, 'a plan starts this long after the latest joint state, s '
                              '(covers planning and delivery)', positive),
    'resync_tolerance': Param(0.1, 'plan from the measured position when it is farther than '
                              'this from the commanded one, rad', positive),
}

BUSY_PERIOD_S = 0.005  # wall s between looks at the newest joint state while a path is handled
LINGER_S = 2.0         # wall s the state subscription stays open after the last path
MAX_STATE_AGE_S = 0.1  # wall s: a newer state is awaited before planning from an older one


def generator_limits(p):
    """GeneratorLimits of the parameters, checked as at start (ParameterError, InputError)."""
    n = len(p.joints)
    for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
        v = getattr(p, name)
        if len(v) != n or min(v) <= 0:
            raise ParameterError(f'parameter {name!r} = {v} is invalid; allowed: {n} '
                                 'values > 0 (one per joint)')
    return GeneratorLimits(
        p.max_velocity, p.max_acceleration, p.max_jerk,
        (p.linear_velocity, p.linear_acceleration, p.linear_jerk),
        (p.angular_velocity, p.angular_acceleration, p.angular_jerk))


class TrajectoryGeneratorNode(Node):
    def __init__(self):
        super().__init__('trajectory_generator')
        self.p = p = declare_all(self, PARAMETERS, apply=self._apply)
        self.joints = list(p.joints)
        limits = generator_limits(p)
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints,
                                          tool_offset=p.tool_offset if any(p.tool_offset)
                                          else None)
        self.gen = TrajectoryGenerator(self.model, limits, p.profile, ik_period=p.ik_period,
                                       max_jump=p.max_jump,
                                       resync_tolerance=p.resync_tolerance)
        self.endpoint_name = p.tip_frame + ('_tool' if any(p.tool_offset) else '')
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.hand_over = HandOver(self.gen, self.joints, p.replan_lead_time)
        self.sent = None       # the (JointTrajectory, MultiDOFJointTrajectory) resent
        self.rejections = KindThrottle()   # the same rejection repeated: one line a second
        self.waiting_logged = False
        self.jtc_pub = self.create_publisher(JointTrajectory, JOINT_TRAJECTORY, 10)
        self.ep_pub = self.create_publisher(MultiDOFJointTrajectory, ENDPOINT_TRAJECTORY, 10)
        # the newest joint state is read when needed, as the planner does: between paths the
        # generator does not subscribe to the 500 Hz stream (each delivery costs ~70 us of
        # CPU here even with no Python callback: ~3 % of a core). A path opens the
        # subscription and waits for its first fresh state (HandOver.stale), so a slow match
        # delays the plan but never starts it at an old stamp; while a path is handled a
        # wall timer looks at the newest state every BUSY_PERIOD_S, and the subscription
        # stays open LINGER_S after the last path, for goals sent one after another
        self.state = LatestMessage(self, JointState, JOINT_STATES)
        self.busy_timer = None
        self.idle_since = None   # wall s since nothing was left to do
        self.diag = NodeDiagnostics(self, report=self._report)
        self.create_subscription(JointTrajectory, PLANNER_JOINT_PATH, self._on_joint_path,
                                 LATCHED)
        self.create_subscription(PoseArray, PLANNER_CARTESIAN_PATH, self._on_cartesian_path,
                                 LATCHED)
        self.create_subscription(JointTrajectory, PLANNER_JOINT_VIA_PATH, self._on_via_path,
                                 LATCHED)

    def _apply(self, new, changes):
        """Live tuning (ros/params.py): new limits for the next plan (the one running
        keeps the limits it was planned with)."""
        self.gen.limits = generator_limits(new)

    # -- inputs ----------------------------------------------------------------------------
    def _on_joint_path(self, msg, through=False):
        try:
            path = JointPath.checked(msg.joint_names, [pt.positions for pt in msg.points],
                                     self.joints, through=through)
            self._check_limits(path)
        except PlanRejected as exc:
            what = 'via path' if through else 'joint path'
            self.rejections(self.get_logger().error, f'rejected {what}: {exc}')
            return
        self._new_request(path)

    def _check_limits(self, path):
        """PlanRejected naming the first waypoint position outside the URDF's limits (a
        via spline through 1e300 rad made scipy raise instead of the limit check)."""
        col = [self.joints.index(x) for x in path.names]
        lo, hi = self.model.lower[col], self.model.upper[col]
        out = (path.rows < lo) | (path.rows > hi)
        if out.any():
            i, c = (int(x[0]) for x in np.nonzero(out))
            raise PlanRejected(f'points[{i}].positions[{c}] ({path.names[c]}) = '
                               f'{path.rows[i, c]:.6g} rad is outside its limits '
                               f'[{lo[c]:.6g}, {hi[c]:.6g}] rad')

    def _on_via_path(self, msg):
        self._on_joint_path(msg, through=True)

    def _on_cartesian_path(self, msg):
        frame = msg.header.frame_id
        try:
            if frame not in ('', self.p.base_frame):
                raise InputError(f"header.frame_id {frame!r}: expected '{self.p.base_frame}'")
            if not msg.poses:
                raise InputError('Cartesian path has no poses')
            poses = [conversions.pose_matrix(ps, f'poses[{i}]')
                     for i, ps in enumerate(msg.poses)]
        except InputError as exc:
            self.rejections(self.get_logger().error, f'rejected Cartesian path: {exc}')
            return
        self._new_request(PosePath(poses))

    def _report(self):
        return OK, self.hand_over.status(), {}

    def _subscribed(self):
        if self.jtc_pub.get_subscription_count():
            self.waiting_logged = False
            return True
        return False

    def _newest_state(self):
        """(t, q) of the newest joint state since the subscription opened, or None."""
        msg = self.state.take()
        if msg is None or not self.state.fresh:
            return None
        return self.reader.read(msg, velocity=False)

    def _poll(self):
        """Busy tick: act on a joint state newer than the last; LINGER_S of wall time after
        the last path is handled, the timer ends and the subscription closes."""
        msg = self.state.take_new()
        state = None if msg is None else self.reader.read(msg, velocity=False)
        if state is not None:
            self._act(self.hand_over.state(state[0], state[1], self._subscribed()))
        if self.hand_over.busy:
            self.idle_since = None
            return
        now = time.monotonic()
        if self.idle_since is None:
            self.idle_since = now
        elif now - self.idle_since >= LINGER_S and self.busy_timer is not None:
            self.destroy_timer(self.busy_timer)
            self.busy_timer = None
            self.state.close()

    def _new_request(self, path):
        if not self.state.is_open:
            self.state.open()
            self.hand_over.stale()
        state = self._newest_state()
        if state is not None and self.state.age() > MAX_STATE_AGE_S:
            # no state for a while (a cut or congested link): planned from this one, the
            # plan would start in the past; wait for the next
            self.hand_over.stale()
            state = None
        if state is not None:
            self.hand_over.observe(state[0], state[1])
        self._act(self.hand_over.request(path, self._subscribed()))
        self.idle_since = None
        if self.busy_timer is None:
            self.busy_timer = self.create_timer(BUSY_PERIOD_S, self._poll,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _act(self, step):
        log = self.get_logger()
        if step.waiting and not self.waiting_logged:
            log.info(f'waiting for a subscriber of {JOINT_TRAJECTORY}')
            self.waiting_logged = True
        if step.rejected:
            self.rejections(log.error, f'rejected path, the current motion continues: '
                                       f'{step.rejected}')
        if step.dropped:
            self.rejections(log.error, f'{step.dropped}; the path is dropped, the current '
                                       'motion continues')
        if step.resend and self.sent is not None:
            for pub, msg in zip((self.jtc_pub, self.ep_pub), self.sent):
                pub.publish(msg)
        if step.publish is not None:
            self._publish(step.publish)
            log.info(f'new trajectory: {step.publish.description}, starting at '
                     f't = {step.publish.t_start:.3f} s')

    # -- outputs ---------------------------------------------------------------------------
    def _publish(self, plan):
        period = self.p.point_period
        t, q, qd, qdd = plan.joint_points(period)
        jt = JointTrajectory()
        conversions.fill_time(jt.header.stamp, plan.t_start)
        jt.joint_names = self.joints
        for k in range(t.size):
            pt = JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                                      accelerations=[] if qdd is None else qdd[k].tolist())
            conversions.fill_time(pt.time_from_start, t[k])
            jt.points.append(pt)
        md = conversions.endpoint_trajectory_msg(*plan.endpoint_points(self.model, period),
                                                 t_start=plan.t_start,
                                                 frame=self.p.base_frame,
                                                 endpoint=self.endpoint_name)
        self.jtc_pub.publish(jt)
        self.ep_pub.publish(md)
        self.sent = (jt, md)


def main(args=None):
    return run_node(TrajectoryGeneratorNode, args)


if __name__ == '__main__':
    sys.exit(main())
