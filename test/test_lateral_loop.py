"""LateralLoop: the lateral controller's law choice, projections and stop policy per tick,
against closed forms on a straight plan (no DDS)."""

import dataclasses
import math

import numpy as np
import pytest

from robolab_ros.vehicle.bicycle import RACECAR
from robolab_ros.vehicle.lateral import (AutoSwitchController, LateralLQR, LateralLQRParams,
                                         LateralMPC, LateralMPCParams, PathController,
                                         PathControllerParams, PreviewController,
                                         PreviewParams, Stanley, StanleyParams, SwitchParams)
from robolab_ros.errors import InputError
from robolab_ros.vehicle.lateral_loop import (DIAGNOSTICS_LAYOUT, MODE_CODES, LateralLoop,
                                              OdometryGate)
from robolab_ros.vehicle.planning import path_from_poses

K_Y, X_LA, K, K_SOFT, K_YM, PREVIEW_X_LA = 1.0, 0.5, 2.5, 1.0, 0.5, 1.0
L, LR = RACECAR.L, RACECAR.lr


def loop(law, **kw):
    path_law = PathController(PathControllerParams.from_vehicle(RACECAR, K_Y, X_LA))
    preview = PreviewController(PreviewParams(K_YM, PREVIEW_X_LA, RACECAR.max_steer))
    lp = LateralLoop(law, Stanley(StanleyParams(K, K_SOFT, L, RACECAR.max_steer)), path_law,
                     preview, AutoSwitchController(path_law, preview, SwitchParams(
                         0.5, 0.5, RACECAR.max_steer)),
                     **dict(dict(lr=LR, speed=2.0, decel=1.0, preview_x_la=PREVIEW_X_LA,
                                 lead_timeout=0.3, lane_timeout=0.3, odom_timeout=0.5,
                                 search_ahead=1.0, end_tolerance=0.02), **kw))
    x = np.linspace(0.0, 10.0, 201)
    lp.set_path(path_from_poses(x, np.zeros_like(x), np.zeros_like(x)))
    return lp


def diag(tick):
    return dict(zip(DIAGNOSTICS_LAYOUT, tick.diagnostics))


def test_nothing_before_odometry_and_a_plan():
    lp = loop('path')
    assert lp.update(0.0, 0.02) is None
    lp.set_odometry(0.0, 1.0, 0.0, 0.0, 2.0)
    assert lp.update(0.0, 0.02) is not None


def test_path_law_on_the_cog_error_closed_form():
    """Straight plan (kappa = 0, no feedforward): delta = -k_y (y_e + x_la psi_e) at the CoG,
    lr ahead of the rear axle."""
    lp = loop('path')
    psi = 0.05
    lp.set_odometry(1.0, 2.0, 0.1, psi, 2.0)
    tick = lp.update(1.0, 0.02)
    y_e = 0.1 + LR * math.sin(psi)
    assert diag(tick)['y_e'] == pytest.approx(y_e, abs=1e-9)
    assert tick.delta == pytest.approx(-K_Y * (y_e + X_LA * psi), abs=1e-9)
    assert tick.mode == 'path' and diag(tick)['mode'] == MODE_CODES['path']
    assert tick.speed == 2.0


def test_stanley_acts_at_the_front_axle_closed_form():
    lp = loop('stanley')
    psi, u = 0.1, 2.0
    lp.set_odometry(1.0, 2.0, 0.05, psi, u)
    tick = lp.update(1.0, 0.02)
    y_front = 0.05 + L * math.sin(psi)
    assert diag(tick)['y_e_front'] == pytest.approx(y_front, abs=1e-9)
    want = -psi - math.atan(K * y_front / (K_SOFT + u))
    assert tick.delta == pytest.approx(max(-RACECAR.max_steer, want), abs=1e-9)


def test_preview_uses_a_fresh_lead_vehicle_else_the_plan_ahead():
    lp = loop('preview')
    lp.set_odometry(1.0, 2.0, 0.2, 0.0, 2.0)
    lp.set_lead(1.0, 5.0, 0.3)                       # 0.3 m left of base_link
    tick = lp.update(1.1, 0.02)
    assert diag(tick)['y_m'] == pytest.approx(-0.3)   # y_m = -y_target (10.4.1)
    assert tick.delta == pytest.approx(-K_YM * -0.3)
    tick = lp.update(1.5, 0.02)                      # the lead is 0.5 s old: the plan point
    assert diag(tick)['y_m'] == pytest.approx(0.2, abs=1e-9)   # plan 0.2 m right of the CoG
    assert tick.delta == pytest.approx(-K_YM * 0.2, abs=1e-9)


def test_auto_follows_the_path_while_the_lane_is_visible_then_the_lead():
    lp = loop('auto')
    lp.set_odometry(1.0, 2.0, 0.1, 0.0, 2.0)
    assert lp.update(1.0, 0.02).mode == 'path'
    lp.lane_not_visible(1.0)
    lp.set_lead(1.02, 5.0, 0.0)
    assert lp.update(1.02, 0.02).mode == 'preview'


def test_stale_odometry_commands_a_stop():
    lp = loop('path')
    lp.set_odometry(1.0, 2.0, 0.0, 0.0, 2.0)
    tick = lp.update(1.6, 0.02)
    assert (tick.speed, tick.delta, tick.odom_age) == (0.0, 0.0, pytest.approx(0.6))


def test_brakes_into_the_end_and_stays_stopped():
    lp = loop('path', decel=1.0)
    lp.set_odometry(1.0, 10.0 - 1.0 - LR, 0.0, 0.0, 2.0)   # CoG 1 m before the end
    tick = lp.update(1.0, 0.02)
    assert tick.speed == pytest.approx(math.sqrt(2 * 1.0 * 1.0), rel=1e-6)
    lp.set_odometry(1.1, 10.0 - LR, 0.0, 0.0, 0.1)         # CoG at the end
    tick = lp.update(1.1, 0.02)
    assert tick.reached_end and 'reached the end of /plan' in tick.reached_end
    assert tick.speed == 0.0 and tick.mode == 'stopped'
    lp.set_odometry(1.2, 10.0 - LR - 0.5, 0.0, 0.0, 0.0)   # even if it rolls back
    tick = lp.update(1.2, 0.02)
    assert tick.speed == 0.0 and tick.reached_end is None
    lp.set_path(dataclasses.replace(lp.path))              # a new plan: drives again
    assert lp.update(1.3, 0.02).speed > 0.0


def test_an_unknown_law_is_refused():
    with pytest.raises(ValueError, match="law 'pid'"):
        loop('pid')
    with pytest.raises(ValueError, match="law 'mpc' needs"):
        loop('mpc')


def test_lqr_takes_the_error_rates_from_the_odometry_twist():
    """Straight plan, aligned: y_e_dot is the CoG's lateral speed v + lr r (base_link is the
    rear axle), psi_e_dot the yaw rate (10.9)-(10.10); delta = -K x, no feedforward."""
    lqr = LateralLQR(RACECAR, LateralLQRParams(q=(4.0, 0.0, 1.0, 0.0), r=1.0,
                                               speeds=(1.0, 2.0, 3.0), dt=0.02))
    lp = loop('lqr', lqr=lqr)
    u, v, r = 2.0, 0.03, 0.2
    lp.set_odometry(1.0, 2.0, 0.1, 0.0, u, v, r)
    tick = lp.update(1.0, 0.02)
    K = lqr.gain(u)
    assert tick.delta == pytest.approx(-K @ [0.1, v + LR * r, 0.0, r], abs=1e-9)
    assert tick.mode == 'lqr' and diag(tick)['mode'] == MODE_CODES['lqr']


def test_mpc_law_steers_within_its_rate_limit_from_the_loop():
    mpc = LateralMPC(RACECAR, LateralMPCParams(speeds=(2.0,), max_steer_rate=1.0))
    lp = loop('mpc', mpc=mpc)
    lp.set_odometry(1.0, 2.0, 0.3, 0.0, 2.0)        # 0.3 m left of the path: steer right
    tick = lp.update(1.0, 0.02)
    assert tick.mode == 'mpc' and tick.delta == pytest.approx(-1.0 * 0.02, abs=1e-6)


# -- REP-105 continuity: what the loop acts on ---------------------------------------------

def test_odometry_gate_refuses_back_stamps_jumps_and_speeds_naming_the_field():
    g = OdometryGate(max_jump=0.5, max_speed=50.0)
    g.check(1.0, 0.0, 0.0, 2.0)
    g.check(1.01, 0.02, 0.0, 2.0)                       # 2 m/s for 10 ms
    with pytest.raises(InputError, match=r'header\.stamp 0\.000000 s is 1\.010000 s before'):
        g.check(0.0, 0.02, 0.0, 2.0)                    # the fuzz's zero stamp
    with pytest.raises(InputError, match=r'pose\.position \(1e\+300, 0\) m'):
        g.check(1.02, 1e300, 0.0, 2.0)
    # the bound grows with the time between the states: 0.5 m + 50 m/s x 0.1 s = 5.5 m
    with pytest.raises(InputError, match='at most 5.5 m'):
        g.check(1.11, 6.0, 0.0, 2.0)
    g.check(1.11, 5.0, 0.0, 2.0)
    with pytest.raises(InputError, match=r'twist\.linear\.x = 1e\+300 m/s'):
        g.check(1.12, 5.0, 0.0, 1e300)
    assert g.last == (1.11, 5.0, 0.0)                   # the refusals left the last state


def test_odometry_gate_re_anchors_on_a_run_but_not_on_strays():
    # the last state taken was stamped in the future: the plant's own states look old until
    # RUN of them have come, continuous with each other; then the gate takes them
    g = OdometryGate()
    g.check(100.0, 0.0, 0.0, 0.0)
    for i in range(OdometryGate.RUN - 1):
        with pytest.raises(InputError):
            g.check(1.0 + 0.01 * i, 0.0, 0.0, 0.0)
    g.check(1.0 + 0.01 * (OdometryGate.RUN - 1), 0.0, 0.0, 0.0)
    assert g.last[0] == pytest.approx(1.09)
    # bad states interleaved with good ones (a flood) never form a run: each good one resets
    for i in range(5 * OdometryGate.RUN):
        t = 2.0 + 0.01 * i
        g.check(t, 0.0, 0.0, 0.0)
        with pytest.raises(InputError):
            g.check(t, 1e300 * (1 if i % 2 else -1), 0.0, 0.0)
    # and a relocalised driver (a 20 m jump that stays) is followed after RUN states
    t = g.last[0]
    taken = 0
    for i in range(1, 2 * OdometryGate.RUN):
        try:
            g.check(t + 0.01 * i, 20.0, 0.0, 0.0)
            taken += 1
        except InputError:
            pass
    assert g.last[1] == 20.0 and taken == OdometryGate.RUN


def test_the_loop_keeps_its_last_odometry_when_the_gate_refuses():
    lp = loop('path')
    lp.set_odometry(1.0, 2.0, 0.1, 0.0, 2.0)
    with pytest.raises(InputError):
        lp.set_odometry(0.5, 2.0, 0.1, 0.0, 2.0)
    assert lp.odom[0] == 1.0
