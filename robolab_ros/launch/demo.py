"""``make demo``: run the graphs with goals for a fixed sim duration and print a summary.

Each scenario starts ``robolab launch GRAPH`` on a free ROS domain (the launcher's output
goes to ``out/demo_<scenario>.log``), sends its goal from this process once the whole graph
listens, ends the run (Ctrl-C to the launcher) a fixed number of sim seconds after the goal,
watches ``/joint_states`` and reports the goal, the
final joint error, the achieved publish rate (messages per second of sim time) and the
real-time factor (sim seconds per wall second). The vehicle scenarios (``VEHICLE_SCENARIOS``)
send a preset path as ``/route`` to the vehicle graph and report the largest lateral error of
the racecar's CoG after its first second of motion, the final distance to the path's end and
the real-time factor. Exit code 0 when every scenario met its tolerance and every launch
ended cleanly.
"""

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from robolab_ros.launch.domains import reserve_domain_id

GOAL = [0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5]


@dataclass
class Scenario:
    name: str
    graph: str
    sets: tuple
    goal: list
    duration: float = 6.0       # s of sim time from the goal to the end of the run
    tolerance: float = 0.01
    timeout: float = 120.0      # s of wall time for the whole run


SCENARIOS = (
    Scenario('joint goal, position interface', 'manipulator',
             ('/**.command_interface=position',), GOAL),
    Scenario('joint goal, effort interface', 'manipulator',
             ('/**.command_interface=effort',), GOAL),
)


def _subscribed(node, topic, node_name):
    """True when node ``node_name`` has a subscription on ``topic`` (graph discovery)."""
    return any(i.node_name == node_name for i in node.get_subscriptions_info_by_topic(topic))


def run_scenario(sc, log_dir, record=None):
    import rclpy
    from sensor_msgs.msg import JointState

    from robolab_ros.nodes.runtime import make_executor
    from robolab_ros.ros.topics import JOINT_TRAJECTORY, PLANNER_JOINT_PATH
    from robolab_ros.robots import IIWA_JOINTS

    domain = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    slug = sc.name.replace(',', '').replace(' ', '_')
    log_path = os.path.join(log_dir, f'demo_{slug}.log')
    cmd = [sys.executable, '-m', 'robolab_ros.cli', 'launch', sc.graph, '--domain-id',
           str(domain)]
    for s in sc.sets:
        cmd += ['--set', s]
    cmd += ['--record', record] if record else []

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('demo_monitor', context=ctx)
    states = []
    node.create_subscription(JointState, '/joint_states',
                             lambda m: states.append((time.monotonic(), m)), 100)
    goal_pub = node.create_publisher(JointState, '/goal_joints', 10)
    executor = make_executor(ctx)
    executor.add_node(node)

    def sim_now():
        stamp = states[-1][1].header.stamp
        return stamp.sec + stamp.nanosec * 1e-9

    deadline = time.monotonic() + sc.timeout
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        t_goal = None
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            # The goal goes once the whole chain planner -> generator -> controller listens
            # (start-up takes seconds on a loaded machine); the run ends sc.duration s of sim
            # time after it.
            # (by node name: a bag recorder subscribes to every topic too).
            if t_goal is None and states and all(
                    _subscribed(node, topic, name) for topic, name in (
                        ('/goal_joints', 'manipulator_planner'),
                        (PLANNER_JOINT_PATH, 'trajectory_generator'),
                        (JOINT_TRAJECTORY, 'joint_controller'))):
                goal = JointState(name=list(IIWA_JOINTS), position=[float(x) for x in sc.goal])
                goal_pub.publish(goal)
                t_goal = sim_now()
            if t_goal is not None and sim_now() >= t_goal + sc.duration:
                break
        sent = t_goal is not None
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
    node.destroy_node()
    ctx.try_shutdown()

    if len(states) < 2:
        return dict(name=sc.name, ok=False, note=f'no /joint_states received (see {log_path})')
    wall = [w for w, _ in states]
    sim = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in states]
    q_final = np.array(states[-1][1].position)
    err = np.abs(q_final - np.array(sc.goal))
    rate = (len(sim) - 1) / (sim[-1] - sim[0])
    rtf = (sim[-1] - sim[0]) / (wall[-1] - wall[0])
    ok = code == 0 and sent and float(err.max()) < sc.tolerance
    return dict(name=sc.name, ok=ok, goal=sc.goal, max_err=float(err.max()), rate=rate,
                rtf=rtf, sim_s=sim[-1] - sim[0], code=code, log=log_path)


@dataclass
class VehicleScenario:
    """A vehicle run: the racecar drives a preset path (sent as a route) and stops at its end."""

    name: str
    preset: str
    preset_args: dict
    sets: tuple
    tolerance: float = 0.15     # max CoG lateral error after the first second, m
    rtf: float = 1.0           # real time, as a vehicle drives
    timeout: float = 120.0


VEHICLE_SCENARIOS = (
    VehicleScenario('double lane change, path', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=path',)),
    VehicleScenario('double lane change, stanley', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=stanley',)),
    VehicleScenario('circle R 2 m, path', 'circle', {'radius': 2.0},
                    ('vehicle_lateral_controller.law=path',)),
    VehicleScenario('lane hidden 3-6.5 m, auto', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=auto', 'vehicle_plant.lane_blocked_from=3.0',
                     'vehicle_plant.lane_blocked_until=6.5')),
)


def run_vehicle_scenario(sc, log_dir, record=None):
    """Launch the vehicle graph, send the preset as /route once this monitor has discovered
    the graph (so it sees the whole run), wait until the car has stopped at the end; return
    the max CoG lateral error after the first second of motion, the final distance to the
    path's end and the real-time factor."""
    import math

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry, Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from scipy.spatial import cKDTree
    from std_msgs.msg import String

    from robolab_ros.nodes.runtime import make_executor
    from robolab_ros.vehicle.planning import scenario_path

    domain = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    slug = sc.name.replace(',', '').replace(' ', '_')
    log_path = os.path.join(log_dir, f'demo_vehicle_{slug}.log')
    cmd = [sys.executable, '-m', 'robolab_ros.cli', 'launch', 'vehicle', '--domain-id',
           str(domain), '--set', 'vehicle_planner.scenario=none',
           '--set', 'vehicle_planner.use_route_headings=true',
           '--set', f'vehicle_plant.real_time_factor={sc.rtf}']
    for item in sc.sets:
        cmd += ['--set', item]
    cmd += ['--record', record] if record else []
    path = scenario_path(sc.preset, **sc.preset_args)

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('demo_vehicle_monitor', context=ctx)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    odom, modes, plans = [], [], []
    node.create_subscription(Odometry, '/odom', lambda m: odom.append((time.monotonic(), m)),
                             100)
    node.create_subscription(String, '/vehicle_lateral_controller/mode',
                             lambda m: modes.append(m.data), 100)
    node.create_subscription(Path, '/plan', plans.append, latched)
    route_pub = node.create_publisher(Path, '/route', latched)
    executor = make_executor(ctx)
    executor.add_node(node)
    sent = False
    deadline = time.monotonic() + sc.timeout
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        t_ready = None
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            ready = (len(odom) > 5 and route_pub.get_subscription_count() > 0 and
                     node.count_publishers('/vehicle_lateral_controller/mode') > 0)
            if not sent and ready:
                t_ready = t_ready or time.monotonic()
                if time.monotonic() - t_ready > 0.5:     # let the writers match us too
                    odom.clear()
                    route_pub.publish(_route_msg(path, PoseStamped, Path))
                    sent = True
            if sent and modes and modes[-1] == 'stopped' and odom and \
                    abs(odom[-1][1].twist.twist.linear.x) < 0.005:
                break
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            code = proc.wait()
    node.destroy_node()
    ctx.try_shutdown()

    if not sent or len(odom) < 10 or not plans:
        return dict(name=sc.name, ok=False, note=f'no run recorded (see {log_path})')
    wall = np.array([w for w, _ in odom])
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in odom])
    u = np.array([m.twist.twist.linear.x for _, m in odom])
    q = [m.pose.pose.orientation for _, m in odom]
    psi = np.array([math.atan2(2 * (o.w * o.z + o.x * o.y), 1 - 2 * (o.y ** 2 + o.z ** 2))
                    for o in q])
    lr = 0.155   # rear axle -> CoG of the racecar (config/vehicle.yaml)
    cog = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in odom]) + \
        lr * np.c_[np.cos(psi), np.sin(psi)]
    px = np.array([p.pose.position.x for p in plans[-1].poses])
    py = np.array([p.pose.position.y for p in plans[-1].poses])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
    sd = np.linspace(0.0, s[-1], int(s[-1] / 0.002) + 1)
    err = cKDTree(np.c_[np.interp(sd, s, px), np.interp(sd, s, py)]).query(cog)[0]
    moving = np.nonzero(np.abs(u) > 0.05)[0]
    if moving.size == 0:
        return dict(name=sc.name, ok=False, note=f'the car did not move (see {log_path})')
    t0 = t[moving[0]]
    max_err = float(err[t > t0 + 1.0].max())
    to_end = float(np.hypot(cog[-1, 0] - px[-1], cog[-1, 1] - py[-1]))
    rtf = (t[-1] - t[moving[0]]) / (wall[-1] - wall[moving[0]])
    ok = code == 0 and max_err < sc.tolerance and to_end < 0.1 and modes[-1] == 'stopped'
    return dict(name=sc.name, ok=ok, max_err=max_err, to_end=to_end, rtf=rtf,
                sim_s=t[-1] - t0, code=code, log=log_path,
                modes='/'.join(m for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]))


def _route_msg(path, PoseStamped, Path, step=0.25):
    import math
    msg = Path()
    msg.header.frame_id = 'odom'
    for s in np.linspace(0.0, path.length, max(int(round(path.length / step)), 1) + 1):
        x, y, h, _ = path.sample(s)
        ps = PoseStamped()
        ps.header.frame_id = 'odom'
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(h / 2), math.cos(h / 2)
        msg.poses.append(ps)
    return msg


def print_vehicle_summary(results):
    if not results:
        return
    print()
    print('vehicle (racecar at 2 m/s, lateral error of the CoG against /plan)')
    print(f'{"scenario":34s} {"max |y_e| after 1 s m":>22s} {"final to end m":>15s} '
          f'{"real-time factor":>17s} {"modes":>24s} {"launcher":>9s}  result')
    for r in results:
        if 'max_err' not in r:
            print(f'{r["name"]:34s} {r["note"]}')
            continue
        print(f'{r["name"]:34s} {r["max_err"]:22.4f} {r["to_end"]:15.4f} {r["rtf"]:17.2f} '
              f'{r["modes"]:>24s} {"exit " + str(r["code"]):>9s}  '
              f'{"PASS" if r["ok"] else "FAIL"}')


def _bag_dir(bags, name):
    """Where a scenario records (the first one of each graph), emptied first."""
    import shutil
    path = os.path.join(bags, name)
    shutil.rmtree(path, ignore_errors=True)
    return path


def main(argv=None):
    import argparse
    parser = argparse.ArgumentParser(prog='python -m robolab_ros.launch.demo')
    parser.add_argument('--bags', default=os.path.join('out', 'bags'),
                        help='the first manipulator and vehicle scenarios record their run to '
                             'BAGS/manipulator and BAGS/vehicle (default out/bags)')
    parser.add_argument('--sample-bags', action='store_true',
                        help='remake the sample bags: only those two scenarios, into bags/')
    args = parser.parse_args(argv)
    if args.sample_bags:
        args.bags = 'bags'
    log_dir = os.path.join(os.getcwd(), 'out')
    os.makedirs(log_dir, exist_ok=True)
    os.makedirs(args.bags, exist_ok=True)
    results = []
    for i, sc in enumerate(SCENARIOS[:1] if args.sample_bags else SCENARIOS):
        print(f'running: {sc.name} ({sc.duration} s of sim time) ...', flush=True)
        record = _bag_dir(args.bags, 'manipulator') if i == 0 else None
        results.append(run_scenario(sc, log_dir, record))
    vehicle_results = []
    for i, sc in enumerate(VEHICLE_SCENARIOS[:1] if args.sample_bags else VEHICLE_SCENARIOS):
        print(f'running: {sc.name} (vehicle, until it stops) ...', flush=True)
        record = _bag_dir(args.bags, 'vehicle') if i == 0 else None
        vehicle_results.append(run_vehicle_scenario(sc, log_dir, record))
    from robolab_ros.launch import demo_endpoint     # the endpoint modes (issue 6)
    endpoint_results = []
    for sc in ([] if args.sample_bags else demo_endpoint.ENDPOINT_SCENARIOS):
        print(f'running: {sc.name} (endpoint, {sc.duration} s of sim time) ...', flush=True)
        endpoint_results.append(demo_endpoint.run_endpoint_scenario(sc, log_dir))
    print()
    print('robolab_ros demo summary')
    print('goal (rad):', GOAL)
    print(f'{"scenario":34s} {"max |q - goal| rad":>19s} {"/joint_states Hz":>17s} '
          f'{"real-time factor":>17s} {"launcher":>9s}  result')
    for r in results:
        if 'max_err' not in r:
            print(f'{r["name"]:34s} {r["note"]}')
            continue
        print(f'{r["name"]:34s} {r["max_err"]:19.5f} {r["rate"]:17.1f} {r["rtf"]:17.2f} '
              f'{"exit " + str(r["code"]):>9s}  {"PASS" if r["ok"] else "FAIL"}')
    print_vehicle_summary(vehicle_results)
    demo_endpoint.print_endpoint_summary(endpoint_results)
    print(f'logs: {log_dir}/demo_*.log; bags of the first runs: {args.bags}/manipulator, '
          f'{args.bags}/vehicle')
    return 0 if all(r['ok'] for r in results + vehicle_results + endpoint_results) else 1


if __name__ == '__main__':
    sys.exit(main())
