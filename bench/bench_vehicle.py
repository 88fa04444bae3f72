"""Lateral vehicle control: compute time per control tick for each law (L10).

Each row is one call of the law's ``update`` (the work a ``vehicle_lateral_controller`` tick
does after parsing the messages), and the projection onto a dense path with
:class:`~robolab_ros.vehicle.path.PathTracker`, alone and followed by the law.
"""

import math

import numpy as np

from bench.common import Table, time_us
from robolab_ros.vehicle.bicycle import RACECAR
from robolab_ros.vehicle.lateral import (
    AutoSwitchController, LateralLQR, LateralLQRParams, LateralMPC, LateralMPCParams,
    PathController, PathControllerParams, PreviewController, PreviewParams, Stanley,
    StanleyParams, SwitchParams, discrete_error_model, preview_offset)
from robolab_ros.vehicle.path import Path, PathTracker

REPEAT = 3000


def _circle_path(radius=3.0, n=2000):
    th = np.linspace(0.0, 2 * math.pi * 0.95, n)
    return Path.from_xy(radius * np.sin(th), radius * (1 - np.cos(th)))


def run():
    p = RACECAR
    u, kappa = 2.0, 1 / 3.0
    stanley = Stanley(StanleyParams(k=2.0, k_soft=0.5, wheelbase=p.lf, max_steer=p.max_steer))
    path = PathController(PathControllerParams.from_vehicle(p, k_y=1.0, x_la=0.5))
    preview = PreviewController(PreviewParams(k_ym=0.3, x_la=1.0, max_steer=p.max_steer))
    switch = AutoSwitchController(path, preview, SwitchParams(max_steer=p.max_steer))
    lqr = LateralLQR(p, LateralLQRParams(q=(10.0, 0.0, 1.0, 0.0), r=1.0,
                                         speeds=(0.5, 1.0, 2.0, 3.0, 5.0)))
    dlqr_law = LateralLQR(p, LateralLQRParams(q=(4.0, 0.0, 1.0, 0.0), r=1.0, dt=0.02,
                                              speeds=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0)))
    y_e, psi_e = 0.05, -0.02
    state = {'k': 0}

    def auto_switch():
        # lane visible 9 ticks of 10: exercises both laws and the blending
        state['k'] += 1
        lane = (y_e, psi_e, kappa) if state['k'] % 10 else None
        return switch.update(0.01, u, path_errors=lane,
                             y_m=preview_offset(y_e, psi_e, kappa, 1.0))

    laws = [
        ('stanley (10.5)', lambda: stanley.update(y_e, psi_e, u, 0.01)),
        ('path + feedforward (10.13)-(10.16)', lambda: path.update(y_e, psi_e, kappa, u, 0.01)),
        ('preview (10.17)-(10.18)',
         lambda: preview.update(preview_offset(y_e, psi_e, kappa, 1.0), 0.01)),
        ('auto-switch path/preview (10.4.1)', auto_switch),
        ('LQR, gain-scheduled (error model)',
         lambda: lqr.update(y_e, 0.01, psi_e, -0.02, kappa, u, 0.01)),
        ('LQR, discrete at 50 Hz (10.12)',
         lambda: dlqr_law.update(y_e, 0.01, psi_e, -0.02, kappa, u, 0.02)),
        ('MPC, N = 25 at 50 Hz, warm-started', _mpc_tick(p, u, True)),
        ('MPC, N = 25 at 50 Hz, cold (reset every tick)', _mpc_tick(p, u, False)),
    ]
    table = Table('Lateral control law, one tick (racecar, 2 m/s)',
                  ['law', 'median (us)', 'p99 (us)'])
    for name, fn in laws:
        med, p99 = time_us(fn, REPEAT)
        table.rows.append([name, med, p99])

    trk = PathTracker(_circle_path(), search_ahead=1.0)
    th = {'a': 0.0}

    def track():
        th['a'] = (th['a'] + 0.002) % (2 * math.pi * 0.9)
        a = th['a']
        return trk.update(3.05 * math.sin(a), 3.0 - 3.05 * math.cos(a), a)

    def tick():
        pr = track()
        return path.update(pr.y_e, pr.psi_e, pr.curvature, u, 0.01)

    proj = Table('Path projection (2000-point circle, 1 m search window)',
                 ['step', 'median (us)', 'p99 (us)'])
    for name, fn in (('PathTracker.update', track), ('PathTracker.update + path law', tick)):
        trk.reset()
        th['a'] = 0.0
        med, p99 = time_us(fn, REPEAT)
        proj.rows.append([name, med, p99])
    return [table, proj, _planner_table()]


def _mpc_tick(p, u, warm):
    """One MPC tick in a closed loop on the sampled error model, the curvature switching
    between 0 and +-0.5 1/m every second (the solver sees a changing problem)."""
    mpc = LateralMPC(p, LateralMPCParams(), warm_start=warm)
    Ad, Bd, Ed = discrete_error_model(p, u, 0.02)
    st = {'x': np.array([0.1, 0.0, 0.05, 0.0]), 'k': 0}

    def tick():
        kappa = (0.0, 0.5, 0.0, -0.5)[(st['k'] // 50) % 4]
        st['k'] += 1
        cmd = mpc.update(*st['x'], kappa, u, 0.02)
        st['x'] = Ad @ st['x'] + Bd[:, 0] * cmd.delta + Ed[:, 0] * u * kappa
        return cmd
    return tick


def _planner_table():
    """vehicle_planner's work per /route and the controller's per /plan (not per tick)."""
    from robolab_ros.vehicle.planning import path_from_poses, scenario_path, spline_path

    dlc = scenario_path('double_lane_change')
    s = np.linspace(0.0, dlc.length, 51)
    wx, wy = (np.array([dlc.sample(v)[i] for v in s]) for i in (0, 1))
    plan = spline_path(wx, wy, spacing=0.05)
    rows = [
        (f'spline_path, {wx.size} waypoints -> {plan.s.size} poses (12.6 m, 5 cm)',
         lambda: spline_path(wx, wy, spacing=0.05)),
        (f'path_from_poses, {plan.s.size} poses (/plan -> Path)',
         lambda: path_from_poses(plan.x, plan.y, plan.heading)),
        ('PathTracker(plan) construction', lambda: PathTracker(plan, search_ahead=1.0)),
    ]
    table = Table('Vehicle planner and /plan parsing (once per route / plan)',
                  ['step', 'median (us)', 'p99 (us)'])
    for name, fn in rows:
        med, p99 = time_us(fn, 200)
        table.rows.append([name, med, p99])
    return table
