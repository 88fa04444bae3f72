"""Identify the racecar's understeer gradient K_us from steady-state circle runs (9.6, (9.53)).

Drives the PyBullet racecar of ``vehicle_plant`` (the plant node's own world and motors,
stepped in this process as fast as it goes, with DDS discovery off so nothing leaves the
process) open loop at constant speed u and bicycle steering angle delta, lets it settle into
its circle, averages the base_link (rear-axle centre) twist over the measuring window and
fits delta - atan(L / R) = K_us a_y / g ((9.53) with the DESIGN.md erratum and the exact
low-speed term, :func:`~robolab_ros.vehicle.bicycle.fit_understeer_gradient`) over the runs
in the linear range (a_y / g at most ``--max-ay-g``). Prints every run, then K_us with its
standard error and residual, and the front cornering stiffness that gives the racecar preset
that K_us with its rear one ((9.54), :func:`~robolab_ros.vehicle.bicycle.
front_stiffness_for_understeer`).

    .venv/bin/python tools/identify_kus.py            # about 40 s on one core
"""

import argparse
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

from robolab_ros.vehicle.bicycle import (G, RACECAR, fit_understeer_gradient,  # noqa: E402
                                         front_stiffness_for_understeer)


def circle_run(plant, u, delta, settle, measure):
    """Drive ``plant`` (a VehiclePlant) from rest at speed u (m/s), steer delta (rad) for
    ``settle`` + ``measure`` s of sim time; the mean (v_x, v_y, r) of base_link over the
    measuring window (m/s, m/s, rad/s) and the spread (std) of r."""
    plant.place((0.0, 0.0, 0.0))
    plant.speed, plant.delta, plant.dirty = u, delta, True
    dt = plant.p.time_step
    n_settle, n_total = int(round(settle / dt)), int(round((settle + measure) / dt))
    samples = []
    for k in range(n_total):
        plant.last_valid_step = plant.step_count      # a fresh reference every step
        plant.step()
        if k >= n_settle:
            _, _, v, w = plant.base_state()
            samples.append((v[0], v[1], w[2]))
    a = np.asarray(samples)
    return a.mean(axis=0), float(a[:, 2].std())


def make_plant():
    """The vehicle_plant node on its own context, with DDS discovery off while its
    participant is made (the caller's environment is left as it was)."""
    import rclpy

    from sim_nodes.vehicle_plant import VehiclePlant

    key = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
    old = os.environ.get(key)
    os.environ[key] = 'OFF'
    try:
        ctx = rclpy.Context()
        rclpy.init(args=['--ros-args', '-p', 'real_time_factor:=0.0', '-p',
                         'lead_vehicle:=false', '--log-level', 'warn'], context=ctx)
        return VehiclePlant(context=ctx), ctx
    finally:
        if old is None:
            del os.environ[key]
        else:
            os.environ[key] = old


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--speeds', type=float, nargs='+', default=[1.0, 1.5, 2.0, 2.5, 3.0],
                    help='m/s')
    ap.add_argument('--steer', type=float, nargs='+', default=[0.05, 0.1, 0.15, 0.2],
                    help='bicycle steering angles, rad')
    ap.add_argument('--max-ay-g', type=float, default=0.2,
                    help='runs above this a_y / g are shown but left out of the fit')
    ap.add_argument('--settle', type=float, default=3.0, help='s of sim time before measuring')
    ap.add_argument('--measure', type=float, default=6.0, help='s of sim time averaged')
    args = ap.parse_args(argv)
    plant, ctx = make_plant()
    L = plant.wheelbase
    rows = []
    try:
        print(f'racecar: L = {L:.4f} m (from the URDF), time step {plant.p.time_step} s')
        print('   u m/s  delta rad   V m/s   r rad/s  std(r)     R m   a_y/g  '
              'delta-atan(L/R)  used')
        for u in args.speeds:
            for delta in args.steer:
                (vx, vy, r), r_std = circle_run(plant, u, delta, args.settle, args.measure)
                V = math.hypot(vx, vy)
                R = V / r
                ay_g = V * r / G
                used = abs(ay_g) <= args.max_ay_g
                rows.append((delta, R, V, used))
                print(f'{u:8.2f} {delta:10.3f} {V:7.3f} {r:9.4f} {r_std:7.4f} {R:7.3f} '
                      f'{ay_g:7.3f} {delta - math.atan(L / R):16.5f}  {"yes" if used else "no"}')
    finally:
        plant.destroy_node()
        ctx.try_shutdown()
    used = [row for row in rows if row[3]]
    if not used:
        print(f'no run at a_y / g <= {args.max_ay_g}: nothing to fit', file=sys.stderr)
        return 1
    d, R, V, _ = (np.array(c) for c in zip(*used))
    fit = fit_understeer_gradient(d, R, V, L, exact_kinematic=True)
    print(f'\nK_us = {fit.K_us:.4f} rad (standard error {fit.K_us_std:.4f}) from {fit.n} runs at '
          f'a_y/g <= {args.max_ay_g}; residual rms {fit.residual_rms:.5f} rad, max '
          f'{fit.residual_max:.5f} rad')
    cf = front_stiffness_for_understeer(RACECAR, fit.K_us)
    print(f'with the preset C_alpha_r = {RACECAR.c_alpha_r:.0f} N/rad: C_alpha_f = {cf:.1f} '
          f'N/rad gives that K_us (9.54)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
