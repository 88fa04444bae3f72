"""A probe on a simulated host (test_graph_hosts.py): prints the newest /joint_states every
20 ms of wall time as ``q STAMP q1 ... qn``, so a test in another network namespace reads
where the arm is from this process's output."""

import sys
import time

import rclpy
from sensor_msgs.msg import JointState


def main():
    rclpy.init()
    node = rclpy.create_node('host_probe')
    latest = []
    node.create_subscription(JointState, '/joint_states', lambda m: latest.append(m), 10)
    last = 0.0
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.01)
            if latest and time.monotonic() - last >= 0.02:
                m = latest[-1]
                latest.clear()
                t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                print('q', f'{t:.4f}', ' '.join(f'{x:.6f}' for x in m.position), flush=True)
                last = time.monotonic()
    except KeyboardInterrupt:
        pass


if __name__ == '__main__':
    sys.exit(main())
