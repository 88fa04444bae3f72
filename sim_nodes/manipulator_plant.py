"""manipulator_plant: a PyBullet arm standing in for a ros2_control robot.

Mirrors joint_state_broadcaster + forward_command_controller (INTERFACES.md):

- steps PyBullet (DIRECT mode) at a fixed ``time_step`` and publishes ``/clock`` from its own
  step count, every step; ``/joint_states`` (position, velocity, effort = torque actually
  applied) at ``publish_rate`` Hz of sim time;
- listens on the command topic of its ``command_interface`` only:
  position (3.3.1, PyBullet's PD motor tracks the commanded angles with the URDF's effort
  limit), velocity, or effort (3.3.2: default motors disabled, the commanded torques and
  gravity really act);
- safety: a command with NaN/inf or the wrong length is dropped with a throttled warning and
  the last valid command stays; after ``command_timeout`` s of sim time without a valid
  command it holds the current position (effort mode: gravity-compensated PD hold,
  G(q) + M(q) (hold_kp e - hold_kd qd), from PyBullet's own inverse dynamics).

``real_time_factor`` paces the loop against the wall clock (1.0 = real time, 0 = as fast as
possible). The URDF is loaded with URDF_USE_INERTIA_FROM_FILE and link/joint damping set to
zero, so M(q), G(q) agree with pinocchio on the same file (DESIGN.md).
"""

import sys
import time

import numpy as np
import pybullet
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.nodes.params import ParameterError, declare_all
from robolab_ros.nodes.runtime import make_executor, run_node
from robolab_ros.robots import resolve_urdf
from robolab_ros.nodes.topics import CLOCK, COMMAND_TOPICS, JOINT_STATES
from sim_nodes.parameters import MANIPULATOR_PLANT

PARAMETERS = MANIPULATOR_PLANT


class ManipulatorPlant(Node):
    """PyBullet manipulator behind the forward command controller topics."""

    def __init__(self, **node_kwargs):
        super().__init__('manipulator_plant', **node_kwargs)
        self.p = declare_all(self, PARAMETERS)
        self._build_sim()
        self.interface = self.p.command_interface
        self.step_count = 0
        self.hold_q = self._read_state()[0].copy()
        self.command = None          # last valid command (np.ndarray), None before the first
        self.last_valid_step = None  # step of the last valid command
        self.holding = True
        self.publish_every = max(1, int(round(1.0 / (self.p.publish_rate * self.p.time_step))))

        self.clock_pub = self.create_publisher(
            Clock, CLOCK, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.js_pub = self.create_publisher(JointState, JOINT_STATES, 10)
        self.create_subscription(Float64MultiArray, COMMAND_TOPICS[self.interface],
                                 self._on_command, 10)
        self.get_logger().info(
            f'{len(self.joints)} joints, {self.interface} interface, step {self.p.time_step} s, '
            f'/joint_states every {self.publish_every} steps, rtf {self.p.real_time_factor}')

    # -- simulation set-up -----------------------------------------------------------------
    def _build_sim(self):
        urdf = resolve_urdf(self.p.robot_description)
        n = len(self.p.joints)
        if len(self.p.initial_positions) != n:
            raise ParameterError(
                f"parameter 'initial_positions' has {len(self.p.initial_positions)} values; "
                f"expected {n} (one per entry of 'joints')")
        self.sim = pybullet.connect(pybullet.DIRECT)
        pb = self._pb = _Bound(self.sim)
        pb.setGravity(0, 0, -9.81)
        pb.setTimeStep(self.p.time_step)
        self.robot = pb.loadURDF(urdf, useFixedBase=True,
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        by_name = {}
        for j in range(pb.getNumJoints(self.robot)):
            info = pb.getJointInfo(self.robot, j)
            by_name[info[1].decode()] = (j, info)
        missing = [name for name in self.p.joints if name not in by_name]
        if missing:
            raise ParameterError(f"parameter 'joints': {missing} not in {urdf}; the URDF has "
                                 f"{sorted(by_name)}")
        self.joints = list(self.p.joints)
        self.idx = [by_name[name][0] for name in self.joints]
        self.effort_limit = np.array([by_name[name][1][10] for name in self.joints])
        self.effort_limit[self.effort_limit <= 0] = 1e3  # URDFs without limits: generous cap
        for link in range(-1, pb.getNumJoints(self.robot)):
            pb.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0)
        for j, q0 in zip(self.idx, self.p.initial_positions):
            pb.resetJointState(self.robot, j, q0, 0.0)
        if self.p.command_interface == 'effort':
            # Disable the default velocity motors so commanded torques and gravity act.
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.VELOCITY_CONTROL,
                                         forces=[0.0] * n)
        self.applied = np.zeros(n)

    def _read_state(self):
        states = self._pb.getJointStates(self.robot, self.idx)
        q = np.array([s[0] for s in states])
        v = np.array([s[1] for s in states])
        return q, v, np.array([s[3] for s in states])

    # -- commands --------------------------------------------------------------------------
    def _on_command(self, msg):
        data = np.asarray(msg.data, dtype=float)
        if data.shape != (len(self.joints),):
            self.get_logger().warn(
                f'dropped command: size of input data ({data.size}) is not matching the '
                f'expected size ({len(self.joints)})', throttle_duration_sec=1.0)
            return
        if not np.all(np.isfinite(data)):
            self.get_logger().warn(f'dropped command: non-finite values {data.tolist()}',
                                   throttle_duration_sec=1.0)
            return
        self.command = data
        self.last_valid_step = self.step_count
        if self.holding:
            self.holding = False

    def _apply(self, q, v):
        pb, n = self._pb, len(self.joints)
        stale = (self.last_valid_step is None or
                 (self.step_count - self.last_valid_step) * self.p.time_step
                 > self.p.command_timeout)
        if stale and not self.holding:
            self.holding = True
            self.hold_q = q.copy()
            self.get_logger().warn(f'no valid command for {self.p.command_timeout} s: holding '
                                   f'position')
        gains = dict(positionGains=[self.p.position_gain] * n,
                     velocityGains=[self.p.velocity_gain] * n,
                     forces=self.effort_limit.tolist())
        if self.interface == 'effort':
            if self.holding:
                # Gravity-compensated PD hold, weighted by the mass matrix so that the
                # light wrist joints stay stable at a 1 ms step.
                qs = q.tolist()
                g = np.array(pb.calculateInverseDynamics(self.robot, qs, [0.0] * n, [0.0] * n))
                m = np.array(pb.calculateMassMatrix(self.robot, qs))
                tau = g + m @ (self.p.hold_kp * (self.hold_q - q) - self.p.hold_kd * v)
            else:
                tau = self.command
            tau = np.clip(tau, -self.effort_limit, self.effort_limit)
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.TORQUE_CONTROL,
                                         forces=tau.tolist())
            self.applied = tau
        elif self.holding:
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.POSITION_CONTROL,
                                         targetPositions=self.hold_q.tolist(),
                                         targetVelocities=[0.0] * n, **gains)
        elif self.interface == 'position':
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.POSITION_CONTROL,
                                         targetPositions=self.command.tolist(),
                                         targetVelocities=[0.0] * n, **gains)
        else:
            pb.setJointMotorControlArray(self.robot, self.idx, pybullet.VELOCITY_CONTROL,
                                         targetVelocities=self.command.tolist(),
                                         velocityGains=gains['velocityGains'],
                                         forces=gains['forces'])

    # -- loop ------------------------------------------------------------------------------
    def stamp(self):
        ns = self.step_count * int(round(self.p.time_step * 1e9))
        return divmod(ns, 1_000_000_000)

    def step(self):
        """One physics step: apply the command, step, publish /clock (and /joint_states)."""
        q, v, measured_effort = self._read_state()
        self._apply(q, v)
        self._pb.stepSimulation()
        self.step_count += 1
        sec, nsec = self.stamp()
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        self.clock_pub.publish(clock)
        if self.step_count % self.publish_every == 0:
            q, v, measured_effort = self._read_state()
            msg = JointState()
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            msg.name = self.joints
            msg.position = q.tolist()
            msg.velocity = v.tolist()
            effort = self.applied if self.interface == 'effort' else measured_effort
            msg.effort = np.asarray(effort, dtype=float).tolist()
            self.js_pub.publish(msg)

    def loop(self, executor, keep_going=lambda: True):
        """Step until shutdown (or ``keep_going()`` is false), paced by ``real_time_factor``;
        callbacks run between steps."""
        rtf = self.p.real_time_factor
        wall_per_step = self.p.time_step / rtf if rtf > 0 else 0.0
        t0 = time.monotonic()
        while rclpy.ok(context=self.context) and keep_going():
            # spin_once(0) costs ~0.1 ms even when idle: poll once per /joint_states period
            # (the controllers answer each joint state); pacing waits below also spin.
            if self.step_count % self.publish_every == 0:
                executor.spin_once(timeout_sec=0.0)
            self.step()
            if wall_per_step:
                deadline = t0 + self.step_count * wall_per_step
                while (ahead := deadline - time.monotonic()) > 0:
                    executor.spin_once(timeout_sec=ahead)

    def destroy_node(self):
        try:
            pybullet.disconnect(self.sim)
        except Exception:  # already disconnected
            pass
        super().destroy_node()


class _Bound:
    """pybullet functions bound to one physics client."""

    def __init__(self, client):
        self.client = client

    def __getattr__(self, name):
        fn = getattr(pybullet, name)
        return lambda *a, **kw: fn(*a, physicsClientId=self.client, **kw)


def _spin_plant(node):
    executor = make_executor(node.context)
    executor.add_node(node)
    node.loop(executor)


def main(args=None):
    return run_node(ManipulatorPlant, args, spin_fn=_spin_plant)


if __name__ == '__main__':
    sys.exit(main())
