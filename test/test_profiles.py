"""Joint-space profiles (L8): cubic (8.2)-(8.10), quintic, trapezoidal; synchronisation; limit
checks. References: closed forms, finite differences, the notes' example (8.4)-(8.5).
"""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.limits import (JointLimits, LimitViolation, check_limits,
                                             limit_violations)
from robolab_ros.trajectories.profiles import (CubicProfile, PiecewisePolynomial,
                                               QuinticProfile, TrapezoidalProfile, Trajectory,
                                               trapezoidal_minimum_time)


def fd_consistent(p, t, h=1e-6, rtol=1e-5):
    """Central differences of q and qd agree with qd and qdd at interior points ``t``."""
    q_p, qd_p, _ = p.sample(t + h)
    q_m, qd_m, _ = p.sample(t - h)
    _, qd, qdd = p.sample(t)
    scale_v = max(1.0, np.abs(qd).max())
    scale_a = max(1.0, np.abs(qdd).max())
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, atol=rtol * scale_v)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, atol=rtol * scale_a)


def jump_at(p, t, order, eps=1e-9):
    """|derivative(order)(t+) - derivative(order)(t-)| from the sampler."""
    a = p.sample(t + eps)[order]
    b = p.sample(t - eps)[order]
    return np.abs(np.asarray(a) - np.asarray(b))


# --------------------------------------------------------------------------- cubic / quintic

def test_cubic_notes_example_matches_closed_form():
    # (8.4)-(8.5): from rest at 0 to rest at pi/4; (8.10) solved by hand: a2 = 3D/T^2, a3 = -2D/T^3
    T, D = 2.0, np.pi / 4
    p = CubicProfile(0.0, D, T)
    np.testing.assert_allclose(p.alpha, [0.0, 0.0, 3 * D / T ** 2, -2 * D / T ** 3], atol=1e-15)
    t = np.linspace(0, T, 11)
    q, qd, qdd = p.sample(t)
    np.testing.assert_allclose(q, 3 * D * (t / T) ** 2 - 2 * D * (t / T) ** 3, atol=1e-14)
    np.testing.assert_allclose(qd, 6 * D * t / T ** 2 - 6 * D * t ** 2 / T ** 3, atol=1e-14)
    np.testing.assert_allclose(qdd, 6 * D / T ** 2 - 12 * D * t / T ** 3, atol=1e-14)


def test_cubic_boundary_conditions_with_velocities_exact():
    q0, q1 = np.array([0.1, -0.4, 2.0]), np.array([1.2, 0.3, -1.0])
    v0, v1 = np.array([0.5, -0.2, 0.0]), np.array([-0.3, 0.0, 1.5])
    p = CubicProfile(q0, q1, 1.7, v0, v1)
    q, qd, _ = p.sample(0.0)
    np.testing.assert_allclose(q, q0, atol=1e-15)
    np.testing.assert_allclose(qd, v0, atol=1e-15)
    q, qd, _ = p.sample(1.7)
    np.testing.assert_allclose(q, q1, atol=1e-13)
    np.testing.assert_allclose(qd, v1, atol=1e-13)
    fd_consistent(p, np.linspace(0.1, 1.6, 9))
    # jerk of a cubic is constant 6 alpha_3
    np.testing.assert_allclose(p.jerk(np.array([0.2, 1.0]))[0], 6 * p.alpha[:, 3], rtol=1e-12)


def test_quintic_boundary_conditions_exact_and_rest_to_rest_closed_form():
    q0, q1 = np.array([0.0, 1.0]), np.array([2.0, -1.0])
    v0, v1, a0, a1 = [0.3, -0.1], [0.0, 0.4], [1.0, 0.0], [-0.5, 2.0]
    p = QuinticProfile(q0, q1, 2.5, v0, v1, a0, a1)
    for t, q, v, a in ((0.0, q0, v0, a0), (2.5, q1, v1, a1)):
        got = p.sample(t)
        np.testing.assert_allclose(got[0], q, atol=1e-12)
        np.testing.assert_allclose(got[1], v, atol=1e-12)
        np.testing.assert_allclose(got[2], a, atol=1e-12)
    fd_consistent(p, np.linspace(0.1, 2.4, 9))
    # rest to rest: q = D (10 s^3 - 15 s^4 + 6 s^5)
    r = QuinticProfile(0.0, 2.0, 4.0)
    s = np.linspace(0, 1, 21)
    np.testing.assert_allclose(r.sample(4.0 * s)[0],
                               2.0 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5), atol=1e-13)


@pytest.mark.parametrize('cls, v_coef, a_coef, j_coef', [
    (CubicProfile, 1.5, 6.0, 12.0),
    (QuinticProfile, 15.0 / 8.0, 10.0 / np.sqrt(3.0), 60.0),
])
def test_polynomial_from_limits_rest_to_rest_is_minimal(cls, v_coef, a_coef, j_coef):
    # peak velocity v_coef D/T, acceleration a_coef D/T^2, jerk j_coef D/T^3 (closed forms)
    q0, q1 = np.array([0.0, 0.5, 1.0]), np.array([1.0, -1.5, 1.2])
    v, a, j = 1.0, np.array([2.0, 2.0, 0.5]), 20.0
    p = cls.from_limits(q0, q1, v, a, j_max=j)
    D = np.abs(q1 - q0)
    T_ref = np.max([v_coef * D / v, np.sqrt(a_coef * D / a), np.cbrt(j_coef * D / j)])
    assert p.duration == pytest.approx(T_ref, rel=1e-12)
    lim = JointLimits(velocity=v, acceleration=a, jerk=j)
    check_limits(p.sampled(1e-3), lim)
    # the binding limit is met: some joint reaches a limit
    tr = p.sampled(1e-4)
    ratio = max(np.abs(tr.qd).max(axis=0).max() / v,
                (np.abs(tr.qdd).max(axis=0) / a).max(), np.abs(tr.qddd).max() / j)
    assert ratio == pytest.approx(1.0, abs=1e-6)


def test_quintic_from_limits_with_boundary_velocity_is_feasible_and_tight():
    q0, q1 = np.array([0.0, 0.2]), np.array([1.0, -0.3])
    v0 = np.array([0.6, -0.4])
    a0 = np.array([0.5, 0.0])
    p = QuinticProfile.from_limits(q0, q1, 1.0, 2.0, v0=v0, a0=a0)
    got = p.sample(0.0)
    np.testing.assert_allclose(got[1], v0, atol=1e-12)
    np.testing.assert_allclose(got[2], a0, atol=1e-12)
    check_limits(p.sampled(1e-3), JointLimits(velocity=1.0, acceleration=2.0))
    shorter = QuinticProfile(q0, q1, 0.99 * p.duration, v0=v0, a0=a0)
    assert limit_violations(shorter.sampled(1e-3), JointLimits(velocity=1.0, acceleration=2.0))
    with pytest.raises(InputError, match='v0'):
        QuinticProfile.from_limits(0.0, 1.0, 1.0, 1.0, v0=1.5)


# ---------------------------------------------------------------------------------- trapezoid

def test_trapezoid_minimum_time_both_cases():
    v, a = 1.0, 2.0
    # cruise reached: D >= v^2/a = 0.5
    p = TrapezoidalProfile(0.0, 2.0, v_max=v, a_max=a)
    assert p.duration == pytest.approx(2.0 / v + v / a, rel=1e-14)
    assert not p.triangular[0]
    assert p.v_peak[0] == pytest.approx(v)
    # triangular: D < v^2/a, peak velocity sqrt(D a) < v
    p = TrapezoidalProfile(1.0, 0.8, v_max=v, a_max=a)
    assert p.duration == pytest.approx(2 * np.sqrt(0.2 / a), rel=1e-14)
    assert p.triangular[0]
    assert p.v_peak[0] == pytest.approx(-np.sqrt(0.2 * a), rel=1e-12)
    assert p.extrema(1)[0][0] == pytest.approx(np.sqrt(0.2 * a), rel=1e-12)
    tr = p.sampled(1e-4)
    assert np.abs(tr.qd).max() == pytest.approx(np.sqrt(0.2 * a), rel=1e-3)
    assert tr.q[-1] == pytest.approx(0.8, abs=1e-14)
    np.testing.assert_allclose(trapezoidal_minimum_time([2.0, 0.2], v, a),
                               [2.5, 2 * np.sqrt(0.1)], rtol=1e-14)


def test_trapezoid_boundaries_continuity_and_acceleration_jump():
    p = TrapezoidalProfile(0.3, -1.2, v_max=0.8, a_max=1.5)
    q, qd, qdd = p.sample(0.0)
    assert (q, qd) == (0.3, 0.0)
    q, qd, qdd = p.sample(p.duration)
    assert q == pytest.approx(-1.2, abs=1e-14) and qd == pytest.approx(0.0, abs=1e-14)
    for b in p.breakpoints[1:-1]:
        assert jump_at(p, b, 0) < 1e-8           # C1: position and velocity continuous
        assert jump_at(p, b, 1) < 1e-8
        assert jump_at(p, b, 2) == pytest.approx(1.5, rel=1e-9)   # acceleration jumps by a
    fd_consistent(p, np.array([0.2, 1.0, p.duration - 0.2]))


def test_trapezoid_driven_by_duration():
    # duration alone: ramps of T/3, cruise velocity 1.5 D / T
    p = TrapezoidalProfile([0.0, 1.0], [3.0, 0.0], duration=2.0)
    np.testing.assert_allclose(p.t_accel, 2.0 / 3.0)
    np.testing.assert_allclose(p.v_peak, [1.5 * 3 / 2, -1.5 / 2])
    np.testing.assert_allclose(p.sample(2.0)[0], [3.0, 0.0], atol=1e-14)
    # duration + a_max: D = v_c (T - v_c / a)
    T, a, D = 3.0, 2.0, 2.0
    p = TrapezoidalProfile(0.0, D, duration=T, a_max=a)
    vc = p.v_peak[0]
    assert vc * (T - vc / a) == pytest.approx(D, rel=1e-12)
    assert np.abs(p.sampled(1e-3).qdd).max() == pytest.approx(a)
    with pytest.raises(InputError, match='shorter than the minimum'):
        TrapezoidalProfile(0.0, D, duration=1.0, a_max=a)            # needs 2 sqrt(D/a) = 2 s
    with pytest.raises(InputError, match='shorter than the minimum'):
        TrapezoidalProfile(0.0, D, duration=2.0, v_max=1.0, a_max=a)  # needs 2.5 s
    with pytest.raises(InputError, match='needs a duration or both'):
        TrapezoidalProfile(0.0, 1.0, v_max=1.0)


def test_trapezoid_at_its_minimum_time_is_exactly_triangular():
    # many random boundary cases, against the closed forms: a triangle at T = 2 sqrt(D/a) has
    # peak velocity sqrt(a D) and no cruise; at D = v^2/a the triangle's peak is exactly v.
    # (The rounding of a^2 T^2 - 4 a D left a cruise of up to ~1e-7 T and peak velocities off
    # by ~2e-8 relative.)
    rng = np.random.default_rng(14)
    for _ in range(500):
        D, a = rng.uniform(1e-3, 5.0), rng.uniform(0.05, 20.0)
        v_peak = np.sqrt(a * D)
        q0 = rng.uniform(-2, 2)
        sign = rng.choice([-1.0, 1.0])
        for p in (TrapezoidalProfile(q0, q0 + sign * D, v_max=v_peak * rng.uniform(1, 3),
                                     a_max=a),
                  TrapezoidalProfile(q0, q0 + sign * D, duration=2 * np.sqrt(D / a), a_max=a)):
            T = p.duration
            assert T == pytest.approx(2 * np.sqrt(D / a), rel=4e-16)
            assert p.triangular[0]
            assert abs(T - 2 * p.t_accel[0]) <= 4e-16 * T              # no cruise at all
            assert abs(abs(p.v_peak[0]) - v_peak) <= 1e-14 * v_peak     # rounding (was 2e-8)
            assert np.sign(p.v_peak[0]) == sign
            q, qd, _ = p.sample(T)
            assert q == pytest.approx(q0 + sign * D, abs=1e-14) and abs(qd) < 1e-14
        # on the border between the cases: the triangle just reaches v_max
        v = rng.uniform(0.1, 3.0)
        p = TrapezoidalProfile(0.0, v * v / a, v_max=v, a_max=a)
        assert p.triangular[0]
        assert abs(p.v_peak[0] - v) <= 1e-14 * v
        assert abs(p.duration - 2 * p.t_accel[0]) <= 4e-16 * p.duration
    # a genuine short cruise (1e-6 T) is kept
    p = TrapezoidalProfile(0.0, 1.0, duration=2.0 * (1 + 1e-6), a_max=1.0)
    assert not p.triangular[0] and p.duration - 2 * p.t_accel[0] > 1e-7


def test_trapezoid_multi_joint_sync_slowest_sets_time():
    q0 = np.array([0.0, 0.0, 1.0, 0.5])
    q1 = np.array([2.0, 0.1, -1.5, 0.5])                 # one joint does not move
    v, a = np.array([1.0, 1.0, 2.0, 1.0]), np.array([2.0, 2.0, 1.0, 1.0])
    p = TrapezoidalProfile(q0, q1, v_max=v, a_max=a)
    own = trapezoidal_minimum_time(q1 - q0, v, a)
    assert p.duration == pytest.approx(own.max(), rel=1e-14)
    tr = p.sampled(1e-3)
    np.testing.assert_allclose(tr.q[0], q0)
    np.testing.assert_allclose(tr.q[-1], q1, atol=1e-13)
    np.testing.assert_allclose(tr.qd[-1], 0.0, atol=1e-13)
    # every moving joint is still moving just before the end and already moving just after 0
    moving = q1 != q0
    assert np.all(np.abs(p.sample(p.duration - 1e-3)[1][moving]) > 0)
    assert np.all(np.abs(p.sample(1e-3)[1][moving]) > 0)
    check_limits(tr, JointLimits(velocity=v, acceleration=a))


# ---------------------------------------------------------------------------- common shape

def test_sampler_shapes_and_clamping():
    p = CubicProfile([0.0, 1.0], [1.0, 0.0], 2.0)
    q, qd, qdd = p.sample(0.5)
    assert q.shape == qd.shape == qdd.shape == (2,)
    q, qd, qdd = p.sample(np.linspace(0, 2, 7))
    assert q.shape == (7, 2)
    before, after = p.sample(-1.0), p.sample(5.0)
    np.testing.assert_allclose(before[0], [0.0, 1.0])
    np.testing.assert_allclose(after[0], [1.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(after[1], 0.0, atol=1e-14)
    s = CubicProfile(0.0, 1.0, 2.0)
    assert isinstance(s.sample(1.0)[0], float)
    assert s.sample([0.0, 1.0])[0].shape == (2,)
    tr = s.sampled(0.3)
    assert isinstance(tr, Trajectory)
    assert tr.t[-1] == 2.0 and np.all(np.diff(tr.t) > 0) and tr.duration == 2.0
    assert tr.q.shape == tr.qd.shape == tr.qdd.shape == tr.qddd.shape == (tr.t.size,)
    with pytest.raises(InputError, match='dt'):
        s.sampled(0.0)
    with pytest.raises(InputError, match='finite'):
        s.sample(np.nan)


def test_bad_inputs_named():
    with pytest.raises(InputError, match='duration'):
        CubicProfile(0.0, 1.0, -1.0)
    with pytest.raises(DimensionError, match='one length n'):
        CubicProfile([0.0, 1.0], [1.0, 0.0, 2.0], 1.0)
    with pytest.raises(InputError, match='q1 must be finite'):
        QuinticProfile(0.0, np.inf, 1.0)
    with pytest.raises(InputError, match='a_max'):
        TrapezoidalProfile(0.0, 1.0, v_max=1.0, a_max=0.0)


def test_time_scaling_and_fit_to_limits():
    p = QuinticProfile(0.0, 1.0, 1.0)
    slow = p.time_scaled(2.0)
    t = np.linspace(0, 1, 9)
    q, qd, qdd = p.sample(t)
    q2, qd2, qdd2 = slow.sample(2 * t)
    np.testing.assert_allclose(q2, q, atol=1e-14)
    np.testing.assert_allclose(qd2, qd / 2, atol=1e-14)
    np.testing.assert_allclose(qdd2, qdd / 4, atol=1e-14)
    fit = p.fit_to_limits(0.5, 10.0)           # velocity binds: 15/8 / k = 0.5
    assert fit.duration == pytest.approx(15 / 8 / 0.5, rel=1e-9)


# ---------------------------------------------------------------------------------- limits

def test_limit_violation_names_joint_quantity_limit_value_and_time():
    p = CubicProfile([0.0, 0.0], [1.0, 2.0], 2.0)    # peak velocities 0.75 and 1.5 at t = 1 s
    lim = JointLimits(velocity=[1.0, 1.0])
    with pytest.raises(LimitViolation) as exc:
        check_limits(p, lim, joint_names=['shoulder', 'elbow'])
    e = exc.value
    assert isinstance(e, InputError)
    assert (e.joint, e.joint_index, e.quantity, e.limit) == ('elbow', 1, 'velocity', 1.0)
    assert e.value == pytest.approx(1.5, rel=1e-12) and e.time == pytest.approx(1.0, rel=1e-9)
    assert 'elbow' in str(e) and 'velocity' in str(e) and '1.5' in str(e)
    # the sampled trajectory: the violation starts where |qd| first exceeds 1:
    # 6 D t/T^2 (1 - t/T) = 1 with D = 2, T = 2 -> t = 1 - 1/sqrt(3)
    with pytest.raises(LimitViolation) as exc:
        check_limits(p.sampled(1e-4), lim, joint_names=['shoulder', 'elbow'])
    assert exc.value.joint == 'elbow'
    assert exc.value.time == pytest.approx(1 - 1 / np.sqrt(3), abs=2e-4)
    assert exc.value.value == pytest.approx(1.5, rel=1e-6)


def test_limit_checks_position_acceleration_jerk():
    p = QuinticProfile([0.0, 1.0], [2.0, -1.0], 2.0)
    found = limit_violations(p, JointLimits(lower=[-2.0, -0.5], upper=[1.5, 2.0]))
    assert [(v.joint, v.quantity, v.limit) for v in found] == [
        ('joint 0', 'position', 1.5), ('joint 1', 'position', -0.5)]
    assert found[0].value == pytest.approx(2.0, abs=1e-12) and found[0].time == 2.0
    acc_peak = 10 / np.sqrt(3) * 2 / 4                 # 10/sqrt(3) D / T^2
    found = limit_violations(p, JointLimits(acceleration=[acc_peak * 1.001, acc_peak * 0.999]))
    assert [(v.joint, v.quantity) for v in found] == [('joint 1', 'acceleration')]
    assert abs(found[0].value) == pytest.approx(acc_peak, rel=1e-9)
    # jerk 60 D / T^3 at the ends
    assert not limit_violations(p, JointLimits(jerk=[15.001, 15.001]))
    found = limit_violations(p, JointLimits(jerk=[10.0, 20.0]))
    assert [(v.joint, abs(v.value)) for v in found] == [('joint 0', pytest.approx(15.0))]
    # a trapezoid's acceleration jumps: its jerk is unbounded at the corners
    tp = TrapezoidalProfile(0.0, 1.0, v_max=1.0, a_max=2.0)
    found = limit_violations(tp, JointLimits(jerk=1e6))
    assert found and found[0].quantity == 'jerk' and np.isinf(found[0].value)
    assert found[0].time == pytest.approx(0.5)
    # within the limits nothing is reported and check_limits passes the input through
    tr = p.sampled(1e-3)
    assert check_limits(tr, JointLimits(velocity=10.0, acceleration=10.0, jerk=100.0)) is tr


def test_limit_inputs_rejected():
    with pytest.raises(InputError, match='velocity must be positive'):
        JointLimits(velocity=[1.0, -1.0])
    with pytest.raises(InputError, match='exceeds upper'):
        JointLimits(lower=[1.0], upper=[0.0])
    p = CubicProfile([0.0, 0.0], [1.0, 1.0], 1.0)
    with pytest.raises(DimensionError, match='joint_names'):
        check_limits(p, JointLimits(velocity=1.0), joint_names=['a'])
    with pytest.raises(InputError, match='Trajectory or a PiecewisePolynomial'):
        check_limits(np.zeros(3), JointLimits(velocity=1.0))
    assert isinstance(p, PiecewisePolynomial)
