"""Reference paths and the projection of the vehicle onto them (L10 10.2): Path, PathTracker.

A :class:`Path` is a polyline with headings, curvature and arc length; a :class:`PathTracker`
projects the vehicle onto it once per tick (never backwards, handling the path's end) and
returns a :class:`PathProjection` with the errors the laws of :mod:`robolab_ros.vehicle.lateral`
take, in their sign convention: ``y_e`` (m) positive when the vehicle is left of the path,
``psi_e`` = psi - heading (rad) wrapped to (-pi, pi] by :func:`wrap_angle`.

Example
-------
A vehicle 0.1 m left of a straight 2 m path, at 0.5 m along it, heading 0.2 rad to the left:

>>> tracker = PathTracker(Path.from_xy([0.0, 1.0, 2.0], [0.0, 0.0, 0.0]))
>>> proj = tracker.update(0.5, 0.1, 0.2)
>>> round(proj.s, 6), round(proj.y_e, 6), round(proj.psi_e, 6), proj.at_end
(0.5, 0.1, 0.2, False)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite, check_finite_scalars


def wrap_angle(a):
    """Wrap an angle (rad) to (-pi, pi]."""
    w = math.remainder(float(a), 2.0 * math.pi)
    return math.pi if w == -math.pi else w


@dataclass(frozen=True, eq=False)
class Path:
    """A reference path as a polyline with headings and curvature.

    Attributes
    ----------
    x, y : ndarray (N,)
        Points (m) in the path's frame (``odom``), N >= 2, consecutive points distinct.
    heading : ndarray (N,)
        Tangent direction (rad).
    curvature : ndarray (N,)
        kappa (1/m), left positive.
    s : ndarray (N,)
        Arc length (m), strictly increasing.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    s: np.ndarray

    def __post_init__(self):
        arrays = {}
        for f in ('x', 'y', 'heading', 'curvature', 's'):
            a = np.asarray(getattr(self, f), dtype=float)
            if a.ndim != 1:
                raise DimensionError(f'Path.{f} must be 1-D; got shape {a.shape}')
            check_finite(f'Path.{f}', a)
            arrays[f] = a
            object.__setattr__(self, f, a)
        n = {f: a.size for f, a in arrays.items()}
        if len(set(n.values())) != 1:
            raise DimensionError(f'Path arrays must have equal lengths; got {n}')
        if arrays['x'].size < 2:
            raise InputError(f'Path needs at least 2 points; got {arrays["x"].size}')
        if np.any(np.diff(arrays['s']) <= 0):
            i = int(np.argmax(np.diff(arrays['s']) <= 0))
            raise InputError(f'Path.s must be strictly increasing (m); s[{i}] = '
                             f'{arrays["s"][i]}, s[{i + 1}] = {arrays["s"][i + 1]}')
        seg = np.hypot(np.diff(arrays['x']), np.diff(arrays['y']))
        if np.any(seg < 1e-9):
            i = int(np.argmax(seg < 1e-9))
            raise InputError(f'Path points {i} and {i + 1} coincide at '
                             f'({arrays["x"][i]}, {arrays["y"][i]}) m')

    @classmethod
    def from_xy(cls, x, y):
        """A path through the points (m) with chord arc length, finite-difference heading and
        curvature kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^1.5."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if x.shape != y.shape or x.ndim != 1 or x.size < 2:
            raise DimensionError(f'x and y must be equal 1-D arrays of >= 2 points; got '
                                 f'{x.shape}, {y.shape}')
        check_finite('x, y', np.concatenate([x, y]))
        seg = np.hypot(np.diff(x), np.diff(y))
        if np.any(seg < 1e-9):
            i = int(np.argmax(seg < 1e-9))
            raise InputError(f'points {i} and {i + 1} coincide at ({x[i]}, {y[i]}) m')
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if x.size == 2:
            h = math.atan2(y[1] - y[0], x[1] - x[0])
            return cls(x, y, np.full(2, h), np.zeros(2), s)
        dx, dy = np.gradient(x, s), np.gradient(y, s)
        ddx, ddy = np.gradient(dx, s), np.gradient(dy, s)
        heading = np.unwrap(np.arctan2(dy, dx))
        kappa = (dx * ddy - dy * ddx) / np.power(dx * dx + dy * dy, 1.5)
        return cls(x, y, heading, kappa, s)

    @property
    def length(self):
        """Total arc length (m)."""
        return float(self.s[-1])

    def sample(self, s):
        """(x, y, heading, curvature) at arc length s (m), clamped to [0, length]."""
        s = min(max(float(s), 0.0), self.length)
        i = int(np.clip(np.searchsorted(self.s, s, side='right') - 1, 0, self.s.size - 2))
        t = (s - self.s[i]) / (self.s[i + 1] - self.s[i])
        return (self.x[i] + t * (self.x[i + 1] - self.x[i]),
                self.y[i] + t * (self.y[i + 1] - self.y[i]),
                self.heading[i] + t * wrap_angle(self.heading[i + 1] - self.heading[i]),
                self.curvature[i] + t * (self.curvature[i + 1] - self.curvature[i]))


@dataclass(frozen=True)
class PathProjection:
    """The vehicle's projection onto the path (one :meth:`PathTracker.update`).

    Attributes
    ----------
    s : float
        Arc length of the projection (m), never decreasing between updates, in [0, length].
    index : int
        Segment index i (the projection lies between points i and i+1).
    x, y : float
        Foot point (m) (on the extension of the first / last segment before the start / past
        the end).
    heading, curvature : float
        Path tangent (rad) and curvature (1/m) there.
    y_e : float
        Signed lateral offset (m), left of the path positive.
    psi_e : float
        psi - heading (rad), wrapped to (-pi, pi].
    at_end : bool
        The projection reached the last point (within the tracker's end tolerance) or passed it.
    distance_to_end : float
        length - s (m), >= 0.
    distance_past_end : float
        How far (m) beyond the last point the vehicle's projection lies on the extended last
        segment (0 until the end is passed).
    """

    s: float
    index: int
    x: float
    y: float
    heading: float
    curvature: float
    y_e: float
    psi_e: float
    at_end: bool
    distance_to_end: float
    distance_past_end: float


class PathTracker:
    """Nearest point on a polyline path that never jumps backwards and handles the path's end.

    Each update searches the segments from the previous projection forward, over at most
    ``search_ahead`` metres of arc, and takes the FIRST local minimum of the distance (not the
    global one), so a path that comes back near itself (a hairpin, a figure of eight) is not
    short-cut, and the projection's arc length s never decreases (when the vehicle backs up
    it stays at the last s). Before the first point and past the last one the errors are
    taken against the extended end segments.

    Parameters
    ----------
    path : Path
    search_ahead : float
        Arc length (m) searched ahead of the last projection per update; make it larger than
        the distance travelled per update.
    end_tolerance : float
        Distance to the end (m) at which ``at_end`` becomes true.
    """

    def __init__(self, path, search_ahead=5.0, end_tolerance=0.05):
        if not isinstance(path, Path):
            raise InputError(f'path must be a Path; got {type(path).__name__}')
        check_finite_scalars(search_ahead=search_ahead, end_tolerance=end_tolerance)
        if not search_ahead > 0 or end_tolerance < 0:
            raise InputError('search_ahead (m) must be > 0 and end_tolerance (m) >= 0; got '
                             f'{search_ahead}, {end_tolerance}')
        self.path = path
        self.search_ahead = float(search_ahead)
        self.end_tolerance = float(end_tolerance)
        p = path
        self._ax, self._ay = p.x[:-1], p.y[:-1]
        self._dx, self._dy = np.diff(p.x), np.diff(p.y)
        self._len2 = self._dx ** 2 + self._dy ** 2
        self._seg_len = np.sqrt(self._len2)
        self.reset()

    def reset(self, s0=0.0):
        """Restart the search at arc length ``s0`` (m); ``None`` starts with a global nearest
        search on the first update (for a vehicle placed anywhere along the path)."""
        self._global = s0 is None
        s0 = 0.0 if s0 is None else min(max(float(s0), 0.0), self.path.length)
        self._i = int(np.clip(np.searchsorted(self.path.s, s0, side='right') - 1, 0,
                              self.path.s.size - 2))
        self._s = s0

    @property
    def s(self):
        """Arc length (m) of the last projection."""
        return self._s

    def _project(self, idx, px, py):
        """Clamped segment parameters t, foot points and distances for segments ``idx``."""
        t = ((px - self._ax[idx]) * self._dx[idx] + (py - self._ay[idx]) * self._dy[idx]) \
            / self._len2[idx]
        t = np.clip(t, 0.0, 1.0)
        fx = self._ax[idx] + t * self._dx[idx]
        fy = self._ay[idx] + t * self._dy[idx]
        return t, np.hypot(px - fx, py - fy)

    def update(self, x, y, psi):
        """Project the vehicle's reference point (x, y) (m) with heading psi (rad).

        Returns
        -------
        PathProjection
        """
        check_finite_scalars(x=x, y=y, psi=psi)
        p, n_seg = self.path, self.path.s.size - 1
        if self._global:
            t, d = self._project(np.arange(n_seg), x, y)
            self._i = int(np.argmin(d))
            self._s = float(p.s[self._i] + t[self._i] * self._seg_len[self._i])
            self._global = False
        i0 = self._i
        i1 = int(np.searchsorted(p.s, p.s[i0] + self.search_ahead, side='right'))
        idx = np.arange(i0, min(max(i1, i0 + 1), n_seg))
        t, d = self._project(idx, x, y)
        # first local minimum of the distance along the path
        rising = np.nonzero(d[1:] > d[:-1] + 1e-12)[0]
        j = int(rising[0]) if rising.size else int(idx.size - 1)
        i, ti = int(idx[j]), float(t[j])
        s_new = float(p.s[i] + ti * self._seg_len[i])
        if s_new < self._s:  # never backwards
            i, s_new = self._i, self._s
            ti = (s_new - p.s[i]) / self._seg_len[i]
        self._i, self._s = i, s_new
        # errors against the segment line (extended beyond the path's ends)
        t_line = ((x - self._ax[i]) * self._dx[i] + (y - self._ay[i]) * self._dy[i]) \
            / self._len2[i]
        past_end = 0.0
        if i == n_seg - 1 and t_line > 1.0:
            ti = t_line
            past_end = (t_line - 1.0) * self._seg_len[i]
        elif i == 0 and t_line < 0.0 and self._s == 0.0:
            ti = t_line
        fx = self._ax[i] + ti * self._dx[i]
        fy = self._ay[i] + ti * self._dy[i]
        tx, ty = self._dx[i] / self._seg_len[i], self._dy[i] / self._seg_len[i]
        y_e = tx * (y - fy) - ty * (x - fx)
        tc = min(max(ti, 0.0), 1.0)
        heading = p.heading[i] + tc * wrap_angle(p.heading[i + 1] - p.heading[i])
        kappa = p.curvature[i] + tc * (p.curvature[i + 1] - p.curvature[i])
        to_end = max(p.length - self._s, 0.0)
        return PathProjection(s=self._s, index=i, x=float(fx), y=float(fy),
                              heading=float(wrap_angle(heading)), curvature=float(kappa),
                              y_e=float(y_e), psi_e=wrap_angle(psi - heading),
                              at_end=bool(to_end <= self.end_tolerance or past_end > 0),
                              distance_to_end=to_end, distance_past_end=past_end)

    def point_ahead(self, distance):
        """(x, y, heading, curvature) of the path ``distance`` (m) ahead of the last projection
        (clamped at the end), e.g. the target of the preview controller."""
        return self.path.sample(self._s + float(distance))
