"""Parallel robots (5.2), (5.3): Gruebler examples, planar legged platform IK and FK."""


import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.parallel import (PLANAR, PRISMATIC, REVOLUTE, SPATIAL,
                                              SPHERICAL, UNIVERSAL, PlanarLeggedPlatform,
                                              PlatformPose, grubler, planar_legged_mobility)

def test_grubler_examples():
    assert grubler(PLANAR, 4, [REVOLUTE] * 4) == 1                       # four-bar
    assert grubler(SPATIAL, 14, [UNIVERSAL, PRISMATIC, SPHERICAL] * 6) == 6  # Stewart
    assert planar_legged_mobility(2) == 3                                # notes' 2-leg robot
    assert grubler(PLANAR, 6, [REVOLUTE, PRISMATIC, REVOLUTE] * 2) == 3
    assert planar_legged_mobility(3) == 3                                # 3-RPR
    # serial planar 2R arm: 3 bodies, 2 joints
    assert grubler(PLANAR, 3, [REVOLUTE] * 2) == 2
    # five-bar linkage: 2 DoF; a rigid triangle of 3 bars: 0 (a structure)
    assert grubler(PLANAR, 5, [REVOLUTE] * 5) == 2
    assert grubler(PLANAR, 3, [REVOLUTE] * 3) == 0
    with pytest.raises(InputError, match='m must be'):
        grubler(4, 3, [1])
    with pytest.raises(InputError, match='joint DoF'):
        grubler(PLANAR, 3, [3])


@pytest.fixture
def two_leg():
    return PlanarLeggedPlatform(base_points=[[-0.5, 0.0], [0.5, 0.0]],
                                platform_points=[[-0.1, 0.0], [0.1, 0.0]])


def test_inverse_kinematics_is_5_2(two_leg):
    pose = PlatformPose(0.1, 0.6, 0.2)
    x = np.array([pose.x, pose.y])
    R = np.array([[np.cos(pose.phi), -np.sin(pose.phi)], [np.sin(pose.phi), np.cos(pose.phi)]])
    for n in range(2):
        b, p = two_leg.base_points[n], two_leg.platform_points[n]
        l_vec = two_leg.leg_vectors(pose)[n]
        p_vec = -R @ p  # the notes' platform vector: platform joint -> endpoint
        np.testing.assert_allclose(b + l_vec + p_vec, x, atol=1e-15)      # (5.2)
        assert two_leg.inverse(pose)[n] == pytest.approx(np.linalg.norm(x - p_vec - b))


def test_two_leg_forward_with_known_orientation_matches_circle_intersection(two_leg):
    pose = PlatformPose(0.1, 0.6, 0.2)
    L = two_leg.inverse(pose)
    sols = two_leg.forward(L, phi=pose.phi)
    # independent closed form: the platform origin lies on two circles centred at
    # c_n = b_n - R p_n with radii l_n
    R = np.array([[np.cos(0.2), -np.sin(0.2)], [np.sin(0.2), np.cos(0.2)]])
    c = two_leg.base_points - two_leg.platform_points @ R.T
    d = np.linalg.norm(c[1] - c[0])
    a = (L[0] ** 2 - L[1] ** 2 + d ** 2) / (2 * d)
    h = np.sqrt(L[0] ** 2 - a ** 2)
    u = (c[1] - c[0]) / d
    mid = c[0] + a * u
    perp = np.array([-u[1], u[0]])
    expected = sorted([tuple(mid + h * perp), tuple(mid - h * perp)])
    got = sorted([(s.x, s.y) for s in sols])
    assert len(sols) == 2
    np.testing.assert_allclose(got, expected, atol=1e-9)
    for s in sols:
        assert s.phi == pytest.approx(0.2)
        np.testing.assert_allclose(two_leg.inverse(s), L, atol=1e-9)


def test_two_leg_needs_orientation(two_leg):
    with pytest.raises(InputError, match='give phi'):
        two_leg.forward([0.6, 0.6])


def test_three_rpr_forward_finds_every_assembly_mode():
    """3-RPR: three leg lengths fix the pose with several solutions; each reproduces them."""
    robot = PlanarLeggedPlatform(base_points=[[0.794, 0.167], [-0.92, 0.423], [0.138, 0.652]],
                                 platform_points=[[0.039, 0.376], [0.596, -0.179],
                                                  [-0.395, -0.13]])
    pose = PlatformPose(0.253, -0.061, 0.53)
    L = robot.inverse(pose)
    sols = robot.forward(L)
    assert len(sols) == 6  # the most a 3-RPR can have
    assert min(max(abs(s.x - pose.x), abs(s.y - pose.y), abs(s.phi - pose.phi))
               for s in sols) < 1e-7
    for s in sols:
        np.testing.assert_allclose(robot.inverse(s), L, atol=1e-9)
    # independent count: for each phi, legs 1 and 2 put the platform origin on two circle
    # intersections; leg 3's length error along each branch changes sign once per solution
    phis = np.linspace(-np.pi, np.pi, 100001)
    c_, s_ = np.cos(phis)[:, None], np.sin(phis)[:, None]
    P, B = robot.platform_points, robot.base_points
    RP = np.stack([c_ * P[:, 0] - s_ * P[:, 1], s_ * P[:, 0] + c_ * P[:, 1]], -1)  # (N, 3, 2)
    c0, c1 = B[0] - RP[:, 0], B[1] - RP[:, 1]
    d = np.linalg.norm(c1 - c0, axis=1)
    a = (L[0] ** 2 - L[1] ** 2 + d ** 2) / (2 * d)
    with np.errstate(invalid='ignore'):
        h = np.sqrt(L[0] ** 2 - a ** 2)  # NaN where the two circles do not meet
    u = (c1 - c0) / d[:, None]
    perp = np.stack([-u[:, 1], u[:, 0]], -1)
    roots = 0
    for sign in (1.0, -1.0):
        xy = c0 + a[:, None] * u + sign * h[:, None] * perp
        err = np.linalg.norm(xy + RP[:, 2] - B[2], axis=1) - L[2]
        ok = np.isfinite(err[1:]) & np.isfinite(err[:-1])
        roots += int(np.sum(ok & (np.sign(err[1:]) != np.sign(err[:-1]))))
    assert len(sols) == roots
    poses = np.array([s.as_array() for s in sols])
    for i in range(len(poses)):
        for j in range(i):
            assert np.abs(poses[i] - poses[j]).max() > 1e-6


def test_unassemblable_lengths_give_no_solution(two_leg):
    assert two_leg.forward([0.1, 0.1], phi=0.0) == []  # legs too short to meet


def test_bad_inputs(two_leg):
    with pytest.raises(DimensionError, match='lengths'):
        two_leg.forward([0.5, 0.5, 0.5], phi=0.0)
    with pytest.raises(InputError, match='>= 0'):
        two_leg.forward([-0.5, 0.5], phi=0.0)
    with pytest.raises(DimensionError, match='pose'):
        two_leg.inverse([0.0, 0.0])
    with pytest.raises(DimensionError, match='platform_points'):
        PlanarLeggedPlatform([[0, 0], [1, 0]], [[0, 0]])
