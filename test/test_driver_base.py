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
    with pytest.raises(LaunchError, match='vehicle_plant has no mock'):
        node_module('vehicle_plant', mock=True)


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
