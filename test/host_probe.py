"""A probe on a simulated host (test_graph_hosts.py, bench/bench_hosts.py): an rclpy process in
a network namespace whose output tells a test in another namespace what it sees.

``host_probe.py [joints]``
    the newest /joint_states every 20 ms of wall time as ``q STAMP q1 ... qn``;
``host_probe.py odom``
    every /odom as ``o STAMP X Y YAW U WALL`` (base_link in odom, m, rad, m/s; WALL the
    CLOCK_MONOTONIC time of receipt, s, which every namespace shares);
``host_probe.py diag``
    every /diagnostics status as ``d {"name": ..., "level": ..., "message": ..., "values":
    {key: value}}`` (JSON on one line);
``host_probe.py routes FILE``
    sends a /route (reliable, transient local, depth 1: INTERFACES.md "Vehicle") for every
    line ``SCENARIO X0 Y0 PSI0 [LENGTH]`` appended to FILE: the preset ``SCENARIO`` of
    robolab_ros.vehicle.planning moved to start at (X0, Y0, PSI0), sampled every 0.25 m with
    headings (``LENGTH`` m for 'straight'); once the planner subscribes and has acknowledged
    it, prints ``route sent K N`` (K the line's number from 1, N the waypoints). One process
    for every route of a test: starting rclpy takes seconds on a loaded machine.
"""

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from robolab_ros.ros.conversions import path_msg, seconds, yaw
from robolab_ros.ros.qos import DIAGNOSTICS_QOS, PLAN_QOS

ROUTE_STEP = 0.25     # m between the route's waypoints (test_graph_vehicle.py does the same)


def spin(node, on_idle=None):
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.01)
            if on_idle is not None:
                on_idle()
    except KeyboardInterrupt:
        pass


def joints(node):
    latest = []
    node.create_subscription(JointState, '/joint_states', lambda m: latest.append(m), 10)
    last = [0.0]

    def show():
        if latest and time.monotonic() - last[0] >= 0.02:
            m = latest[-1]
            latest.clear()
            print('q', f'{seconds(m.header.stamp):.4f}',
                  ' '.join(f'{x:.6f}' for x in m.position), flush=True)
            last[0] = time.monotonic()
    spin(node, show)


def odom(node):
    def show(m):
        p = m.pose.pose
        print('o', f'{seconds(m.header.stamp):.4f}', f'{p.position.x:.5f}',
              f'{p.position.y:.5f}', f'{yaw(p.orientation):.5f}',
              f'{m.twist.twist.linear.x:.5f}', f'{time.monotonic():.4f}', flush=True)
    node.create_subscription(Odometry, '/odom', show,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    spin(node)


def diag(node):
    def show(msg):
        for st in msg.status:
            level = st.level[0] if isinstance(st.level, bytes) else int(st.level)
            print('d', json.dumps({'name': st.name, 'level': level, 'message': st.message,
                                   'values': {kv.key: kv.value for kv in st.values}}),
                  flush=True)
    node.create_subscription(DiagnosticArray, '/diagnostics', show, DIAGNOSTICS_QOS)
    spin(node)


def route_msg(node, name, x0, y0, psi0, length=None):
    from robolab_ros.vehicle.planning import scenario_path
    kw = {'length': float(length)} if length is not None else {}
    path = scenario_path(name, start_pose=(float(x0), float(y0), float(psi0)), **kw)
    n = max(int(round(path.length / ROUTE_STEP)), 1)
    samples = [path.sample(path.length * k / n) for k in range(n + 1)]
    return path_msg([s[0] for s in samples], [s[1] for s in samples], [s[2] for s in samples],
                    'odom', node.get_clock().now().to_msg())


def routes(node, path):
    pub = node.create_publisher(PathMsg, '/route', PLAN_QOS)
    done = 0
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            try:
                with open(path) as f:
                    lines = [x.split() for x in f.read().splitlines() if x.strip()]
            except FileNotFoundError:
                continue
            for words in lines[done:]:
                done += 1
                msg = route_msg(node, *words)
                while pub.get_subscription_count() == 0 and rclpy.ok():
                    rclpy.spin_once(node, timeout_sec=0.05)
                pub.publish(msg)
                while not pub.wait_for_all_acked(Duration(seconds=1.0)):
                    print(f'route {done}: not acknowledged yet', flush=True)
                print('route sent', done, len(msg.poses), flush=True)
    except KeyboardInterrupt:
        pass


def main(argv):
    mode = argv[0] if argv else 'joints'
    modes = {'joints': joints, 'odom': odom, 'diag': diag, 'routes': routes}
    if mode not in modes:
        print(f'host_probe: mode {mode!r}; expected one of {sorted(modes)}', file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node('host_probe')
    try:
        return modes[mode](node, *argv[1:]) or 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
