"""Lateral control (L10 10.2, 10.4): Stanley, path/preview control, switching, LQR, projection.

Closed loops run the linear vehicle-road model of 10.3 (dynamic bicycle + road errors) with
RK4 and the controller in the loop at 100 Hz (zero-order hold). Vehicles: the passenger car
of ``PASSENGER_CAR`` (1500 kg, Iz 2500 kg m^2, lf 1.2 m, lr 1.4 m, C_alpha 80 / 100 kN/rad)
and the 1:10 ``RACECAR``.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy import optimize
from scipy.linalg import solve_continuous_are

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.vehicle.bicycle import (
    PASSENGER_CAR, RACECAR, KinematicBicycle, error_model_lpv, steady_state_sideslip,
    steady_state_steer, vehicle_road_model)
from robolab_ros.vehicle.lateral import (
    AutoSwitchController, LateralLQR, LateralLQRParams, PathController, PathControllerParams,
    PreviewController, PreviewParams, Stanley, StanleyParams, SwitchParams,
    curvature_feedforward, error_rates, path_steer, preview_offset, preview_offset_from_target,
    preview_steer, stanley_steer)
from robolab_ros.vehicle.path import Path, PathTracker, wrap_angle

DT = 0.01


def simulate(p, u, kappa, law, T, x0=(0.0, 0.0, 0.0, 0.0), kappa_of_t=None):
    """Closed loop of the vehicle-road model (v, r, y_e, psi_e) with ``law(t, x) -> delta``.

    RK4 with the steering held over each DT step. Returns times, states (N, 4) and deltas.
    """
    s = vehicle_road_model(p, u)
    A, B = s.A, s.B
    x = np.array(x0, dtype=float)
    n = int(round(T / DT))
    ts, xs, ds = np.empty(n + 1), np.empty((n + 1, 4)), np.empty(n)
    ts[0], xs[0] = 0.0, x
    for k in range(n):
        t = k * DT
        kap = kappa if kappa_of_t is None else kappa_of_t(t)
        d = law(t, x)
        ds[k] = d
        w = np.array([d, kap])
        f = lambda z: A @ z + B @ w  # noqa: E731
        k1 = f(x)
        k2 = f(x + 0.5 * DT * k1)
        k3 = f(x + 0.5 * DT * k2)
        k4 = f(x + DT * k3)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ts[k + 1], xs[k + 1] = t + DT, x
    return ts, xs, ds


# ---------------------------------------------------------------------------------------------
# conventions
# ---------------------------------------------------------------------------------------------

def test_wrap_angle_range():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-0.3 + 4 * math.pi) == pytest.approx(-0.3)


def test_error_rates_first_order_and_exact():
    v, r, u, pe, kap = 0.3, 0.1, 15.0, 0.02, 0.01
    yd, pd = error_rates(v, r, u, pe, kap)
    assert yd == pytest.approx(v + u * pe, rel=1e-3)            # (10.9) to first order
    assert pd == pytest.approx(r - u * kap, rel=1e-2)           # (10.10)
    # exact: a vehicle driving a concentric circle of radius R - y_e about the path's centre
    R, y_e, V = 50.0, 2.0, 10.0
    yd, pd = error_rates(0.0, V / (R - y_e), V, 0.0, 1.0 / R, y_e=y_e)
    assert yd == pytest.approx(0.0, abs=1e-12) and pd == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# Stanley (10.5, corrected)
# ---------------------------------------------------------------------------------------------

STANLEY = StanleyParams(k=2.0, k_soft=0.5, wheelbase=0.325, max_steer=0.6)


def test_stanley_signs_softening_and_saturation():
    # left of the path -> steer right; heading left of the path -> steer right
    assert stanley_steer(STANLEY, 0.2, 0.0, 2.0).delta < 0
    assert stanley_steer(STANLEY, 0.0, 0.1, 2.0).delta == pytest.approx(-0.1)
    # defined at u = 0 through the softening speed
    c0 = stanley_steer(STANLEY, 0.05, 0.0, 0.0)
    assert c0.delta == pytest.approx(-math.atan(2.0 * 0.05 / 0.5))
    assert math.isfinite(c0.delta) and not c0.saturated
    # continuous as u -> 0
    assert stanley_steer(STANLEY, 0.05, 0.0, 1e-9).delta == pytest.approx(c0.delta, abs=1e-8)
    # the notes' printed form atan(k y_e / y_e) would not depend on the offset at all
    assert stanley_steer(STANLEY, 0.05, 0.0, 1.0).delta != \
        stanley_steer(STANLEY, 0.5, 0.0, 1.0).delta
    big = stanley_steer(STANLEY, 5.0, 0.5, 1.0)
    assert big.saturated and big.delta == -0.6 and big.delta_unclipped < -0.6


def test_stanley_converges_on_a_straight_line_from_an_offset():
    # kinematic racecar, errors measured at the front axle against the x axis
    lf, lr, V = 0.170, 0.155, 2.0
    ctl = Stanley(dataclasses.replace(STANLEY, wheelbase=lf))
    kb = KinematicBicycle(lf, lr, state0=(0.0, 0.8, 0.0))
    e, ts = [], []
    for k in range(1500):
        X, Y, psi = kb.state
        fx, fy = ctl.front_axle(X, Y, psi)
        cmd = ctl.update(fy, psi, V, DT)
        assert abs(cmd.delta) <= STANLEY.max_steer
        e.append(fy)
        ts.append(k * DT)
        kb.update(V, cmd.delta, DT)
    e = np.array(e)
    assert abs(e[-1]) < 1e-4
    assert np.min(e) > -0.01                           # no significant overshoot
    # small errors decay like e_dot = -v_f k e / (k_soft + V) (Hoffmann et al.'s analysis)
    k1, k2 = 800, 900
    rate = math.log(e[k1] / e[k2]) / ((k2 - k1) * DT)
    assert rate == pytest.approx(STANLEY.k * V / (STANLEY.k_soft + V), rel=0.1)


# ---------------------------------------------------------------------------------------------
# path controller with feedforward (10.13)-(10.16)
# ---------------------------------------------------------------------------------------------

def test_curvature_feedforward_is_the_steady_state_steer():
    # independent reference: the steady state of the Newton-Euler equations (9.74)-(9.75) with
    # linear tyres (9.76)-(9.79), written out here and solved numerically for the (v, r,
    # delta) that hold yaw rate r = u / R: that delta is the feedforward of (10.14)
    p = PASSENGER_CAR

    def residual(z, u, R):
        v, r, delta = z
        fyf = p.c_alpha_f * (delta - (v + p.lf * r) / u)
        fyr = p.c_alpha_r * (-(v - p.lr * r) / u)
        return [(fyf + fyr) / p.m - u * r, (p.lf * fyf - p.lr * fyr) / p.Iz, r - u / R]

    for u in (5.0, 20.0, 30.0):
        for R in (50.0, -200.0):
            sol = optimize.root(residual, [0.0, u / R, p.L / R], args=(u, R), method='lm',
                                options={'xtol': 1e-15, 'ftol': 1e-15})
            assert sol.success and np.max(np.abs(residual(sol.x, u, R))) < 1e-9
            ff = curvature_feedforward(1 / R, u, p.L, p.K_us)
            assert ff == pytest.approx(sol.x[2], rel=1e-9)


def test_path_controller_zero_steady_state_error_on_a_circle():
    # 10.4: with the feedforward (10.13)-(10.14) (K_us and the steady-state sideslip) the
    # closed loop of the linear bicycle settles on a constant-radius curve with y_e = 0
    p, u, R = PASSENGER_CAR, 20.0, 150.0
    params = PathControllerParams.from_vehicle(p, k_y=0.05, x_la=15.0)
    ctl = PathController(params)
    law = lambda t, x: ctl.update(x[2], x[3], 1 / R, u, DT).delta  # noqa: E731
    t, xs, ds = simulate(p, u, 1 / R, law, 30.0, x0=(0.0, 0.0, 0.5, 0.0))
    assert abs(xs[-1, 2]) < 1e-4
    assert abs(xs[0, 2]) == 0.5
    assert np.max(np.abs(xs[t > 20, 2])) < 1e-3
    assert ds[-1] == pytest.approx(steady_state_steer(p, R, u), rel=1e-3)
    # heading error settles at -beta_ss (the velocity, not the body, is tangent to the path)
    assert xs[-1, 3] == pytest.approx(-steady_state_sideslip(p, R, u), rel=1e-3)


def test_path_controller_without_sideslip_term_leaves_x_la_beta_error():
    # camera-only feedforward (10.14) ignores beta_ss: the error settles at x_la * beta_ss,
    # and vanishes when the look-ahead is zero
    p, u, R = PASSENGER_CAR, 20.0, 150.0
    params = PathControllerParams.from_vehicle(p, k_y=0.05, x_la=15.0, sideslip_feedforward=False)
    ctl = PathController(params)
    law = lambda t, x: ctl.update(x[2], x[3], 1 / R, u).delta  # noqa: E731
    _, xs, _ = simulate(p, u, 1 / R, law, 40.0)
    beta = steady_state_sideslip(p, R, u)
    assert xs[-1, 2] == pytest.approx(params.x_la * beta, rel=1e-3)
    assert abs(xs[-1, 2]) > 0.01


def test_path_controller_on_the_racecar_with_wrong_k_us_has_an_error():
    # the feedforward needs the right K_us (why DESIGN.md asks to identify it)
    p, u, R = RACECAR, 2.0, 3.0
    good = PathController(PathControllerParams.from_vehicle(p, k_y=1.0, x_la=0.5))
    bad = PathController(dataclasses.replace(good.params, k_us=0.0))
    for ctl, zero in ((good, True), (bad, False)):
        law = lambda t, x: ctl.update(x[2], x[3], 1 / R, u).delta  # noqa: E731
        _, xs, _ = simulate(p, u, 1 / R, law, 12.0, x0=(0, 0, 0.1, 0))
        assert bool(abs(xs[-1, 2]) < 1e-4) is zero


# ---------------------------------------------------------------------------------------------
# single-point preview (10.17)-(10.18)
# ---------------------------------------------------------------------------------------------

def test_preview_offset_geometry():
    # a straight path along x, vehicle at y_e = 0.2 heading psi_e = 0.1, look-ahead 5 m
    assert preview_offset(0.2, 0.1, 0.0, 5.0) == pytest.approx(0.2 + 5 * math.sin(0.1))
    # a circle of radius R: the road at arc distance x_la is kappa x_la^2 / 2 to the left
    R, xla = 100.0, 8.0
    road_y = R - math.sqrt(R * R - xla * xla)
    assert preview_offset(0.0, 0.0, 1 / R, xla) == pytest.approx(-road_y, rel=5e-3)
    assert preview_offset_from_target(0.4) == -0.4


def test_preview_controller_tracks():
    p, u = PASSENGER_CAR, 20.0
    prm = PreviewParams(k_ym=0.04, x_la=15.0, max_steer=0.6)
    ctl = PreviewController(prm)
    # straight road from an offset: converges
    law = lambda t, x: ctl.update(preview_offset(x[2], x[3], 0.0, prm.x_la)).delta  # noqa
    _, xs, _ = simulate(p, u, 0.0, law, 20.0, x0=(0.0, 0.0, 1.0, 0.0))
    assert abs(xs[-1, 2]) < 1e-3 and abs(xs[-1, 3]) < 1e-4
    # curve: settles at the predicted corner-cutting offset (no feedforward, 10.4.3)
    R = 300.0
    law = lambda t, x: ctl.update(preview_offset(x[2], x[3], 1 / R, prm.x_la)).delta  # noqa
    _, xs, ds = simulate(p, u, 1 / R, law, 30.0)
    d_ss, b_ss = steady_state_steer(p, R, u), steady_state_sideslip(p, R, u)
    predicted = -d_ss / prm.k_ym + prm.x_la * b_ss + 0.5 * prm.x_la ** 2 / R
    assert xs[-1, 2] == pytest.approx(predicted, rel=1e-3)
    assert abs(xs[-1, 2]) < 0.5
    assert preview_steer(prm, 100.0).saturated


# ---------------------------------------------------------------------------------------------
# bumpless automatic switch with hysteresis (10.4.1)
# ---------------------------------------------------------------------------------------------

def make_switch(t_return=0.5, t_blend=0.5):
    path = PathController(PathControllerParams.from_vehicle(RACECAR, k_y=1.0, x_la=0.5))
    prev = PreviewController(PreviewParams(k_ym=0.3, x_la=1.0, max_steer=0.6))
    return AutoSwitchController(path, prev, SwitchParams(t_return=t_return, t_blend=t_blend,
                                                         max_steer=0.6))


def run_switch(sw, lane_visible, T=12.0, R=2.5, u=2.0):
    modes, cmds = [], []

    def law(t, x):
        y_m = preview_offset(x[2], x[3], 1 / R, sw.preview.params.x_la)
        path = (x[2], x[3], 1 / R) if lane_visible(t) else None
        cmd = sw.update(DT, u, path_errors=path, y_m=y_m)
        modes.append(cmd.mode)
        cmds.append(cmd)
        return cmd.delta

    t, xs, ds = simulate(RACECAR, u, 1 / R, law, T, x0=(0, 0, 0.05, 0))
    return t[:-1], xs, ds, modes, cmds


def test_auto_switch_is_bumpless():
    lane = lambda t: not (4.0 <= t < 7.0)  # noqa: E731  the lead vehicle hides the lane
    sw = make_switch()
    t, xs, ds, modes, _ = run_switch(sw, lane)
    modes = np.array(modes)
    changes = np.nonzero(modes[1:] != modes[:-1])[0] + 1
    assert [modes[i] for i in changes] == ['preview', 'path']
    assert t[changes[0]] == pytest.approx(4.0, abs=1.5 * DT)
    assert t[changes[1]] == pytest.approx(7.0 + 0.5, abs=1.5 * DT)     # after t_return
    jumps = np.abs(np.diff(ds))
    assert np.max(jumps[100:]) < 0.05                                    # after the start
    assert np.max(jumps[changes - 1]) < 0.01
    # meaningful: the two laws disagree by more than 0.05 rad at the switch instants
    sw0 = make_switch(t_blend=0.0)
    _, _, ds0, _, _ = run_switch(sw0, lane)
    assert np.max(np.abs(np.diff(ds0))[changes - 1]) > 0.05
    # and the path controller is back on the path afterwards
    assert abs(xs[-1, 2]) < 1e-3


def test_auto_switch_hysteresis_ignores_a_flickering_lane():
    # the lane flickers hidden 0.2 s / visible 0.2 s from 4 s on, the last gap ending at
    # 7.8 s: visible spells shorter than t_return, so control stays with preview until the
    # lane has been back for t_return
    def lane(t):
        if t < 4.0 or t >= 7.8:
            return True
        return (t - 4.0) % 0.4 >= 0.2

    sw = make_switch(t_return=0.5)
    t, xs, ds, modes, _ = run_switch(sw, lane)
    modes = np.array(modes)
    changes = np.nonzero(modes[1:] != modes[:-1])[0] + 1
    assert len(changes) == 2 and sw.switches == 2
    assert t[changes[0]] == pytest.approx(4.0, abs=1.5 * DT)
    assert t[changes[1]] == pytest.approx(7.8 + 0.5, abs=1.5 * DT)
    assert np.max(np.abs(np.diff(ds))[100:]) < 0.05


def test_auto_switch_holds_without_measurements():
    sw = make_switch()
    c1 = sw.update(DT, 2.0, path_errors=(0.1, 0.0, 0.3), y_m=None)
    c2 = sw.update(DT, 2.0, path_errors=None, y_m=None)
    assert c1.mode == 'path' and c2.mode == 'hold' and c2.delta == c1.delta
    c3 = sw.update(DT, 2.0, path_errors=None, y_m=0.2)
    assert c3.mode == 'preview' and c3.delta == pytest.approx(c2.delta)   # bumpless
    sw.reset()
    assert sw.mode is None and sw.switches == 0


# ---------------------------------------------------------------------------------------------
# LQR on the error model
# ---------------------------------------------------------------------------------------------

def test_lqr_gains_match_scipy_and_stabilise_across_speeds():
    ctl = LateralLQR(PASSENGER_CAR, LateralLQRParams(q=(1.0, 0.0, 5.0, 0.0), r=20.0))
    lpv = error_model_lpv(PASSENGER_CAR)
    Q, R = np.diag([1.0, 0.0, 5.0, 0.0]), np.array([[20.0]])
    for u, K in zip(ctl.speeds, ctl.gains):
        A, B1, _ = lpv.matrices(u)
        P = solve_continuous_are(A, B1, Q, R)
        np.testing.assert_allclose(K, (np.linalg.solve(R, B1.T @ P)).ravel(), rtol=1e-6)
    # stable at every speed of a fine grid, including between the grid points (interpolated)
    for u in np.linspace(1.0, 45.0, 89):
        A, B1, _ = lpv.matrices(u)
        lam = np.linalg.eigvals(A - B1 @ ctl.gain(u)[None, :])
        assert np.max(lam.real) < -1e-3, (u, lam)


def test_lqr_zero_steady_state_error_on_a_circle():
    p, u, R = PASSENGER_CAR, 25.0, 200.0
    ctl = LateralLQR(p, LateralLQRParams(q=(1.0, 0.0, 5.0, 0.0), r=20.0))

    def law(t, x):
        v, r, ye, pe = x
        return ctl.update(ye, v + u * pe, pe, r - u / R, 1 / R, u).delta

    _, xs, _ = simulate(p, u, 1 / R, law, 25.0, x0=(0, 0, 0.5, 0))
    assert abs(xs[-1, 2]) < 1e-4


def test_lqr_racecar_speeds():
    ctl = LateralLQR(RACECAR, LateralLQRParams(q=(10.0, 0.0, 1.0, 0.0), r=1.0,
                                               speeds=(0.5, 1.0, 2.0, 3.0, 5.0)))
    lpv = error_model_lpv(RACECAR)
    for u in np.linspace(0.5, 5.0, 19):
        A, B1, _ = lpv.matrices(u)
        assert np.max(np.linalg.eigvals(A - B1 @ ctl.gain(u)[None, :]).real) < 0


# ---------------------------------------------------------------------------------------------
# PathTracker
# ---------------------------------------------------------------------------------------------

def straight(n=101, length=10.0):
    x = np.linspace(0, length, n)
    return Path.from_xy(x, np.zeros(n))


def hairpin(gap=1.0, leg=8.0, ds=0.05):
    """Out along y = 0, a half circle of diameter ``gap``, back along y = gap."""
    n_leg = int(leg / ds)
    x1 = np.linspace(0, leg, n_leg, endpoint=False)
    th = np.linspace(-math.pi / 2, math.pi / 2, int(math.pi * gap / 2 / ds), endpoint=False)
    xc, yc = leg + gap / 2 * np.cos(th), gap / 2 + gap / 2 * np.sin(th)
    x3 = np.linspace(leg, 0, n_leg)
    x = np.concatenate([x1, xc, x3])
    y = np.concatenate([np.zeros(n_leg), yc, np.full(n_leg, gap)])
    return Path.from_xy(x, y)


def test_tracker_errors_on_a_straight_path():
    tr = PathTracker(straight())
    pr = tr.update(3.0, 0.4, 0.1)
    assert pr.s == pytest.approx(3.0) and pr.y_e == pytest.approx(0.4)   # left positive
    assert pr.psi_e == pytest.approx(0.1) and pr.curvature == pytest.approx(0.0)
    pr = tr.update(3.5, -0.2, -0.2)
    assert pr.y_e == pytest.approx(-0.2) and pr.psi_e == pytest.approx(-0.2)
    assert not pr.at_end and pr.distance_to_end == pytest.approx(6.5)


def test_tracker_circle_heading_and_curvature():
    R = 5.0
    th = np.linspace(0, 1.5 * math.pi, 600)
    path = Path.from_xy(R * np.cos(th), R * np.sin(th))
    tr = PathTracker(path)
    for ang in np.linspace(0.2, 4.5, 20):
        pr = tr.update((R - 0.3) * math.cos(ang), (R - 0.3) * math.sin(ang), ang + math.pi / 2)
        assert pr.y_e == pytest.approx(0.3, abs=1e-3)          # inside a left turn: left
        assert pr.curvature == pytest.approx(1 / R, rel=1e-3)
        assert pr.psi_e == pytest.approx(0.0, abs=1e-2)
        assert pr.s == pytest.approx(R * ang, rel=1e-3)


def test_tracker_never_jumps_backwards_on_a_hairpin():
    gap = 1.0
    path = hairpin(gap=gap)
    tr = PathTracker(path, search_ahead=2.0)
    # the vehicle drives the path 0.6 m off it toward the other leg on both legs (outside
    # the turn in between), so on each leg a global nearest-point search picks the other leg
    s_true = np.linspace(0, path.length - 0.01, 800)
    s_out, wrong_global = [], 0
    for s in s_true:
        x, y, h, _ = path.sample(s)
        off = 0.6 if (s < 8.0 or s > path.length - 8.0) else -0.2
        px, py = x - off * math.sin(h), y + off * math.cos(h)
        pr = tr.update(px, py, h)
        s_out.append(pr.s)
        d = np.hypot(path.x - px, path.y - py)
        wrong_global += abs(path.s[int(np.argmin(d))] - s) > 2.0
        assert pr.y_e == pytest.approx(off, abs=0.02)
    s_out = np.array(s_out)
    assert np.all(np.diff(s_out) >= 0)
    np.testing.assert_allclose(s_out, s_true, atol=0.05)
    assert wrong_global > 100                     # the test would catch a global search


def test_tracker_does_not_go_backwards_when_the_vehicle_reverses():
    tr = PathTracker(straight())
    tr.update(5.0, 0.1, 0.0)
    pr = tr.update(4.0, 0.1, math.pi)
    assert pr.s == pytest.approx(5.0)
    assert pr.y_e == pytest.approx(0.1)


def test_tracker_path_end_and_start():
    tr = PathTracker(straight(), end_tolerance=0.05)
    pr = tr.update(-0.5, 0.2, 0.0)                    # before the start
    assert pr.s == 0.0 and pr.y_e == pytest.approx(0.2) and not pr.at_end
    for x in np.arange(0.0, 9.9, 0.5):
        pr = tr.update(x, 0.0, 0.0)
        assert not pr.at_end
    pr = tr.update(9.97, 0.0, 0.0)
    assert pr.at_end and pr.distance_past_end == 0.0
    pr = tr.update(10.8, -0.3, 0.0)                   # past the end: still reported
    assert pr.at_end and pr.s == pytest.approx(10.0)
    assert pr.distance_past_end == pytest.approx(0.8) and pr.y_e == pytest.approx(-0.3)
    assert tr.point_ahead(3.0)[0] == pytest.approx(10.0)


def test_tracker_global_start():
    tr = PathTracker(straight(), search_ahead=1.0)
    tr.reset(s0=None)
    pr = tr.update(7.2, 0.1, 0.0)
    assert pr.s == pytest.approx(7.2)


def test_path_validation():
    with pytest.raises(InputError, match='coincide'):
        Path.from_xy([0, 1, 1, 2], [0, 0, 0, 0])
    with pytest.raises(InputError, match='finite'):
        Path.from_xy([0, 1, float('nan')], [0, 0, 0])
    with pytest.raises(DimensionError):
        Path.from_xy([0, 1, 2], [0, 0])
    with pytest.raises(InputError, match='at least 2'):
        Path([0.0], [0.0], [0.0], [0.0], [0.0])
    with pytest.raises(InputError, match='increasing'):
        Path([0, 1, 2], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 2, 1])
    with pytest.raises(InputError, match='finite'):
        stanley_steer(STANLEY, float('nan'), 0.0, 1.0)
    with pytest.raises(InputError, match='k_y'):
        PathControllerParams(k_y=-1, x_la=1, wheelbase=1, k_us=0, max_steer=0.5)
    with pytest.raises(InputError, match='k_soft'):
        StanleyParams(k=1, k_soft=0, wheelbase=1, max_steer=0.5)
    with pytest.raises(InputError, match='speeds'):
        LateralLQRParams(speeds=(2.0, 1.0))
    with pytest.raises(InputError):
        path_steer(PathControllerParams(1, 1, 1, 0, 0.5), 0.0, 0.0, float('inf'), 1.0)
