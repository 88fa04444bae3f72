"""Cartesian straight lines (L8, 8.1): the line is exact at every sample, orientation by SLERP
(checked against scipy's Slerp) or by the axis-angle error with validity, and IK at every
sample on the iiwa with jump, joint-limit and reachability reports.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from robolab_ros import rotations as rot
from robolab_ros.errors import InputError
from robolab_ros.trajectories.cartesian import (CartesianLine, CartesianPathError,
                                                ik_along_path)
from robolab_ros.trajectories.profiles import TrapezoidalProfile


def pose(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


R0 = rot.euler_to_matrix([0.3, -0.2, 0.5], 'zyx')
R1 = rot.axis_angle_to_matrix([1.0, 2.0, -0.5], 1.2) @ R0      # 1.2 rad away (< pi/2)
P0, P1 = np.array([0.4, -0.1, 0.5]), np.array([0.1, 0.3, 0.8])


@pytest.mark.parametrize('profile', ['cubic', 'quintic', 'trapezoidal', 'scurve'])
def test_line_exact_at_samples_with_each_profile(profile):
    line = CartesianLine(pose(R0, P0), pose(R1, P1), profile=profile, v_max=0.3, a_max=1.0,
                         j_max=10.0)
    t = line.sample_times(0.01)
    T, twist, twist_dot = line.sample(t)
    s = (T[:, :3, 3] - P0) @ (P1 - P0) / np.dot(P1 - P0, P1 - P0)
    # every sample lies on the segment: p = P0 + s (P1 - P0), 0 <= s <= 1, monotone
    np.testing.assert_allclose(T[:, :3, 3], P0 + s[:, None] * (P1 - P0), atol=1e-15)
    assert np.all(np.diff(s) >= -1e-15) and s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(T[0], pose(R0, P0), atol=1e-12)
    np.testing.assert_allclose(T[-1], pose(R1, P1), atol=1e-12)
    # linear velocity by finite differences, speed limit held and just met
    h = 1e-6
    tm = t[1:-1]
    fd = (line.sample(tm + h)[0][:, :3, 3] - line.sample(tm - h)[0][:, :3, 3]) / (2 * h)
    np.testing.assert_allclose(twist[1:-1, :3], fd, atol=1e-6)
    speed = np.linalg.norm(twist[:, :3], axis=1)
    assert speed.max() <= 0.3 * (1 + 1e-9)
    assert np.linalg.norm(twist_dot[:, :3], axis=1).max() <= 1.0 * (1 + 1e-9)
    assert np.abs(twist[[0, -1]]).max() < 1e-12               # rest to rest


def test_slerp_matches_scipy_and_axis_angle_gives_the_same_rotation():
    a = CartesianLine(pose(R0, P0), pose(R1, P1), profile='quintic', duration=2.0)
    b = CartesianLine(pose(R0, P0), pose(R1, P1), profile='quintic', duration=2.0,
                      orientation='axis_angle')
    c = CartesianLine(pose(R0, P0), pose(R1, P1), profile='quintic', duration=2.0,
                      orientation='cross')
    ref = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([R0, R1])))
    t = np.linspace(0, 2.0, 41)
    s = a.path_parameter(t)[0]
    Ra = a.sample(t)[0][:, :3, :3]
    np.testing.assert_allclose(Ra, ref(s).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(b.sample(t)[0][:, :3, :3], Ra, atol=1e-12)
    np.testing.assert_allclose(c.sample(t)[0][:, :3, :3], Ra, atol=1e-12)
    assert a.angle == pytest.approx(1.2, rel=1e-12)
    assert b.orientation_check.valid and c.orientation_check.valid
    # angular velocity = axis * angle * ds/dt, from finite differences of R(t)
    _, twist, _ = a.sample(t)
    h = 1e-6
    for k in (5, 20, 33):
        dR = a.sample(t[k] + h)[0][:3, :3] @ a.sample(t[k] - h)[0][:3, :3].T
        w = Rotation.from_matrix(dR).as_rotvec() / (2 * h)
        np.testing.assert_allclose(twist[k, 3:], w, atol=1e-6)


def test_orientation_validity_is_checked_and_reported():
    big = rot.axis_angle_to_matrix([0.0, 0.0, 1.0], 2.0) @ R0          # 2 rad > pi/2
    with pytest.raises(InputError, match=r'\(8\.14\)'):
        CartesianLine(pose(R0, P0), pose(big, P1), duration=1.0, orientation='axis_angle')
    with pytest.raises(InputError, match=r'\(8\.19\)'):
        CartesianLine(pose(R0, P0), pose(big, P1), duration=1.0, orientation='cross')
    # SLERP handles any pair; the (8.14) check is still reported
    line = CartesianLine(pose(R0, P0), pose(big, P1), duration=1.0)
    assert not line.orientation_check.valid and line.angle == pytest.approx(2.0)
    mid = line.sample(0.5)[0][:3, :3]
    np.testing.assert_allclose(mid, rot.axis_angle_to_matrix([0, 0, 1], 1.0) @ R0, atol=1e-12)
    with pytest.raises(InputError, match='orientation must be'):
        CartesianLine(np.eye(4), np.eye(4), duration=1.0, orientation='euler')


def test_limits_duration_and_custom_profile():
    # angular limits bind when the rotation is large and the line short
    line = CartesianLine(pose(R0, P0), pose(R1, P0 + 0.01), profile='trapezoidal',
                         v_max=1.0, a_max=1.0, w_max=0.5, dw_max=2.0)
    w = np.linalg.norm(line.sample(line.sample_times(1e-3))[1][:, 3:], axis=1)
    assert w.max() == pytest.approx(0.5, rel=1e-9)
    with pytest.raises(InputError, match='shorter than the minimum'):
        CartesianLine(pose(R0, P0), pose(R1, P1), profile='quintic', v_max=0.1, a_max=1.0,
                      duration=1.0)
    s = TrapezoidalProfile(0.0, 1.0, duration=3.0)
    line = CartesianLine(pose(R0, P0), pose(R1, P1), profile=s)
    assert line.duration == 3.0
    with pytest.raises(InputError, match='from 0 to 1'):
        CartesianLine(pose(R0, P0), pose(R1, P1), profile=TrapezoidalProfile(0.0, 2.0,
                                                                              duration=1.0))
    with pytest.raises(InputError, match='needs'):
        CartesianLine(pose(R0, P0), pose(R1, P1), profile='scurve', v_max=1.0)
    with pytest.raises(InputError, match='T_end'):
        CartesianLine(np.eye(4), 2 * np.eye(4), duration=1.0)
    with pytest.raises(InputError, match='velocity and acceleration limits'):
        CartesianLine(pose(R0, P0), pose(R1, P1), profile='cubic', v_max=1.0)
    hold = CartesianLine(pose(R0, P0), pose(R0, P0), v_max=1.0, a_max=1.0)   # no motion
    T, twist, _ = hold.sample(np.linspace(0, 1, 5))
    np.testing.assert_allclose(T, np.broadcast_to(pose(R0, P0), T.shape), atol=1e-15)
    assert not twist.any()


# ------------------------------------------------------------------------------ IK on the iiwa

Q_A = np.array([0.2, 0.5, -0.3, -1.2, 0.4, 0.8, 0.1])


def test_ik_along_a_feasible_line_is_continuous_and_on_the_path(iiwa):
    T0 = iiwa.fk(Q_A)
    T1 = pose(rot.rot_z(0.4) @ T0[:3, :3], T0[:3, 3] + [0.1, -0.1, 0.05])
    line = CartesianLine(T0, T1, profile='scurve', v_max=0.2, a_max=0.5, j_max=5.0,
                         w_max=1.0, dw_max=2.0, ddw_max=20.0)
    path = ik_along_path(iiwa, line, Q_A, 0.02, max_jump=0.1)
    assert path.success and path.failures == ()
    assert path.raise_for_failure() is path
    poses = line.sample(path.t)[0]
    for q, T in zip(path.q, poses):
        np.testing.assert_allclose(iiwa.fk(q), T, atol=1e-5)
    assert np.abs(np.diff(path.q, axis=0)).max() <= 0.1
    np.testing.assert_allclose(path.q[0], Q_A, atol=1e-4)
    tr = path.trajectory()
    assert tr.qd.shape == path.q.shape


def test_ik_jump_detection_fires_with_index(iiwa):
    T0 = iiwa.fk(Q_A)
    T1 = pose(T0[:3, :3], T0[:3, 3] + [0.1, 0.0, 0.0])
    line = CartesianLine(T0, T1, profile='quintic', duration=1.0)
    # a tiny threshold: the first sample whose step exceeds it is reported
    path = ik_along_path(iiwa, line, Q_A, 0.05, max_jump=2e-3)
    f = path.first_failure('jump')
    assert not path.success and f is not None
    steps = np.abs(np.diff(np.vstack([Q_A, path.q]), axis=0)).max(axis=1)
    assert f.index == int(np.argmax(steps > 2e-3))
    assert f.time == pytest.approx(path.t[f.index])
    assert f.joint in iiwa.joint_names and abs(f.value) > 2e-3
    assert f'sample {f.index}' in f.message
    # a seed in another configuration: the first solution is far from it (a branch change)
    q_far = Q_A + np.array([1.5, -0.5, 1.0, 0.8, -1.0, 0.5, 1.5])
    path = ik_along_path(iiwa, line, q_far, 0.05, seeds=8)
    f = path.first_failure('jump')
    assert f is not None and f.index == 0 and 'seed' in f.message
    with pytest.raises(CartesianPathError, match='jumps'):
        path.raise_for_failure()


def test_ik_reachability_and_joint_limit_failures_reported(iiwa):
    T0 = iiwa.fk(Q_A)
    far = pose(T0[:3, :3], T0[:3, 3] + [1.5, 0.0, 0.0])     # beyond the iiwa's ~1.2 m reach
    line = CartesianLine(T0, far, profile='quintic', duration=2.0)
    path = ik_along_path(iiwa, line, Q_A, 0.1, max_jump=np.pi, max_iter=100)
    f = path.first_failure('unreachable')
    assert f is not None and 0 < f.index < len(path.t) and f.joint is None
    assert 'unreachable' in f.message and f'sample {f.index}' in f.message
    assert np.all(path.residual[:f.index] < 1e-5) and path.residual[f.index] > 1e-5
    assert path.residual[-1] > 0.1                         # the far end is well out of reach
    quick = ik_along_path(iiwa, line, Q_A, 0.1, max_jump=np.pi, max_iter=100,
                          stop_at_first=True)
    assert len(quick.failures) == 1 and quick.failures[0].index == f.index
    assert np.all(np.isnan(quick.q[f.index + 1:]))
    # joint limits: the last joint near its upper limit, the flange turned further about its
    # axis, and an IK allowed 1 rad beyond the limits -> the check names joint 7
    qc = Q_A.copy()
    qc[6] = iiwa.upper[6] - 0.05
    Tc = iiwa.fk(qc)
    Td = pose(Tc[:3, :3] @ rot.rot_z(0.3), Tc[:3, 3])
    line = CartesianLine(Tc, Td, profile='quintic', duration=1.0)
    path = ik_along_path(iiwa, line, qc, 0.05, lower=iiwa.lower - 1.0, upper=iiwa.upper + 1.0)
    f = path.first_failure('joint_limit')
    assert f is not None and f.joint == 'lbr_iiwa_joint_7'
    assert f.value > iiwa.upper[6] and path.q[f.index - 1, 6] <= iiwa.upper[6] + 1e-9
    assert 'above its limit' in f.message


def test_ik_bad_inputs(iiwa):
    line = CartesianLine(iiwa.fk(Q_A), iiwa.fk(Q_A), duration=1.0)
    with pytest.raises(InputError, match='q_seed'):
        ik_along_path(iiwa, line, Q_A[:3], 0.1)
    with pytest.raises(InputError, match='max_jump'):
        ik_along_path(iiwa, line, Q_A, 0.1, max_jump=0.0)
    with pytest.raises(InputError, match='dt'):
        ik_along_path(iiwa, line, Q_A, -0.1)
