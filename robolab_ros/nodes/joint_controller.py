"""joint_controller: brings the arm to a joint goal (L3.3).

Subscribes ``/joint_states`` (names reordered to ``joints``) and ``/goal_joints`` (a
JointState with names and positions; names may be a subset: the other joints keep their
goal), and on every joint state publishes one command on the forward-command topic of its
``command_interface``: PID-corrected position setpoints, velocity commands, or PD plus
gravity-compensation torques from pinocchio's G(q) (effort). The control law lives in
:mod:`robolab_ros.control.joint_control`; this node only converts messages.
"""

import sys

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.control.joint_control import (INTERFACES, JointControlParams,
                                               JointGoalController)
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.nodes.params import Param, ParameterError, declare_all, finite_list, one_of
from robolab_ros.nodes.runtime import run_node
from robolab_ros.nodes.topics import COMMAND_TOPICS, GOAL_JOINTS, JOINT_STATES
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf

PARAMETERS = {
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint frame of the URDF'),
    'joints': Param(list(IIWA_JOINTS), 'joint names, in command order'),
    'command_interface': Param('position', 'command topic to publish on', one_of(*INTERFACES)),
    'kp': Param([0.1] * 7, 'PID kp per joint (position/velocity interfaces)', finite_list()),
    'ki': Param([1.0] * 7, 'PID ki per joint, 1/s', finite_list()),
    'kd': Param([0.0] * 7, 'PID kd per joint, s', finite_list()),
    'effort_kp': Param([100.0] * 7, 'effort PD stiffness per joint, 1/s^2 (times M(q))',
                       finite_list()),
    'effort_kd': Param([20.0] * 7, 'effort PD damping per joint, 1/s (times M(q))',
                       finite_list()),
    'max_velocity': Param([1.0] * 7, 'reference speed towards the goal per joint, rad/s',
                          finite_list()),
}


class JointController(Node):
    def __init__(self):
        super().__init__('joint_controller')
        self.p = declare_all(self, PARAMETERS)
        self.joints = list(self.p.joints)
        n = len(self.joints)
        for name in ('kp', 'ki', 'kd', 'effort_kp', 'effort_kd', 'max_velocity'):
            if len(getattr(self.p, name)) != n:
                raise ParameterError(f'parameter {name!r} has {len(getattr(self.p, name))} '
                                     f'values; expected {n} (one per joint)')
        self.model = RobotModel.from_urdf(resolve_urdf(self.p.robot_description),
                                          self.p.tip_frame, joint_names=self.joints)
        gains = JointControlParams(self.p.command_interface, self.p.kp, self.p.ki, self.p.kd,
                                   self.p.effort_kp, self.p.effort_kd, self.p.max_velocity)
        self.ctrl = JointGoalController(gains, gravity=self.model.gravity,
                                        mass_matrix=self.model.mass_matrix)
        self.last_stamp = None
        self.pending_goal = None  # a goal that came before the first joint state
        self.order = None  # index map from a JointState's names to self.joints
        self.pub = self.create_publisher(Float64MultiArray,
                                         COMMAND_TOPICS[self.p.command_interface], 10)
        self.create_subscription(JointState, JOINT_STATES, self._on_state, 10)
        self.create_subscription(JointState, GOAL_JOINTS, self._on_goal, 10)

    def _on_goal(self, msg):
        names, pos = list(msg.name), np.asarray(msg.position, dtype=float)
        unknown = [x for x in names if x not in self.joints]
        if unknown or len(names) != len(pos) or not names:
            self.get_logger().error(
                f'rejected /goal_joints: names {names} (unknown: {unknown}) with '
                f'{len(pos)} positions; expected names from {self.joints}, one position each')
            return
        if not np.all(np.isfinite(pos)):
            self.get_logger().error(f'rejected /goal_joints: non-finite positions {pos.tolist()}')
            return
        idx = [self.joints.index(x) for x in names]
        lo, hi = self.model.lower[idx], self.model.upper[idx]
        bad = [(names[i], pos[i], lo[i], hi[i]) for i in range(len(idx))
               if not lo[i] <= pos[i] <= hi[i]]
        if bad:
            j, v, a, b = bad[0]
            self.get_logger().error(f'rejected /goal_joints: {j} = {v:.4f} rad is outside its '
                                    f'limits [{a:.4f}, {b:.4f}]')
            return
        goal = self.ctrl.goal.copy() if self.ctrl.goal is not None else None
        if goal is None:
            self.pending_goal = (idx, pos)
            return
        goal[idx] = pos
        self.ctrl.set_goal(goal)
        self.get_logger().info(f'new goal {np.round(goal, 4).tolist()}')

    def _on_state(self, msg):
        if self.order is None or len(msg.name) != len(self.order):
            try:
                self.order = [list(msg.name).index(j) for j in self.joints]
            except ValueError:
                self.get_logger().warn(f'/joint_states names {list(msg.name)} do not hold '
                                       f'{self.joints}', throttle_duration_sec=1.0)
                self.order = None
                return
        q = np.asarray(msg.position, dtype=float)[self.order]
        qd = np.asarray(msg.velocity, dtype=float)[self.order]
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.last_stamp is None or t <= self.last_stamp:
            self.last_stamp = t
            if self.ctrl.goal is None:
                self.ctrl.set_goal(q)
                pending = self.pending_goal
                if pending is not None:
                    goal = q.copy()
                    goal[pending[0]] = pending[1]
                    self.ctrl.set_goal(goal)
            return
        dt, self.last_stamp = t - self.last_stamp, t
        cmd = self.ctrl.update(q, qd, dt)
        self.pub.publish(Float64MultiArray(data=cmd.tolist()))


def main(args=None):
    return run_node(JointController, args)


if __name__ == '__main__':
    sys.exit(main())
