"""The vehicle planner's core: route validation, the spline path, presets (no ROS)."""

import math

import numpy as np
import pytest

from robolab_ros.errors import InputError
from robolab_ros.vehicle.path import Path, PathTracker
from robolab_ros.vehicle.planning import (ISO3888_OFFSET, ISO3888_SECTIONS, RouteError,
                                          approach_speed, circle_path, double_lane_change,
                                          iso3888_lanes, max_curvature_for, path_from_poses,
                                          point_in_body, scenario_path, slalom, spline_path,
                                          straight_path, transform_path, validate_route)


def dpsi_ds(path):
    """Curvature as the arc-length derivative of the heading (independent of the spline)."""
    return np.gradient(np.unwrap(path.heading), path.s)


def tangent_heading(path):
    """Heading of the chords between consecutive points (an independent estimate)."""
    return np.unwrap(np.arctan2(np.diff(path.y), np.diff(path.x)))


def distance_to_polyline(px, py, x, y):
    """Distance (m) of point (px, py) to the polyline (x, y)."""
    ax, ay, dx, dy = x[:-1], y[:-1], np.diff(x), np.diff(y)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return float(np.min(np.hypot(px - ax - t * dx, py - ay - t * dy)))


# --- route validation ----------------------------------------------------------------------

def test_validate_route_accepts_and_returns_arrays():
    x, y = validate_route([0, 1, 2], [0, 0.5, 0])
    assert x.dtype == float and x.tolist() == [0.0, 1.0, 2.0] and y.tolist() == [0, 0.5, 0]


@pytest.mark.parametrize('x,y,kw,fragment', [
    ([0.0], [0.0], {}, 'at least 2 waypoints; got 1'),
    ([], [], {}, 'at least 2 waypoints; got 0'),
    ([0, 1, float('nan')], [0, 0, 0], {}, 'waypoint 2 is not finite'),
    ([0, 1, 2], [0, float('inf'), 0], {}, 'waypoint 1 is not finite'),
    ([0, 1, 1, 2], [0, 0, 0, 0], {}, 'waypoints 1 and 2 repeat'),
    ([0, 1, 1.0005], [0, 0, 0], {}, 'waypoints 1 and 2 repeat'),
    ([0, 1], [0, 0], {'frame_id': 'map'}, "route is in frame 'map'; expected 'odom'"),
    ([0, 1], [0, 0], {'frame_id': ''}, "route is in frame ''"),
    ([0, 1], [0, 0], {'waypoint_frames': ['', 'base_link']}, "waypoint 1 is in frame"),
    ([0, 1, 2], [0, 0], {}, 'equal length'),
])
def test_validate_route_rejects_with_a_clear_message(x, y, kw, fragment):
    with pytest.raises(RouteError) as e:
        validate_route(x, y, **kw)
    assert fragment in str(e.value)
    assert isinstance(e.value, InputError) and isinstance(e.value, ValueError)


def test_validate_route_same_point_apart_is_not_repeated():
    validate_route([0, 1, 0], [0, 0, 0])   # coming back to a point later is fine
    validate_route([0, 1], [0, 0], waypoint_frames=['odom', ''])


# --- spline ------------------------------------------------------------------------------

def test_spline_passes_through_the_waypoints_with_uniform_spacing():
    wx = np.array([0.0, 1.0, 2.5, 3.0, 4.0])
    wy = np.array([0.0, 0.8, 0.2, -0.5, 0.0])
    p = spline_path(wx, wy, spacing=0.02)
    assert isinstance(p, Path)
    for x, y in zip(wx, wy):
        assert distance_to_polyline(x, y, p.x, p.y) < 2e-4
    ds = np.diff(p.s)
    np.testing.assert_allclose(ds[:-1], 0.02, rtol=2e-3)   # chord of a 2 cm arc
    assert 0.002 <= ds[-1] <= 0.0201
    assert (p.x[0], p.y[0]) == (0.0, 0.0) and p.x[-1] == pytest.approx(4.0)


def test_spline_headings_are_the_tangents_and_curvature_is_dpsi_ds():
    p = spline_path([0, 1, 2, 3, 4], [0, 0.5, 0, -0.5, 0], spacing=0.01)
    mid = 0.5 * (p.heading[1:] + p.heading[:-1])
    np.testing.assert_allclose(tangent_heading(p), mid, atol=1e-4)
    np.testing.assert_allclose(dpsi_ds(p)[2:-2], p.curvature[2:-2], rtol=1e-2, atol=2e-3)


def test_two_waypoints_give_a_straight_line():
    p = spline_path([1.0, 4.0], [2.0, 6.0], spacing=0.1)
    assert p.length == pytest.approx(5.0)
    np.testing.assert_allclose(p.heading, math.atan2(4, 3), atol=1e-12)
    np.testing.assert_allclose(p.curvature, 0.0, atol=1e-12)


def test_circle_through_waypoints_has_curvature_one_over_r():
    R = 2.0
    th = np.linspace(0.0, 2 * np.pi, 25)[:-1]     # a waypoint every 15 degrees
    p = spline_path(R * np.sin(th), R * (1 - np.cos(th)), spacing=0.01, closed=True)
    np.testing.assert_allclose(p.curvature, 1.0 / R, rtol=0.01)
    np.testing.assert_allclose(np.hypot(p.x, p.y - R), R, atol=1e-4)
    assert p.length == pytest.approx(2 * np.pi * R, rel=1e-3)
    # clockwise waypoints: negative curvature (right turn)
    q = spline_path(R * np.sin(th), -R * (1 - np.cos(th)), spacing=0.01, closed=True)
    assert np.all(q.curvature < 0)


def test_clamped_end_headings():
    th = np.linspace(0.0, np.pi / 2, 5)
    x, y = 2 * np.sin(th), 2 * (1 - np.cos(th))
    free = spline_path(x, y, spacing=0.01)
    clamped = spline_path(x, y, spacing=0.01, start_heading=0.0, end_heading=np.pi / 2)
    assert clamped.heading[0] == pytest.approx(0.0, abs=1e-12)
    assert clamped.heading[-1] == pytest.approx(np.pi / 2, abs=1e-12)
    # the true tangents of the arc: clamping brings the ends onto the circle
    assert abs(free.heading[0]) > 0.01
    err = lambda p: np.max(np.abs(np.hypot(p.x, p.y - 2.0) - 2.0))  # noqa: E731
    assert err(clamped) < 0.2 * err(free)


def test_spline_rejects_bad_input():
    with pytest.raises(RouteError, match='repeat'):
        spline_path([0, 0], [0, 0])
    with pytest.raises(InputError, match='spacing'):
        spline_path([0, 1], [0, 0], spacing=0.0)
    with pytest.raises(RouteError, match='closed route needs at least 3'):
        spline_path([0, 1], [0, 0], closed=True)
    with pytest.raises(RouteError, match='must not repeat its first'):
        spline_path([0, 1, 1, 0], [0, 0, 1, 0], closed=True)


# --- presets -----------------------------------------------------------------------------

def test_straight_and_circle_presets():
    s = straight_path(3.0, spacing=0.1)
    assert s.length == pytest.approx(3.0) and np.all(s.y == 0) and np.all(s.curvature == 0)
    c = circle_path(2.0, angle=np.pi, spacing=0.05)
    np.testing.assert_allclose(np.hypot(c.x, c.y - 2.0), 2.0, atol=1e-12)
    assert c.x[-1] == pytest.approx(0.0, abs=1e-12) and c.y[-1] == pytest.approx(4.0)
    assert c.heading[-1] == pytest.approx(np.pi)
    np.testing.assert_allclose(dpsi_ds(c), 0.5, rtol=1e-3)
    right = circle_path(-2.0, angle=np.pi / 2)
    assert right.y[-1] == pytest.approx(-2.0) and np.all(right.curvature == -0.5)
    with pytest.raises(InputError, match='radius'):
        circle_path(0.0)


def test_double_lane_change_geometry_iso3888_1():
    scale = 0.1
    p = double_lane_change(scale=scale, spacing=0.02)
    total = sum(ISO3888_SECTIONS) * scale
    assert p.x[0] == 0.0 and p.x[-1] == pytest.approx(total)
    lanes = iso3888_lanes(scale=scale, vehicle_width=0.25)
    for lane in lanes:
        inside = (p.x >= lane.x_start) & (p.x <= lane.x_end)
        np.testing.assert_allclose(p.y[inside], lane.y_centre, atol=1e-9)
    assert lanes[1].y_centre == pytest.approx(ISO3888_OFFSET * scale)
    # ISO widths 1.1 b + 0.25, 1.2 b + 0.25, 1.3 b + 0.25 (m at full scale)
    full = iso3888_lanes(scale=1.0, vehicle_width=1.8)
    assert [w.width for w in full] == pytest.approx([2.23, 2.41, 2.59])
    assert (full[1].x_start, full[1].x_end, full[2].x_start) == (45.0, 70.0, 95.0)
    # smooth: heading and curvature continuous, curvature = d psi / d s
    ds = np.diff(p.s).max()
    assert np.max(np.abs(np.diff(p.heading))) < 1.05 * np.abs(p.curvature).max() * ds
    dkappa_max = 60 * 0.35 / 2.5 ** 3          # max |y'''| of the quintic over 2.5 m (1/m^2)
    assert np.max(np.abs(np.diff(p.curvature))) < 1.1 * dkappa_max * ds
    # (a central difference misses by up to |kappa'| ds where kappa' jumps: the sections' ends)
    np.testing.assert_allclose(dpsi_ds(p)[1:-1], p.curvature[1:-1], atol=dkappa_max * ds)
    # the lane change as a quintic over 3 m: peak curvature 10/sqrt(3) A / l^2 (A = 0.35 m)
    kmax = 10 / math.sqrt(3) * 0.35 / 2.5 ** 2
    assert np.max(np.abs(p.curvature)) == pytest.approx(kmax, rel=0.02)
    big = double_lane_change(scale=1.0, spacing=0.5)
    assert big.x[-1] == pytest.approx(125.0) and big.y.max() == pytest.approx(3.5)


def test_slalom_weaves_past_the_cones():
    p = slalom(spacing_cones=1.8, amplitude=0.2, n_cones=5, lead_in=1.0, lead_out=1.0,
               spacing=0.01)
    for k in range(1, 6):
        xc = 1.0 + 1.8 * k
        i = int(np.argmin(np.abs(p.x - xc)))
        assert p.y[i] == pytest.approx(0.2 if k % 2 else -0.2, abs=2e-3)
    assert p.x[-1] == pytest.approx(1.0 + 1.8 * 6 + 1.0)
    assert p.y[0] == 0.0 and p.y[-1] == pytest.approx(0.0, abs=1e-12)


def test_scenario_path_moves_to_the_start_pose_and_checks_names():
    base = scenario_path('double_lane_change')
    moved = scenario_path('double_lane_change', start_pose=(1.0, 2.0, np.pi / 2))
    assert (moved.x[0], moved.y[0]) == pytest.approx((1.0, 2.0))
    np.testing.assert_allclose(moved.x, 1.0 - base.y, atol=1e-12)
    np.testing.assert_allclose(moved.y, 2.0 + base.x, atol=1e-12)
    np.testing.assert_allclose(moved.heading, base.heading + np.pi / 2)
    np.testing.assert_allclose(moved.curvature, base.curvature)
    assert scenario_path('circle', radius=1.5).curvature[0] == pytest.approx(1 / 1.5)
    assert scenario_path('straight', length=4.0).length == pytest.approx(4.0)
    assert scenario_path('slalom', n_cones=3).x[-1] == pytest.approx(1.0 + 1.8 * 4 + 1.0)
    with pytest.raises(InputError, match="'figure8' is unknown"):
        scenario_path('figure8')
    with pytest.raises(InputError, match='takes no argument'):
        scenario_path('straight', radius=2.0)
    p = transform_path(base, (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(p.x, base.x)


# --- path from a nav_msgs/Path, helpers ----------------------------------------------------

def test_path_from_poses_recovers_curvature_from_headings():
    c = circle_path(2.0, angle=np.pi, spacing=0.05)
    p = path_from_poses(c.x, c.y, np.arctan2(np.sin(c.heading), np.cos(c.heading)))
    # unwrapped across +-pi; chords: d psi / chord = 1/R (1 + d psi^2 / 24)
    np.testing.assert_allclose(p.curvature, 0.5, rtol=(0.05 / 2) ** 2 / 24 * 1.01)
    d = double_lane_change(spacing=0.05)
    q = path_from_poses(d.x, d.y, d.heading)
    np.testing.assert_allclose(q.curvature, d.curvature, atol=0.02)
    with pytest.raises(RouteError, match='repeat'):
        path_from_poses([0, 0, 1], [0, 0, 0], [0, 0, 0])
    with pytest.raises(RouteError, match='headings'):
        path_from_poses([0, 1, 2], [0, 0, 0], [0, float('nan'), 0])


def test_plan_is_trackable_end_to_end():
    """The controller's projection on a planned DLC: a vehicle on the path has y_e = 0."""
    p = double_lane_change(spacing=0.05)
    trk = PathTracker(p, search_ahead=1.0)
    for s in np.arange(0.0, p.length, 0.04):
        x, y, h, _ = p.sample(s)
        proj = trk.update(x, y, h)
        assert abs(proj.y_e) < 1e-9 and abs(proj.psi_e) < 0.01
    assert trk.update(*p.sample(p.length)[:3]).at_end


def test_approach_speed_stops_at_the_end():
    assert approach_speed(2.0, 1.0, 10.0) == 2.0
    assert approach_speed(2.0, 1.0, 0.5) == pytest.approx(1.0)   # sqrt(2 a d)
    assert approach_speed(2.0, 1.0, 0.0) == 0.0
    assert approach_speed(2.0, 1.0, -0.1) == 0.0
    # braking at decel from v reaches v = 0 after v^2 / (2 a): the profile's own distance
    v = approach_speed(5.0, 2.0, 1.0)
    assert v ** 2 / (2 * 2.0) == pytest.approx(1.0)
    with pytest.raises(InputError, match='decel'):
        approach_speed(2.0, 0.0, 1.0)


def test_point_in_body_and_curvature_limit():
    assert point_in_body((1.0, 1.0, np.pi / 2), (1.0, 3.0)) == pytest.approx((2.0, 0.0))
    assert point_in_body((0.0, 0.0, np.pi / 2), (1.0, 0.0)) == pytest.approx((0.0, -1.0))
    assert max_curvature_for(0.325, 0.6) == pytest.approx(math.tan(0.6) / 0.325)
