"""The floor of the real-time table: a bare rclpy pair, no robolab code on the hot path.

``python -m bench.rt_pair pub SECONDS OUT`` publishes a 7-joint JointState at 500 Hz (wall
clock) and records, for each reply, the round trip from its publication to the echo's
arrival; ``python -m bench.rt_pair echo`` answers every state with a 7-value
Float64MultiArray on another topic, as a controller answers the plant. Both spin the project's
executor (EventsExecutor with a timeout). The round trip is the pair's closed-loop delay.
"""

import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.ros.runtime import make_executor

NAMES = [f'lbr_iiwa_joint_{i}' for i in range(1, 8)]


def echo():
    rclpy.init()
    node = rclpy.create_node('rt_pair_echo')
    pub = node.create_publisher(Float64MultiArray, '/rt_pair/command', 10)
    out = Float64MultiArray()

    def on_state(msg):
        out.data = [float(msg.header.stamp.nanosec)] + list(msg.position[:6])
        pub.publish(out)

    node.create_subscription(JointState, '/rt_pair/state', on_state, 1)
    ex = make_executor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


def pub(seconds, path):
    rclpy.init()
    node = rclpy.create_node('rt_pair_pub')
    pub = node.create_publisher(JointState, '/rt_pair/state', 10)
    sent = {}
    rtt = []
    node.create_subscription(Float64MultiArray, '/rt_pair/command',
                             lambda m: rtt.append(time.monotonic_ns() - sent.pop(int(m.data[0]),
                                                                               0)), 10)
    ex = make_executor()
    ex.add_node(node)
    msg = JointState(name=NAMES, position=[0.0] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        k += 1
        msg.header.stamp.nanosec = k
        sent[k] = time.monotonic_ns()
        pub.publish(msg)
        while (ahead := t0 + k * 0.002 - time.monotonic()) > 0:
            ex.spin_once(timeout_sec=ahead)
    with open(path, 'w') as f:
        json.dump({'sent': k, 'rtt_ns': [r for r in rtt if r < 10**9]}, f)


if __name__ == '__main__':
    if sys.argv[1] == 'echo':
        echo()
    else:
        pub(float(sys.argv[2]), sys.argv[3])
