"""Via points (L8): cubic segments with given / heuristic velocities, the C2 spline (against
scipy's CubicSpline), the quintic spline at rest at both ends (against the closed-form
rest-to-rest quintic), the approximating B-spline (against scipy's BSpline) and its deviation,
and the via path timed within the limits (against densely sampled limits).
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline, CubicSpline

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.limits import JointLimits, LimitViolation, check_limits
from robolab_ros.trajectories.via import (BSplineApproximation, ViaCubic, ViaQuinticSpline,
                                          ViaSpline, distinct_vias, heuristic_via_velocities,
                                          spline_via_velocities, timed_via_spline,
                                          via_times_from_limits)

T_VIA = np.array([0.0, 0.7, 1.5, 2.1, 3.4])
Q_VIA = np.array([[0.0, 1.0], [0.8, 0.2], [0.3, -0.4], [1.1, -0.1], [0.5, 0.6]])


def jumps(p, order, eps=1e-9):
    """Largest jump of derivative ``order`` at the interior via times."""
    t = T_VIA[1:-1]
    return np.abs(p.sample(t + eps)[order] - p.sample(t - eps)[order]).max()


def test_via_cubic_passes_vias_with_given_velocities_c1():
    qd = np.array([[0.0, 0.0], [0.5, -1.0], [0.2, 0.3], [-0.4, 0.1], [0.0, 0.0]])
    p = ViaCubic(T_VIA, Q_VIA, qd)
    q, v, _ = p.sample(T_VIA)
    np.testing.assert_allclose(q, Q_VIA, atol=1e-13)
    np.testing.assert_allclose(v, qd, atol=1e-12)
    assert jumps(p, 0) < 1e-8 and jumps(p, 1) < 1e-7
    assert jumps(p, 2) > 0.1                      # accelerations are not matched (L8)
    assert p.duration == T_VIA[-1]


def test_heuristic_via_velocities():
    t = np.array([0.0, 1.0, 2.0, 4.0, 5.0])
    q = np.array([0.0, 1.0, 3.0, 2.0, 2.0])
    v = heuristic_via_velocities(t, q, v_start=0.1, v_end=-0.2)
    # slopes 1, 2, -0.5, 0: same sign -> mean; sign change or a zero slope -> 0
    np.testing.assert_allclose(v, [0.1, 1.5, 0.0, 0.0, -0.2])
    p = ViaCubic(t, q, v)
    np.testing.assert_allclose(p.sample(t)[0], q, atol=1e-13)


@pytest.mark.parametrize('v_start, v_end', [(0.0, 0.0), ([0.3, -0.2], [0.1, 0.4])])
def test_spline_matches_scipy_clamped_cubic_spline(v_start, v_end):
    p = ViaSpline(T_VIA, Q_VIA, v_start, v_end)
    bc = ((1, np.broadcast_to(v_start, (2,))), (1, np.broadcast_to(v_end, (2,))))
    ref = CubicSpline(T_VIA, Q_VIA, bc_type=bc)
    t = np.linspace(0, T_VIA[-1], 301)
    q, qd, qdd = p.sample(t)
    np.testing.assert_allclose(q, ref(t), atol=1e-12)
    np.testing.assert_allclose(qd, ref(t, 1), atol=1e-11)
    np.testing.assert_allclose(qdd, ref(t, 2), atol=1e-10)
    np.testing.assert_allclose(p.jerk(t[1:-1]), ref(t[1:-1], 3), atol=1e-9)
    assert jumps(p, 2) < 1e-6                   # continuous acceleration at the vias (C2)
    np.testing.assert_allclose(spline_via_velocities(T_VIA, Q_VIA, v_start, v_end),
                               ref(T_VIA, 1), atol=1e-12)


def test_spline_one_joint_and_two_points():
    p = ViaSpline([0.0, 2.0], [1.0, 3.0])      # no interior via: the rest-to-rest cubic
    assert p.sample(1.0)[1] == pytest.approx(1.5 * 2 / 2)
    v = spline_via_velocities([0.0, 1.0, 3.0], [0.0, 1.0, 1.0])
    assert v.shape == (3,)


def test_bspline_approximates_and_reports_largest_deviation():
    p = BSplineApproximation(T_VIA, Q_VIA)
    # starts and ends at the end vias, at rest (velocity and acceleration)
    for t, q in ((0.0, Q_VIA[0]), (T_VIA[-1], Q_VIA[-1])):
        got = p.sample(t)
        np.testing.assert_allclose(got[0], q, atol=1e-13)
        np.testing.assert_allclose(got[1], 0.0, atol=1e-12)
        np.testing.assert_allclose(got[2], 0.0, atol=1e-10)
    # does not pass through the interior vias; the deviation is reported exactly
    dev = p.sample(T_VIA)[0] - Q_VIA
    assert np.abs(dev[1:-1]).max() > 1e-3
    np.testing.assert_allclose(p.deviations, dev, atol=1e-12)
    assert p.max_deviation == pytest.approx(np.abs(dev).max(), rel=1e-12)
    assert p.max_deviation_index == int(np.argmax(np.abs(dev).max(axis=1)))
    # the piecewise-polynomial form equals scipy's B-spline of the same knots and control
    # points; C2 everywhere; inside the control points' bounding box (convex hull property)
    ref = BSpline(p.spline.t, p.spline.c, 3)
    t = np.linspace(0, T_VIA[-1], 401)
    q, qd, qdd = p.sample(t)
    np.testing.assert_allclose(q, ref(t), atol=1e-12)
    np.testing.assert_allclose(qdd, ref(t, 2), atol=1e-9)
    for b in p.breakpoints[1:-1]:
        lo, hi = p.sample(b - 1e-9), p.sample(b + 1e-9)
        assert np.abs(hi[2] - lo[2]).max() < 1e-5
    assert np.all(q >= Q_VIA.min(axis=0) - 1e-12) and np.all(q <= Q_VIA.max(axis=0) + 1e-12)


def test_timing_then_fit_to_limits():
    q = np.array([[0.0, 0.0], [1.0, -0.5], [1.5, 0.5], [0.5, 1.0]])
    t = via_times_from_limits(q, v_max=1.0, a_max=2.0)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    # segment 1 (largest move 1.0 rad): trapezoid minimum time 1/1 + 1/2
    assert t[1] == pytest.approx(1.5)
    spline = ViaSpline(t, q).fit_to_limits(1.0, 2.0)
    check_limits(spline, JointLimits(velocity=1.0, acceleration=2.0))
    peaks = [spline.extrema(1)[0].max() / 1.0, spline.extrema(2)[0].max() / 2.0]
    assert max(peaks) == pytest.approx(1.0, rel=1e-9)     # one limit is just met


def test_bad_via_inputs():
    with pytest.raises(InputError, match='increase strictly'):
        ViaSpline([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(InputError, match='start at 0'):
        ViaSpline([1.0, 2.0], [0.0, 1.0])
    with pytest.raises(DimensionError, match='q_via'):
        ViaSpline([0.0, 1.0, 2.0], [[0.0, 1.0], [1.0, 2.0]])
    with pytest.raises(DimensionError, match='qd_via'):
        ViaCubic([0.0, 1.0], [0.0, 1.0], [0.0])
    with pytest.raises(InputError, match='degree'):
        BSplineApproximation(T_VIA, Q_VIA, degree=7)
    with pytest.raises(InputError, match='finite'):
        ViaSpline([0.0, 1.0], [0.0, np.nan])


def test_quintic_spline_with_two_points_is_the_rest_to_rest_quintic():
    T, D = 1.7, np.array([0.8, -0.3])
    p = ViaQuinticSpline([0.0, T], [[0.1, 0.2], [0.1 + D[0], 0.2 + D[1]]])
    tau = np.linspace(0, 1, 51)
    ref = np.array([0.1, 0.2]) + np.outer(10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5, D)
    np.testing.assert_allclose(p.sample(tau * T)[0], ref, atol=1e-12)


def test_quintic_spline_passes_the_vias_smoothly_and_rests_at_both_ends():
    p = ViaQuinticSpline(T_VIA, Q_VIA)
    q, qd, qdd = p.sample(T_VIA)
    np.testing.assert_allclose(q, Q_VIA, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-10)
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-9)
    assert np.abs(qd[1:-1]).max() > 0.1                   # moving at the interior vias
    np.testing.assert_allclose(p.breakpoints, T_VIA)
    for order, tol in ((0, 1e-12), (1, 1e-10), (2, 1e-9), (3, 1e-7)):
        assert np.abs(p.jumps(order)[0]).max() < tol      # q .. jerk continuous (C4)


def test_distinct_vias_drops_repeats():
    q = [[0.0, 1.0], [0.0, 1.0], [0.5, 1.0], [0.5, 1.0 + 1e-12], [0.0, 0.0]]
    assert distinct_vias(q).tolist() == [[0.0, 1.0], [0.5, 1.0], [0.0, 0.0]]


def dense(p, dt=1e-3):
    t = np.arange(0.0, p.duration, dt)
    return t, p.sample(t), p.jerk(t)


def test_timed_via_spline_passes_every_via_moving_within_the_limits():
    q_via = np.array([[0.0, 0.0, 0.5], [0.6, -0.4, 0.5], [1.2, 0.1, 0.2], [0.9, 0.6, -0.3],
                      [0.9, 0.6, -0.3], [0.2, 0.2, 0.0]])      # one repeat, dropped
    v, a, j = np.array([1.0, 0.8, 1.2]), np.array([2.0, 1.5, 2.5]), np.array([10.0] * 3)
    p = timed_via_spline(q_via, v, a, j, lower=[-1.0] * 3, upper=[1.5] * 3)
    vias = distinct_vias(q_via)
    t_via = p.breakpoints
    assert t_via.size == len(vias) and t_via[0] == 0.0
    q, qd, qdd = p.sample(t_via)
    np.testing.assert_allclose(q, vias, atol=1e-12)            # through each via exactly
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-11)
    speed = np.linalg.norm(qd[1:-1], axis=1)
    assert speed.min() > 0.2, speed                            # does not stop at a via
    # the limits on a 1 ms grid, independent of the root finding of fit_to_limits
    _, (qs, qds, qdds), js = dense(p)
    ratios = [np.abs(qds).max(axis=0) / v, np.abs(qdds).max(axis=0) / a,
              np.abs(js).max(axis=0) / j]
    worst = max(float(r.max()) for r in ratios)
    assert worst <= 1.0 + 1e-9
    assert worst > 0.995                                       # as fast as the limits allow
    assert qs.min() >= -1.0 and qs.max() <= 1.5


def test_timed_via_spline_rejects_an_overshoot_of_the_position_limit():
    q_via = [[0.0], [1.0], [0.5]]
    p = timed_via_spline(q_via, 1.0, 2.0)
    _, (qs, qd, _), _ = dense(p)
    peak = float(qs.max())
    assert peak > 1.0 + 1e-3                                   # the spline overshoots the via
    with pytest.raises(LimitViolation, match=r'elbow: position 1\.0\d+ rad .* above the upper '
                                             r'limit 1\.001'):
        timed_via_spline(q_via, 1.0, 2.0, upper=[1.001], joint_names=['elbow'])
    assert timed_via_spline(q_via, 1.0, 2.0, upper=[peak + 1e-6]).duration == p.duration


def test_timed_via_spline_needs_two_distinct_vias():
    with pytest.raises(InputError, match='two distinct via points; got 1'):
        timed_via_spline([[0.3, 0.1], [0.3, 0.1]], 1.0, 1.0)
