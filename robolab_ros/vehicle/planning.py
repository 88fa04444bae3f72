"""Reference paths for the vehicle: route validation, a spline through waypoints, presets.

The ``vehicle_planner`` node turns a coarse route (``/route``, waypoints in ``odom``) into a
dense, smooth reference path (``/plan``) with headings and curvature, the input of the lateral
controllers of :mod:`robolab_ros.vehicle.lateral` (L10 10.2, 10.4).

- :func:`validate_route` rejects what cannot be planned: fewer than two points, NaN/inf,
  repeated consecutive points, the wrong frame.
- :func:`spline_path` fits a cubic spline x(t), y(t) through the waypoints (t = chord length,
  natural end conditions; ``closed=True`` makes it periodic), resamples it at a fixed
  arc-length spacing and takes heading psi = atan2(y', x') and curvature
  kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^1.5 from the spline's exact derivatives.
- Presets (:func:`scenario_path`): straight, circle, the double lane change of ISO 3888-1
  scaled to the vehicle (:func:`double_lane_change`), slalom.
- :func:`path_from_poses` rebuilds a :class:`~robolab_ros.vehicle.path.Path` from what a
  nav_msgs/Path carries (points and headings): kappa = d psi / d s.

All lengths in m, angles in rad, curvature in 1/m (left turn positive), frame ``odom``.

Example
-------
A quarter circle of radius 2 m through nine waypoints: the spline's curvature in the middle is
within 1 % of 1/R.

>>> th = np.linspace(0.0, np.pi / 2, 9)
>>> p = spline_path(2.0 * np.sin(th), 2.0 * (1.0 - np.cos(th)), spacing=0.01)
>>> k = p.curvature[p.s.size // 2]
>>> bool(abs(k - 0.5) < 0.005)
True
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from robolab_ros.errors import InputError
from robolab_ros.vehicle.path import Path

ODOM = 'odom'


class RouteError(InputError):
    """A route cannot be planned (names the waypoint, the value and what is expected)."""


# ---------------------------------------------------------------------------------------------
# route validation
# ---------------------------------------------------------------------------------------------

def validate_route(x, y, frame_id=ODOM, expected_frame=ODOM, min_separation=1e-3,
                   waypoint_frames=()):
    """Check a route of waypoints; return them as float arrays (x, y) (m).

    Parameters
    ----------
    x, y : array_like (N,)
        Waypoint coordinates (m) in ``frame_id``.
    frame_id : str
        Frame of the route (a nav_msgs/Path header); must equal ``expected_frame``.
    expected_frame : str
        The frame the planner plans in.
    min_separation : float
        Consecutive waypoints closer than this (m) count as repeated.
    waypoint_frames : sequence of str
        Frames of the individual waypoints (the poses' headers); empty strings mean "the
        route's frame", any other must equal ``expected_frame``.

    Raises
    ------
    RouteError
        Fewer than 2 points, a NaN/inf coordinate, repeated consecutive points, or a frame
        other than ``expected_frame``.
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    if x.ndim != 1 or x.shape != y.shape:
        raise RouteError(f'route x and y must be 1-D of equal length; got shapes {x.shape}, '
                         f'{y.shape}')
    if frame_id != expected_frame:
        raise RouteError(f'route is in frame {frame_id!r}; expected {expected_frame!r}')
    for i, f in enumerate(waypoint_frames):
        if f and f != expected_frame:
            raise RouteError(f'waypoint {i} is in frame {f!r}; expected {expected_frame!r}')
    if x.size < 2:
        raise RouteError(f'route needs at least 2 waypoints; got {x.size}')
    bad = np.nonzero(~(np.isfinite(x) & np.isfinite(y)))[0]
    if bad.size:
        i = int(bad[0])
        raise RouteError(f'waypoint {i} is not finite: ({x[i]}, {y[i]}) m')
    gap = np.hypot(np.diff(x), np.diff(y))
    rep = np.nonzero(gap < min_separation)[0]
    if rep.size:
        i = int(rep[0])
        raise RouteError(f'waypoints {i} and {i + 1} repeat ({x[i]}, {y[i]}) m: they are '
                         f'{gap[i]:.3g} m apart; expected >= {min_separation} m')
    return x, y


# ---------------------------------------------------------------------------------------------
# spline through waypoints
# ---------------------------------------------------------------------------------------------

def spline_path(x, y, spacing=0.05, closed=False, start_heading=None, end_heading=None,
                oversample=20):
    """Smooth path through waypoints: cubic spline, resampled every ``spacing`` m of arc.

    Parameters
    ----------
    x, y : array_like (N,)
        Waypoints (m), N >= 2 (validated with :func:`validate_route`). Two waypoints give a
        straight line.
    spacing : float
        Arc length between output points (m); the last interval may be shorter.
    closed : bool
        Periodic spline through the waypoints and back to the first (which must not be
        repeated at the end); needs N >= 3.
    start_heading, end_heading : float or None
        Tangent direction (rad) imposed at the first / last waypoint (clamped end condition);
        None leaves that end natural (zero second derivative). Ignored when ``closed``.
    oversample : int
        Evaluation points per output point for the arc-length integral.

    Returns
    -------
    Path
        Points, heading psi = atan2(y', x') (unwrapped), curvature
        kappa = (x' y'' - y' x'') / |r'|^3 (1/m), and chord arc length s (m).
    """
    x, y = validate_route(x, y)
    if not (math.isfinite(spacing) and spacing > 0):
        raise InputError(f'spacing (m) must be a finite number > 0; got {spacing}')
    if closed:
        if x.size < 3:
            raise RouteError(f'a closed route needs at least 3 waypoints; got {x.size}')
        if math.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-3:
            raise RouteError('a closed route must not repeat its first waypoint at the end')
        x, y = np.append(x, x[0]), np.append(y, y[0])
    t = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    if closed:
        bcx = bcy = 'periodic'
    else:
        ends = [(2, 0.0, 0.0) if h is None else (1, math.cos(h), math.sin(h))
                for h in (start_heading, end_heading)]
        for h in (start_heading, end_heading):
            if h is not None and not math.isfinite(h):
                raise InputError(f'start/end heading (rad) must be finite; got {h}')
        bcx = tuple((order, vx) for order, vx, _ in ends)
        bcy = tuple((order, vy) for order, _, vy in ends)
    sx, sy = CubicSpline(t, x, bc_type=bcx), CubicSpline(t, y, bc_type=bcy)
    # arc length s(t) by the trapezoid rule on a fine grid, then t at uniform s
    n_fine = max(int(math.ceil(t[-1] / spacing)) * oversample, 2 * oversample)
    tf = np.linspace(0.0, t[-1], n_fine + 1)
    speed = np.hypot(sx(tf, 1), sy(tf, 1))
    sf = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(tf))])
    n_out = max(int(math.ceil(sf[-1] / spacing - 1e-9)), 1)
    s_out = np.append(np.arange(n_out) * spacing, sf[-1])
    if s_out[-1] - s_out[-2] < 0.1 * spacing and n_out > 1:   # no sliver at the end
        s_out = np.delete(s_out, -2)
    tq = np.interp(s_out, sf, tf)
    px, py = sx(tq), sy(tq)
    d1x, d1y, d2x, d2y = sx(tq, 1), sy(tq, 1), sx(tq, 2), sy(tq, 2)
    heading = np.unwrap(np.arctan2(d1y, d1x))
    kappa = (d1x * d2y - d1y * d2x) / np.power(d1x * d1x + d1y * d1y, 1.5)
    return _path(px, py, heading, kappa)


def _path(x, y, heading, kappa):
    """A Path with the chord arc length (what PathTracker measures)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    return Path(x=x, y=y, heading=heading, curvature=kappa, s=s)


def path_from_poses(x, y, heading):
    """Rebuild a Path from a nav_msgs/Path's points (m) and headings (rad).

    nav_msgs/Path has no curvature field: kappa = d psi / d s is recovered from the headings
    (second-order finite differences on the chord arc length; for an evenly sampled circle
    the relative error is d psi^2 / 24 per step). Repeated or non-finite points raise
    :class:`RouteError`.
    """
    x, y = validate_route(x, y, min_separation=1e-9)
    heading = np.unwrap(np.asarray(heading, dtype=float))
    if heading.shape != x.shape or not np.all(np.isfinite(heading)):
        raise RouteError(f'headings must be {x.size} finite angles (rad); got {heading.size}')
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    kappa = np.gradient(heading, s) if x.size > 2 else np.zeros(x.size)
    return Path(x=x, y=y, heading=heading, curvature=kappa, s=s)


def transform_path(path, pose):
    """The path moved rigidly by ``pose`` = (x0, y0, psi0) (m, m, rad): rotate, then shift."""
    x0, y0, p0 = (float(v) for v in pose)
    c, s = math.cos(p0), math.sin(p0)
    return Path(x=x0 + c * path.x - s * path.y, y=y0 + s * path.x + c * path.y,
                heading=path.heading + p0, curvature=path.curvature.copy(), s=path.s.copy())


# ---------------------------------------------------------------------------------------------
# presets
# ---------------------------------------------------------------------------------------------

def straight_path(length, spacing=0.05):
    """Straight line from the origin along +x, ``length`` m."""
    _positive('length (m)', length)
    n = max(int(math.ceil(length / spacing)), 1)
    x = np.linspace(0.0, length, n + 1)
    return _path(x, np.zeros_like(x), np.zeros_like(x), np.zeros_like(x))


def circle_path(radius, angle=2.0 * math.pi, spacing=0.05):
    """Circular arc from the origin, heading +x, turning left (``radius`` > 0) or right (< 0).

    Centre (0, radius); ``angle`` (rad) of arc; kappa = 1 / radius exactly.
    """
    if not (math.isfinite(radius) and radius != 0):
        raise InputError(f'radius (m) must be finite and non-zero; got {radius}')
    _positive('angle (rad)', angle)
    r = abs(radius)
    n = max(int(math.ceil(r * angle / spacing)), 2)
    th = np.linspace(0.0, angle, n + 1)
    sgn = 1.0 if radius > 0 else -1.0
    x, y = r * np.sin(th), sgn * r * (1.0 - np.cos(th))
    return _path(x, y, sgn * th, np.full(th.size, 1.0 / radius))


#: ISO 3888-1 (severe double lane change) at full scale: section lengths (m) of the entry lane,
#: the lane change, the offset lane, the lane change back, the exit lane and the run-out, and
#: the lateral offset (m) of the offset lane's centreline.
ISO3888_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0, 15.0)
ISO3888_OFFSET = 3.5


@dataclass(frozen=True)
class Lane:
    """One coned lane of the course: x range (m), centreline offset y (m), width (m)."""

    x_start: float
    x_end: float
    y_centre: float
    width: float


def iso3888_lanes(scale=1.0, vehicle_width=1.8):
    """The three coned lanes of ISO 3888-1, scaled: widths 1.1 b + 0.25, 1.2 b + 0.25 and
    1.3 b + 0.25 (m, b the vehicle width at full scale = ``vehicle_width`` / ``scale``)."""
    _positive('scale', scale)
    _positive('vehicle_width (m)', vehicle_width)
    a, b, c, d, e, _ = np.cumsum(ISO3888_SECTIONS) * scale
    w = vehicle_width
    return (Lane(0.0, a, 0.0, 1.1 * w + 0.25 * scale),
            Lane(b, c, ISO3888_OFFSET * scale, 1.2 * w + 0.25 * scale),
            Lane(d, e, 0.0, 1.3 * w + 0.25 * scale))


def _smoothstep5(u):
    """Quintic 10u^3 - 15u^4 + 6u^5 and its first two derivatives (zero at u = 0, 1)."""
    u = np.clip(u, 0.0, 1.0)
    return (u ** 3 * (10 - 15 * u + 6 * u * u), 30 * u * u * (1 - u) ** 2,
            60 * u * (1 - u) * (1 - 2 * u))


def double_lane_change(scale=0.1, spacing=0.05, offset=ISO3888_OFFSET):
    """Centreline of the ISO 3888-1 double lane change, scaled by ``scale``.

    Sections (full scale) 15 m entry, 30 m lane change, 25 m in the lane ``offset`` m (3.5 m)
    to the left, 25 m back, 15 m exit, 15 m run-out; lengths and offset times ``scale``
    (0.1 for the 1:10 racecar: 12.5 m long, 0.35 m offset). The lane changes follow a quintic
    smoothstep, so heading and curvature are continuous. The cone lanes' widths are in
    :func:`iso3888_lanes`.
    """
    _positive('scale', scale)
    l1, l2, l3, l4, l5, l6 = (v * scale for v in ISO3888_SECTIONS)
    A = offset * scale
    total = l1 + l2 + l3 + l4 + l5 + l6
    n = max(int(math.ceil(total / (0.25 * spacing))), 8)
    x = np.linspace(0.0, total, n + 1)
    f1, d1, dd1 = _smoothstep5((x - l1) / l2)
    f2, d2, dd2 = _smoothstep5((x - l1 - l2 - l3) / l4)
    y = A * (f1 - f2)
    dy = A * (d1 / l2 - d2 / l4)
    ddy = A * (dd1 / l2 ** 2 - dd2 / l4 ** 2)
    heading = np.arctan(dy)
    kappa = ddy / np.power(1.0 + dy * dy, 1.5)
    return _resample(x, y, heading, kappa, spacing)


def slalom(spacing_cones=1.8, amplitude=0.2, n_cones=5, lead_in=1.0, lead_out=1.0,
           spacing=0.05):
    """Weave past ``n_cones`` cones ``spacing_cones`` m apart, ``amplitude`` m to each side.

    Waypoints: the start, the end of the lead-in, one per cone alternately left and right of
    the line (the first to the left), one cone spacing after the last, the end of the lead-out;
    the path is the :func:`spline_path` through them. Defaults: an 18 m slalom at 1:10.
    """
    _positive('spacing_cones (m)', spacing_cones)
    _positive('amplitude (m)', amplitude)
    if int(n_cones) < 1:
        raise InputError(f'n_cones must be >= 1; got {n_cones}')
    _positive('lead_in (m)', lead_in)
    _positive('lead_out (m)', lead_out)
    k = np.arange(1, int(n_cones) + 1)
    xc = lead_in + k * spacing_cones
    yc = amplitude * np.where(k % 2 == 1, 1.0, -1.0)
    x_end = xc[-1] + spacing_cones
    x = np.concatenate([[0.0, lead_in], xc, [x_end, x_end + lead_out]])
    y = np.concatenate([[0.0, 0.0], yc, [0.0, 0.0]])
    return spline_path(x, y, spacing=spacing)


def _resample(x, y, heading, kappa, spacing):
    """Resample an analytic fine path at ~``spacing`` m of arc (linear in the fine samples)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    n = max(int(math.ceil(s[-1] / spacing - 1e-9)), 1)
    sq = np.linspace(0.0, s[-1], n + 1)
    return _path(np.interp(sq, s, x), np.interp(sq, s, y), np.interp(sq, s, heading),
                 np.interp(sq, s, kappa))


SCENARIOS = ('straight', 'circle', 'double_lane_change', 'slalom')


def scenario_path(name, spacing=0.05, start_pose=(0.0, 0.0, 0.0), **kw):
    """A preset reference path, moved to start at ``start_pose`` (x, y, psi) (m, m, rad).

    ``name`` and its keyword arguments:

    - ``'straight'``: ``length`` (m, default 10);
    - ``'circle'``: ``radius`` (m, default 2), ``angle`` (rad, default 2 pi);
    - ``'double_lane_change'``: ``scale`` (default 0.1, the 1:10 racecar);
    - ``'slalom'``: ``spacing_cones``, ``amplitude``, ``n_cones``, ``lead_in``, ``lead_out``.
    """
    if name == 'straight':
        path = straight_path(kw.pop('length', 10.0), spacing)
    elif name == 'circle':
        path = circle_path(kw.pop('radius', 2.0), kw.pop('angle', 2.0 * math.pi), spacing)
    elif name == 'double_lane_change':
        path = double_lane_change(kw.pop('scale', 0.1), spacing)
    elif name == 'slalom':
        path = slalom(spacing=spacing, **{k: kw.pop(k) for k in list(kw) if k in (
            'spacing_cones', 'amplitude', 'n_cones', 'lead_in', 'lead_out')})
    else:
        raise InputError(f'scenario {name!r} is unknown; expected one of {SCENARIOS}')
    if kw:
        raise InputError(f'scenario {name!r} takes no argument(s) {sorted(kw)}')
    return transform_path(path, start_pose)


def approach_speed(v_max, decel, distance_to_end):
    """Speed (m/s) that stops at the end with constant deceleration: min(v_max, sqrt(2 a d)).

    ``decel`` a (m/s^2) > 0, ``distance_to_end`` d (m) >= 0 (negative counts as 0).
    """
    _positive('decel (m/s^2)', decel)
    return min(float(v_max), math.sqrt(2.0 * decel * max(float(distance_to_end), 0.0)))


def point_in_body(pose, point):
    """A point (x, y) (m) of the odom frame in the frame of ``pose`` = (x, y, psi) (m, m, rad):
    x forward, y left (e.g. the lead vehicle seen from base_link)."""
    x0, y0, psi = (float(v) for v in pose)
    dx, dy = float(point[0]) - x0, float(point[1]) - y0
    c, s = math.cos(psi), math.sin(psi)
    return c * dx + s * dy, -s * dx + c * dy


def max_curvature_for(wheelbase, max_steer):
    """Tightest curvature (1/m) a kinematic bicycle can drive: tan(max_steer) / L (9.32)."""
    return math.tan(max_steer) / wheelbase


def _positive(name, value):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f'{name} must be a finite number > 0; got {value}')
