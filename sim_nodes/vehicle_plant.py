"""vehicle_plant: the PyBullet racecar behind a bicycle_steering_controller reference.

Mirrors ros2_controllers' bicycle_steering_controller on a front-steered, rear-driven car
(INTERFACES.md "Vehicle"):

- ``/bicycle_steering_controller/reference`` (TwistStamped, best effort, depth 1):
  ``linear.x`` speed u (m/s), ``angular.z`` yaw rate omega (rad/s) of the rear-axle centre;
  the bicycle steering angle is delta = atan(omega L / u) (:func:`steer_from_yaw_rate`); below
  1 mm/s the last angle is held. The two steering hinges are position-controlled to the
  Ackermann angles of delta (9.26)-(9.27) (:func:`ackermann_wheel_angles`), the rear wheels
  velocity-controlled to u / r, the front wheels roll freely (driving all four makes the
  racecar scrub, DESIGN.md). A reference with NaN/inf is dropped with a throttled warning;
  |delta| > ``max_steer`` and |u| > ``max_speed`` are clipped with a throttled warning; beyond
  ten times a limit (``driver.IMPLAUSIBLE``) the reference is refused and the last valid one
  stays.
- no valid reference for ``reference_timeout`` (1.0 s of sim time), or none yet: the rear
  wheels brake to a stop (velocity 0 with ``brake_force``), the steering holds.
- publishes ``/clock`` at ``clock_rate`` (from the step count), and at ``odom_rate``:
  ``/odom`` (nav_msgs/Odometry: the pose of ``base_link`` in ``odom`` -- base_link of the
  racecar URDF is the REAR-AXLE CENTRE on the ground; the twist in ``base_link``, ground
  truth from the simulator), ``/vehicle/joint_states`` (steering, driven, free wheels); at
  ``sensor_rate``: ``/lane_visible`` and, with ``lead_vehicle``, ``/lead_vehicle``.
- the simulated preceding vehicle drives ``/plan`` ``lead_headway`` m of arc ahead of the
  ego vehicle's projection onto it; ``/lead_vehicle`` is its position in ``base_link``
  (PointStamped) -- the radar/camera fusion of 10.4.1. While the ego vehicle's arc length
  along /plan lies in [``lane_blocked_from``, ``lane_blocked_until``) (m; a scripted cut-in,
  independent of when the run starts) it blocks the camera's view: ``/lane_visible`` false.

The odom frame is the simulator's world frame; the car starts at ``initial_pose`` after
settling on the ground for 0.2 s (before sim time starts). ``real_time_factor`` paces the
loop against the wall clock (0 = as fast as possible).

:class:`WheeledPlant` holds what this plant shares with ``diff_drive_plant``: the world, the
stepping loop, /clock, the base_link state and the Odometry message.
"""

import math
import os
import sys
import time

import numpy as np
import pybullet
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from robolab_ros import rotations
from robolab_ros.errors import InputError
from robolab_ros.ros.params import ParameterError, declare_all
from robolab_ros.ros.runtime import run_node, running
from sim_nodes.common import Bound, spin_plant
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import OK, NodeDiagnostics
from robolab_ros.ros.qos import CLOCK_QOS, PLAN_QOS
from robolab_ros.ros.topics import (BICYCLE_REFERENCE, CLOCK, LANE_VISIBLE, LEAD_VEHICLE,
                                    ODOM, PLAN, VEHICLE_JOINT_STATES)
from robolab_ros.robots import pybullet_data_path, resolve_urdf
from robolab_ros.ros.driver import bicycle_command
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.vehicle.bicycle import ackermann_wheel_angles
from robolab_ros.vehicle.path import PathTracker
from robolab_ros.vehicle.planning import path_from_poses, point_in_body
from sim_nodes.parameters import VEHICLE_PLANT

PARAMETERS = VEHICLE_PLANT
SETTLE_STEPS_S = 0.2
MAX_LAG_S = 0.02  # wall s behind schedule before the plant stops catching up
V_MIN = 1e-3  # m/s: below this the yaw rate carries no steering information


def vehicle_urdf(name_or_path):
    """'racecar' / 'husky' (pybullet_data) or a URDF path -> an existing URDF path."""
    named = {'racecar': ('racecar', 'racecar.urdf'), 'husky': ('husky', 'husky.urdf')}
    if name_or_path in named:
        return os.path.join(pybullet_data_path(), *named[name_or_path])
    return resolve_urdf(name_or_path)


def yaw_of(qx, qy, qz, qw):
    """Yaw (rad) of a pybullet quaternion (x, y, z, w)."""
    return rotations.yaw_from_quat((qw, qx, qy, qz))


class WheeledPlant(Node):
    """A PyBullet wheeled robot on a plane: world, stepping loop, /clock, base_link state."""

    def __init__(self, name, table, **node_kwargs):
        super().__init__(name, **node_kwargs)
        self.p = declare_all(self, table)
        self.sim = pybullet.connect(pybullet.DIRECT)
        pb = self._pb = Bound(self.sim)
        pb.setGravity(0, 0, -9.81)
        pb.setTimeStep(self.p.time_step)
        self.plane = pb.loadURDF(os.path.join(pybullet_data_path(), 'plane.urdf'))
        self.robot = pb.loadURDF(vehicle_urdf(self.p.robot_description), [0, 0, 0.0],
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        self.joint_index = {pb.getJointInfo(self.robot, j)[1].decode(): j
                            for j in range(pb.getNumJoints(self.robot))}
        info = pb.getDynamicsInfo(self.robot, -1)
        self._inertial_inv = pybullet.invertTransform(info[3], info[4])
        self.step_count = 0
        self.publish_every = self.every(self.p.odom_rate)
        self.clock_every = self.every(self.p.clock_rate)
        self.clock_pub = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        # the stepping loop's pacing waits spin the executor, so the wall timer fires
        self.diag = NodeDiagnostics(self, report=self._report)

    def _report(self):
        return OK, f'sim time {self.step_count * self.p.time_step:.2f} s', {}

    def every(self, rate):
        """Physics steps per period of ``rate`` (Hz of sim time), at least 1."""
        return max(1, int(round(1.0 / (rate * self.p.time_step))))

    def joints(self, param):
        """Indices of the joints named by parameter ``param``; a missing name stops the node."""
        names = list(getattr(self.p, param))
        missing = [n for n in names if n not in self.joint_index]
        if missing:
            raise ParameterError(f'parameter {param!r}: {missing} not in the URDF; it has '
                                 f'{sorted(self.joint_index)}')
        return [self.joint_index[n] for n in names]

    def place(self, pose):
        """Put the base_link at pose (x, y, yaw) on the ground and let it settle (0.2 s)."""
        x, y, yaw = pose
        q = pybullet.getQuaternionFromEuler([0.0, 0.0, yaw])
        com = pybullet.multiplyTransforms([x, y, 0.0], q, *pybullet.invertTransform(
            *self._inertial_inv))
        self._pb.resetBasePositionAndOrientation(self.robot, com[0], com[1])
        for _ in range(int(round(SETTLE_STEPS_S / self.p.time_step))):
            self._pb.stepSimulation()

    # -- state -----------------------------------------------------------------------------
    def base_state(self):
        """base_link: position (3,), quaternion (x, y, z, w), linear and angular velocity of
        its origin in base_link (3,), (3,)."""
        pb = self._pb
        com_pos, com_orn = pb.getBasePositionAndOrientation(self.robot)
        pos, orn = pybullet.multiplyTransforms(com_pos, com_orn, *self._inertial_inv)
        lin, ang = pb.getBaseVelocity(self.robot)
        w = np.asarray(ang)
        v = np.asarray(lin) + np.cross(w, np.asarray(pos) - np.asarray(com_pos))
        R = np.asarray(pybullet.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.asarray(pos), orn, R.T @ v, R.T @ w

    def stamp(self):
        ns = self.step_count * int(round(self.p.time_step * 1e9))
        return divmod(ns, 1_000_000_000)

    def now_s(self):
        return self.step_count * self.p.time_step

    def odometry(self, pos, orn, v_body, w_body, frame='odom', child='base_link'):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp()
        msg.header.frame_id, msg.child_frame_id = frame, child
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = (float(c) for c in pos)
        o = p.orientation
        o.x, o.y, o.z, o.w = (float(c) for c in orn)
        t = msg.twist.twist
        t.linear.x, t.linear.y, t.linear.z = (float(c) for c in v_body)
        t.angular.x, t.angular.y, t.angular.z = (float(c) for c in w_body)
        return msg

    def joint_state_msg(self, names, idx):
        states = self._pb.getJointStates(self.robot, idx)
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp()
        msg.name = list(names)
        msg.position = [float(s[0]) for s in states]
        msg.velocity = [float(s[1]) for s in states]
        msg.effort = [float(s[3]) for s in states]
        return msg

    def stale(self, last_valid_step, timeout):
        return last_valid_step is None or \
            (self.step_count - last_valid_step) * self.p.time_step > timeout

    # -- loop ------------------------------------------------------------------------------
    def apply(self):
        """Set the motors for this step (subclasses)."""

    def publish_state(self):
        """Publish the odom-rate topics (subclasses)."""

    def step(self):
        """One physics step; then the state topics and /clock when due (state first, so a
        sim-time timer woken by this /clock finds the state of the same instant)."""
        self.apply()
        self._pb.stepSimulation()
        self.step_count += 1
        if self.step_count % self.publish_every == 0:
            self.publish_state()
        if self.step_count % self.clock_every == 0:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = self.stamp()
            self.clock_pub.publish(clock)

    def loop(self, executor, keep_going=lambda: True):
        """Step until shutdown, paced by ``real_time_factor``; callbacks run between steps.

        A plant that fell behind its schedule (the process was not scheduled, the machine is
        loaded) does not catch up by running fast: the debt beyond ``MAX_LAG_S`` of wall time
        is dropped, so sim time slows down instead of bursting ahead of the controllers.
        """
        rtf = self.p.real_time_factor
        wall_per_step = self.p.time_step / rtf if rtf > 0 else 0.0
        t0, n0 = time.monotonic(), self.step_count
        while running(self.context) and keep_going():
            if self.step_count % self.publish_every == 0:
                executor.spin_once(timeout_sec=0.0)
            self.step()
            if wall_per_step:
                deadline = t0 + (self.step_count - n0) * wall_per_step
                now = time.monotonic()
                if now - deadline > MAX_LAG_S:
                    t0, n0 = now, self.step_count
                    self.diag.add('late steps (sim time slowed down)')
                    continue
                while (ahead := deadline - time.monotonic()) > 0:
                    executor.spin_once(timeout_sec=ahead)

    def destroy_node(self):
        try:
            pybullet.disconnect(self.sim)
        except Exception:  # already disconnected
            pass
        super().destroy_node()


class VehiclePlant(WheeledPlant):
    """PyBullet racecar behind /bicycle_steering_controller/reference."""

    def __init__(self, **node_kwargs):
        super().__init__('vehicle_plant', PARAMETERS, **node_kwargs)
        pb = self._pb
        self.steer_idx = self.joints('steering_joints')
        self.drive_idx = self.joints('drive_joints')
        self.free_idx = self.joints('free_joints')
        for name in ('steering_joints', 'drive_joints'):
            if len(getattr(self.p, name)) != 2:
                raise ParameterError(f'parameter {name!r} must name 2 joints (left, right); '
                                     f'got {list(getattr(self.p, name))}')
        # geometry from the URDF at the origin: wheelbase and steered track
        hinge = [np.asarray(pb.getLinkState(self.robot, j)[4]) for j in self.steer_idx]
        rear = [np.asarray(pb.getLinkState(self.robot, j)[4]) for j in self.drive_idx]
        self.wheelbase = float(0.5 * (hinge[0][0] + hinge[1][0]) - 0.5 * (rear[0][0] + rear[1][0]))
        self.track = float(abs(hinge[0][1] - hinge[1][1]))
        if not self.wheelbase > 0:
            raise ParameterError(f"parameter 'steering_joints': hinges lie {self.wheelbase} m "
                                 "ahead of the 'drive_joints'; expected a front-steered car")
        pb.setJointMotorControlArray(self.robot, self.free_idx, pybullet.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * len(self.free_idx),
                                     forces=[0.0] * len(self.free_idx))
        self.joint_names = (list(self.p.steering_joints) + list(self.p.drive_joints)
                            + list(self.p.free_joints))
        self.all_idx = self.steer_idx + self.drive_idx + self.free_idx
        self.speed, self.delta = 0.0, 0.0
        self.last_valid_step = None
        self.braking = None   # None: not decided yet; True/False: the motors are set so
        self.dirty = True
        self.sensor_every = self.every(self.p.sensor_rate)
        self.place(self.p.initial_pose)

        self.plan = None
        self.tracker = None
        self.plan_rejections = KindThrottle()
        self.odom_pub = self.create_publisher(Odometry, ODOM, 10)
        self.js_pub = self.create_publisher(JointState, VEHICLE_JOINT_STATES, 10)
        self.lane_pub = self.create_publisher(Bool, LANE_VISIBLE, 10)
        self.lead_pub = self.create_publisher(PointStamped, LEAD_VEHICLE, 10)
        self.create_subscription(
            TwistStamped, BICYCLE_REFERENCE, self._on_reference,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(PathMsg, PLAN, self._on_plan, PLAN_QOS)
        self.get_logger().info(
            f'racecar: wheelbase {self.wheelbase:.4f} m, track {self.track:.4f} m, step '
            f'{self.p.time_step} s, /odom every {self.publish_every} steps, rtf '
            f'{self.p.real_time_factor}; braked until the first reference')

    # -- inputs ----------------------------------------------------------------------------
    def _on_reference(self, msg):
        u, omega = msg.twist.linear.x, msg.twist.angular.z
        if not (math.isfinite(u) and math.isfinite(omega)):
            self.diag.add('dropped references (non-finite)')
            self.get_logger().warn(f'dropped reference: non-finite linear.x = {u}, angular.z = '
                                   f'{omega}', throttle_duration_sec=1.0)
            return
        # the envelope of the car driver base class: speed and steering angle clipped
        try:
            u, delta, notes = bicycle_command(u, omega, self.delta, self.wheelbase,
                                              self.p.max_speed, self.p.max_steer, V_MIN)
        except InputError as exc:   # not valid: the last valid reference stays
            self.diag.add('refused references (implausible)')
            self.get_logger().warn(f'refused reference: {exc}', throttle_duration_sec=1.0)
            return
        if 'speed' in notes:
            self.diag.add('clipped references (speed)')
            self.get_logger().warn(notes['speed'], throttle_duration_sec=1.0)
        if 'steer' in notes:
            self.diag.add('clipped references (steering)')
            self.get_logger().warn(notes['steer'], throttle_duration_sec=1.0)
        self.speed, self.delta = u, delta
        self.last_valid_step = self.step_count
        self.dirty = True

    def _on_plan(self, msg):
        try:
            x, y, h = conversions.path_arrays(msg)
            self.plan = path_from_poses(x, y, h)
        except InputError as exc:   # one line a second for bad plans, whatever the field
            self.diag.add('ignored plans')
            self.plan_rejections(self.get_logger().warn,
                                 f'ignored /plan for the lead vehicle: {exc}', kind='/plan')
            return
        self.tracker = PathTracker(self.plan, search_ahead=2.0)
        self.tracker.reset(None)

    # -- motors ----------------------------------------------------------------------------
    def apply(self):
        stale = self.stale(self.last_valid_step, self.p.reference_timeout)
        if stale and self.braking is not True:
            if self.braking is False:
                self.get_logger().warn(f'no valid reference for {self.p.reference_timeout} s: '
                                       f'braking to a stop')
            self.braking, self.dirty = True, True
        elif not stale and self.braking is not False:
            if self.braking:
                self.get_logger().info('reference received: driving')
            self.braking, self.dirty = False, True
        if not self.dirty:
            return
        self.dirty = False
        pb, r = self._pb, self.p.wheel_radius
        left, right = ackermann_wheel_angles(self.delta, self.wheelbase, self.track)
        pb.setJointMotorControlArray(self.robot, self.steer_idx, pybullet.POSITION_CONTROL,
                                     targetPositions=[left, right],
                                     forces=[self.p.steer_force] * 2)
        target = 0.0 if self.braking else self.speed / r
        force = self.p.brake_force if self.braking else self.p.drive_force
        pb.setJointMotorControlArray(self.robot, self.drive_idx, pybullet.VELOCITY_CONTROL,
                                     targetVelocities=[target] * 2, forces=[force] * 2)

    # -- outputs ---------------------------------------------------------------------------
    def publish_state(self):
        pos, orn, v, w = self.base_state()
        self.odom_pub.publish(self.odometry(pos, orn, v, w))
        self.js_pub.publish(self.joint_state_msg(self.joint_names, self.all_idx))
        if self.step_count % self.sensor_every:
            return
        if self.tracker is None:   # no /plan yet: nothing to drive on, nothing to block
            self.lane_pub.publish(Bool(data=True))
            return
        yaw = yaw_of(*orn)
        proj = self.tracker.update(float(pos[0]), float(pos[1]), yaw)
        blocked = self.p.lane_blocked_from <= proj.s < self.p.lane_blocked_until
        self.lane_pub.publish(Bool(data=not (self.p.lead_vehicle and blocked)))
        if self.p.lead_vehicle:
            lx, ly, _, _ = self.plan.sample(proj.s + self.p.lead_headway)
            msg = PointStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp()
            msg.header.frame_id = 'base_link'
            msg.point.x, msg.point.y = point_in_body((pos[0], pos[1], yaw), (lx, ly))
            self.lead_pub.publish(msg)


def main(args=None):
    return run_node(VehiclePlant, args, spin_fn=spin_plant)


if __name__ == '__main__':
    sys.exit(main())
