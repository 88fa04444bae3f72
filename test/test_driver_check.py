"""The checks of ``robolab check-driver`` (robolab_ros/driver_check.py) on synthetic records:
a clean record passes, each known fault fails its own check and names the figure."""

import math

import numpy as np
import pytest

from robolab_ros import driver_check as dc
from robolab_ros.robots import IIWA_JOINTS, IIWA_JOINT_LIMITS, iiwa_urdf_path

JOINTS = list(IIWA_JOINTS)


def spec(key='joint_states', **kw):
    return dc.TopicSpec(key, '/joint_states', dc.JOINT_STATE, **kw)


def ep(rel='reliable', dur='volatile', node='driver', msg_type=dc.JOINT_STATE):
    return dc.Endpoint(node, msg_type, rel, dur)


# -- contract and endpoints ---------------------------------------------------------------

def test_contract_follows_the_plant_parameters():
    specs = {s.key: s for s in dc.contract('manipulator', {'publish_rate': 250.0,
                                                           'command_interface': 'velocity'})}
    assert specs['joint_states'].rate == 250.0
    assert specs['commands'].topic == '/forward_velocity_controller/commands'
    assert specs['commands'].direction == 'in' and not specs['clock'].required
    car = {s.key: s for s in dc.contract('vehicle', {'odom_rate': 100.0})}
    assert car['reference'].reliability == 'best_effort'          # INTERFACES.md
    assert car['odom'].rate == car['vehicle_joint_states'].rate == 100.0
    husky = {s.key: s for s in dc.contract('diff_drive', {'odom_rate': 50.0})}
    assert husky['cmd_vel'].reliability == 'reliable'
    with pytest.raises(ValueError, match='graph'):
        dc.contract('boat', {'odom_rate': 1.0})


def test_present_needs_the_type_and_one_publisher():
    s = spec()
    assert dc.check_present(s, [ep()]).status == dc.PASS
    r = dc.check_present(s, [])
    assert r.status == dc.FAIL and 'no publisher' in r.figure
    r = dc.check_present(s, [ep(msg_type='std_msgs/msg/String')])
    assert r.status == dc.FAIL and 'std_msgs/msg/String' in r.figure
    r = dc.check_present(s, [ep(node='plant'), ep(node='driver')])
    assert r.status == dc.FAIL and '2 publishers' in r.figure
    assert dc.check_present(spec(required=False), []).status == dc.SKIP


def test_qos_follows_the_request_vs_offered_rules():
    reliable_out = spec()
    r = dc.check_qos(reliable_out, [ep('best_effort')])
    assert r.status == dc.FAIL and 'never match' in r.reason
    assert dc.check_qos(reliable_out, [ep('reliable', 'transient_local')]).status == dc.PASS
    latched = spec(durability='transient_local')
    assert dc.check_qos(latched, [ep('reliable', 'volatile')]).status == dc.FAIL
    best_effort_out = spec('clock', reliability='best_effort')
    assert dc.check_qos(best_effort_out, [ep('reliable')]).status == dc.PASS
    # a driver's subscription: it may ask for less than the contract's publisher offers,
    # not more
    best_effort_in = spec('reference', direction='in', reliability='best_effort')
    r = dc.check_qos(best_effort_in, [ep('reliable')])
    assert r.status == dc.FAIL and 'requests reliable' in r.reason
    reliable_in = spec('commands', direction='in')
    r = dc.check_qos(reliable_in, [ep('best_effort')])
    assert r.status == dc.PASS and 'may drop' in r.reason
    assert dc.check_qos(reliable_in, [ep('reliable', 'transient_local')]).status == dc.FAIL


# -- rates and stamps ----------------------------------------------------------------------

def stamps(rate, seconds=3.0, t0=10.0):
    return t0 + np.arange(int(rate * seconds)) / rate


def test_rate_on_stamps_within_five_percent():
    r = dc.check_rate('js', stamps(500.0), 500.0, arrivals=stamps(430.0))
    assert r.status == dc.PASS and r.value == pytest.approx(500.0)
    assert '430.0 Hz on arrival' in r.figure      # arrival is a figure, not a criterion
    assert dc.check_rate('js', stamps(480.0), 500.0).status == dc.PASS      # -4 %
    low = dc.check_rate('js', stamps(450.0), 500.0)                         # -10 %
    assert low.status == dc.FAIL and '10.0% below' in low.reason
    assert dc.check_rate('js', stamps(530.0), 500.0).status == dc.FAIL      # +6 %
    assert dc.check_rate('js', stamps(500.0)[:2], 500.0).status == dc.FAIL


def test_rate_counts_missing_periods_but_holds_the_tick_rate():
    t = np.delete(stamps(500.0), np.arange(5, 1500, 50))   # 2 % of the messages lost
    r = dc.check_rate('js', t, 500.0)
    assert r.status == dc.PASS and '30 missing periods' in r.figure


def test_minimum_rate_is_a_lower_bound():
    assert dc.check_rate('clock', stamps(1000.0), 100.0, minimum=True).status == dc.PASS
    assert dc.check_rate('clock', stamps(90.0), 100.0, minimum=True).status == dc.FAIL


def test_stamps_must_strictly_increase():
    t = stamps(500.0)
    assert dc.check_monotonic('js', t).status == dc.PASS
    t[100] = t[99]
    t[200] = t[198]
    r = dc.check_monotonic('js', t)
    assert r.status == dc.FAIL and r.value == 2


def test_clock_under_sim_time():
    t = stamps(500.0, t0=2.0)
    arrivals = 1.7e9 + (t - 2.0) + 0.003         # 3 ms of delivery
    clock = stamps(100.0, t0=2.0)
    clock_arrivals = 1.7e9 + (clock - 2.0) + 0.001
    r = dc.check_clock('js', t, arrivals, clock, clock_arrivals)
    assert r.status == dc.PASS and abs(r.value) < 0.011
    wall = dc.check_clock('js', arrivals - 0.003, arrivals, clock, clock_arrivals)
    assert wall.status == dc.FAIL and 'not on the graph clock' in wall.reason
    late = dc.check_clock('js', t - 0.5, arrivals, clock, clock_arrivals)   # 0.5 s behind
    assert late.status == dc.FAIL


def test_clock_without_sim_time_is_the_wall_clock():
    arrivals = 1.7e9 + np.arange(1000) / 500.0
    ok = dc.check_clock('js', arrivals - 0.004, arrivals)
    assert ok.status == dc.PASS and ok.value == pytest.approx(-0.004, abs=1e-6)
    sim = dc.check_clock('js', arrivals - 1.7e9, arrivals)     # sim stamps, no /clock
    assert sim.status == dc.FAIL
    assert dc.check_clock('js', arrivals - 0.4, arrivals, wall_tolerance=0.5).status == dc.PASS


# -- joints ---------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def urdf():
    return dc.urdf_joints(iiwa_urdf_path())


def test_urdf_joints_reads_the_iiwa_limits(urdf):
    assert list(urdf) == JOINTS
    for name, limit in zip(JOINTS, IIWA_JOINT_LIMITS):
        assert urdf[name].upper == pytest.approx(limit) and urdf[name].lower == -urdf[name].upper
        assert urdf[name].effort == 300.0


def test_urdf_continuous_joints_have_no_position_limits():
    from robolab_ros.robots import pybullet_data_path
    car = dc.urdf_joints(f'{pybullet_data_path()}/racecar/racecar.urdf')
    wheel = car['left_rear_wheel_joint']
    assert wheel.type == 'continuous' and wheel.lower == -math.inf and wheel.effort == 10.0
    assert car['left_steering_hinge_joint'].upper == 1.0


def test_joint_names_and_order(urdf):
    good = [tuple(JOINTS)] * 5
    assert dc.check_joint_names('js', good, JOINTS, urdf).status == dc.PASS
    assert dc.check_joint_order('js', JOINTS, JOINTS).status == dc.PASS
    reverse = JOINTS[::-1]
    assert dc.check_joint_names('js', [tuple(reverse)], JOINTS, urdf).status == dc.PASS
    r = dc.check_joint_order('js', reverse, JOINTS)
    assert r.status == dc.FAIL and 'position 0 is lbr_iiwa_joint_7' in r.figure
    r = dc.check_joint_names('js', [tuple(JOINTS[:6])], JOINTS, urdf)
    assert r.status == dc.FAIL and 'missing' in r.reason
    r = dc.check_joint_names('js', [tuple(JOINTS[:6]) + ('gripper',)], JOINTS, urdf)
    assert r.status == dc.FAIL and "['gripper'] are not movable joints" in r.reason
    r = dc.check_joint_names('js', [tuple(JOINTS), tuple(reverse)], JOINTS, urdf)
    assert r.status == dc.FAIL and '2 different name lists' in r.figure
    assert dc.check_joint_order('js', JOINTS[:6], JOINTS).status == dc.SKIP


def test_arrays_lengths_and_finiteness():
    assert dc.check_arrays('js', [(7, 7)] * 3, 7, [True] * 3).status == dc.PASS
    assert dc.check_arrays('js', [(7, 7), (7, 0)], 7, [True] * 2).status == dc.FAIL
    assert dc.check_arrays('js', [(7, 7)] * 2, 7, [True, False]).status == dc.FAIL


def test_position_limits(urdf):
    q = np.tile(np.array([0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]), (10, 1))
    r = dc.check_position_limits('js', JOINTS, q, urdf)
    assert r.status == dc.PASS and r.value == pytest.approx(2.0944 - 1.3, abs=1e-3)
    q[4, 3] = -2.2
    r = dc.check_position_limits('js', JOINTS, q, urdf)
    assert r.status == dc.FAIL and 'lbr_iiwa_joint_4' in r.figure and 'below' in r.figure


def motion(n=1500, rate=500.0):
    """A smooth joint motion and its exact velocity (rad, rad/s), 7 joints."""
    t = 5.0 + np.arange(n) / rate
    w = np.linspace(1.0, 3.0, 7)
    q = 0.3 * np.sin(w * t[:, None])
    v = 0.3 * w * np.cos(w * t[:, None])
    return t, q, v


def test_velocity_consistent_with_position_differences():
    t, q, v = motion()
    r = dc.check_velocity_consistency('js', JOINTS, t, q, v)
    assert r.status == dc.PASS and r.value == 0.0
    # a velocity lagging by one period (a filtering driver) still passes
    assert dc.check_velocity_consistency('js', JOINTS, t[1:], q[1:], v[:-1]).status == dc.PASS
    # lost samples: dt from the stamps, still consistent
    keep = np.ones(t.size, bool)
    keep[::7] = False
    assert dc.check_velocity_consistency('js', JOINTS, t[keep], q[keep],
                                         v[keep]).status == dc.PASS


@pytest.mark.parametrize('fault', ['degrees', 'zeros', 'sign'])
def test_velocity_faults_fail(fault):
    t, q, v = motion()
    bad = {'degrees': np.degrees(v), 'zeros': np.zeros_like(v), 'sign': -v}[fault]
    r = dc.check_velocity_consistency('js', JOINTS, t, q, bad)
    assert r.status == dc.FAIL and r.value > 0.5


def test_velocity_of_a_wrapping_continuous_joint():
    t = np.arange(1000) / 100.0
    v = np.full((t.size, 1), 30.0)
    q = np.angle(np.exp(1j * 30.0 * t))[:, None]         # wraps at +-pi every 0.21 s
    assert dc.check_velocity_consistency('w', ['wheel'], t, q, v, continuous=['wheel']
                                         ).status == dc.PASS
    assert dc.check_velocity_consistency('w', ['wheel'], t, q, v).status == dc.FAIL


def test_efforts(urdf):
    e = np.full((5, 7), 10.0)
    assert dc.check_efforts('js', JOINTS, [7] * 5, e, urdf).status == dc.PASS
    r = dc.check_efforts('js', JOINTS, [7, 7, 0, 7, 7], e[:4], urdf)
    assert r.status == dc.FAIL and 'without 7 efforts' in r.figure
    e[2, 1] = 301.0
    r = dc.check_efforts('js', JOINTS, [7] * 5, e, urdf)
    assert r.status == dc.FAIL and 'lbr_iiwa_joint_2' in r.figure
    e[2, 1] = np.nan
    assert dc.check_efforts('js', JOINTS, [7] * 5, e, urdf).status == dc.FAIL


# -- odometry ---------------------------------------------------------------------------------

def test_odom_frames():
    assert dc.check_odom_frames('odom', [('odom', 'base_link')] * 3).status == dc.PASS
    r = dc.check_odom_frames('odom', [('map', 'base_link')])
    assert r.status == dc.FAIL and "'map'" in r.figure


def circle(n=500, rate=100.0, v=1.0, w=0.5):
    """A car on a circle: poses and the body-frame twist of its base_link."""
    t = np.arange(n) / rate
    yaw = w * t
    x, y = v / w * np.sin(yaw), v / w * (1 - np.cos(yaw))
    return t, x, y, yaw, np.full(n, v), np.zeros(n), np.full(n, w)


def test_odom_twist_consistent_with_poses():
    t, x, y, yaw, vx, vy, wz = circle()
    r = dc.check_odom_twist('odom', t, x, y, yaw, vx, vy, wz)
    assert r.status == dc.PASS, r
    # the twist in the odom frame instead of base_link: wrong as soon as the heading turns
    world_vx, world_vy = vx * np.cos(yaw), vx * np.sin(yaw)
    r = dc.check_odom_twist('odom', t, x, y, yaw, world_vx, world_vy, wz)
    assert r.status == dc.FAIL
    r = dc.check_odom_twist('odom', t, x, y, yaw, vx, vy, -wz)
    assert r.status == dc.FAIL and 'angular.z' in r.figure


# -- active -----------------------------------------------------------------------------------

def test_still_and_keeps_publishing():
    a = 100.0 + np.arange(600) / 500.0            # arrivals, wall s
    t = a - 95.0                                  # stamps
    q = np.zeros((600, 7))
    r = dc.check_still('hold', a, t, q, 100.2, 101.0, q_ref=np.zeros(7), period=0.002)
    assert r.status == dc.PASS
    q[400:, 6] = 0.0015                            # moved 1.5 mrad
    r = dc.check_still('hold', a, t, q, 100.2, 101.0, q_ref=np.zeros(7), period=0.002)
    assert r.status == dc.FAIL and r.value == pytest.approx(0.0015)
    # a driver that stops publishing in the window (a crash on a bad command)
    q[:] = 0.0
    cut = a < 100.5
    r = dc.check_still('nan', a[cut], t[cut], q[cut], 100.2, 100.6, period=0.002)
    assert r.status == dc.FAIL and 'keeps publishing' in r.reason
    # a stall of 0.6 s in the stamps
    gap = (a < 100.4) | (a > 101.0)
    r = dc.check_still('nan', a[gap], t[gap], q[gap], 100.2, 100.8, period=0.002)
    assert r.status == dc.FAIL and 'longest stamp gap 604.0 ms' in r.figure
    # per-column tolerances (a vehicle: m, m, rad)
    pose = np.zeros((600, 3))
    pose[:, 2] = 0.0015
    r = dc.check_still('hold', a, t, pose, 100.0, 101.0, q_ref=np.zeros(3), tol=(1e-3, 1e-3, 2e-3))
    assert r.status == dc.PASS


def test_timeout_hold_and_the_time_at_rest():
    t = np.arange(2000) / 500.0                   # 4 s of graph time
    t_last = 1.0
    # a velocity-commanded joint: keeps 0.05 rad/s for the 0.5 s timeout, then holds
    stop = t_last + 0.5
    q = (0.05 * np.clip(t, None, stop))[:, None]
    r = dc.check_timeout_hold('timeout', t, q, t_last, 0.5, 0.002)
    assert r.status == dc.PASS
    assert 'at rest 0.482 s after' in r.figure      # within 1 mrad of the final hold
    assert dc.stop_time(t, q, t_last) == pytest.approx(stop - 0.02, abs=0.003)
    # no hold: it keeps moving
    r = dc.check_timeout_hold('timeout', t, (0.05 * t)[:, None], t_last, 0.5, 0.002)
    assert r.status == dc.FAIL and 'never came to rest' in r.figure
    # a hold that comes 0.2 s late fails; a braking allowance covers a slow stop
    late = (0.05 * np.clip(t, None, stop + 0.2))[:, None]
    assert dc.check_timeout_hold('timeout', t, late, t_last, 0.5, 0.002).status == dc.FAIL
    assert dc.check_timeout_hold('timeout', t, late, t_last, 0.5, 0.002,
                                 settle=0.3).status == dc.PASS
    # no messages after the deadline
    early = t < 1.4
    assert dc.check_timeout_hold('timeout', t[early], q[early], t_last, 0.5,
                                 0.002).status == dc.FAIL


def test_results_print_and_serialise():
    results = [dc.Result('a.rate', dc.PASS, '500 Hz', 'ok', 500.0),
               dc.Result('b.clock', dc.FAIL, 'off', 'bad', float('nan'))]
    text = dc.format_results(results)
    assert text.splitlines()[1].startswith('FAIL  b.clock')
    assert dc.failed(results) == ['b.clock']
    assert results[1].as_dict()['value'] is None


def test_velocity_as_the_mean_over_the_last_period_passes():
    """Encoder odometry reports the displacement of the period that ends at the sample (as
    diff_drive_controller does): a step in speed is exact in that convention, not in the
    mean of the two ends."""
    t = np.arange(200) / 100.0
    v = np.where(t >= 1.0, 0.2, 0.0)
    x = np.concatenate([[0.0], np.cumsum(v[1:] * np.diff(t))])
    zeros = np.zeros_like(t)
    r = dc.check_odom_twist('odom', t, x, zeros, zeros, v, zeros, zeros)
    assert r.status == dc.PASS and r.value == 0.0
    late = np.roll(v, 3)        # a twist three periods late is neither
    assert dc.check_odom_twist('odom', t, x, zeros, zeros, late, zeros, zeros).value > 0


def test_velocity_check_survives_the_stamp_jitter_of_a_wall_clock_driver():
    """A driver that stamps each state up to 0.8 ms away from when it read the joints (a
    2 ms loop on a loaded machine): over one period that is a 40 % error in dq/dt, over the
    check's window of ten periods 8 % at most."""
    t, q, v = motion()
    rng = np.random.default_rng(1)
    stamped = t + rng.uniform(-0.8e-3, 0.8e-3, t.size)
    stamped.sort()
    r = dc.check_velocity_consistency('js', JOINTS, stamped, q, v)
    assert r.status == dc.PASS, r
    assert dc.check_velocity_consistency('js', JOINTS, stamped, q, 0.5 * v).status == dc.FAIL
