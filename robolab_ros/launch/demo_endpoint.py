"""The endpoint-control part of ``make demo``: each endpoint mode reaching its goal.

Every scenario starts ``robolab launch manipulator --duration S --set /**.mode=...`` on a free
ROS domain (log in ``out/demo_endpoint_<scenario>.log``), the plant at real time, gives the
goal from this process and computes the metric from the plant's own topics (``/joint_states``
through pinocchio's FK, the wrist force/torque sensor):

- a Cartesian straight line at 0.2 m/s, position- §3.4 and torque-controlled §3.5, full
  dynamics): RMS position error along the line;
- 10 N against the table, §3.7 and §3.6: largest force error over the last second;
- a point 0.5 m beyond reach, §3.4 with DLS: peak joint speed against the limit.
"""

import os
import re
import sys
from dataclasses import dataclass

import numpy as np

from robolab_ros.launch.harness import (Launched, Monitor, drive, graph_env, reserve_domain_id,
                                        stamp)
from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_TOOL_DOWN
from robolab_ros.ros.topics import (ENDPOINT_POSE, ENDPOINT_TRAJECTORY, FORCE_TORQUE,
                                    JOINT_STATES, WRENCH_REFERENCE)

TOOL_DOWN = list(IIWA_TOOL_DOWN)
TOOL = [0.0, 0.0, 0.07]
TABLE = ('manipulator_plant.contact_surface=true',
         'manipulator_plant.surface_position=[0.616, 0.0, 0.358]',
         'manipulator_plant.surface_half_extents=[0.2, 0.3, 0.05]',
         'manipulator_plant.tool_tip_radius=0.015',
         f'manipulator_plant.tool_offset={TOOL}', f'endpoint_controller.tool_offset={TOOL}',
         f'manipulator_plant.initial_positions={TOOL_DOWN}',
         f'endpoint_controller.posture={TOOL_DOWN}', 'endpoint_controller.dynamics=gravity')
SPEED_LIMIT = 1.5


@dataclass
class EndpointScenario:
    name: str
    kind: str              # 'line', 'force' or 'reach'
    sets: tuple
    tolerance: float
    duration: float = 6.0       # s of sim time (the launcher's --duration)
    timeout: float = 180.0      # s of wall time for the whole run


ENDPOINT_SCENARIOS = (
    EndpointScenario('line 0.2 m/s, §3.4 position', 'line',
                     ('/**.mode=endpoint_position', '/**.command_interface=position'), 5e-4),
    EndpointScenario('line 0.2 m/s, §3.5 torque', 'line',
                     ('/**.mode=endpoint_position', '/**.command_interface=effort'), 5e-4),
    EndpointScenario('10 N on the table, §3.7 velocity', 'force',
                     ('/**.mode=endpoint_force', '/**.command_interface=velocity') + TABLE, 0.5),
    EndpointScenario('10 N on the table, §3.6 torque', 'force',
                     ('/**.mode=endpoint_force', '/**.command_interface=effort') + TABLE, 0.5),
    EndpointScenario('0.5 m beyond reach, §3.4 DLS', 'reach',
                     ('/**.mode=endpoint_position', '/**.command_interface=velocity'),
                     SPEED_LIMIT * 1.01),
)


def _model():
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path
    return RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS)


class _Drive:
    """The scenario's goal, given from the monitor once the controller listens: a line, a
    wrench reference (3 N to approach the table, then 10 N), or a point beyond reach."""

    def __init__(self, sc, mon, model):
        from geometry_msgs.msg import WrenchStamped
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        self.sc, self.mon, self.model = sc, mon, model
        self.traj_pub = mon.publisher(MultiDOFJointTrajectory, ENDPOINT_TRAJECTORY)
        self.wref_pub = mon.publisher(WrenchStamped, WRENCH_REFERENCE)
        self.stage = 0
        self.goal = {}

    def _wrench_ref(self, fz):
        from geometry_msgs.msg import WrenchStamped
        msg = WrenchStamped()
        msg.header.frame_id = IIWA_BASE_FRAME
        msg.wrench.force.z = float(fz)
        self.wref_pub.publish(msg)

    def __call__(self):
        from robolab_ros.ros.conversions import endpoint_trajectory_msg
        from robolab_ros.trajectories.cartesian import CartesianLine
        states = self.mon.messages(JOINT_STATES)
        ready = (len(states) > 50 and len(self.mon.messages(ENDPOINT_POSE)) > 50 and
                 self.traj_pub.get_subscription_count() > 0 and
                 self.wref_pub.get_subscription_count() > 0)
        if not ready:
            return False
        now, q = stamp(states[-1]), np.array(states[-1].position)
        kind, model = self.sc.kind, self.model
        if self.stage == 0 and kind == 'line':
            T0 = model.fk(q)
            T1 = T0.copy()
            T1[:3, 3] += [0.0, 0.25, -0.1]
            line = CartesianLine(T0, T1, profile='trapezoidal', v_max=0.2, a_max=1.0)
            t = line.sample_times(0.01)
            self.traj_pub.publish(endpoint_trajectory_msg(t, *line.sample(t), t_start=now + 0.3,
                                                          frame=IIWA_BASE_FRAME))
            self.goal.update(line=line, t0=now + 0.3)
            self.stage = 1
        elif self.stage == 0 and kind == 'force':
            self._wrench_ref(-3.0)
            self.goal.update(t_approach=now)
            self.stage = 1
        elif self.stage == 1 and kind == 'force' and now > self.goal['t_approach'] + 1.5:
            self._wrench_ref(-10.0)
            self.goal.update(t_step=now)
            self.stage = 2
        elif self.stage == 0 and kind == 'reach':
            shoulder = model.joint_positions(q)[1]
            reach = np.linalg.norm(model.fk(np.zeros(7))[:3, 3] - shoulder)
            T = model.fk(q)
            d = (T[:3, 3] - shoulder) / np.linalg.norm(T[:3, 3] - shoulder)
            T[:3, 3] = shoulder + d * (reach + 0.5)
            self.traj_pub.publish(endpoint_trajectory_msg([0.0], [T], t_start=now + 0.2,
                                                          frame=IIWA_BASE_FRAME))
            self.goal.update(t0=now + 0.2)
            self.stage = 1
        return False          # the launcher's --duration ends the run


def evaluate(sc, model, goal, states, walls, wrenches, pose_stamps):
    """The scenario's metric from what the monitor recorded (pure): RMS distance of the
    endpoint (FK of /joint_states) to the line, the largest force error over the last second
    (the wrist sensor), or the peak joint speed after the goal."""
    t = np.array([stamp(m) for m in states])
    q = np.array([m.position for m in states])
    p = np.array(sorted(pose_stamps))
    rate = (p.size - 1) / (p[-1] - p[0]) if p.size > 2 else float('nan')
    rtf = (t[-1] - t[0]) / (walls[-1] - walls[0])
    if sc.kind == 'line':
        line, t0 = goal['line'], goal['t0']
        w = (t >= t0) & (t <= t0 + line.duration + 0.3)
        x = np.array([model.fk(qq)[:3, 3] for qq in q[w]])
        ref = np.array([line.sample(min(tt - t0, line.duration))[0][:3, 3] for tt in t[w]])
        value = float(np.sqrt(np.mean(np.sum((x - ref) ** 2, axis=1)))) if w.any() else np.inf
        metric = 'RMS position error, m'
    elif sc.kind == 'force':
        tw = np.array([stamp(m) for m in wrenches])
        fz = -np.array([m.wrench.force.z for m in wrenches])     # sensor z points down
        held = fz[tw >= tw[-1] - 1.0] if 't_step' in goal else np.array([np.inf])
        value = float(np.max(np.abs(held - 10.0)))
        metric = 'max |F - 10 N| last 1 s, N'
    else:
        qd = np.array([m.velocity for m in states])
        value = float(np.abs(qd[t >= goal['t0']]).max())
        metric = 'peak joint speed, rad/s'
    return dict(metric=metric, value=value, rate=rate, rtf=rtf, ok=value < sc.tolerance)


def run_endpoint_scenario(sc, log_dir, record=None):
    """Run one scenario through the harness: launch, drive, stop, evaluate (``record``: a
    bag directory for the run)."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import JointState

    domain = reserve_domain_id()
    slug = re.sub(r'[^A-Za-z0-9._-]+', '_', sc.name).strip('_')
    log_path = os.path.join(log_dir, f'demo_endpoint_{slug}.log')
    args = ['manipulator', '--domain-id', str(domain), '--duration', str(sc.duration)]
    for s in sc.sets:
        args += ['--set', s]
    args += ['--record', record] if record else []
    model = _model()
    mon = Monitor(domain, 'demo_endpoint_monitor')
    mon.record(JointState, JOINT_STATES)
    mon.record(WrenchStamped, FORCE_TORQUE)
    mon.record(PoseStamped, ENDPOINT_POSE)
    step = _Drive(sc, mon, model)
    launched = Launched(args, graph_env(domain), log_path)
    drive(launched, step, timeout=sc.timeout)
    code = launched.stop()
    timed = mon.timed(JOINT_STATES)
    wrenches, poses = mon.messages(FORCE_TORQUE), mon.messages(ENDPOINT_POSE)
    mon.close()
    base = dict(name=sc.name, code=code, log=log_path, tol=sc.tolerance)
    if len(timed) < 10 or not step.goal:
        return dict(base, ok=False, note=f'no run recorded (see {log_path})')
    result = evaluate(sc, model, step.goal, [m for _, m in timed], [w for w, _ in timed],
                      wrenches, [stamp(m) for m in poses])
    return dict(base, **dict(result, ok=result['ok'] and code == 0))


def print_endpoint_summary(results):
    if not results:
        return
    print()
    print('endpoint control (plant at real time; metrics from /joint_states and the wrist sensor)')
    print(f'{"scenario":36s} {"metric":28s} {"value":>10s} {"tolerance":>10s} '
          f'{"control Hz":>11s} {"rtf":>6s} {"launcher":>9s}  result')
    for r in results:
        if 'value' not in r:
            print(f'{r["name"]:36s} {r["note"]}')
            continue
        print(f'{r["name"]:36s} {r["metric"]:28s} {r["value"]:10.5f} {r["tol"]:10.5f} '
              f'{r["rate"]:11.1f} {r["rtf"]:6.2f} {"exit " + str(r["code"]):>9s}  '
              f'{"PASS" if r["ok"] else "FAIL"}')


def main(argv=None):
    """Run the endpoint scenarios alone (``python -m robolab_ros.launch.demo_endpoint``)."""
    log_dir = os.path.join(os.getcwd(), 'out')
    os.makedirs(log_dir, exist_ok=True)
    results = []
    for sc in ENDPOINT_SCENARIOS:
        print(f'running: {sc.name} ({sc.duration} s of sim time) ...', flush=True)
        results.append(run_endpoint_scenario(sc, log_dir))
    print_endpoint_summary(results)
    return 0 if all(r['ok'] for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
