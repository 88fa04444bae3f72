"""Static stability of a wheeled platform (L9 §9.1).

"Stability is guaranteed with three wheels if the center of gravity is within the triangle
formed by the ground contact points of the wheels. It is improved by 4 and more wheels."
(§9.1). In general the contact points span a *support polygon*, their convex hull on the
ground; the platform stands while the CoG's projection along gravity lies inside it, and the
*stability margin* is the projection's distance to the nearest edge (> 0 inside, < 0
outside): how far the CoG may move before the platform tips about that edge.

On a slope, or while the platform accelerates, the CoG is projected along the effective
gravity g - a instead of straight down (:func:`projected_cog`): the projection moves
downhill, or against the acceleration, by h |a_horizontal| / |g_z - a_z| for a CoG height h.
:func:`tipping_acceleration` is the horizontal acceleration at which the margin in a
direction reaches zero, g d / h: the rollover threshold (static stability factor) of a
vehicle for d = B / 2.

Frames: the platform frame R of :mod:`robolab_ros.vehicle.wheels` (x forward, y left, z up,
the contact points at z = 0); points in m, accelerations in m/s^2 in that frame.

Example
-------
A differential-drive robot with a castor at the back: the triangle of its three contacts,
the CoG 5 cm behind the wheel axle, 0.3 m high. It stands with a margin of 5 cm to the axle
(the nearest edge), and braking at 1.635 m/s^2 tips it forward over that axle.

>>> contacts = [(0.0, 0.2), (0.0, -0.2), (-0.3, 0.0)]
>>> m = static_stability(contacts, cog=(-0.05, 0.0, 0.3))
>>> m.stable, round(m.margin, 4), m.polygon[list(m.edge)].tolist()
(True, 0.05, [[0.0, -0.2], [0.0, 0.2]])
>>> round(tipping_acceleration(contacts, (-0.05, 0.0, 0.3), direction=(-1.0, 0.0)), 3)
1.635
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from robolab_ros.errors import DimensionError, InputError, check_finite

__all__ = ['StabilityMargin', 'support_polygon', 'wheel_contact_points', 'projected_cog',
           'stability_margin', 'static_stability', 'tipping_acceleration', 'G']

G = 9.81


def support_polygon(points):
    """The support polygon of ground contact points: their convex hull, counter-clockwise.

    Parameters
    ----------
    points : array (N, 2) or (N, 3)
        Contact points (m) in the platform frame; a z column is ignored (ground plane).

    Returns
    -------
    ndarray (k, 2)
        Hull vertices counter-clockwise (points inside the hull or on an edge are dropped).

    Raises
    ------
    InputError
        Fewer than three points, or all on one line: no area, no static stability (§9.1).
    """
    pts = check_finite('points (m)', points)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise DimensionError(f'points has shape {pts.shape}; expected (N, 2) or (N, 3)')
    pts = pts[:, :2]
    if pts.shape[0] < 3:
        raise InputError(f'a support polygon needs at least three contact points; got '
                         f'{pts.shape[0]}')
    try:
        hull = ConvexHull(pts)
    except QhullError:
        raise InputError(f'the contact points {pts.tolist()} lie on one line: the support '
                         'polygon has no area') from None
    if hull.volume <= 1e-12 * max(1.0, np.ptp(pts, axis=0).max()) ** 2:
        raise InputError(f'the contact points {pts.tolist()} lie on one line: the support '
                         'polygon has no area')
    return pts[hull.vertices]            # qhull returns 2-D hull vertices counter-clockwise


def wheel_contact_points(config):
    """Ground contact points (N, 2) (m) of the wheels of a
    :class:`~robolab_ros.vehicle.wheels.WheelConfiguration`, in its order.

    A wheel touches the ground below its centre A = l (cos alpha, sin alpha); a castor wheel
    d behind its steering axis along its rolling direction, at its current beta.
    """
    out = []
    for w in config.wheels:
        p = w.l * np.array([math.cos(w.alpha), math.sin(w.alpha)])
        if w.kind == 'castor':
            p = p + w.d * np.array([math.sin(w.alpha + w.beta), -math.cos(w.alpha + w.beta)])
        out.append(p)
    return np.array(out)


def projected_cog(cog, gravity=(0.0, 0.0, -G), acceleration=(0.0, 0.0, 0.0)):
    """Where the line through the CoG along the effective gravity g - a meets the ground.

    Parameters
    ----------
    cog : array (3,)
        CoG in the platform frame (m), height cog[2] >= 0 above the contact plane.
    gravity : array (3,)
        Gravity in the platform frame (m/s^2): (0, 0, -g) on level ground; on a slope of
        angle phi rising along +x, (g sin(phi), 0, -g cos(phi)).
    acceleration : array (3,)
        The platform's acceleration (m/s^2) in its frame.

    Returns
    -------
    ndarray (2,)
    """
    c = check_finite('cog (m)', cog)
    g = check_finite('gravity (m/s^2)', gravity)
    a = check_finite('acceleration (m/s^2)', acceleration)
    for name, v in (('cog', c), ('gravity', g), ('acceleration', a)):
        if v.shape != (3,):
            raise DimensionError(f'{name} has shape {v.shape}; expected (3,)')
    if c[2] < 0:
        raise InputError(f'cog height cog[2] (m) must be >= 0; got {c[2]}')
    e = g - a
    if not e[2] < 0:
        raise InputError(f'the effective gravity g - a = {e.tolist()} m/s^2 must point down '
                         '(negative z): the platform would lift off')
    return c[:2] + c[2] * e[:2] / -e[2]


@dataclass(frozen=True)
class StabilityMargin:
    """A point against a support polygon.

    Attributes
    ----------
    margin : float
        Signed distance (m) from the point to the polygon's boundary: > 0 inside (stable),
        < 0 outside (it tips), 0 on an edge.
    stable : bool
        margin > 0.
    edge : tuple of int
        Indices (i, i + 1) into ``polygon`` of the nearest edge's vertices: the tipping axis.
    point : ndarray (2,)
        The point (the projected CoG), m.
    polygon : ndarray (k, 2)
        The support polygon, counter-clockwise.
    """

    margin: float
    stable: bool
    edge: tuple
    point: np.ndarray
    polygon: np.ndarray


def _edges(poly):
    a = poly
    b = np.roll(poly, -1, axis=0)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    normal = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]    # outward (ccw polygon)
    return a, b, d, length, normal


def stability_margin(polygon, point):
    """Signed distance (m) of ``point`` from the boundary of a convex ``polygon`` (§9.1).

    Parameters
    ----------
    polygon : array (k, 2)
        Convex, counter-clockwise (as :func:`support_polygon` returns it).
    point : array (2,)

    Returns
    -------
    StabilityMargin
    """
    poly = check_finite('polygon (m)', polygon)
    p = check_finite('point (m)', point)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise DimensionError(f'polygon has shape {poly.shape}; expected (k, 2), k >= 3')
    if p.shape != (2,):
        raise DimensionError(f'point has shape {p.shape}; expected (2,)')
    a, _, d, length, normal = _edges(poly)
    d_next = np.roll(d, -1, axis=0)
    if np.any(d[:, 0] * d_next[:, 1] - d[:, 1] * d_next[:, 0] < -1e-12 * length.max() ** 2):
        raise InputError('polygon must be convex and counter-clockwise (use support_polygon)')
    out = np.einsum('ij,ij->i', p - a, normal)               # > 0: outside that edge's line
    if np.all(out <= 0):
        # inside a convex polygon the nearest boundary point is on the nearest edge line
        i = int(np.argmax(out))
        margin = float(-out[i])
    else:
        s = np.clip(np.einsum('ij,ij->i', p - a, d) / length ** 2, 0.0, 1.0)
        dist = np.linalg.norm(a + s[:, None] * d - p, axis=1)   # to each edge segment
        i = int(np.argmin(dist))
        margin = -float(dist[i])
    return StabilityMargin(margin=margin, stable=margin > 0, edge=(i, (i + 1) % len(poly)),
                           point=p.copy(), polygon=poly.copy())


def static_stability(contacts, cog, gravity=(0.0, 0.0, -G), acceleration=(0.0, 0.0, 0.0)):
    """Static stability of a platform (§9.1): the projected CoG against the support polygon.

    ``contacts`` (N, 2) or (N, 3) contact points or a
    :class:`~robolab_ros.vehicle.wheels.WheelConfiguration`; the other arguments as in
    :func:`projected_cog`. Returns a :class:`StabilityMargin`.
    """
    if hasattr(contacts, 'wheels'):
        contacts = wheel_contact_points(contacts)
    return stability_margin(support_polygon(contacts), projected_cog(cog, gravity, acceleration))


def tipping_acceleration(contacts, cog, direction, g=G):
    """Horizontal acceleration (m/s^2) along ``direction`` at which the platform tips.

    Accelerating along u moves the projected CoG by -h a u / g; it reaches the polygon's edge
    after the distance d from the CoG's ground point along -u, so a_tip = g d / h (for a
    vehicle turning, d = B / 2: the rollover threshold a_y = g B / (2 h)). 0 when the CoG's
    ground point is already outside; inf for a CoG on the ground.

    Parameters
    ----------
    contacts : array (N, 2) or WheelConfiguration
    cog : array (3,)
        CoG (m), height cog[2] above the contacts.
    direction : array (2,)
        Direction of the acceleration in the ground plane (normalised here).
    g : float
        m/s^2.
    """
    if hasattr(contacts, 'wheels'):
        contacts = wheel_contact_points(contacts)
    poly = support_polygon(contacts)
    u = check_finite('direction', direction)
    if u.shape != (2,) or not np.linalg.norm(u) > 0:
        raise InputError(f'direction must be a non-zero (2,) vector; got {u.tolist()}')
    u = u / np.linalg.norm(u)
    c = check_finite('cog (m)', cog)
    if c.shape != (3,) or c[2] < 0:
        raise InputError(f'cog must be (x, y, h) with h >= 0 m; got {c.tolist()}')
    base = stability_margin(poly, c[:2])
    if not base.stable:
        return 0.0
    if c[2] == 0:
        return math.inf
    a, _, _, _, normal = _edges(poly)
    # the ray c - t u leaves through the first edge line it crosses: n.(c - t u - a) = 0
    rate = normal @ -u
    gap = np.einsum('ij,ij->i', a - c[:2], normal)           # > 0 inside
    t = np.where(rate > 1e-15, gap / np.where(rate > 1e-15, rate, 1.0), math.inf)
    return float(g * t.min() / c[2])
