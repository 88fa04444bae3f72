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
import re
import sys
import time
from dataclasses import dataclass

import numpy as np

from robolab_ros.launch.harness import (Launched, Monitor, drive, graph_env, reserve_domain_id,
                                        stamp)
from robolab_ros.vehicle.bicycle import RACECAR

GOAL = [0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5]
RACECAR_LR = RACECAR.lr   # rear axle -> CoG (config/vehicle.yaml)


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


def evaluate_joint_goal(sc, timed_states, sent, code, log_path):
    """Final joint error, publish rate (per s of sim time) and real-time factor of a run
    from the recorded (wall time, JointState) pairs (pure)."""
    if len(timed_states) < 2:
        return dict(name=sc.name, ok=False, note=f'no /joint_states received (see {log_path})')
    wall = [w for w, _ in timed_states]
    sim = [stamp(m) for _, m in timed_states]
    err = np.abs(np.array(timed_states[-1][1].position) - np.array(sc.goal))
    rate = (len(sim) - 1) / (sim[-1] - sim[0])
    rtf = (sim[-1] - sim[0]) / (wall[-1] - wall[0])
    ok = code == 0 and sent and float(err.max()) < sc.tolerance
    return dict(name=sc.name, ok=ok, goal=sc.goal, max_err=float(err.max()), rate=rate,
                rtf=rtf, sim_s=sim[-1] - sim[0], code=code, log=log_path)


def _launch_args(graph, domain, sets, record):
    args = [graph, '--domain-id', str(domain)]
    for s in sets:
        args += ['--set', s]
    return args + (['--record', record] if record else [])


def _log_path(log_dir, prefix, name):
    return os.path.join(log_dir, f'{prefix}_{re.sub(r"[^A-Za-z0-9._-]+", "_", name)}.log')


def run_scenario(sc, log_dir, record=None):
    """A joint goal: sent once the chain planner -> generator -> controller listens (start-up
    takes seconds on a loaded machine); the run ends sc.duration s of sim time after it."""
    from sensor_msgs.msg import JointState

    from robolab_ros.robots import IIWA_JOINTS
    from robolab_ros.ros.topics import (GOAL_JOINTS, JOINT_STATES, JOINT_TRAJECTORY,
                                        PLANNER_JOINT_PATH)

    domain = reserve_domain_id()
    log_path = _log_path(log_dir, 'demo', sc.name)
    mon = Monitor(domain, 'demo_monitor')
    mon.record(JointState, JOINT_STATES)
    goal_pub = mon.publisher(JointState, GOAL_JOINTS)
    chain = ((GOAL_JOINTS, 'manipulator_planner'), (PLANNER_JOINT_PATH, 'trajectory_generator'),
             (JOINT_TRAJECTORY, 'joint_controller'))
    sent = {}

    def step():
        states = mon.messages(JOINT_STATES)
        if not states:
            return False
        now = stamp(states[-1])
        if not sent and all(mon.subscribed(topic, name) for topic, name in chain):
            goal_pub.publish(JointState(name=list(IIWA_JOINTS),
                                        position=[float(x) for x in sc.goal]))
            sent['t'] = now
        return bool(sent) and now >= sent['t'] + sc.duration

    launched = Launched(_launch_args(sc.graph, domain, sc.sets, record), graph_env(domain),
                        log_path)
    drive(launched, step, sc.timeout)
    code = launched.stop()
    timed = mon.timed(JOINT_STATES)
    mon.close()
    return evaluate_joint_goal(sc, timed, bool(sent), code, log_path)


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
    # the laws beside each other: measured 2.6-13 mm RMS, 5-22 mm max (README "vehicle");
    # 0.05 m leaves room for a loaded machine
    VehicleScenario('double lane change, path', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=path',), tolerance=0.05),
    VehicleScenario('double lane change, stanley', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=stanley',), tolerance=0.05),
    VehicleScenario('double lane change, lqr', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=lqr',), tolerance=0.05),
    VehicleScenario('double lane change, mpc', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=mpc',), tolerance=0.05),
    VehicleScenario('circle R 2 m, path', 'circle', {'radius': 2.0},
                    ('vehicle_lateral_controller.law=path',), tolerance=0.05),
    VehicleScenario('circle R 2 m, lqr', 'circle', {'radius': 2.0},
                    ('vehicle_lateral_controller.law=lqr',), tolerance=0.05),
    VehicleScenario('circle R 2 m, mpc', 'circle', {'radius': 2.0},
                    ('vehicle_lateral_controller.law=mpc',), tolerance=0.05),
    VehicleScenario('lane hidden 3-6.5 m, auto', 'double_lane_change', {},
                    ('vehicle_lateral_controller.law=auto', 'vehicle_plant.lane_blocked_from=3.0',
                     'vehicle_plant.lane_blocked_until=6.5')),
)


def evaluate_vehicle(sc, timed_odom, modes, plan, sent, code, log_path):
    """Largest CoG lateral error against the plan after the first second of motion, final
    distance of the CoG to the plan's end, real-time factor (pure)."""
    from scipy.spatial import cKDTree

    from robolab_ros.ros import conversions
    if not sent or len(timed_odom) < 10 or plan is None:
        return dict(name=sc.name, ok=False, note=f'no run recorded (see {log_path})')
    wall = np.array([w for w, _ in timed_odom])
    odom = [m for _, m in timed_odom]
    t = np.array([stamp(m) for m in odom])
    u = np.array([m.twist.twist.linear.x for m in odom])
    psi = np.array([conversions.yaw(m.pose.pose.orientation) for m in odom])
    cog = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for m in odom]) + \
        RACECAR_LR * np.c_[np.cos(psi), np.sin(psi)]
    px, py, _ = conversions.path_arrays(plan)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
    sd = np.linspace(0.0, s[-1], int(s[-1] / 0.002) + 1)
    err = cKDTree(np.c_[np.interp(sd, s, px), np.interp(sd, s, py)]).query(cog)[0]
    moving = np.nonzero(np.abs(u) > 0.05)[0]
    if moving.size == 0:
        return dict(name=sc.name, ok=False, note=f'the car did not move (see {log_path})')
    t0 = t[moving[0]]
    max_err = float(err[t > t0 + 1.0].max())
    to_end = float(np.hypot(cog[-1, 0] - px[-1], cog[-1, 1] - py[-1]))
    rtf = (t[-1] - t0) / (wall[-1] - wall[moving[0]])
    ok = code == 0 and max_err < sc.tolerance and to_end < 0.1 and modes[-1] == 'stopped'
    return dict(name=sc.name, ok=ok, max_err=max_err, to_end=to_end, rtf=rtf,
                sim_s=t[-1] - t0, code=code, log=log_path,
                modes='/'.join(m for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]))


def run_vehicle_scenario(sc, log_dir, record=None):
    """Send the preset path as /route once the monitor has discovered the graph (so it sees
    the whole run); the run ends when the car has stopped at the end."""
    from nav_msgs.msg import Odometry, Path
    from std_msgs.msg import String

    from robolab_ros.ros import conversions
    from robolab_ros.ros.qos import PLAN_QOS
    from robolab_ros.ros.topics import LATERAL_MODE, ODOM, PLAN, ROUTE
    from robolab_ros.vehicle.planning import scenario_path

    domain = reserve_domain_id()
    log_path = _log_path(log_dir, 'demo_vehicle', sc.name)
    path = scenario_path(sc.preset, **sc.preset_args)
    s = np.linspace(0.0, path.length, max(int(round(path.length / 0.25)), 1) + 1)
    x, y, h = np.array([path.sample(si)[:3] for si in s]).T
    route = conversions.path_msg(x, y, h, 'odom', conversions.time_msg(0.0))
    mon = Monitor(domain, 'demo_vehicle_monitor')
    mon.record(Odometry, ODOM)
    mon.record(String, LATERAL_MODE)
    mon.record(Path, PLAN, qos=PLAN_QOS)
    route_pub = mon.publisher(Path, ROUTE, qos=PLAN_QOS)
    sent = {}

    def step():
        odom = mon.messages(ODOM)
        modes = mon.messages(LATERAL_MODE)
        if 't' not in sent:
            if len(odom) > 5 and route_pub.get_subscription_count() > 0 and \
                    mon.node.count_publishers(LATERAL_MODE) > 0:
                sent.setdefault('ready', time.monotonic())
                if time.monotonic() - sent['ready'] > 0.5:     # let the writers match us too
                    mon.clear(ODOM)
                    route_pub.publish(route)
                    sent['t'] = time.monotonic()
            return False
        return bool(modes and modes[-1].data == 'stopped' and odom and
                    abs(odom[-1].twist.twist.linear.x) < 0.005)

    sets = ('vehicle_planner.scenario=none', 'vehicle_planner.use_route_headings=true',
            f'vehicle_plant.real_time_factor={sc.rtf}') + tuple(sc.sets)
    launched = Launched(_launch_args('vehicle', domain, sets, record), graph_env(domain),
                        log_path)
    drive(launched, step, sc.timeout)
    code = launched.stop()
    timed, modes = mon.timed(ODOM), [m.data for m in mon.messages(LATERAL_MODE)]
    plans = mon.messages(PLAN)
    mon.close()
    return evaluate_vehicle(sc, timed, modes, plans[-1] if plans else None, 't' in sent, code,
                            log_path)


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


def _slug(name):
    return re.sub(r'[^A-Za-z0-9._-]+', '_', name).strip('_')


def _bag_dir(bags, name):
    """Where a scenario records, emptied first."""
    import shutil
    path = os.path.join(bags, name)
    shutil.rmtree(path, ignore_errors=True)
    return path


def _report(bag, out_dir):
    """``robolab report`` of one scenario's bag: the index path, or why there is none."""
    from robolab_ros.report.html import write_report
    try:
        return write_report(bag, out_dir).index
    except Exception as exc:       # a report must never hide the demo's own result
        return f'no report ({type(exc).__name__}: {exc})'


def main(argv=None):
    import argparse
    parser = argparse.ArgumentParser(prog='python -m robolab_ros.launch.demo')
    parser.add_argument('--bags', default=os.path.join('out', 'bags'),
                        help='every scenario records its run to BAGS/<scenario> (default '
                             'out/bags); out/report/<scenario>/index.html plots it')
    parser.add_argument('--sample-bags', action='store_true',
                        help='remake the sample bags: only the first manipulator and vehicle '
                             'scenarios, into bags/manipulator and bags/vehicle')
    args = parser.parse_args(argv)
    if args.sample_bags:
        args.bags = 'bags'
    log_dir = os.path.join(os.getcwd(), 'out')
    report_dir = os.path.join(log_dir, 'report')
    os.makedirs(log_dir, exist_ok=True)
    os.makedirs(args.bags, exist_ok=True)
    bags = {}

    def bag_for(sc, sample_name):
        name = sample_name if args.sample_bags else _slug(sc.name)
        bags[sc.name] = _bag_dir(args.bags, name)
        return bags[sc.name]

    results = []
    for sc in SCENARIOS[:1] if args.sample_bags else SCENARIOS:
        print(f'running: {sc.name} ({sc.duration} s of sim time) ...', flush=True)
        results.append(run_scenario(sc, log_dir, bag_for(sc, 'manipulator')))
    vehicle_results = []
    for sc in VEHICLE_SCENARIOS[:1] if args.sample_bags else VEHICLE_SCENARIOS:
        print(f'running: {sc.name} (vehicle, until it stops) ...', flush=True)
        vehicle_results.append(run_vehicle_scenario(sc, log_dir, bag_for(sc, 'vehicle')))
    from robolab_ros.launch import demo_endpoint     # the endpoint modes
    endpoint_results = []
    for sc in ([] if args.sample_bags else demo_endpoint.ENDPOINT_SCENARIOS):
        print(f'running: {sc.name} (endpoint, {sc.duration} s of sim time) ...', flush=True)
        endpoint_results.append(demo_endpoint.run_endpoint_scenario(sc, log_dir,
                                                                    bag_for(sc, None)))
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
    print()
    print('reports (robolab report of each run):')
    for name, bag in bags.items():
        print(f'  {name}: {_report(bag, os.path.join(report_dir, os.path.basename(bag)))}')
    print(f'logs: {log_dir}/demo_*.log; bags: {args.bags}/')
    return 0 if all(r['ok'] for r in results + vehicle_results + endpoint_results) else 1


if __name__ == '__main__':
    sys.exit(main())
