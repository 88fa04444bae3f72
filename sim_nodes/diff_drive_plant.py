"""diff_drive_plant: the PyBullet husky behind a diff_drive_controller cmd_vel.

Mirrors ros2_controllers' diff_drive_controller (INTERFACES.md "Vehicle"):

- ``/diff_drive_controller/cmd_vel`` (TwistStamped, reliable, depth 10): ``linear.x`` v
  (m/s), ``angular.z`` omega (rad/s). The wheel rates come from the inverse kinematics of
  (9.19), phi_dot_A = (v - l omega) / r (left), phi_dot_B = (v + l omega) / r (right)
  (:func:`~robolab_ros.vehicle.wheels.diff_drive_inverse`, l = ``wheel_separation`` / 2); the
  husky's two wheels of a side get the same rate (velocity control, ``max_wheel_torque``). A
  command with NaN/inf is dropped with a throttled warning; |v| > ``max_speed`` and
  |omega| > ``max_yaw_rate`` are clipped with a throttled warning (diff_drive_controller's
  ``linear.x.max_velocity`` / ``angular.z.max_velocity``; 1.0 m/s is the husky's top
  speed); beyond ten times a limit (``driver.IMPLAUSIBLE``) the command is refused and the
  last valid one stays;
  after ``command_timeout`` (0.5 s of sim time) without a valid one the wheels stop.
- ``/odom`` (nav_msgs/Odometry, ``odom`` -> ``base_link``, at ``odom_rate``): wheel-encoder
  odometry with (9.19), integrated exactly per arc from the mean encoder angle of each side
  (:class:`~robolab_ros.vehicle.wheels.DiffDriveOdometry`); the twist is its v and omega.
- ``/ground_truth/odom`` (same type, same stamps): the simulator's pose and body-frame twist
  of the husky's root link ``base_footprint`` (the centre between the wheels, on the ground),
  so odometry drift is measurable. The odometry starts at the true initial pose.
- ``/vehicle/joint_states``: the four wheels; ``/clock`` every physics step.

The husky is a skid-steer: it turns by sliding its wheels sideways, which (9.19) -- the
rolling-without-sliding model of a two-wheel differential drive -- does not describe; that is
the odometry's systematic error. With isotropic Coulomb friction the husky (track about equal
to its wheelbase) barely turns in PyBullet, so the wheel contacts' sideways friction is
``lateral_friction_ratio`` times the rolling-direction friction (anisotropic friction).
"""

import math
import sys

import numpy as np
import pybullet
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from robolab_ros.errors import InputError
from robolab_ros.ros.driver import check_plausible
from robolab_ros.ros.params import ParameterError
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros.topics import (DIFF_DRIVE_CMD_VEL, GROUND_TRUTH_ODOM, ODOM,
                                    VEHICLE_JOINT_STATES)
from robolab_ros.vehicle.wheels import DiffDriveOdometry, diff_drive_inverse
from sim_nodes.parameters import DIFF_DRIVE_PLANT
from sim_nodes.common import spin_plant
from sim_nodes.vehicle_plant import WheeledPlant, yaw_of

PARAMETERS = DIFF_DRIVE_PLANT


class DiffDrivePlant(WheeledPlant):
    """PyBullet husky behind /diff_drive_controller/cmd_vel, encoder odometry + ground truth."""

    def __init__(self, **node_kwargs):
        super().__init__('diff_drive_plant', PARAMETERS, **node_kwargs)
        pb = self._pb
        self.left_idx = self.joints('left_joints')
        self.right_idx = self.joints('right_joints')
        if not self.left_idx or not self.right_idx:
            raise ParameterError("parameters 'left_joints' and 'right_joints' must each name "
                                 'at least one wheel')
        self.wheel_idx = self.left_idx + self.right_idx
        self.wheel_names = list(self.p.left_joints) + list(self.p.right_joints)
        for j in self.wheel_idx:
            pb.changeDynamics(self.robot, j,
                              anisotropicFriction=[1.0, self.p.lateral_friction_ratio, 1.0])
        self.r, self.l = self.p.wheel_radius, 0.5 * self.p.wheel_separation
        self.v = self.omega = 0.0
        self.last_valid_step = None
        self.stopped = None
        self.dirty = True
        self.place(self.p.initial_pose)
        pos, orn, _, _ = self.base_state()
        phi_a, phi_b = self._encoders()
        self.odo = DiffDriveOdometry(self.r, self.l,
                                     (float(pos[0]), float(pos[1]), yaw_of(*orn)))
        self.odo.reset(phi_A=phi_a, phi_B=phi_b)
        self.odom_pub = self.create_publisher(Odometry, ODOM, 10)
        self.truth_pub = self.create_publisher(Odometry, GROUND_TRUTH_ODOM, 10)
        self.js_pub = self.create_publisher(JointState, VEHICLE_JOINT_STATES, 10)
        self.create_subscription(TwistStamped, DIFF_DRIVE_CMD_VEL, self._on_cmd_vel, 10)
        self.get_logger().info(
            f'husky: r {self.r} m, l {self.l} m, step {self.p.time_step} s, /odom every '
            f'{self.publish_every} steps, rtf {self.p.real_time_factor}; stopped until the '
            f'first cmd_vel')

    def _encoders(self):
        states = self._pb.getJointStates(self.robot, self.wheel_idx)
        q = np.array([s[0] for s in states])
        n = len(self.left_idx)
        return float(q[:n].mean()), float(q[n:].mean())

    def _on_cmd_vel(self, msg):
        v, w = msg.twist.linear.x, msg.twist.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.diag.add('dropped cmd_vel (non-finite)')
            self.get_logger().warn(f'dropped cmd_vel: non-finite linear.x = {v}, angular.z = '
                                   f'{w}', throttle_duration_sec=1.0)
            return
        limits = (('linear.x', v, self.p.max_speed, 'm/s'),
                  ('angular.z', w, self.p.max_yaw_rate, 'rad/s'))
        try:
            for name, value, limit, unit in limits:
                check_plausible(name, value, limit, unit)
        except InputError as exc:   # not valid: the last valid command stays
            self.diag.add('refused cmd_vel (implausible)')
            self.get_logger().warn(f'refused cmd_vel: {exc}', throttle_duration_sec=1.0)
            return
        for name, value, limit, unit in limits:
            if abs(value) > limit:
                self.diag.add(f'clipped cmd_vel ({name})')
                self.get_logger().warn(f'cmd_vel {name} = {value:.3f} {unit} clipped to '
                                       f'+-{limit} {unit}', throttle_duration_sec=1.0)
        v = min(max(v, -self.p.max_speed), self.p.max_speed)
        w = min(max(w, -self.p.max_yaw_rate), self.p.max_yaw_rate)
        self.v, self.omega = v, w
        self.last_valid_step = self.step_count
        self.dirty = True

    def apply(self):
        stale = self.stale(self.last_valid_step, self.p.command_timeout)
        if stale != self.stopped:
            if stale and self.stopped is False:
                self.get_logger().warn(f'no valid cmd_vel for {self.p.command_timeout} s: '
                                       f'stopping')
            self.stopped, self.dirty = stale, True
        if not self.dirty:
            return
        self.dirty = False
        a, b = (0.0, 0.0) if self.stopped else diff_drive_inverse(self.v, self.omega, self.r,
                                                                  self.l)
        n, m = len(self.left_idx), len(self.right_idx)
        self._pb.setJointMotorControlArray(
            self.robot, self.wheel_idx, pybullet.VELOCITY_CONTROL,
            targetVelocities=[a] * n + [b] * m, forces=[self.p.max_wheel_torque] * (n + m))

    def publish_state(self):
        pos, orn, v, w = self.base_state()
        self.truth_pub.publish(self.odometry(pos, orn, v, w))
        x, y, th = self.odo.update(*self._encoders(), self.publish_every * self.p.time_step)
        odom = self.odometry((x, y, 0.0), (0.0, 0.0, math.sin(th / 2), math.cos(th / 2)),
                             (self.odo.v, 0.0, 0.0), (0.0, 0.0, self.odo.omega))
        self.odom_pub.publish(odom)
        self.js_pub.publish(self.joint_state_msg(self.wheel_names, self.wheel_idx))


def main(args=None):
    return run_node(DiffDrivePlant, args, spin_fn=spin_plant)


if __name__ == '__main__':
    sys.exit(main())
