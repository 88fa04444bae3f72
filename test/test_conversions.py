"""robolab_ros.ros.conversions: messages <-> arrays, against scipy's rotations and the
message definitions (one quaternion tolerance for every node)."""

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose, Quaternion, Transform, Twist, Wrench
from scipy.spatial.transform import Rotation
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from robolab_ros import rotations
from robolab_ros.errors import InputError
from robolab_ros.ros import conversions as cv

RNG = np.random.default_rng(7)


def _random_transform():
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=RNG.integers(1 << 30)).as_matrix()
    T[:3, 3] = RNG.uniform(-1, 1, 3)
    return T


def test_time_round_trips_to_the_nanosecond():
    t = 12.3456789015
    msg = cv.fill_time(Time(), t)
    assert (msg.sec, msg.nanosec) == (12, 345678902)       # rounded, not truncated
    assert cv.seconds(msg) == pytest.approx(t, abs=1e-9)
    d = cv.fill_time(Duration(), 0.9999999999)             # rounds up into the next second
    assert (d.sec, d.nanosec) == (1, 0)
    assert cv.seconds(cv.time_msg(3.25)) == 3.25


def test_pose_and_transform_match_scipy_and_round_trip():
    for _ in range(20):
        T = _random_transform()
        pose = cv.fill_pose(Pose(), T)
        x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
        q = [pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]
        assert np.allclose(q, [x, y, z, w], atol=1e-12) or \
            np.allclose(q, [-x, -y, -z, -w], atol=1e-12)
        np.testing.assert_allclose(cv.pose_matrix(pose), T, atol=1e-12)
        tf = cv.fill_transform(Transform(), T)
        np.testing.assert_allclose(cv.transform_matrix(tf), T, atol=1e-12)
        assert cv.pose_msg(T) == pose


def test_one_quaternion_tolerance_for_poses_and_transforms():
    tol = rotations.QUAT_UNIT_TOL
    inside, outside = 1.0 + 0.5 * tol, 1.0 + 2.0 * tol
    pose, tf = Pose(), Transform()
    pose.orientation.w = tf.rotation.w = inside
    for T in (cv.pose_matrix(pose), cv.transform_matrix(tf)):     # accepted, normalised
        np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-15)
    pose.orientation.w = tf.rotation.w = outside
    with pytest.raises(InputError, match=r'goal\.orientation .* has norm 1\.02'):
        cv.pose_matrix(pose, 'goal')
    with pytest.raises(InputError, match=r'points\[3\]\.rotation .* has norm 1\.02'):
        cv.transform_matrix(tf, 'points[3]')
    pose.orientation.w, pose.position.y = 1.0, math.nan
    with pytest.raises(InputError, match=r'pose\.position \[0\.0, nan, 0\.0\] m is not finite'):
        cv.pose_matrix(pose)


def test_yaw_matches_scipy_zyx_euler():
    for _ in range(50):
        r = Rotation.random(random_state=RNG.integers(1 << 30))
        x, y, z, w = r.as_quat()
        q = Quaternion(x=x, y=y, z=z, w=w)
        assert cv.yaw(q) == pytest.approx(r.as_euler('ZYX')[0], abs=1e-9)
    q = cv.fill_yaw(Quaternion(), 2.5)
    assert cv.yaw(q) == pytest.approx(2.5, abs=1e-12)
    assert (q.x, q.y) == (0.0, 0.0)


def test_twist_and_wrench_order_linear_then_angular():
    v = np.arange(1.0, 7.0)
    tw = cv.fill_twist(Twist(), v)
    assert (tw.linear.x, tw.linear.z, tw.angular.x, tw.angular.z) == (1.0, 3.0, 4.0, 6.0)
    np.testing.assert_array_equal(cv.twist_array(tw), v)
    w = cv.fill_wrench(Wrench(), v[:3], v[3:])
    f, m = cv.wrench_arrays(w)
    np.testing.assert_array_equal(np.concatenate([f, m]), v)


def test_endpoint_trajectory_round_trip_and_errors():
    msg = MultiDOFJointTrajectory()
    with pytest.raises(InputError, match='points is empty'):
        cv.endpoint_trajectory_arrays(msg)
    for k in range(2):
        pt = MultiDOFJointTrajectoryPoint()
        tf = Transform()
        tf.translation.x = 0.1 * k
        tf.rotation.w = 1.0
        pt.transforms = [tf]
        pt.velocities = [Twist()] if k == 0 else []
        pt.time_from_start.sec = k
        msg.points.append(pt)
    with pytest.raises(InputError, match='1 of 2 points have velocities'):
        cv.endpoint_trajectory_arrays(msg)
    msg.points[0].velocities = []
    times, poses, twists, accels = cv.endpoint_trajectory_arrays(msg)
    np.testing.assert_allclose(times, [0.0, 1.0])
    np.testing.assert_allclose(poses[1][:3, 3], [0.1, 0.0, 0.0])
    assert twists is None and accels is None
    msg.points[1].transforms[0].rotation.w = 0.5
    with pytest.raises(InputError, match=r'points\[1\]\.transforms\[0\]\.rotation .* has norm'):
        cv.endpoint_trajectory_arrays(msg)

    Ts = np.array([_random_transform() for _ in range(3)])
    tw = RNG.normal(size=(3, 6))
    back = cv.endpoint_trajectory_msg([0.0, 0.5, 1.25], Ts, tw, -tw, t_start=7.5,
                                      frame='base')
    assert back.header.frame_id == 'base' and cv.seconds(back.header.stamp) == 7.5
    times, poses, twists, accels = cv.endpoint_trajectory_arrays(back)
    np.testing.assert_allclose(times, [0.0, 0.5, 1.25])
    np.testing.assert_allclose(poses, Ts, atol=1e-12)
    np.testing.assert_allclose(twists, tw)
    np.testing.assert_allclose(accels, -tw)


def test_planar_path_round_trip():
    x, y = np.array([0.0, 1.0, 2.5]), np.array([0.0, -0.5, 0.25])
    h = np.array([0.0, -0.4, 3.0])
    msg = cv.path_msg(x, y, h, 'odom', cv.time_msg(2.0))
    assert msg.header.frame_id == 'odom' and len(msg.poses) == 3
    assert msg.poses[1].header.frame_id == 'odom'
    for got, want in zip(cv.path_arrays(msg), (x, y, h)):
        np.testing.assert_allclose(got, want, atol=1e-12)
