"""Endpoint controller: compute time per tick (7-DoF iiwa) and the control rate in the graph.

- One :meth:`EndpointController.update` per law, each with the DLS inverse (4.15), a
  null-space task ((5.1) kinematic or (6.12) dynamic) and, for the torque laws, the
  dynamics (G(q) or M qdd_r + C qd + G); then the pieces of the most expensive tick beside
  the library calls it replaces (task_dynamics' projector).
- The running graph (``test/endpoint_graph.py``: plant + endpoint controller as processes,
  real time, no lockstep): how many control ticks per second of sim time reach the plant's
  500 Hz ``/joint_states``, the gaps between ticks, in joint mode (pose only) and in the
  torque law with full dynamics.
"""

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench.common import Table, time_us
from robolab_ros.control.endpoint_control import (CartesianReference, EndpointControlParams,
                                                  EndpointController,
                                                  dynamic_null_space_torque,
                                                  dls_with_null_space, pose_error)
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.manipulator.task_dynamics import dynamic_null_space_projector
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path

READY = [0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]
LAWS = [
    ('(3.4) position-controlled, velocity command', 'endpoint_position', 'velocity', 'gravity'),
    ('(3.4) position-controlled, integrated positions', 'endpoint_position', 'position',
     'gravity'),
    ('(3.5) impedance + G(q)', 'endpoint_position', 'effort', 'gravity'),
    ('(3.5) impedance + full dynamics', 'endpoint_position', 'effort', 'full'),
    ('(3.6) force, torque-controlled + full dynamics', 'endpoint_force', 'effort', 'full'),
    ('(3.7) force, position-controlled', 'endpoint_force', 'velocity', 'gravity'),
]


def _params(mode, interface, dynamics):
    return EndpointControlParams(
        mode=mode, interface=interface, kp=[10.0] * 6, stiffness=[1000.0] * 3 + [5.0] * 3,
        damping=[60.0] * 3 + [0.1] * 3,
        force_gain=[1.0] * 6 if interface == 'effort' else [0.002] * 6,
        force_damping=[60.0] * 3 + [0.1] * 3, force_axes=[False, False, True] + [False] * 3,
        posture=READY, max_joint_velocity=[1.5] * 7, dynamics=dynamics,
        null_space_task='posture')


def compute_tables(repeat):
    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS)
    q = np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.3])
    qd = np.linspace(-0.3, 0.3, 7)
    T = model.fk(q)
    T[:3, 3] += [0.01, 0.0, -0.01]
    ref = CartesianReference(T, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.05]),
                             np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.1]))
    F_r = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
    F_m = np.array([0.0, 0.0, -8.0, 0.0, 0.0, 0.0])
    laws = Table('Endpoint controller: one tick, 7-DoF iiwa (DLS + null space + dynamics)',
                 ['law', 'median us', 'p99 us', 'max tick rate at median, kHz'])
    for name, mode, interface, dynamics in LAWS:
        c = EndpointController(model, _params(mode, interface, dynamics))
        med, p99 = time_us(lambda: c.update(q, qd, 0.002, ref, F_r, F_m), repeat)
        laws.rows.append([name, med, p99, 1e3 / med])
    J, M = model.jacobian(q), model.mass_matrix(q)
    tau_n = np.linspace(-1.0, 1.0, 7)
    c = EndpointController(model, _params('endpoint_position', 'effort', 'full'))
    pieces = Table('Endpoint controller tick, the pieces (7-DoF)', ['piece', 'median us',
                                                                  'p99 us'])
    for name, fn in [
            ('FK + Jacobian (pinocchio)', lambda: (model.fk(q), model.jacobian(q))),
            ('pose error (8.14) via rotations.orientation_error', lambda: pose_error(T, T)),
            ('DLS (4.15) + kinematic null space (5.1), one SVD',
             lambda: dls_with_null_space(J, ref.twist, tau_n)),
            ('dynamic null space (6.12), per-tick form', lambda: dynamic_null_space_torque(
                J, M, tau_n)),
            ('dynamic null space (6.12), task_dynamics projector matrix',
             lambda: dynamic_null_space_projector(J, M) @ tau_n),
            ('M(q) (CRBA)', lambda: model.mass_matrix(q)),
            ('tau_dyn full: Jdot qd + DLS qdd_r + RNEA',
             lambda: c.dynamics_torque(q, qd, J, ref))]:
        med, p99 = time_us(fn, repeat)
        pieces.rows.append([name, med, p99])
    return [laws, pieces]


def _graph_rate(sets, seconds):
    """Run the endpoint graph for ``seconds`` of wall time; (pose rate, js rate, gap p50,
    p99, max) in sim time."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from robolab_ros.launch.domains import reserve_domain_id
    from robolab_ros.nodes.runtime import make_executor

    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, os.path.join(here, '..', 'test'))
    from endpoint_graph import write_config

    domain = reserve_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    cfg = write_config(tempfile.mktemp(suffix='.yaml'))
    cmd = [sys.executable, os.path.join(here, '..', 'test', 'endpoint_graph.py'), '--config',
           cfg, '--domain-id', str(domain)]
    for s in sets:
        cmd += ['--set', s]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('bench_endpoint', context=ctx)
    poses, states = [], []
    st = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
    node.create_subscription(PoseStamped, '/endpoint_controller/pose',
                             lambda m: poses.append(st(m)), 1000)
    node.create_subscription(JointState, '/joint_states', lambda m: states.append(st(m)), 1000)
    ex = make_executor(ctx)
    ex.add_node(node)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(poses) < 50 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        poses.clear()
        states.clear()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        import signal
        for sig, wait in ((signal.SIGINT, 8), (signal.SIGKILL, 2)):
            if proc.poll() is None:
                os.killpg(proc.pid, sig)
                try:
                    proc.wait(wait)
                except subprocess.TimeoutExpired:
                    pass
        node.destroy_node()
        ctx.try_shutdown()
    p, s = np.array(sorted(poses)), np.array(sorted(states))
    if p.size < 3 or s.size < 3:
        return [float('nan')] * 5
    gaps = np.diff(p) * 1e3
    return [(p.size - 1) / (p[-1] - p[0]), (s.size - 1) / (s[-1] - s[0]),
            float(np.median(gaps)), float(np.percentile(gaps, 99)), float(gaps.max())]


def graph_table(seconds):
    t = Table('Endpoint controller in the running graph (plant 500 Hz /joint_states, real '
              f'time, {seconds:.0f} s)', ['configuration', 'control rate, Hz of sim time',
                                          '/joint_states Hz', 'tick gap p50 ms', 'p99 ms',
                                          'max ms'])
    for name, sets in [
            ('joint mode (pose only)', ['/**.mode=joint']),
            ('(3.4) velocity interface', ['/**.mode=endpoint_position',
                                          '/**.command_interface=velocity']),
            ('(3.5) effort, full dynamics', ['/**.mode=endpoint_position',
                                             '/**.command_interface=effort'])]:
        t.rows.append([name] + _graph_rate(sets, seconds))
    return t


def run(repeat=2000, graph_seconds=6.0):
    return compute_tables(repeat) + [graph_table(graph_seconds)]
