"""A stand-in manipulator driver with one fault on purpose, for ``robolab check-driver``'s
tests: ``python test/faulty_driver.py --fault FAULT [--interface position|velocity]``.

Without a fault it keeps the contract (INTERFACES.md "Manipulator"): the iiwa's seven
joints as an ideal servo (position interface: q follows the command as a first-order lag of
``TAU_S``; velocity interface: q integrates the commanded velocity), ``/joint_states`` at
500 Hz and ``/clock`` at 100 Hz of its own sim time (one tick per state, paced to the wall
clock; a late tick slows sim time down, as the PyBullet plant does), NaN/inf and
wrong-length commands dropped, a hold after ``--timeout`` s without a valid command. With
``--clock wall`` it runs as a real robot's driver does: no /clock, stamps from the wall clock.

Faults (each breaks one rule):

- ``wrong_order``: /joint_states names (and arrays) in reverse order;
- ``rate_low``: ticks 10 % slow (450 Hz);
- ``wall_stamps``: /joint_states stamped with the wall clock while /clock runs sim time;
- ``nan_accepted``: non-finite command values are taken as 0 (and so the arm moves);
- ``no_hold``: the command timeout is ignored (the last command stays for ever);
- ``best_effort``: /joint_states published best effort (the contract says reliable).
"""

import argparse
import math
import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
from robolab_ros.ros.qos import CLOCK_QOS
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros.topics import CLOCK, COMMAND_TOPICS, JOINT_STATES

FAULTS = ('none', 'wrong_order', 'rate_low', 'wall_stamps', 'nan_accepted', 'no_hold',
          'best_effort')
RATE_HZ = 500.0
CLOCK_PERIOD_S = 0.01   # /clock at 100 Hz of sim time
CLOCK_NS = 10_000_000
TAU_S = 0.05             # position servo time constant


class FaultyDriver(Node):
    def __init__(self, fault, interface, timeout, clock='sim'):
        super().__init__('faulty_driver')
        self.fault, self.interface, self.timeout = fault, interface, timeout
        self.n = len(IIWA_JOINTS)
        self.q = np.array(IIWA_READY, dtype=float)
        self.v = np.zeros(self.n)
        self.target = self.q.copy()        # position interface
        self.command_v = np.zeros(self.n)  # velocity interface
        self.last_valid = None             # sim time of the last valid command
        self.holding = True
        self.period = 1.0 / (RATE_HZ * (0.9 if fault == 'rate_low' else 1.0))
        self.tick_count = 0
        self.clock_ticks = 0
        reliability = (ReliabilityPolicy.BEST_EFFORT if fault == 'best_effort'
                       else ReliabilityPolicy.RELIABLE)
        self.js_pub = self.create_publisher(JointState, JOINT_STATES,
                                            QoSProfile(depth=10, reliability=reliability))
        self.wall = clock == 'wall'
        self.clock_pub = None if self.wall else self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        self.create_subscription(Float64MultiArray, COMMAND_TOPICS[interface], self.on_command,
                                 10)
        self.names = list(IIWA_JOINTS)[::-1] if fault == 'wrong_order' else list(IIWA_JOINTS)
        self.create_timer(self.period, self.tick)
        self.get_logger().info(f'fault {fault}, {interface} interface, {1 / self.period:.0f} Hz')

    def now(self):
        return self.tick_count * self.period

    def on_command(self, msg):
        data = np.asarray(msg.data, dtype=float)
        if data.shape != (self.n,):
            self.get_logger().warn(f'dropped command: size {data.size}, expected {self.n}',
                                   throttle_duration_sec=1.0)
            return
        if not np.all(np.isfinite(data)):
            if self.fault != 'nan_accepted':
                self.get_logger().warn(f'dropped command: non-finite {data.tolist()}',
                                       throttle_duration_sec=1.0)
                return
            data = np.where(np.isfinite(data), data, 0.0)
        if self.interface == 'position':
            self.target = data
        else:
            self.command_v = data
        self.last_valid = self.now()
        self.holding = False

    def tick(self):
        dt = self.period
        stale = self.last_valid is None or self.now() - self.last_valid > self.timeout
        if stale and not self.holding and self.fault != 'no_hold':
            self.holding = True
            self.target = self.q.copy()
            self.command_v = np.zeros(self.n)
            self.get_logger().warn(f'no valid command for {self.timeout} s: holding')
        if self.interface == 'position' or self.holding:
            decay = math.exp(-dt / TAU_S)
            self.q = self.target + (self.q - self.target) * decay
            self.v = (self.target - self.q) / TAU_S
        else:
            self.q = self.q + self.command_v * dt
            self.v = self.command_v.copy()
        self.tick_count += 1
        t = self.now()
        msg = JointState()
        stamp = time.time() if self.fault == 'wall_stamps' or self.wall else t
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int((stamp % 1.0) * 1e9)
        order = slice(None, None, -1) if self.fault == 'wrong_order' else slice(None)
        msg.name = self.names
        msg.position = self.q[order].tolist()
        msg.velocity = self.v[order].tolist()
        msg.effort = [0.0] * self.n
        self.js_pub.publish(msg)
        k = int(t / CLOCK_PERIOD_S + 1e-9)
        if k > self.clock_ticks and self.clock_pub:  # 100 Hz of sim time, any state rate
            self.clock_ticks = k
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(k * CLOCK_NS, 1_000_000_000)
            self.clock_pub.publish(c)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--fault', choices=FAULTS, default='none')
    p.add_argument('--interface', choices=('position', 'velocity'), default='position')
    p.add_argument('--timeout', type=float, default=0.5)
    p.add_argument('--clock', choices=('sim', 'wall'), default='sim')
    a, rest = p.parse_known_args(sys.argv[1:] if argv is None else argv)
    return run_node(lambda: FaultyDriver(a.fault, a.interface, a.timeout, a.clock), rest)


if __name__ == '__main__':
    sys.exit(main())
