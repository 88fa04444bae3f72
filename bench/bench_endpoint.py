"""Controller ticks (7-DoF iiwa): compute time per tick, its pieces, and the rate in the graph.

- The endpoint-controller tick as the ``endpoint_controller`` node runs it per joint state
  (:meth:`EndpointLoop.update`): one kinematics pass (``model.endpoint_state``, with Jdot qd
  for full dynamics; the baseline's ``model.fk``) + the trajectory sample + the F/T
  conversion (the sensor frame's pose from that pass + :func:`wrench_on_environment`) +
  :meth:`EndpointController.update` on that pass's T and J, for every law
  §3.4-§3.7 on every command interface, with the DLS inverse (4.15), a null-space task
  ((5.1) kinematic or (6.12) dynamic) and, for the torque laws, the dynamics. Target: median
  <= 100 us for every law, null-space task and dynamics (the PASS column).
- Its pieces, timed alone: FK + Jacobian (+ Jdot qd), dynamics terms, SVD + DLS, null space,
  the node-side work, and pinocchio's bare FK + frame Jacobian as the floor.
- The joint-controller tick: :meth:`TrajectoryExecutor.update` + :meth:`JointTrackingController
  .update` per interface and effort law. Target: median <= 50 us.
- Baseline: the same ticks of the code before the compute work of 2026-12-15
  (``robolab_ros`` at commit ``BASELINE``, loaded from git into private modules),
  measured in the same run: the ``x faster`` column is baseline median / median. Without
  git the column reads n/a.
- The kernels' start-up cost (:mod:`robolab_ros.control.endpoint_kernels`, numba): import
  + compile (or cache load) + warm-up at the first controller's construction, in a fresh
  process, with numba's cache in place and with an empty one (``NUMBA_CACHE_DIR`` a new
  folder: what a fresh clone pays once).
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
import types

import numpy as np

from bench.common import Table, time_us
from robolab_ros.launch.harness import start_process, stop_process
from robolab_ros.robots import IIWA_READY

BASELINE = '10ecd2fba075441f3e53faad6fe2103c6c56c015'   # before the compute work of 2026-12-15
ENDPOINT_TARGET_US = 100.0
JOINT_TARGET_US = 50.0
READY = list(IIWA_READY)
Q = np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.3])
QD = np.linspace(-0.3, 0.3, 7)
DT = 0.002
LAWS = [   # (name, mode, interface)
    ('§3.4 velocity interface', 'endpoint_position', 'velocity'),
    ('§3.4 position interface (integrated)', 'endpoint_position', 'position'),
    ('§3.5 impedance, effort', 'endpoint_position', 'effort'),
    ('§3.6 force, effort', 'endpoint_force', 'effort'),
    ('§3.7 force, velocity interface', 'endpoint_force', 'velocity'),
    ('§3.7 force, position interface', 'endpoint_force', 'position'),
]
TASKS = ('none', 'posture', 'joint_limits', 'manipulability')

# the modules the compute work changed, in import order (each may import the ones before it)
_BASELINE_MODULES = [
    ('robolab_ros.manipulator.inverses', 'robolab_ros/manipulator/inverses.py'),
    ('robolab_ros.manipulator.task_priority', 'robolab_ros/manipulator/task_priority.py'),
    ('robolab_ros.manipulator.model', 'robolab_ros/manipulator/model.py'),
    ('robolab_ros.control.endpoint_control', 'robolab_ros/control/endpoint_control.py'),
    ('robolab_ros.control.joint_control', 'robolab_ros/control/joint_control.py'),
    ('robolab_ros.trajectories.execution', 'robolab_ros/trajectories/execution.py'),
]


def load_baseline(commit=BASELINE):
    """The modules of ``_BASELINE_MODULES`` at ``commit`` as private modules (a namespace of
    them by short name), or None without git. While they load, their names point at each
    other, so the old endpoint controller runs on the old model, DLS and null-space code;
    afterwards ``sys.modules`` is as before."""
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
    try:
        sources = [subprocess.run(['git', 'show', f'{commit}:{path}'], cwd=root, check=True,
                                  capture_output=True, text=True).stdout
                   for _, path in _BASELINE_MODULES]
    except (OSError, subprocess.CalledProcessError):
        return None
    saved = {name: sys.modules.get(name) for name, _ in _BASELINE_MODULES}
    ns = types.SimpleNamespace()
    try:
        for (name, path), source in zip(_BASELINE_MODULES, sources):
            short = name.rsplit('.', 1)[1]
            mod = types.ModuleType(f'bench_baseline_{short}')
            mod.__file__ = f'{commit[:7]}:{path}'
            sys.modules[mod.__name__] = mod              # dataclasses look the module up
            sys.modules[name] = mod
            exec(compile(source, mod.__file__, 'exec'), mod.__dict__)
            setattr(ns, short, mod)
    finally:
        for name, mod in saved.items():
            if mod is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = mod
    return ns


def _lib():
    """The current modules, in the same namespace shape as :func:`load_baseline`."""
    from robolab_ros.control import endpoint_control, joint_control
    from robolab_ros.manipulator import inverses, model, task_priority
    from robolab_ros.trajectories import execution
    return types.SimpleNamespace(inverses=inverses, task_priority=task_priority, model=model,
                                 endpoint_control=endpoint_control, joint_control=joint_control,
                                 execution=execution)


def _robot(lib):
    from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path
    return lib.model.RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME,
                                          joint_names=IIWA_JOINTS)


def _params(lib, mode, interface, dynamics='full', task='posture'):
    return lib.endpoint_control.EndpointControlParams(
        mode=mode, interface=interface, kp=[10.0] * 6, stiffness=[1000.0] * 3 + [5.0] * 3,
        damping=[60.0] * 3 + [0.1] * 3,
        force_gain=[1.0] * 6 if interface == 'effort' else [0.002] * 6,
        force_damping=[60.0] * 3 + [0.1] * 3, force_axes=[False, False, True] + [False] * 3,
        posture=READY, max_joint_velocity=[1.5] * 7, max_joint_acceleration=[30.0] * 7,
        dynamics=dynamics, null_space_task=task, max_force=50.0)


class _EndpointTick:
    """One node tick of the endpoint controller with ``lib`` (current or baseline): what
    ``endpoint_controller._on_state`` computes per joint state, messages aside. The
    reference is a 0.2 m, 0.3 rad, 1 s quintic line sent as 21 points with twists and rates
    (the Hermite path), sampled at a time that advances 2 ms per tick."""

    def __init__(self, lib, model, mode, interface, dynamics, task):
        from robolab_ros.robots import IIWA_TIP_FRAME
        from robolab_ros.trajectories.cartesian import CartesianLine
        ec = lib.endpoint_control
        self.ec, self.model, self.frame = ec, model, IIWA_TIP_FRAME
        self.ctrl = ec.EndpointController(model, _params(lib, mode, interface, dynamics, task))
        from robolab_ros.rotations import rot_z
        T0 = model.fk(Q)
        T1 = T0.copy()
        T1[:3, 3] += [0.2, 0.0, -0.05]
        T1[:3, :3] = rot_z(0.3) @ T0[:3, :3]       # and a turn: the general sample path
        line = CartesianLine(T0, T1, profile='quintic', duration=1.0)
        t = line.sample_times(0.05)
        P, tw, ac = line.sample(t)
        # the baseline has the trajectory classes in endpoint_control, today's tree in
        # trajectories.endpoint
        from robolab_ros.trajectories import endpoint as current
        traj = ec if hasattr(ec, 'TimedTrajectory') else current
        self.traj = traj.TimedTrajectory(traj.EndpointTrajectory(t, P, tw, ac), 0.0)
        self.F_r = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
        self.f, self.m = np.array([0.0, 0.0, 8.0]), np.array([0.0, 0.01, 0.0])
        self.t = 0.0
        # the loop of the baseline made FK, the sensor frame's FK and the law's own pass
        self.one_pass = hasattr(model, '_placed_frame_pose')
        self.full = interface == 'effort' and dynamics == 'full'
        self.tick()

    def tick(self):
        q, model = Q, self.model
        self.t = self.t + DT if self.t < 1.0 else 0.0
        if self.one_pass:         # today's EndpointLoop.update: one kinematics pass reused
            if self.full:
                T, J, jdq = model.endpoint_state(q, QD)
                kinematics = (T, J, None, jdq)
            else:
                T, J = model.endpoint_state(q)
                kinematics = (T, J, None)
            ref = self.traj.sample(self.t)
            F_m = self.ec.wrench_on_environment(model._placed_frame_pose(q, self.frame),
                                                T[:3, 3], self.f, self.m)
            return self.ctrl.update(q, QD, DT, ref, self.F_r, F_m, kinematics)
        T = model.fk(q)
        ref = self.traj.sample(self.t)
        F_m = self.ec.wrench_on_environment(model.frame_pose(q, self.frame), T[:3, 3],
                                            self.f, self.m)
        return self.ctrl.update(q, QD, DT, ref, self.F_r, F_m)


def _pieces(lib, model, mode, interface, dynamics, task, repeat):
    """Median and p99 (us) of the pieces of one tick of the current code, timed alone."""
    import pinocchio as pin
    ec = lib.endpoint_control
    tick = _EndpointTick(lib, model, mode, interface, dynamics, task)
    ctrl, k = tick.ctrl, tick.ctrl._kernels
    torque = interface == 'effort'
    full = torque and dynamics == 'full'
    T, J, jdq = model.endpoint_state(Q, QD)
    kin = (T, J, None, jdq) if full else (T, J, None)
    M = model.mass_matrix(Q)
    ref = tick.traj.sample(0.5)
    fid, LWA = model.tip_frame_id, pin.LOCAL_WORLD_ALIGNED
    hess = model._kinematic_hessian_flat(Q) if task == 'manipulability' else np.zeros(0)
    pieces = [
        ('pinocchio bare FK + frame Jacobian (the floor)',
         lambda: (pin.computeFrameJacobian(model.model, model.data, Q, fid, LWA),
                  model.data.oMf[fid].homogeneous)),
        ('FK + Jacobian' + (' + Jdot qd' if full else '') + ' (RobotModel.endpoint_state)',
         (lambda: model.endpoint_state(Q, QD)) if full else (lambda: model.endpoint_state(Q))),
    ]
    if torque:
        dyn = {'none': lambda: model.mass_matrix(Q),
               'gravity': lambda: (model.mass_matrix(Q), model.gravity(Q)),
               'full': lambda: (model.mass_matrix(Q), model.nonlinear_effects(Q, QD))}[dynamics]
        pieces.append(('dynamics terms: M(q)' + {'none': '', 'gravity': ' + G(q)',
                                                 'full': ' + C(q, qd) qd + G(q)'}[dynamics],
                       dyn))
    if task == 'manipulability':
        pieces.append(("pinocchio's kinematic Hessian (manipulability task)",
                       lambda: model._kinematic_hessian_flat(Q)))
    if torque:
        tau_dyn = model.nonlinear_effects(Q, QD) if full else model.gravity(Q)
        law = ('torque law kernel (SVD, (3.10)/(3.13), DLS of xdd_r, (6.12), brake)',
               lambda: k.torque_tick(J, T, ref.T, Q, QD, ref.twist, ref.accel, jdq, tick.F_r,
                                     tick.F_r, M, tau_dyn, hess, ctrl._six, ctrl._joint,
                                     ctrl._scal, ctrl._task, ctrl._force, ctrl._dyn))
    else:
        law = ('velocity law kernel (SVD, (3.8)/(3.16), (4.15), (5.1), limits)',
               lambda: k.velocity_tick(J, T, ref.T, Q, QD, ref.twist, tick.F_r, tick.F_r, hess,
                                       ctrl._six, ctrl._joint, ctrl._scal, ctrl._task,
                                       ctrl._force, ctrl._position, QD, Q, DT))
    pieces += [
        law,
        ('node side: trajectory sample + F/T wrench (sensor frame pose + conversion)',
         lambda: (tick.traj.sample(0.5),
                  ec.wrench_on_environment(model._placed_frame_pose(Q, tick.frame), T[:3, 3],
                                           tick.f, tick.m))),
        ('EndpointController.update alone (on the kinematics pass)',
         lambda: ctrl.update(Q, QD, DT, ref, tick.F_r, tick.F_r, kin)),
    ]
    return [(name, *time_us(fn, repeat)) for name, fn in pieces]


def time_interleaved(fns, repeats, chunks=40, warmup=20):
    """Median and p99 (us) of each of ``fns``, ``repeats[i]`` calls of ``fns[i]``, measured
    in ``chunks`` alternating rounds so that a load change on a shared machine hits all
    alike."""
    repeats = list(repeats)[:len(fns)]
    for fn in fns:
        for _ in range(warmup):
            fn()
    samples = [np.empty(r) for r in repeats]
    clock = time.perf_counter_ns
    for c in range(chunks):
        for fn, out, r in zip(fns, samples, repeats):
            for i in range(c * r // chunks, (c + 1) * r // chunks):
                t0 = clock()
                fn()
                out[i] = clock() - t0
    return [(float(np.median(s)) / 1e3, float(np.percentile(s, 99)) / 1e3) for s in samples]


def machine_speed(repeat=20000):
    """Median us of np.add on two 7-vectors: about 0.5 us on a quiet machine of this kind,
    more when other work shares the cores (every figure of the run scales with it)."""
    a = np.linspace(0.0, 1.0, 7)
    return time_us(lambda: np.add(a, a), repeat, warmup=200)[0]


def _verdict(med, target):
    return 'PASS' if med <= target else 'FAIL'


def _speedup(base, med):
    return 'n/a' if base is None else f'{base / med:.1f}'


def endpoint_tables(repeat, base):
    lib = _lib()
    model = _robot(lib)
    bmodel = _robot(base) if base is not None else None

    def measure(mode, interface, dynamics, task, reps):
        fns = [_EndpointTick(lib, model, mode, interface, dynamics, task).tick]
        if base is not None:
            fns.append(_EndpointTick(base, bmodel, mode, interface, dynamics, task).tick)
        out = time_interleaved(fns, [reps, max(reps // 4, 200)])
        return out[0][0], out[0][1], out[1][0] if base is not None else None

    laws = Table(f'Endpoint-controller tick per law (node work per joint state: kinematics '
                 f'pass + trajectory sample + F/T wrench + update), posture null space, full '
                 f'dynamics for effort; target median <= {ENDPOINT_TARGET_US:.0f} us',
                 ['law', 'median us', 'p99 us', 'baseline median us', 'x faster',
                  'bare pinocchio FK+J us', 'x floor', 'verdict'])
    floor = None
    pieces = []
    for name, mode, interface in LAWS:
        dynamics = 'full' if interface == 'effort' else 'gravity'
        med, p99, bmed = measure(mode, interface, dynamics, 'posture', repeat)
        rows = _pieces(lib, model, mode, interface, dynamics, 'posture', repeat)
        floor = rows[0][1]
        laws.rows.append([name, med, p99, 'n/a' if bmed is None else bmed,
                          _speedup(bmed, med), floor, f'{med / floor:.0f}',
                          _verdict(med, ENDPOINT_TARGET_US)])
        t = Table(f'Pieces of the {name} tick (timed alone; they overlap: the update '
                  f'contains the others but the node side)', ['piece', 'median us', 'p99 us'],
                  [list(r) for r in rows])
        pieces.append(t)
    grid = Table('Endpoint-controller tick, every law x null-space task x dynamics (dynamics '
                 'only acts in the torque laws (effort))',
                 ['law', 'null space', 'dynamics', 'median us', 'p99 us',
                  'baseline median us', 'x faster', 'verdict'])
    fails = 0
    for name, mode, interface in LAWS:
        for dynamics in (('none', 'gravity', 'full') if interface == 'effort' else ('gravity',)):
            for task in TASKS:
                med, p99, bmed = measure(mode, interface, dynamics, task, repeat // 2)
                fails += med > ENDPOINT_TARGET_US
                grid.rows.append([name, task, dynamics if interface == 'effort' else '-',
                                  med, p99, 'n/a' if bmed is None else bmed,
                                  _speedup(bmed, med), _verdict(med, ENDPOINT_TARGET_US)])
    grid.title += f': {len(grid.rows) - fails} of {len(grid.rows)} within target'
    return [laws, grid] + pieces


class _JointTick:
    """One tick of the ``joint_controller`` node with ``lib``: the executor samples a
    21-point quintic trajectory (positions, velocities, accelerations; path and goal
    tolerances on) and the law turns it into a command. The trajectory restarts when it
    ends, so every tick but one in 950 is mid-trajectory."""

    def __init__(self, lib, model, interface, law):
        jc, ex = lib.joint_control, lib.execution
        n = 7
        self.params = jc.JointControlParams(
            interface, kp=[0.1] * n, ki=[1.0] * n, kd=[0.0] * n, effort_law=law,
            effort_kp=[100.0] * n, effort_kd=[20.0] * n, pd_kp=[400.0] * n,
            pd_kd=[40.0] * n, reference_omega_n=[10.0] * n)
        self.law = jc.JointTrackingController(self.params, model)
        self.exec = ex.TrajectoryExecutor(n, ex.Tolerances(np.full(n, 0.5), np.full(n, 0.05)))
        t = np.linspace(0.0, 2.0, 21)
        w = np.pi / 2.0
        amp = np.linspace(0.1, 0.4, n)
        points = [(float(tk), Q + amp * np.sin(w * tk), amp * w * np.cos(w * tk) * (tk < 2.0),
                   -amp * w * w * np.sin(w * tk)) for tk in t]
        raw = ex.RawTrajectory(tuple(f'j{k}' for k in range(n)), 0.0, points)
        self.traj = ex.validate_trajectory(raw, joints=raw.joint_names, now=0.0, hold=Q,
                                           allow_nonzero_velocity_at_trajectory_end=True)
        self.t = 0.0
        self.exec.update(0.0, Q, QD)
        self.exec.set_trajectory(self.traj)

    def tick(self):
        self.t += DT
        if self.t > 1.9:                        # start over (one tick in 950)
            self.t = 0.0
            self.exec.set_trajectory(self.traj)
        s = self.exec.update(self.t, Q, QD)
        return self.law.update(s.q, s.qd, s.qdd, Q, QD, DT)


def joint_table(repeat, base):
    lib = _lib()
    model = _robot(lib)
    bmodel = _robot(base) if base is not None else None
    t = Table(f'Joint-controller tick (TrajectoryExecutor.update + JointTrackingController'
              f'.update); target median <= {JOINT_TARGET_US:.0f} us',
              ['interface / law', 'median us', 'p99 us', 'baseline median us', 'x faster',
               'executor alone us', 'verdict'])
    for interface, law in (('position', 'computed_torque'), ('velocity', 'computed_torque'),
                           ('effort', 'computed_torque'), ('effort', 'inertia_pd'),
                           ('effort', 'pd_gravity')):
        fns = [_JointTick(lib, model, interface, law).tick]
        if base is not None:
            fns.append(_JointTick(base, bmodel, interface, law).tick)
        out = time_interleaved(fns, [repeat, max(repeat // 4, 200)])
        (med, p99), bmed = out[0], out[1][0] if base is not None else None
        ex = _JointTick(lib, model, interface, law)

        def exec_only(ex=ex):
            ex.t = ex.t + DT if ex.t < 1.9 else 0.0
            return ex.exec.update(ex.t, Q, QD)
        emed = time_us(exec_only, repeat)[0]
        name = interface if interface != 'effort' else f'effort, {law}'
        t.rows.append([name, med, p99, 'n/a' if bmed is None else bmed, _speedup(bmed, med),
                       emed, _verdict(med, JOINT_TARGET_US)])
    return t


def compute_tables(repeat=2000):
    base = load_baseline()
    speed = machine_speed()
    tables = endpoint_tables(repeat, base) + [joint_table(repeat, base)]
    note = (f' [this run: np.add of two 7-vectors {speed:.2f} us median, about 0.5 us on a '
            f'quiet machine; baseline = commit {BASELINE[:7]}' +
            ('' if base is not None else ', not available (no git)') + ']')
    for t in tables[:2] + tables[-1:]:
        t.title += note
    return tables


_STARTUP = """
import json, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
from robolab_ros.control import endpoint_control
t2 = time.perf_counter()
endpoint_control._kernels()
t3 = time.perf_counter()
print(json.dumps([t1 - t0, t2 - t1, t3 - t2]))
"""


def _startup(env):
    """(numba import, endpoint_control import, kernels compile/load + warm-up) in s, in a
    fresh interpreter."""
    import json
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
    out = subprocess.run([sys.executable, '-c', _STARTUP], cwd=root, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def startup_table():
    t = Table('Endpoint kernels: start-up cost in a fresh process (once, at the first '
              'EndpointController; never on a tick)',
              ['numba cache', 'import numba s', 'import endpoint_control s',
               'kernels compile or load + warm-up s', 'total s'])
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    _startup(env)                            # the cache in place (written if it was not)
    rows = [('in __pycache__ (every later start)', env)]
    with tempfile.TemporaryDirectory() as empty:
        rows.append(('empty (a fresh clone, once)', dict(env, NUMBA_CACHE_DIR=empty)))
        for name, e in rows:
            a, b, c = _startup(e)
            t.rows.append([name, a, b, c, a + b + c])
    return t


def _graph_rate(sets, seconds):
    """Run the endpoint graph for ``seconds`` of wall time; (pose rate, js rate, gap p50,
    p99, max) in sim time."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from robolab_ros.launch.domains import reserve_domain_id
    from robolab_ros.ros.runtime import make_executor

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
    proc = start_process(cmd, env, capture=False)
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
        stop_process(proc, 8.0)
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
            ('§3.4 velocity interface', ['/**.mode=endpoint_position',
                                          '/**.command_interface=velocity']),
            ('§3.5 effort, full dynamics', ['/**.mode=endpoint_position',
                                             '/**.command_interface=effort'])]:
        t.rows.append([name] + _graph_rate(sets, seconds))
    return t


def run(repeat=2000, graph_seconds=6.0):
    return compute_tables(repeat) + [startup_table(), graph_table(graph_seconds)]


if __name__ == '__main__':      # the compute tables alone: python -m bench.bench_endpoint
    for table in compute_tables(int(sys.argv[1]) if len(sys.argv) > 1 else 2000) + \
            [startup_table()]:
        print()
        print(table.render())
