"""``make demo``: run the graphs with goals for a fixed sim duration and print a summary.

Each scenario starts ``robolab launch GRAPH --duration S`` on a free ROS domain (the
launcher's output goes to ``out/demo_<scenario>.log``), sends its goal from this process once
the plant is up, watches ``/joint_states`` and, when the run ends, reports the goal, the
final joint error, the achieved publish rate (messages per second of sim time) and the
real-time factor (sim seconds per wall second). Exit code 0 when every scenario met its
tolerance and every launch ended cleanly.
"""

import os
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
    duration: float = 6.0
    tolerance: float = 0.01


SCENARIOS = (
    Scenario('joint goal, position interface', 'manipulator',
             ('/**.command_interface=position',), GOAL),
    Scenario('joint goal, effort interface', 'manipulator',
             ('/**.command_interface=effort',), GOAL),
)


def run_scenario(sc, log_dir):
    import rclpy
    from sensor_msgs.msg import JointState

    from robolab_ros.nodes.runtime import make_executor
    from robolab_ros.robots import IIWA_JOINTS

    domain = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    slug = sc.name.replace(',', '').replace(' ', '_')
    log_path = os.path.join(log_dir, f'demo_{slug}.log')
    cmd = [sys.executable, '-m', 'robolab_ros.cli', 'launch', sc.graph, '--domain-id',
           str(domain), '--duration', str(sc.duration)]
    for s in sc.sets:
        cmd += ['--set', s]

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('demo_monitor', context=ctx)
    states = []
    node.create_subscription(JointState, '/joint_states',
                             lambda m: states.append((time.monotonic(), m)), 100)
    goal_pub = node.create_publisher(JointState, '/goal_joints', 10)
    executor = make_executor(ctx)
    executor.add_node(node)
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        sent = False
        while proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if not sent and states and goal_pub.get_subscription_count() > 0:
                goal = JointState(name=list(IIWA_JOINTS), position=[float(x) for x in sc.goal])
                goal_pub.publish(goal)
                sent = True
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


def main():
    log_dir = os.path.join(os.getcwd(), 'out')
    os.makedirs(log_dir, exist_ok=True)
    results = []
    for sc in SCENARIOS:
        print(f'running: {sc.name} ({sc.duration} s of sim time) ...', flush=True)
        results.append(run_scenario(sc, log_dir))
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
    print(f'logs: {log_dir}/demo_*.log')
    return 0 if all(r['ok'] for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
