"""Trajectory generation timings (L8): 7-DoF S-curve against ruckig, and the other profiles.

Every case is a random rest-to-rest 7-DoF move with per-joint limits (fixed seed). Generation
means computing the synchronised profile (ruckig: ``Ruckig.calculate`` into a Trajectory,
offline); sampling means one state at one time.
"""

import numpy as np

from bench.common import Table, time_us
from robolab_ros.trajectories.profiles import QuinticProfile, TrapezoidalProfile
from robolab_ros.trajectories.scurve import SCurveProfile
from robolab_ros.trajectories.via import ViaSpline

N = 7


def _case(rng):
    q0 = rng.uniform(-2.0, 2.0, N)
    q1 = rng.uniform(-2.0, 2.0, N)
    v = rng.uniform(0.5, 2.0, N)
    a = rng.uniform(1.0, 5.0, N)
    j = rng.uniform(5.0, 50.0, N)
    return q0, q1, v, a, j


def _ruckig_rows(q0, q1, v, a, j, ours):
    try:
        import ruckig
    except ImportError:
        return [['ruckig 0.19 (C++), 7-DoF calculate', 'not installed', '', '']]
    otg = ruckig.Ruckig(N)
    inp = ruckig.InputParameter(N)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity = inp.current_acceleration = [0.0] * N
    inp.target_velocity = inp.target_acceleration = [0.0] * N
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
    traj = ruckig.Trajectory(N)
    otg.calculate(inp, traj)
    med, p99 = time_us(lambda: otg.calculate(inp, traj))
    smed, sp99 = time_us(lambda: traj.at_time(0.5 * traj.duration))
    rel = abs(ours.duration - traj.duration) / traj.duration
    return [['ruckig 0.19 (C++), 7-DoF calculate', med, p99, f'{traj.duration:.6f} s'],
            ['ruckig at_time (one state)', smed, sp99,
             f'|T_ours - T_ruckig| / T = {rel:.1e}']]


def run():
    rng = np.random.default_rng(8)
    q0, q1, v, a, j = _case(rng)
    sc = SCurveProfile(q0, q1, v, a, j)
    rows = []
    med, p99 = time_us(lambda: SCurveProfile(q0, q1, v, a, j))
    rows.append(['SCurveProfile, 7-DoF minimum time + sync', med, p99, f'{sc.duration:.6f} s'])
    t_mid = 0.5 * sc.duration
    med, p99 = time_us(lambda: sc.sample(t_mid))
    rows.append(['SCurveProfile.sample (one state)', med, p99, ''])
    t_grid = np.linspace(0, sc.duration, 1000)
    med, p99 = time_us(lambda: sc.sample(t_grid), repeat=300)
    rows.append(['SCurveProfile.sample (1000 times)', med, p99, ''])
    rows += _ruckig_rows(q0, q1, v, a, j, sc)
    first = Table('7-DoF S-curve generation, rest to rest (µs)',
                  ['what', 'median µs', 'p99 µs', 'duration / note'], rows)

    rows = []
    med, p99 = time_us(lambda: TrapezoidalProfile(q0, q1, v_max=v, a_max=a))
    rows.append(['TrapezoidalProfile, limits + sync', med, p99])
    med, p99 = time_us(lambda: QuinticProfile.from_limits(q0, q1, v, a))
    rows.append(['QuinticProfile.from_limits, rest to rest', med, p99])
    v0 = 0.3 * v * rng.uniform(-1, 1, N)
    med, p99 = time_us(lambda: QuinticProfile.from_limits(q0, q1, v, a, v0=v0), repeat=20,
                       warmup=2)
    rows.append(['QuinticProfile.from_limits, moving start (search)', med, p99])
    t_via = np.array([0.0, 1.0, 2.5, 3.0, 4.2, 5.0])
    q_via = rng.uniform(-1, 1, (t_via.size, N))
    med, p99 = time_us(lambda: ViaSpline(t_via, q_via))
    rows.append(['ViaSpline, 6 vias x 7 joints', med, p99])
    second = Table('Other joint-space profiles, 7-DoF (µs)', ['what', 'median µs', 'p99 µs'],
                   rows)
    return [first, second]
