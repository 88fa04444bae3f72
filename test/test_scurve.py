"""Seven-segment S-curve (L8): minimum time against closed forms of the four regimes and against
ruckig (a test-only dependency), limits, C2 continuity, synchronisation, time scaling.
"""

import numpy as np
import pytest

from robolab_ros.errors import InputError
from robolab_ros.trajectories.limits import JointLimits, check_limits, limit_violations
from robolab_ros.trajectories.scurve import SCurveProfile, scurve_minimum_time


# Closed forms of the minimum time, derived independently per regime (symmetric rest to rest,
# distance D): the acceleration phase is jerk up (T_j), constant a (T_a), jerk down (T_j).
def t_va(D, v, a, j):            # v and a reached: accel phase lasts v/a + a/j, covers v/2 of it
    return D / v + v / a + a / j


def t_v(D, v, a, j):             # v reached, a not: T_j = sqrt(v/j), a_peak = sqrt(v j)
    return D / v + 2 * np.sqrt(v / j)


def t_a(D, v, a, j):             # a reached, v not: D = v_p (v_p/a + a/j), T = 2 (v_p/a + a/j)
    vp = (-a * a / j + np.sqrt(a ** 4 / j ** 2 + 4 * a * D)) / 2
    return 2 * (vp / a + a / j)


def t_none(D, v, a, j):          # neither: four jerk segments, D = 2 j T_j^3
    return 4 * (D / (2 * j)) ** (1 / 3)


REGIMES = [
    # (D, v, a, j, closed form, v reached, a reached)
    (1.0, 1.0, 2.0, 10.0, t_va, True, True),      # v >= a^2/j = 0.4, D >= v (v/a + a/j) = 0.7
    (3.0, 0.5, 2.0, 4.0, t_v, True, False),       # v < a^2/j = 1,   D >= 2 v sqrt(v/j)
    (0.5, 2.0, 1.0, 10.0, t_a, False, True),      # D >= 2 a^3/j^2 = 0.02, v_p < v
    (0.01, 2.0, 3.0, 10.0, t_none, False, False),  # D < 2 a^3/j^2 = 0.54
]


@pytest.mark.parametrize('D, v, a, j, closed, v_hit, a_hit', REGIMES)
def test_minimum_time_equals_closed_form_and_limits_are_met(D, v, a, j, closed, v_hit, a_hit):
    p = SCurveProfile(0.2, 0.2 + D, v, a, j)
    assert p.duration == pytest.approx(closed(D, v, a, j), rel=1e-12)
    assert (bool(p.v_reached[0]), bool(p.a_reached[0])) == (v_hit, a_hit)
    vpk, apk, jpk = (p.extrema(k)[0][0] for k in (1, 2, 3))
    assert vpk <= v * (1 + 1e-12) and apk <= a * (1 + 1e-12)
    assert jpk == pytest.approx(j, rel=1e-12)          # a minimum-time profile uses full jerk
    assert (vpk == pytest.approx(v, rel=1e-9)) == v_hit
    assert (apk == pytest.approx(a, rel=1e-9)) == a_hit
    T, tj, ta, tv = scurve_minimum_time(D, v, a, j)
    assert T[0] == pytest.approx(4 * tj[0] + 2 * ta[0] + tv[0], rel=1e-14)


@pytest.mark.parametrize('D, v, a, j, closed, v_hit, a_hit', REGIMES)
def test_boundaries_exact_and_c2_continuity(D, v, a, j, closed, v_hit, a_hit):
    p = SCurveProfile(-0.3, -0.3 - D, v, a, j)          # moving in the negative direction
    q, qd, qdd = p.sample(0.0)
    assert (q, qd, qdd) == (-0.3, 0.0, 0.0)
    q, qd, qdd = p.sample(p.duration)
    assert q == pytest.approx(-0.3 - D, abs=1e-13)
    assert abs(qd) < 1e-13 * max(1.0, v) and abs(qdd) < 1e-12 * max(1.0, a)
    eps = 1e-9
    for b in p.breakpoints[1:-1]:
        lo, hi = p.sample(b - eps), p.sample(b + eps)
        for k, scale in ((0, v), (1, a), (2, j)):
            assert abs(hi[k] - lo[k]) <= 4 * scale * eps   # q, qd, qdd continuous (C2)
    # jerk is piecewise constant in {+j, 0, -j}; the first segment accelerates toward the goal
    jerks = p.jerk(np.linspace(0, p.duration, 401))
    assert np.all(np.isclose(np.abs(jerks), j, rtol=1e-12) | (np.abs(jerks) < 1e-12))
    assert p.jerk(1e-6) == pytest.approx(-j)
    # finite differences of q and qd agree with qd and qdd
    t = np.linspace(0.01, p.duration - 0.01, 37) * 1.0
    h = 1e-6
    np.testing.assert_allclose((p.sample(t + h)[0] - p.sample(t - h)[0]) / (2 * h),
                               p.sample(t)[1], atol=1e-6 * max(1.0, v))
    np.testing.assert_allclose((p.sample(t + h)[1] - p.sample(t - h)[1]) / (2 * h),
                               p.sample(t)[2], atol=1e-5 * max(1.0, a))


def test_duration_longer_than_minimum_is_time_scaled_within_limits():
    p_min = SCurveProfile(0.0, 1.0, 1.0, 2.0, 10.0)
    p = SCurveProfile(0.0, 1.0, 1.0, 2.0, 10.0, duration=3.4)
    assert p.duration == 3.4
    k = 3.4 / p_min.duration
    t = np.linspace(0, p_min.duration, 23)
    np.testing.assert_allclose(p.sample(k * t)[0], p_min.sample(t)[0], atol=1e-13)
    np.testing.assert_allclose(p.sample(k * t)[1], p_min.sample(t)[1] / k, atol=1e-13)
    check_limits(p, JointLimits(velocity=1.0, acceleration=2.0, jerk=10.0))
    with pytest.raises(InputError, match='shorter than the minimum'):
        SCurveProfile(0.0, 1.0, 1.0, 2.0, 10.0, duration=1.6)


def test_multi_joint_sync_slowest_sets_time():
    q0 = np.array([0.0, 0.5, -1.0, 0.3, 0.0, 2.0, 1.0])
    q1 = np.array([1.5, 0.4, 1.0, 0.3, -2.5, 2.01, 1.2])     # joint 3 does not move
    v = np.array([1.0, 1.0, 1.5, 1.0, 2.0, 1.0, 0.2])
    a, j = 3.0, np.array([10.0, 10.0, 30.0, 10.0, 20.0, 10.0, 5.0])
    p = SCurveProfile(q0, q1, v, a, j)
    own = np.array([SCurveProfile(q0[i], q1[i], v[i], a, j[i]).duration
                    if q1[i] != q0[i] else 0.0 for i in range(7)])
    np.testing.assert_allclose(p.joint_minimum_times, own, rtol=1e-14)
    assert p.duration == pytest.approx(own.max(), rel=1e-14)
    np.testing.assert_allclose(p.sample(0.0)[0], q0, atol=0)
    end = p.sample(p.duration)
    np.testing.assert_allclose(end[0], q1, atol=1e-13)
    np.testing.assert_allclose(end[1], 0.0, atol=1e-13)
    np.testing.assert_allclose(end[2], 0.0, atol=1e-12)
    moving = q1 != q0
    assert np.all(np.abs(p.sample(1e-3)[1][moving]) > 0)              # all start together
    assert np.all(np.abs(p.sample(p.duration - 1e-3)[1][moving]) > 0)  # and finish together
    assert not np.any(p.sample(np.linspace(0, p.duration, 50))[1][:, ~moving])
    check_limits(p, JointLimits(velocity=v, acceleration=a, jerk=j))
    check_limits(p.sampled(1e-3), JointLimits(velocity=v, acceleration=a, jerk=j))


def test_scurve_limit_violation_when_limits_are_tighter():
    p = SCurveProfile([0.0, 0.0], [1.0, 1.0], 1.0, 2.0, 10.0)
    found = limit_violations(p, JointLimits(velocity=[1.0, 0.9]), joint_names=['a', 'b'])
    assert [(f.joint, f.quantity, f.limit) for f in found] == [('b', 'velocity', 0.9)]
    assert found[0].value == pytest.approx(1.0, rel=1e-12)
    # v is held over the cruise: the extremum lies inside [0.7, 1.0] s (T_j 0.2, T_a 0.3)
    assert 0.7 - 1e-9 <= found[0].time <= 1.0 + 1e-9


def test_bad_inputs():
    with pytest.raises(InputError, match='j_max'):
        SCurveProfile(0.0, 1.0, 1.0, 1.0, 0.0)
    with pytest.raises(InputError, match='v_max'):
        SCurveProfile(0.0, 1.0, -1.0, 1.0, 1.0)
    with pytest.raises(InputError, match='q1 must be finite'):
        SCurveProfile(0.0, np.nan, 1.0, 1.0, 1.0)
    hold = SCurveProfile(0.5, 0.5, 1.0, 1.0, 1.0)       # no motion: a short hold
    assert hold.sample(hold.duration) == (0.5, 0.0, 0.0)


def test_matches_ruckig_on_200_random_rest_to_rest_cases():
    ruckig = pytest.importorskip('ruckig')
    rng = np.random.default_rng(5)
    otg = ruckig.Ruckig(1)
    inp = ruckig.InputParameter(1)
    traj = ruckig.Trajectory(1)
    worst = 0.0
    regimes = set()
    for _ in range(200):
        q0 = rng.uniform(-2, 2)
        D = 10 ** rng.uniform(-3, 0.7) * rng.choice([-1, 1])
        v, a, j = 10 ** rng.uniform(-1, 0.7), 10 ** rng.uniform(-1, 1), 10 ** rng.uniform(-0.5, 2)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [q0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [q0 + D], [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
        result = otg.calculate(inp, traj)
        assert result in (ruckig.Result.Working, ruckig.Result.Finished)
        p = SCurveProfile(q0, q0 + D, v, a, j)
        regimes.add((bool(p.v_reached[0]), bool(p.a_reached[0])))
        rel = abs(p.duration - traj.duration) / traj.duration
        worst = max(worst, rel)
        assert rel < 0.01, (q0, D, v, a, j, p.duration, traj.duration)
        # the minimum-time rest-to-rest profile is unique: positions agree along the way
        for s in (0.25, 0.5, 0.8):
            assert p.sample(s * p.duration)[0] == pytest.approx(
                traj.at_time(s * traj.duration)[0][0], abs=1e-6 * max(1.0, abs(D)))
    assert len(regimes) == 4           # every regime was exercised
    assert worst < 1e-6                # in fact they agree to ruckig's precision
