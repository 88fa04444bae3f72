"""The driver base's rules without DDS (robolab_ros/ros/driver.py CommandGuard) and the mock
arm's ideal integration (sim_nodes/mock_plant.py MockArm), against closed forms."""

import numpy as np
import pytest

from robolab_ros.errors import InputError
from robolab_ros.ros.driver import CommandGuard
from sim_nodes.mock_plant import MockArm


def test_guard_drops_bad_commands_and_keeps_time_of_the_last_valid_one():
    g = CommandGuard(3, timeout=0.5, now=0.0)
    assert g.holding and not g.timed_out(10.0)           # held from the start: no timeout
    np.testing.assert_array_equal(g.check([1, 2, 3], 1.0), [1.0, 2.0, 3.0])
    assert not g.holding
    assert g.check([1, 2], 1.1) is None and 'size of input data (2)' in g.reason
    assert g.check([1, float('nan'), 3], 1.2) is None and 'non-finite' in g.reason
    assert g.check([1, 2, 3, 4], 1.3) is None
    assert not g.timed_out(1.5)                          # 0.5 s since the last valid one
    assert g.timed_out(1.51) and g.holding               # once
    assert not g.timed_out(2.0)
    g.check([0, 0, 0], 3.0)
    assert not g.holding and g.timed_out(3.6)


def arm(interface, q0=(0.0, 0.5), lower=(-1.0, -1.0), upper=(1.0, 1.0), vmax=(2.0, 2.0)):
    return MockArm(q0, lower, upper, vmax, interface)


def test_position_mock_is_where_the_command_puts_it_within_the_limits():
    a = arm('position')
    a.step(0.002)
    np.testing.assert_array_equal(a.q, [0.0, 0.5])       # no command yet: stays
    a.command = np.array([0.2, 3.0])
    a.step(0.002)
    np.testing.assert_allclose(a.q, [0.2, 1.0])          # clipped to the upper limit
    np.testing.assert_allclose(a.qd, [0.2 / 0.002, 0.5 / 0.002])


def test_velocity_mock_integrates_and_stops_at_the_limit():
    a = arm('velocity')
    a.command = np.array([0.5, 5.0])                     # joint 2 beyond its 2 rad/s
    for _ in range(200):
        a.step(0.002)
    np.testing.assert_allclose(a.q[0], 0.2, rtol=1e-12)  # 0.5 rad/s x 0.4 s
    assert a.q[1] == 1.0 and a.qd[1] == 0.0               # 2 rad/s until the limit, then 0
    a.command = None                                     # hold: no motion
    q = a.q.copy()
    a.step(0.002)
    np.testing.assert_array_equal(a.q, q)


def test_effort_mock_is_refused_with_one_clear_error():
    with pytest.raises(InputError, match="command_interface.*'effort'.*dynamics"):
        arm('effort')


class Diag:
    def __init__(self):
        self.counts = {}

    def add(self, key, n=1):
        self.counts[key] = self.counts.get(key, 0) + n


class Log:
    def __init__(self):
        self.lines = []

    def warn(self, text):
        self.lines.append(text)


def test_input_gaps_count_lost_states_not_the_jitter_of_wall_stamps():
    from robolab_ros.ros.diagnostics import InputGaps
    rng = np.random.default_rng(3)
    # a driver stamping 500 Hz with its wall clock: each stamp up to 1 ms (half a period) late
    stamps = np.arange(2000) * 0.002 + rng.uniform(0.0, 0.001, 2000)
    lost = set(rng.choice(np.arange(200, 2000), 100, replace=False))   # 100 states lost
    kept = [t for i, t in enumerate(stamps) if i not in lost]
    gaps = InputGaps(Diag(), Log())
    total = sum(gaps.update(b - a) for a, b in zip(kept[:-1], kept[1:]))
    assert gaps.period == pytest.approx(0.002, abs=3e-4)
    # each lost state is one interval of about two periods (give or take 1 ms of jitter:
    # some read as 1.15 periods, on time) -- never more than were lost
    assert 60 <= total <= 100
    # the same stream without jitter counts exactly the lost ones
    exact = [i * 0.002 for i in range(2000) if i not in lost]
    gaps = InputGaps(Diag(), Log())
    assert sum(gaps.update(b - a) for a, b in zip(exact[:-1], exact[1:])) == 100


def test_plant_mock_only_where_a_mock_exists():
    from robolab_ros.launch.graph import LaunchError, node_module
    assert node_module('manipulator_plant', mock=True) == 'sim_nodes.mock_plant'
    assert node_module('manipulator_plant') == 'sim_nodes.manipulator_plant'
    assert node_module('vehicle_plant', mock=True) == 'sim_nodes.mock_plant'
    with pytest.raises(LaunchError, match='diff_drive_plant has no mock'):
        node_module('diff_drive_plant', mock=True)


def test_input_gap_pauses_by_the_gap_less_one_period_and_steps_the_law_one_period():
    from robolab_ros.ros.diagnostics import InputGaps
    log = Log()
    gaps = InputGaps(Diag(), log)
    for _ in range(100):
        gaps.update(0.002)
        assert gaps.gap(0.002, 0.25) == (0.0, 0.002)
    assert gaps.gap(0.2, 0.25) == (0.0, 0.2)            # late, but within max_input_gap
    pause, dt = gaps.gap(2.016, 0.25)                    # a 2 s cut link
    assert pause == pytest.approx(2.014) and dt == pytest.approx(0.002)
    assert len(log.lines) == 1 and 'no joint states for 2.016 s' in log.lines[0]


def test_absent_subscribers_by_name_prefix_and_hidden_helper():
    from robolab_ros.ros.driver import absent_subscribers
    present = ['joint_controller', '_trajectory_generator_latest', 'robolab_bag_recorder_123']
    wanted = ['joint_controller', 'trajectory_generator', 'robolab_bag_recorder_*',
              'endpoint_controller', '']
    assert absent_subscribers(present, wanted) == ['endpoint_controller']


# -- the car: VehicleDriver's reference rule, the mock car's kinematic bicycle ------------------

def test_bicycle_reference_to_speed_and_steering_clipped_with_a_note():
    from robolab_ros.ros.driver import bicycle_command
    L = 0.325
    # R = 2 m at 1 m/s: omega = 0.5 rad/s, delta = atan(L / R)
    speed, steer, notes = bicycle_command(1.0, 0.5, 0.0, L, 5.0, 0.6)
    assert speed == 1.0 and steer == pytest.approx(np.arctan(L / 2.0), abs=1e-15)
    assert not notes
    # backwards on the same circle: the yaw rate flips with the speed, the steering does not
    assert bicycle_command(-1.0, -0.5, 0.0, L, 5.0, 0.6)[1] == pytest.approx(steer, abs=1e-15)
    # at a standstill the yaw rate says nothing: the last steering stays
    assert bicycle_command(0.0, 0.3, 0.123, L, 5.0, 0.6)[:2] == (0.0, 0.123)
    speed, steer, notes = bicycle_command(7.0, 20.0, 0.0, L, 5.0, 0.6)
    assert (speed, steer) == (5.0, 0.6)
    assert '7.000 m/s clipped to +-5.0 m/s' in notes['speed']
    assert 'clipped to +-0.6 rad' in notes['steer']
    assert bicycle_command(1.0, -20.0, 0.0, L, 5.0, 0.6)[1] == -0.6


def test_an_implausible_reference_is_refused_naming_the_field():
    """Ten times a limit is a corrupt or mis-scaled message, not an eager controller: refused
    (the caller keeps the last valid reference), where 2x is clipped as before."""
    from robolab_ros.errors import InputError
    from robolab_ros.ros.driver import bicycle_command
    L = 0.325
    assert bicycle_command(10.0, 0.0, 0.0, L, 5.0, 0.6)[0] == 5.0     # clipped
    for u in (1e300, -1e300, 50.01, 5000.0):                          # mm/s sent as m/s
        with pytest.raises(InputError, match=r'linear\.x = .* beyond 10 x the limit'):
            bicycle_command(u, 0.0, 0.0, L, 5.0, 0.6)
    # a yaw rate asking tan(delta) ten times tan(max_steer) at 1 m/s: omega > 10 tan(0.6) / L
    limit = np.tan(0.6) / L
    assert bicycle_command(1.0, 9.9 * limit, 0.0, L, 5.0, 0.6)[1] == 0.6
    with pytest.raises(InputError, match=r'angular\.z = .* rad/s at linear\.x = 1\.000 m/s'):
        bicycle_command(1.0, 10.1 * limit, 0.0, L, 5.0, 0.6)
    # standing still, the yaw rate says nothing and is not judged
    assert bicycle_command(0.0, 1e300, 0.1, L, 5.0, 0.6)[:2] == (0.0, 0.1)


def car(**kw):
    from sim_nodes.mock_plant import MockCar
    args = dict(pose=(0.0, 0.0, 0.0), wheelbase=0.325, track=0.2, rear_track=0.2,
                wheel_radius=0.05, brake_deceleration=5.0)
    args.update(kw)
    return MockCar(**args)


def test_mock_car_drives_the_circle_of_its_steering():
    c = car()
    delta, v, dt = 0.3, 1.5, 0.01
    R = 0.325 / np.tan(delta)                      # rear-axle circle, centre (0, R)
    c.command = (v, delta)
    for _ in range(300):
        c.step(dt)
    theta = v * 3.0 / R                            # heading turned after 3 s
    np.testing.assert_allclose(c.pose(), [R * np.sin(theta), R * (1 - np.cos(theta)), theta],
                               atol=1e-12)
    np.testing.assert_allclose(c.twist, [v, 0.0, v / R], rtol=1e-12)
    q, qd = c.joints()
    # hinges at the Ackermann angles: each steered wheel perpendicular to its radius
    np.testing.assert_allclose(q[:2], [np.arctan(0.325 / (R - 0.1)),
                                       np.arctan(0.325 / (R + 0.1))], atol=1e-12)
    # each wheel rolled the length of its own arc: rear R -+ B/2, front hypot(R -+ B/2, L)
    arcs = theta * np.array([R - 0.1, R + 0.1, np.hypot(R - 0.1, 0.325),
                             np.hypot(R + 0.1, 0.325)])
    np.testing.assert_allclose(q[2:], arcs / 0.05, rtol=1e-12)
    np.testing.assert_allclose(qd[2:], arcs / 3.0 / 0.05, rtol=1e-12)


def test_mock_car_brakes_to_a_stop_at_its_deceleration():
    c = car(pose=(1.0, 2.0, np.pi / 2))
    c.command = (2.0, 0.0)
    c.step(0.01)
    c.command = None                               # braking: 2 m/s at 5 m/s^2 -> 0.4 s
    y0 = c.y
    for _ in range(37):                            # 0.37 s: not stopped yet
        c.step(0.01)
    assert c.speed == pytest.approx(2.0 - 5.0 * 0.37, abs=1e-12)
    for _ in range(20):                            # the stop falls inside a period
        c.step(0.013)
    assert c.speed == 0.0 and c.twist == (0.0, 0.0, 0.0)
    # straight along +y, v0^2 / (2 a) = 0.4 m
    assert c.y - y0 == pytest.approx(0.4, abs=1e-12) and c.x == pytest.approx(1.0, abs=1e-12)


def test_mock_car_geometry_from_the_racecar_urdf():
    from robolab_ros.ros.params import ParameterError
    from robolab_ros.robots import pybullet_data_path
    from sim_nodes.mock_plant import vehicle_geometry
    from sim_nodes.parameters import VEHICLE_PLANT
    import os
    urdf = os.path.join(pybullet_data_path(), 'racecar', 'racecar.urdf')
    steering, drive = (VEHICLE_PLANT[k].default for k in ('steering_joints', 'drive_joints'))
    # the racecar of DESIGN.md: L = 0.325 m, track 0.2 m
    assert vehicle_geometry(urdf, steering, drive) == pytest.approx((0.325, 0.2, 0.2))
    with pytest.raises(ParameterError, match="'drive_joints'.*expected 2 joints"):
        vehicle_geometry(urdf, steering, ['left_rear_wheel_joint', 'no_such_joint'])
    with pytest.raises(ParameterError, match='front-steered'):
        vehicle_geometry(urdf, drive, steering)


def test_mock_lead_vehicle_headway_ahead_and_the_blocked_window():
    from sim_nodes.mock_plant import LeadVehicle
    x = np.linspace(0.0, 10.0, 201)
    lead = LeadVehicle(True, 1.0, 3.0, 6.5)
    assert lead.sense(0.0, 0.0, 0.0) == (True, None)           # no plan yet
    lead.set_plan(x, np.zeros_like(x), np.zeros_like(x))
    visible, point = lead.sense(1.0, 0.2, 0.0)
    assert visible and point == pytest.approx((1.0, -0.2), abs=1e-9)
    seen = [lead.sense(xi, 0.1, 0.2) for xi in np.arange(1.1, 8.0, 0.1)]   # drive along
    hidden = [xi for xi, (v, _) in zip(np.arange(1.1, 8.0, 0.1), seen) if not v]
    assert min(hidden) == pytest.approx(3.0) and max(hidden) == pytest.approx(6.4)
    # in base_link, yawed 0.2 rad left of the path: the lead 1 m ahead on the path
    c, s = np.cos(0.2), np.sin(0.2)
    assert seen[-1][1] == pytest.approx((c * 1.0 - s * 0.1, -s * 1.0 - c * 0.1), abs=1e-9)
    assert LeadVehicle(False, 1.0, 3.0, 6.5).sense(4.0, 0.0, 0.0) == (True, None)


def test_the_mock_is_picked_by_its_node_name():
    from sim_nodes.mock_plant import mocked_node
    assert mocked_node(['x', '--ros-args', '-r', '__node:=vehicle_plant']) == 'vehicle_plant'
    assert mocked_node(['x', '--ros-args', '--params-file', 'p.yaml']) == 'manipulator_plant'
