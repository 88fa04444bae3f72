"""Trajectory execution like joint_trajectory_controller: rejection rules, interpolation
(linear / cubic / quintic by the fields present), start time, hold after the end, path and
goal tolerances, goal_time. References: the profiles' own polynomials (a quintic sampled at
its points is reproduced exactly), closed forms, finite differences.
"""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.execution import (ACCEPTED, GOAL_TIME_EXCEEDED,
                                                PATH_TOLERANCE_VIOLATED, SUCCEEDED,
                                                RawTrajectory, Tolerances, TrajectoryExecutor,
                                                TrajectoryRejected, evaluate_segment,
                                                interpolation_order, segment_coefficients,
                                                validate_trajectory)
from robolab_ros.trajectories.profiles import (QuinticProfile, cubic_coefficients,
                                               quintic_coefficients)

J = ('a', 'b', 'c')
HOLD = np.array([0.1, 0.2, 0.3])


def raw(points, names=J, stamp=0.0):
    return RawTrajectory(tuple(names), stamp, points)


def ok(points, names=J, stamp=0.0, now=10.0, **kw):
    return validate_trajectory(raw(points, names, stamp), joints=J, now=now, hold=HOLD, **kw)


def rejected(points, match, names=J, stamp=0.0, now=10.0, **kw):
    with pytest.raises(TrajectoryRejected, match=match):
        ok(points, names, stamp, now, **kw)


P1 = (1.0, [1.0, 2.0, 3.0], [], [])


# --------------------------------------------------------------------------- rejection rules

def test_accepts_a_plain_trajectory_in_controller_order():
    tr = ok([(0.5, [3.0, 1.0, 2.0], [], []), (1.0, [4.0, 2.0, 3.0], [0, 0, 0], [])],
            names=('c', 'a', 'b'))
    np.testing.assert_array_equal(tr.q, [[1.0, 2.0, 3.0], [2.0, 3.0, 4.0]])
    assert tr.has_qd.tolist() == [False, True] and not tr.has_qdd.any()
    assert tr.duration == 1.0 and tr.start_time == 0.0


def test_rejects_empty_and_unknown_and_duplicate_names():
    rejected([P1], 'Empty joint names', names=())
    rejected([P1], "Incoming joint x doesn't match", names=('a', 'b', 'x'))
    rejected([(1.0, [1, 2, 3], [], [])], 'more than once', names=('a', 'a', 'b'))


def test_missing_joints_rejected_unless_partial_goals_allowed_then_filled_with_hold():
    pts = [(1.0, [5.0, 6.0], [0.5, 0.5], [1.0, 1.0])]
    rejected(pts, r"missing \['b'\]", names=('c', 'a'))
    tr = ok(pts, names=('c', 'a'), allow_partial_joints_goal=True,
            allow_nonzero_velocity_at_trajectory_end=True)
    np.testing.assert_array_equal(tr.q[0], [6.0, HOLD[1], 5.0])       # b keeps the hold
    np.testing.assert_array_equal(tr.qd[0], [0.5, 0.0, 0.5])
    np.testing.assert_array_equal(tr.qdd[0], [1.0, 0.0, 1.0])


def test_rejects_no_points():
    rejected([], 'Empty trajectory')


def test_rejects_a_stamped_trajectory_that_ends_in_the_past_only():
    pts = [(0.5, [1, 2, 3], [], []), (2.0, [1, 2, 3], [], [])]
    rejected(pts, r'ends in the past \(9.500000 < now 10.000000\)', stamp=7.5, now=10.0)
    assert ok(pts, stamp=8.5, now=10.0).start_time == 8.5       # ends at 10.5: accepted
    assert ok(pts, stamp=0.0, now=1e6).start_time == 0.0        # stamp 0: "start now"


@pytest.mark.parametrize('times', [(1.0, 1.0), (1.0, 0.5), (0.0, 0.0)])
def test_rejects_time_from_start_not_strictly_increasing(times):
    pts = [(times[0], [1, 2, 3], [], []), (times[1], [1, 2, 3], [], [])]
    rejected(pts, 'Time between points 0 and 1 is not strictly increasing')


def test_rejects_a_negative_time_from_start():
    rejected([(-0.1, [1, 2, 3], [], [])], 'negative')


@pytest.mark.parametrize('point, field', [
    ((1.0, [1, 2], [], []), 'positions'),
    ((1.0, [1, 2, 3], [0, 0], []), 'velocities'),
    ((1.0, [1, 2, 3], [0, 0, 0], [0, 0, 0, 0]), 'accelerations'),
])
def test_rejects_field_sizes_that_do_not_match_the_names(point, field):
    rejected([point], rf'Mismatch between joint_names \(3\) and {field}')


@pytest.mark.parametrize('point, field', [
    ((1.0, [1, np.nan, 3], [], []), r'positions\[1\] \(b\) is nan'),
    ((1.0, [1, 2, 3], [0, 0, np.inf], []), r'velocities\[2\] \(c\) is inf'),
    ((1.0, [1, 2, 3], [0, 0, 0], [-np.inf, 0, 0]), r'accelerations\[0\] \(a\) is -inf'),
])
def test_rejects_nan_and_inf(point, field):
    rejected([point], field)


def test_rejects_effort_and_non_finite_times():
    rejected([(1.0, [1, 2, 3], [], [], [1, 1, 1])], 'effort')
    rejected([(float('nan'), [1, 2, 3], [], [])], 'time_from_start must be finite')


def test_moving_last_point_rejected_unless_allowed():
    pts = [(1.0, [1, 2, 3], [0.0, 0.1, 0.0], [])]
    rejected(pts, 'Velocity of last trajectory point of joint b is not zero: 0.1')
    assert ok(pts, allow_nonzero_velocity_at_trajectory_end=True).qd[0, 1] == 0.1


def test_rejects_positions_outside_the_limits_when_given():
    rejected([(1.0, [1, 2, 3.5], [], [])], r'joint c = 3.5 rad is outside its limits \[-3, 3\]',
             lower=[-3] * 3, upper=[3] * 3)


# --------------------------------------------------------------------------- interpolation

def test_interpolation_order_follows_the_fields_both_points_carry():
    assert interpolation_order(False, False, True, True) == 1
    assert interpolation_order(True, False, True, True) == 3
    assert interpolation_order(True, True, True, False) == 3
    assert interpolation_order(True, True, True, True) == 5


def test_segment_coefficients_match_the_linear_solve_of_8_10():
    rng = np.random.default_rng(1)
    q0, q1, v0, v1, a0, a1 = rng.normal(size=(6, 4))
    T = 0.7
    c3 = segment_coefficients(q0, q1, T, v0, v1, a0, a1, 3)
    np.testing.assert_allclose(c3[:, :4], cubic_coefficients(q0, q1, T, v0, v1), atol=1e-12)
    assert not c3[:, 4:].any()
    c5 = segment_coefficients(q0, q1, T, v0, v1, a0, a1, 5)
    np.testing.assert_allclose(c5, quintic_coefficients(q0, q1, T, v0, v1, a0, a1), atol=1e-11)
    for c, order in ((c3, 1), (c5, 2)):                       # boundary conditions exact
        for tau, q, v, a in ((0.0, q0, v0, a0), (T, q1, v1, a1)):
            out = evaluate_segment(c, tau)
            np.testing.assert_allclose(out[0], q, atol=1e-12)
            np.testing.assert_allclose(out[1], v, atol=1e-11)
            if order == 2:
                np.testing.assert_allclose(out[2], a, atol=1e-10)
    c1 = segment_coefficients(q0, q1, T, v0, v1, a0, a1, 1)
    np.testing.assert_allclose(evaluate_segment(c1, 0.3)[1], (q1 - q0) / T)


def run(ex, times, q=None, qd=None):
    out = []
    for t in times:
        out.append(ex.update(t, HOLD if q is None else q, np.zeros(3) if qd is None else qd))
    return out


def test_quintic_points_sampled_from_a_quintic_reproduce_it_exactly():
    prof = QuinticProfile([0.0, 1.0, -1.0], [1.0, -0.5, 0.5], 2.0, v0=[0.2, 0, 0],
                          a0=[0, 0.3, 0])
    t_pts = np.array([0.0, 0.4, 1.1, 2.0])
    q, qd, qdd = prof.sample(t_pts)
    traj = ok([(t, q[i], qd[i], qdd[i]) for i, t in enumerate(t_pts)])
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(traj)
    ts = 5.0 + np.linspace(0.0, 2.0, 41)
    samples = run(ex, ts)
    ref = prof.sample(ts - 5.0)
    for k in range(3):
        np.testing.assert_allclose([getattr(s, 'q qd qdd'.split()[k]) for s in samples],
                                   ref[k], atol=1e-10)


def test_cubic_interpolation_is_velocity_continuous_and_linear_is_not():
    pts_v = [(0.0, [0, 0, 0], [0, 0, 0], []), (1.0, [1, 2, 3], [1, 1, 1], []),
             (2.0, [0, 0, 0], [0, 0, 0], [])]
    pts_p = [(t, q, [], []) for t, q, _, _ in pts_v]
    for pts, continuous in ((pts_v, True), (pts_p, False)):
        ex = TrajectoryExecutor(3)
        ex.set_trajectory(ok(pts))
        before, after = run(ex, [0.0, 1.0 - 1e-7, 1.0 + 1e-7])[1:]
        np.testing.assert_allclose(before.q, after.q, atol=1e-5)      # positions continuous
        jump = np.abs(before.qd - after.qd).max()
        assert (jump < 1e-4) if continuous else (jump > 1.0)


def test_velocity_is_the_derivative_of_position_in_every_segment():
    pts = [(0.3, [1, 2, 3], [0.5, 0, -0.5], [1, 0, 0]),
           (0.8, [0, 0, 0], [0, 0, 0], [0, 0, 0])]
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(ok(pts))
    ex.update(0.0, HOLD, np.array([0.2, 0.0, 0.0]))
    h = 1e-6
    for t in (0.1, 0.5, 0.7):
        qp, qm, mid = ex.sample(t + h), ex.sample(t - h), ex.sample(t)
        np.testing.assert_allclose((qp[0] - qm[0]) / (2 * h), mid[1], atol=1e-6)
        np.testing.assert_allclose((qp[1] - qm[1]) / (2 * h), mid[2], atol=1e-4)


# --------------------------------------------------------------------------- timing

def test_interpolates_from_the_measured_state_to_the_first_point():
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(ok([(1.0, [1, 1, 1], [0, 0, 0], [])]))
    q_meas, qd_meas = np.array([0.0, 0.5, 1.0]), np.array([0.3, 0.0, -0.2])
    s0 = ex.update(4.0, q_meas, qd_meas)
    assert s0.event == ACCEPTED
    np.testing.assert_allclose(s0.q, q_meas)          # starts where the arm is ...
    np.testing.assert_allclose(s0.qd, qd_meas)        # ... moving as it moves (cubic)
    s1 = ex.update(5.0, q_meas, qd_meas)
    np.testing.assert_allclose(s1.q, [1, 1, 1])
    assert not s1.before_last_point


def test_open_loop_control_starts_from_the_last_desired_state():
    ex = TrajectoryExecutor(3, open_loop_control=True)
    ex.update(0.0, HOLD, np.zeros(3))                  # holds HOLD
    ex.set_trajectory(ok([(1.0, [1, 1, 1], [0, 0, 0], [])]))
    s = ex.update(0.1, HOLD + 0.05, np.ones(3))
    np.testing.assert_allclose(s.q, HOLD)
    np.testing.assert_allclose(s.qd, 0.0)


def test_first_point_at_time_zero_is_taken_at_once():
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(ok([(0.0, [1, 2, 3], [], [])]))
    s = ex.update(3.0, HOLD, np.zeros(3))
    np.testing.assert_allclose(s.q, [1, 2, 3])
    np.testing.assert_allclose(s.qd, 0.0)


def test_a_stamp_in_the_past_skips_the_elapsed_part():
    prof = QuinticProfile([0.0] * 3, [1.0, 2.0, 3.0], 2.0)
    t_pts = np.linspace(0, 2, 11)
    q, qd, qdd = prof.sample(t_pts)
    traj = ok([(t, q[i], qd[i], qdd[i]) for i, t in enumerate(t_pts)], stamp=9.5, now=10.0)
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(traj)
    s = ex.update(10.0, HOLD, np.zeros(3))
    np.testing.assert_allclose(s.q, prof.sample(0.5)[0], atol=1e-12)


def test_a_future_stamp_waits_and_the_current_trajectory_goes_on():
    first = ok([(0.0, [0, 0, 0], [0, 0, 0], [0, 0, 0]), (2.0, [2, 2, 2], [0, 0, 0], [0, 0, 0])])
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(first)
    ex.update(0.0, HOLD, np.zeros(3))
    second = ok([(0.0, [5, 5, 5], [0, 0, 0], []), (1.0, [6, 6, 6], [0, 0, 0], [])], stamp=1.5,
                now=1.0)
    ex.set_trajectory(second)
    s = ex.update(1.0, HOLD, np.zeros(3))
    assert ex.waiting and s.event is None
    np.testing.assert_allclose(s.q, ex.sample(1.0)[0])       # still the first trajectory
    assert 0.5 < s.q[0] < 1.5
    s = ex.update(1.5, HOLD, np.zeros(3))
    assert s.event == ACCEPTED and not ex.waiting
    np.testing.assert_allclose(s.q, [5, 5, 5])
    # Jazzy's behaviour without deferral: replaced at once, interpolated from the state
    ex2 = TrajectoryExecutor(3, defer_future_start=False)
    ex2.set_trajectory(first)
    ex2.update(0.0, HOLD, np.zeros(3))
    ex2.set_trajectory(second)
    s = ex2.update(1.0, HOLD, np.zeros(3))
    assert s.event == ACCEPTED
    np.testing.assert_allclose(s.q, HOLD)


def test_holds_the_last_point_after_the_end():
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(ok([(0.5, [1, 2, 3], [0, 0, 0], [])]))
    samples = run(ex, [0.0, 0.5, 0.9, 7.0])
    for s in samples[1:]:
        np.testing.assert_allclose(s.q, [1, 2, 3])
        np.testing.assert_allclose(s.qd, 0.0)


def test_holds_the_first_measured_position_without_a_trajectory():
    ex = TrajectoryExecutor(3)
    s = ex.update(0.0, HOLD, np.zeros(3))
    assert not s.active
    s = ex.update(1.0, HOLD + 1.0, np.zeros(3))
    np.testing.assert_allclose(s.q, HOLD)
    np.testing.assert_allclose(s.error, -1.0)


# --------------------------------------------------------------------------- tolerances

def tol(path=0.0, goal=0.0, **kw):
    return Tolerances(np.full(3, path), np.full(3, goal), **kw)


def test_path_tolerance_violation_aborts_and_holds_the_measured_position():
    ex = TrajectoryExecutor(3, tol(path=0.1), joint_names=J)
    ex.set_trajectory(ok([(1.0, [1, 1, 1], [0, 0, 0], [])]))
    ex.update(0.0, HOLD, np.zeros(3))
    stuck = HOLD.copy()
    s = None
    for t in np.arange(0.002, 1.0, 0.002):
        s = ex.update(t, stuck, np.zeros(3))
        if s.event:
            break
    assert s.event == PATH_TOLERANCE_VIOLATED and 'path tolerance' in s.message
    assert 'holding position' in s.message and ' a error' in s.message   # the largest error
    np.testing.assert_allclose(s.q, stuck)
    assert not ex.active
    later = ex.update(1.5, stuck + 0.01, np.zeros(3))
    np.testing.assert_allclose(later.q, stuck)


def test_path_tolerance_is_checked_on_the_first_sample_and_zero_means_off():
    step = ok([(0.0, [1, 1, 1], [], [])])
    ex = TrajectoryExecutor(3, tol(path=0.1))
    ex.set_trajectory(step)
    assert ex.update(0.0, HOLD, np.zeros(3)).event == PATH_TOLERANCE_VIOLATED
    ex = TrajectoryExecutor(3, tol(path=0.0))
    ex.set_trajectory(step)
    s = ex.update(0.0, HOLD, np.zeros(3))
    assert [e for e, _ in s.events] == [ACCEPTED, SUCCEEDED]    # no goal tolerance either


def test_goal_reached_once_within_goal_and_stopped_velocity_tolerances():
    ex = TrajectoryExecutor(3, tol(goal=0.01, stopped_velocity=0.01))
    ex.set_trajectory(ok([(0.5, [1, 1, 1], [0, 0, 0], [])]))
    ex.update(0.0, HOLD, np.zeros(3))
    assert ex.update(0.6, np.array([1.0, 1.0, 1.02]), np.zeros(3)).event is None   # too far
    assert ex.update(0.7, np.ones(3), np.array([0, 0.05, 0])).event is None        # moving
    s = ex.update(0.8, np.ones(3) + 0.005, np.zeros(3))
    assert s.event == SUCCEEDED and '0.300 s after' in s.message
    assert ex.update(0.9, np.ones(3), np.zeros(3)).event is None


def test_goal_time_exceeded_aborts_and_zero_waits_for_ever():
    for goal_time, expect in ((0.2, GOAL_TIME_EXCEEDED), (0.0, None)):
        ex = TrajectoryExecutor(3, tol(goal=0.01, goal_time=goal_time))
        ex.set_trajectory(ok([(0.5, [1, 1, 1], [0, 0, 0], [])]))
        events = [s.event for s in run(ex, np.arange(0.0, 3.0, 0.01))]
        assert events[0] == ACCEPTED
        assert (expect in events) if expect else set(events[1:]) == {None}
    idle = run(TrajectoryExecutor(3, tol(goal=0.01, goal_time=0.2)), [0.0, 5.0])
    assert [x.event for x in idle] == [None, None]          # holding: nothing to time out


def test_a_new_trajectory_replaces_the_active_one():
    ex = TrajectoryExecutor(3)
    ex.set_trajectory(ok([(2.0, [1, 1, 1], [0, 0, 0], [])]))
    ex.update(0.0, HOLD, np.zeros(3))
    ex.set_trajectory(ok([(0.0, [-1, -1, -1], [], [])]))
    s = ex.update(0.5, HOLD, np.zeros(3))
    assert s.events[0][0] == ACCEPTED
    np.testing.assert_allclose(s.q, -1.0)


# --------------------------------------------------------------------------- bad inputs

def test_bad_inputs_raise_errors_that_name_them():
    with pytest.raises(DimensionError, match='hold'):
        validate_trajectory(raw([P1]), joints=J, now=0.0, hold=[0.0, 0.0])
    with pytest.raises(InputError, match='Tolerances.path'):
        Tolerances([-1.0, 0, 0], [0, 0, 0])
    with pytest.raises(DimensionError, match='one per joint'):
        Tolerances([0, 0, 0], [0, 0])
    with pytest.raises(InputError, match='goal_time'):
        Tolerances([0] * 3, [0] * 3, goal_time=-1)
    ex = TrajectoryExecutor(3)
    with pytest.raises(DimensionError, match='q, qd'):
        ex.update(0.0, [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(DimensionError, match='2 joints'):
        ex.set_trajectory(validate_trajectory(raw([(1.0, [1, 2], [], [])], ('a', 'b')),
                                              joints=('a', 'b'), now=0, hold=[0, 0]))


def test_pause_resumes_the_trajectory_where_it_was():
    # the inputs stopped for 2 s mid-motion (a cut link): after pause(2 s) the desired state
    # is the one 2 s earlier on the trajectory's own clock, not its end; the pause shifts
    # the clock only, so every later sample is the unpaused one 2 s later
    traj = ok([(0.5, [0.5, 0.5, 0.5], [], []), (1.0, [1.0, 2.0, 3.0], [0, 0, 0], [])])
    paused, plain = TrajectoryExecutor(3), TrajectoryExecutor(3)
    for ex in (paused, plain):
        ex.update(10.0, HOLD, np.zeros(3))
        ex.set_trajectory(traj)
        ex.update(10.2, HOLD, np.zeros(3))
    paused.pause(2.0)
    for t in (10.3, 10.7, 11.0, 11.5):
        a = paused.update(t + 2.0, HOLD, np.zeros(3))
        b = plain.update(t, HOLD, np.zeros(3))
        np.testing.assert_allclose(a.q, b.q, atol=1e-12)
        np.testing.assert_allclose(a.qd, b.qd, atol=1e-12)
    np.testing.assert_allclose(paused.update(12.3, HOLD, np.zeros(3)).q, [1.0, 2.0, 3.0])


def test_pause_without_a_trajectory_changes_nothing():
    ex = TrajectoryExecutor(3)
    ex.update(0.0, HOLD, np.zeros(3))
    ex.pause(5.0)
    np.testing.assert_array_equal(ex.update(6.0, HOLD, np.zeros(3)).q, HOLD)
