"""The notes' planar 2-DoF arm (4.1)-(4.5): FK, Jacobian, IK with both elbows, the URDF."""


import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.manipulator.planar import (OutOfReachError, Planar2DofParams, planar_elbow,
                                            planar_fk, planar_ik, planar_ik_both,
                                            planar_jacobian)
from robolab_ros.robots import PLANAR_2DOF_JOINTS, planar_2dof_urdf_path

P = Planar2DofParams()

def test_fk_known_configurations():
    np.testing.assert_allclose(planar_fk([0, 0]), [P.l1 + P.l2, 0], atol=1e-15)
    np.testing.assert_allclose(planar_fk([np.pi / 2, 0]), [0, P.l1 + P.l2], atol=1e-15)
    np.testing.assert_allclose(planar_fk([0, np.pi]), [P.l1 - P.l2, 0], atol=1e-15)
    np.testing.assert_allclose(planar_fk([np.pi / 2, -np.pi / 2]), [P.l2, P.l1], atol=1e-15)
    np.testing.assert_allclose(planar_elbow([np.pi / 2, 1.0]), [0, P.l1], atol=1e-15)


def test_jacobian_is_derivative_of_fk():
    h = 1e-6
    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, (50, 2)):
        fd = np.column_stack([(planar_fk(q + h * e) - planar_fk(q - h * e)) / (2 * h)
                              for e in np.eye(2)])
        np.testing.assert_allclose(planar_jacobian(q), fd, atol=1e-9)
        # det J = l1 l2 sin q2: singular exactly at q2 = 0, pi
        np.testing.assert_allclose(np.linalg.det(planar_jacobian(q)),
                                   P.l1 * P.l2 * np.sin(q[1]), atol=1e-14)


def test_ik_returns_both_elbows_and_round_trips():
    rng = np.random.default_rng(1)
    for q in rng.uniform([-np.pi, -np.pi], [np.pi, np.pi], (200, 2)):
        x = planar_fk(q)
        up, down = planar_ik_both(x)
        assert up[1] <= 0 <= down[1]
        for sol in (up, down):
            np.testing.assert_allclose(planar_fk(sol), x, atol=1e-12)
        # the original configuration is one of the two (angles mod 2 pi)
        wrap = lambda a: np.angle(np.exp(1j * a))  # noqa: E731
        assert min(np.abs(wrap(sol - q)).max() for sol in (up, down)) < 1e-9
        chosen = planar_ik(x, elbow='down' if q[1] > 0 else 'up')
        np.testing.assert_allclose(wrap(chosen - q), 0, atol=1e-9)


def test_ik_on_workspace_boundary_is_stretched_arm():
    up, down = planar_ik_both([0.0, P.l1 + P.l2])
    np.testing.assert_allclose(up, [np.pi / 2, 0], atol=1e-12)
    np.testing.assert_allclose(down, up, atol=1e-12)


@pytest.mark.parametrize('x', [[1.0, 0.0], [0.5, 0.8], [0.05, 0.0], [0.0, 0.0]])
def test_ik_out_of_reach_raises(x):
    with pytest.raises(OutOfReachError, match='reaches'):
        planar_ik(x)
    assert issubclass(OutOfReachError, InputError)


def test_bad_inputs():
    with pytest.raises(DimensionError, match='q has shape'):
        planar_fk([0, 0, 0])
    with pytest.raises(InputError, match='finite'):
        planar_jacobian([np.nan, 0])
    with pytest.raises(InputError, match='elbow'):
        planar_ik([0.5, 0.2], elbow='left')
    with pytest.raises(InputError, match='l1'):
        Planar2DofParams(l1=0.0)
    with pytest.raises(InputError, match='m2'):
        Planar2DofParams(m2=-1.0)


def test_fk_orientation_is_the_urdf_tip_frame_angle(arm2):
    # independent reference: the tip frame of the URDF through pinocchio; its x axis in the
    # base's (x, z) plane is the notes' endpoint orientation
    for q in np.random.default_rng(3).uniform(-2 * np.pi, 2 * np.pi, (50, 2)):
        pose = planar_fk(q, orientation=True)
        T = arm2.fk(q)
        np.testing.assert_allclose(pose[:2], T[[0, 2], 3], atol=1e-12)
        assert pose[2] == pytest.approx(np.arctan2(T[2, 0], T[0, 0]), abs=1e-12)
        assert -np.pi <= pose[2] <= np.pi
        np.testing.assert_allclose(planar_fk(q), pose[:2], atol=0)   # old callers: (x, y)
    np.testing.assert_allclose(planar_fk([0.2, -0.7], orientation=True)[2], -0.5, atol=1e-15)


def test_urdf_is_the_notes_arm():
    """The shipped URDF: its (x, z) plane is the notes' (x, y); Jacobian rows (vx, vz)."""
    arm = RobotModel.from_urdf(planar_2dof_urdf_path(), 'tip')
    assert arm.joint_names == PLANAR_2DOF_JOINTS
    total = sum(inertia.mass for inertia in arm.model.inertias[1:])
    assert total == pytest.approx(P.m1 + P.m2)
    for q in np.random.default_rng(2).uniform(-np.pi, np.pi, (50, 2)):
        T = arm.fk(q)
        np.testing.assert_allclose(T[[0, 2], 3], planar_fk(q), atol=1e-12)
        assert abs(T[1, 3]) < 1e-15
        J = arm.jacobian(q)
        np.testing.assert_allclose(J[[0, 2]], planar_jacobian(q), atol=1e-12)
        # planar motion: no out-of-plane velocity, rotation about -y only
        np.testing.assert_allclose(J[[1, 3, 5]], 0, atol=1e-15)
        np.testing.assert_allclose(J[4], [-1, -1], atol=1e-15)
        np.testing.assert_allclose(arm.frame_pose(q, 'link_2')[[0, 2], 3], planar_elbow(q),
                                   atol=1e-12)
