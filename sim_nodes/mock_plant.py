"""manipulator_plant, mocked: ideal integration of the commands, no physics, no pybullet.

``robolab launch manipulator --plant mock`` starts this in the plant's place, under the
plant's name and with its parameters (those without physics are read and ignored), as
ros2_control's mock components and nav2's loopback simulator stand in for a robot: run the
controllers on a machine without pybullet, or against another robot's description.

- position interface: the joints are where the last valid command put them (clipped to the
  URDF's position limits), the velocity is the change over the period;
- velocity interface: the commanded velocities (clipped to the URDF's velocity limits) are
  integrated over each period, stopping at the position limits;
- effort interface: refused at start (one line): torques need a dynamics model, the PyBullet
  plant has one;
- effort is reported as 0; there is no wrist sensor and no contact.

Time: sim time, from 0, published on ``/clock`` at ``clock_rate``; it stays at 0 until the
graph is ready (``ready_subscribers``, INTERFACES.md "Start of a graph") and then advances
one period per period of wall time. The safety rules (bad commands dropped with a warning,
hold after ``command_timeout``) are :class:`robolab_ros.ros.driver.JointDriver`'s.
"""

import sys

import numpy as np
from rosgraph_msgs.msg import Clock

from robolab_ros.ros.driver import JointDriver, wait_until_ready
from robolab_ros.ros.params import ParameterError
from robolab_ros.ros.qos import CLOCK_QOS
from robolab_ros.ros.runtime import make_executor, run_node
from robolab_ros.ros.topics import CLOCK
from robolab_ros.robots import resolve_urdf
from sim_nodes.parameters import MANIPULATOR_PLANT


class MockArm:
    """The joints of a mock arm (no ROS): ``step(dt)`` applies the command of the period."""

    def __init__(self, q0, lower, upper, velocity_limit, interface):
        if interface not in ('position', 'velocity'):
            raise ParameterError(f"parameter 'command_interface' = {interface!r}: the mock "
                                 "plant integrates position and velocity commands only; "
                                 "torques need a dynamics model (use --plant sim)")
        self.interface = interface
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.vmax = np.asarray(velocity_limit, float)
        self.q = np.clip(np.asarray(q0, float), self.lower, self.upper)
        self.qd = np.zeros_like(self.q)
        self.command = None

    def step(self, dt):
        if self.command is None:                         # holding
            self.qd = np.zeros_like(self.q)
            return
        if self.interface == 'position':
            q = np.clip(self.command, self.lower, self.upper)
            self.qd = (q - self.q) / dt
            self.q = q
            return
        v = np.clip(self.command, -self.vmax, self.vmax)
        q = np.clip(self.q + v * dt, self.lower, self.upper)
        self.qd = (q - self.q) / dt
        self.q = q


class MockPlant(JointDriver):
    """The mock arm behind the plant's topics, on its own sim time."""

    def __init__(self, **node_kwargs):
        self.t = 0.0
        super().__init__('manipulator_plant', parameters=MANIPULATOR_PLANT, **node_kwargs)
        from robolab_ros.manipulator.model import RobotModel
        model = RobotModel.from_urdf(resolve_urdf(self.p.robot_description), self.p.tip_frame,
                                     joint_names=self.joints)
        if len(self.p.initial_positions) != len(self.joints):
            raise ParameterError(
                f"parameter 'initial_positions' has {len(self.p.initial_positions)} values; "
                f"expected {len(self.joints)} (one per entry of 'joints')")
        self.arm = MockArm(self.p.initial_positions, model.lower, model.upper,
                           model.velocity_limit, self.p.command_interface)
        self.clock_pub = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        self.clock_msg = Clock()
        self.clock_every = max(1, int(round(self.p.publish_rate / self.p.clock_rate)))
        self.k = 0
        self.get_logger().info(f'mock arm: {self.p.command_interface} commands integrated '
                               f'ideally, /joint_states at {self.p.publish_rate:g} Hz')

    # -- JointDriver ------------------------------------------------------------------------
    def now(self):
        return self.t

    def read(self):
        return self.arm.q, self.arm.qd, np.zeros_like(self.arm.q)

    def write(self, command):
        self.arm.command = command

    def hold(self):
        self.arm.command = self.arm.q.copy() if self.arm.interface == 'position' else None

    def tick(self):
        self.k += 1
        self.t = self.k * self.period
        self.arm.step(self.period)
        if self.k % self.clock_every == 0:
            self.publish_clock()

    def publish_clock(self):
        c = self.clock_msg.clock
        c.sec, c.nanosec = divmod(int(round(self.t * 1e9)), 1_000_000_000)
        self.clock_pub.publish(self.clock_msg)

def spin(node):
    executor = make_executor(node.context)
    executor.add_node(node)
    node.publish_clock()
    wait_until_ready(node, executor)
    node.run(executor)


def main(args=None):
    return run_node(MockPlant, args, spin_fn=spin)


if __name__ == '__main__':
    sys.exit(main())
