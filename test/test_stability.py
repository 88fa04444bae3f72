"""Static stability of a wheeled platform (§9.1): support polygon and stability margin.

References: closed forms (rectangle and triangle margins, the incircle, the tipping angle
on a slope tan(phi) = (B/2) / h and the rollover threshold a_y = g B / (2 h)), matplotlib's
point-in-polygon test and a brute-force distance to the sampled boundary.
"""

import math

import numpy as np
import pytest
from matplotlib.path import Path

from robolab_ros.errors import InputError
from robolab_ros.vehicle.stability import (G, projected_cog, stability_margin,
                                           static_stability, support_polygon,
                                           tipping_acceleration, wheel_contact_points)
from robolab_ros.vehicle.wheels import Wheel, WheelConfiguration, wheel_at

RNG = np.random.default_rng(91)


def shoelace(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_support_polygon_is_the_convex_hull_counter_clockwise():
    corners = np.array([[1.0, 0.5], [-1.0, 0.5], [-1.0, -0.5], [1.0, -0.5]])
    extra = np.array([[0.0, 0.0], [0.3, -0.2], [1.0, 0.0], [0.0, 0.5]])   # inside, on edges
    pts = np.vstack([extra, corners])[RNG.permutation(8)]
    poly = support_polygon(np.column_stack([pts, np.zeros(8)]))          # z ignored
    assert sorted(map(tuple, poly)) == sorted(map(tuple, corners))
    assert shoelace(poly) == pytest.approx(2.0)                          # > 0: ccw


def test_margin_closed_forms_rectangle_and_incircle():
    poly = support_polygon([[0, 0], [2.0, 0], [2.0, 1.2], [0, 1.2]])
    for x, y in RNG.uniform([0, 0], [2.0, 1.2], (50, 2)):
        m = stability_margin(poly, [x, y])
        assert m.stable and m.margin == pytest.approx(min(x, 2 - x, y, 1.2 - y), abs=1e-14)
    # a triangle's incentre is the inradius r = area / semi-perimeter from every edge
    for _ in range(20):
        tri = RNG.uniform(-1, 1, (3, 2))
        la, lb, lc = (np.linalg.norm(tri[1] - tri[2]), np.linalg.norm(tri[2] - tri[0]),
                      np.linalg.norm(tri[0] - tri[1]))
        s = (la + lb + lc) / 2
        area = math.sqrt(max(s * (s - la) * (s - lb) * (s - lc), 0.0))        # Heron
        if area < 1e-3:
            continue
        incentre = (la * tri[0] + lb * tri[1] + lc * tri[2]) / (la + lb + lc)
        m = stability_margin(support_polygon(tri), incentre)
        assert m.margin == pytest.approx(area / s, rel=1e-12)


def test_margin_sign_and_size_against_point_in_polygon_and_sampled_boundary():
    pts = RNG.normal(size=(9, 2))
    poly = support_polygon(pts)
    path = Path(np.vstack([poly, poly[:1]]), closed=True)
    samples = np.concatenate([poly[i] + np.linspace(0, 1, 4001)[:, None]
                              * (poly[(i + 1) % len(poly)] - poly[i]) for i in range(len(poly))])
    edge = max(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1))
    for p in RNG.uniform(-3, 3, (100, 2)):
        m = stability_margin(poly, p)
        assert m.stable == path.contains_point(p)
        brute = np.min(np.linalg.norm(samples - p, axis=1))
        assert abs(m.margin) == pytest.approx(brute, abs=edge / 4000 + 1e-12)
        a, b = m.polygon[list(m.edge)]
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        assert np.linalg.norm(a + t * (b - a) - p) == pytest.approx(abs(m.margin), abs=1e-12)


def test_tipping_on_a_slope_and_in_a_turn_closed_forms():
    B, h = 1.55, 0.55               # the passenger car's track and a CoG height (m)
    contacts = [[1.2, B / 2], [1.2, -B / 2], [-1.4, B / 2], [-1.4, -B / 2]]
    cog = (0.0, 0.0, h)
    for phi in np.linspace(0, 1.2, 13):
        # a slope rising along +y: gravity has a -y component in the platform frame
        m = static_stability(contacts, cog, gravity=(0.0, -G * math.sin(phi),
                                                      -G * math.cos(phi)))
        assert m.margin == pytest.approx(B / 2 - h * math.tan(phi), abs=1e-12)
    phi_tip = math.atan(B / (2 * h))
    assert static_stability(contacts, cog, gravity=(0, -G * math.sin(phi_tip * 0.999),
                                                    -G * math.cos(phi_tip * 0.999))).stable
    a_y = tipping_acceleration(contacts, cog, direction=(0.0, 1.0))
    assert a_y == pytest.approx(G * B / (2 * h), rel=1e-12)              # rollover threshold
    a_x = tipping_acceleration(contacts, cog, direction=(-1.0, 0.0))      # braking
    assert a_x == pytest.approx(G * 1.2 / h, rel=1e-12)
    # at that acceleration the margin is zero; just below it positive
    for k, sign in ((0.999, 1), (1.001, -1)):
        m = static_stability(contacts, cog, acceleration=(0.0, k * a_y, 0.0))
        assert np.sign(m.margin) == sign
    assert projected_cog(cog, acceleration=(0, a_y, 0))[1] == pytest.approx(-B / 2)


def test_contact_points_of_a_wheel_configuration():
    # a differential drive with a castor trailing 4 cm behind its swivel at the back
    left, right = wheel_at(0.0, 0.25, 0.0, 0.1), wheel_at(0.0, -0.25, 0.0, 0.1)
    swivel = wheel_at(-0.4, 0.0, 0.0, 0.05)
    castor = Wheel('castor', swivel.alpha, swivel.beta, swivel.l, 0.05, d=0.04)
    cfg = WheelConfiguration([left, right, castor])
    pts = wheel_contact_points(cfg)
    np.testing.assert_allclose(pts[:2], [[0.0, 0.25], [0.0, -0.25]], atol=1e-15)
    # its rolling direction is +x (heading 0): the contact point is 4 cm along it
    np.testing.assert_allclose(pts[2], [-0.36, 0.0], atol=1e-15)
    m = static_stability(cfg, (-0.1, 0.0, 0.2))
    assert m.stable and m.margin == pytest.approx(0.1, abs=1e-12)       # the wheel axle


def test_bad_input_is_named():
    with pytest.raises(InputError, match='at least three contact points; got 2'):
        support_polygon([[0, 0], [1, 0]])
    with pytest.raises(InputError, match='lie on one line'):
        support_polygon([[0, 0], [1, 1], [2, 2], [3, 3]])
    with pytest.raises(InputError, match=r'cog height cog\[2\] \(m\) must be >= 0'):
        projected_cog((0, 0, -0.1))
    with pytest.raises(InputError, match='must point down'):
        projected_cog((0, 0, 0.3), acceleration=(0, 0, -10.0))
    with pytest.raises(InputError, match='convex and counter-clockwise'):
        stability_margin([[0, 0], [0, 1], [1, 1], [1, 0]], [0.5, 0.5])      # clockwise
    with pytest.raises(InputError, match='points .* must be finite'):
        support_polygon([[0, 0], [1, 0], [np.nan, 1]])
    with pytest.raises(InputError, match='direction must be a non-zero'):
        tipping_acceleration([[0, 0], [1, 0], [0, 1]], (0.2, 0.2, 0.1), (0.0, 0.0))
