"""Iterative IK: convergence, limits, seeds, honest failure on unreachable/singular targets."""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dh import iiwa_dh_chain
from robolab_ros.manipulator.ik import IKResult, solve_ik
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path
from robolab_ros.rotations import make_transform, rot_x, rotation_vector


def _true_errors(model, q, T):
    A = model.fk(q)
    return (np.linalg.norm(A[:3, 3] - T[:3, 3]),
            np.linalg.norm(rotation_vector(T[:3, :3] @ A[:3, :3].T)))


def test_iiwa_full_pose_from_random_reachable_targets(iiwa):
    rng = np.random.default_rng(0)
    ready = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
    for _ in range(15):
        q_true = iiwa.random_configuration(rng)
        T = iiwa.fk(q_true)
        res = solve_ik(iiwa, T, ready, tol=1e-8)
        assert isinstance(res, IKResult)
        assert res.success, res
        ep, eo = _true_errors(iiwa, res.q, T)
        assert ep <= 1e-8 and eo <= 1e-8
        assert res.residual == pytest.approx(np.hypot(ep, eo), abs=1e-15)
        assert np.all(res.q >= iiwa.lower) and np.all(res.q <= iiwa.upper)


def test_nearby_seed_converges_in_few_iterations_on_dh_chain(iiwa):
    """The same solver on our DH chain (same interface); small step from a close seed."""
    chain = iiwa_dh_chain()
    q0 = np.array([0.2, 0.6, -0.3, -1.0, 0.4, 0.7, 0.1])
    T = chain.fk(q0 + 0.05)
    res = solve_ik(chain, T, q0, seeds=0)
    assert res.success and res.attempts == 1 and res.iterations <= 15
    np.testing.assert_allclose(iiwa.fk(res.q)[:3, 3], T[:3, 3], atol=1e-6)


def test_position_only(iiwa, arm2):
    T = make_transform(p=[0.3, -0.2, 0.7])
    res = solve_ik(iiwa, T, np.zeros(7) + 0.1, position_only=True)
    assert res.success and res.orientation_error == 0.0
    assert np.linalg.norm(iiwa.fk(res.q)[:3, 3] - T[:3, 3]) <= 1e-6
    T2 = make_transform(p=[0.3, 0.0, 0.6])  # in the planar arm's x-z plane
    res2 = solve_ik(arm2, T2, [0.1, 0.1], position_only=True)
    assert res2.success
    np.testing.assert_allclose(arm2.fk(res2.q)[:3, 3], T2[:3, 3], atol=1e-6)


def test_unreachable_target_fails_with_its_residual(iiwa, arm2):
    T = make_transform(p=[2.0, 0.0, 0.5])  # iiwa reach is about 1.26 m from the shoulder
    res = solve_ik(iiwa, T, np.zeros(7) + 0.1, position_only=True, seeds=2)
    assert not res.success and res.attempts == 3
    shoulder = np.array([0.0, 0.0, 0.36])
    gap = np.linalg.norm(T[:3, 3] - shoulder) - (0.42 + 0.4 + 0.081)
    assert res.position_error == pytest.approx(gap, abs=1e-3)
    assert res.residual == pytest.approx(_true_errors(iiwa, res.q, T)[0], abs=1e-12)
    # just outside the planar arm's reach: a singular, unreachable target (stretched arm)
    for excess in (1e-3, 1e-5):
        T2 = make_transform(p=[0.9 + excess, 0.0, 0.0])
        res2 = solve_ik(arm2, T2, [0.3, 0.5], position_only=True)
        assert not res2.success
        assert res2.position_error == pytest.approx(excess, rel=1e-2)
    # an orientation the planar arm cannot produce (rotation about its x axis)
    T3 = make_transform(rot_x(0.5), [0.5, 0.0, 0.3])
    res3 = solve_ik(arm2, T3, [0.3, 0.5], seeds=3)
    # every rotation about y is at least 0.5 rad from rot_x(0.5)
    assert not res3.success and res3.orientation_error >= 0.5 - 1e-9
    ep, eo = _true_errors(arm2, res3.q, T3)
    assert res3.residual == pytest.approx(np.hypot(ep, eo), abs=1e-12)


def test_joint_limits_respected_and_reported(arm2):
    q_true = np.array([1.0, 0.8])
    T = arm2.fk(q_true)
    res = solve_ik(arm2, T, [0.2, 0.2], position_only=True, lower=[0.0, -3.0],
                   upper=[0.5, 3.0])
    assert not res.success
    assert 0.0 <= res.q[0] <= 0.5
    ok = solve_ik(arm2, T, [0.2, 0.2], position_only=True)
    assert ok.success


def test_success_flag_is_never_wrong(iiwa):
    """Mixed targets, some unreachable: success <=> the true error is within tol."""
    rng = np.random.default_rng(9)
    tol = 1e-6
    for _ in range(10):
        p = rng.uniform([-1.4, -1.4, -0.3], [1.4, 1.4, 1.6])
        T = make_transform(rot_x(rng.uniform(-3, 3)), p)
        res = solve_ik(iiwa, T, np.zeros(7) + 0.1, tol=tol, seeds=2, max_iter=100)
        ep, eo = _true_errors(iiwa, res.q, T)
        assert res.success == (ep <= tol and eo <= tol)
        assert res.position_error == pytest.approx(ep, abs=1e-12)


def test_bad_inputs(iiwa):
    with pytest.raises(DimensionError, match='T_target'):
        solve_ik(iiwa, np.eye(3), np.zeros(7))
    with pytest.raises(InputError, match='homogeneous'):
        solve_ik(iiwa, 2 * np.eye(4), np.zeros(7))
    with pytest.raises(DimensionError, match='q_seed has length 6; expected 7'):
        solve_ik(iiwa, np.eye(4), np.zeros(6))
    with pytest.raises(InputError, match='lower <= upper'):
        solve_ik(iiwa, np.eye(4), np.zeros(7), lower=np.ones(7), upper=np.zeros(7))
    with pytest.raises(InputError, match='tol'):
        solve_ik(iiwa, np.eye(4), np.zeros(7), tol=0.0)
    with pytest.raises(DimensionError, match='seeds'):
        solve_ik(iiwa, np.eye(4), np.zeros(7), seeds=np.zeros((2, 3)))


def test_pose_error_orientation_is_the_rotations_log_map():
    from robolab_ros.manipulator.ik import pose_error
    from robolab_ros.rotations import rotation_from_vector
    rng = np.random.default_rng(21)
    for _ in range(50):
        rv = rng.normal(size=3)
        rv *= rng.uniform(0, 3.1) / np.linalg.norm(rv)
        A = make_transform(rotation_from_vector(rng.normal(size=3)), rng.normal(size=3))
        T = make_transform(rotation_from_vector(rv) @ A[:3, :3], rng.normal(size=3))
        e = pose_error(T, A)
        np.testing.assert_allclose(e[:3], T[:3, 3] - A[:3, 3], atol=1e-15)
        np.testing.assert_allclose(e[3:], rotation_vector(T[:3, :3] @ A[:3, :3].T), atol=1e-9)
        np.testing.assert_allclose(e[3:], rv, atol=1e-9)


def test_ik_with_tool_offset():
    tool = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, tool_offset=[0, 0, 0.12])
    q_true = np.array([0.4, 0.7, -0.5, -1.3, 0.2, 0.9, -0.3])
    T = tool.fk(q_true)
    res = solve_ik(tool, T, np.zeros(7) + 0.1)
    assert res.success
    ep, eo = _true_errors(tool, res.q, T)
    assert ep <= 1e-6 and eo <= 1e-6
