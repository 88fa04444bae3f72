"""ROS message <-> numpy conversions, in one place for every node, plant and tool.

Conventions (INTERFACES.md): seconds as floats; 4x4 homogeneous transforms; quaternions
``(w, x, y, z)`` as :mod:`robolab_ros.rotations` has them (messages hold ``x, y, z, w``); a
twist or wrench as a (6,) array ``(linear/force, angular/torque)``.

A quaternion read from a message must be finite and of unit norm within
:data:`robolab_ros.rotations.QUAT_UNIT_TOL` (it is then normalised): one tolerance, so a pose
is accepted or rejected alike by every node. Bad input raises
:class:`robolab_ros.errors.InputError` naming the field and its value.

The ``fill_*`` functions write into an existing message and return it, so a node at the
control rate reuses one message instead of allocating one per tick.
"""

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, Transform, Twist
from nav_msgs.msg import Path
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from robolab_ros import rotations
from robolab_ros.errors import InputError

#: m: a planar path coordinate beyond this is refused (1e300 overflowed the arc length to inf
#: and crashed the spline fit: tools/fuzz.py)
MAX_COORDINATE = 1e6

# -- time -------------------------------------------------------------------------------------


def seconds(stamp):
    """builtin_interfaces/Time or Duration -> float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def sec_nsec(t):
    """float seconds -> (sec, nanosec), rounded to the nanosecond."""
    return divmod(int(round(t * 1e9)), 10**9)


def fill_time(msg, t):
    """Write ``t`` (s) into a Time or Duration message in place; returns it."""
    msg.sec, msg.nanosec = sec_nsec(t)
    return msg


def time_msg(t):
    """A new builtin_interfaces/Time of ``t`` seconds."""
    return fill_time(Time(), t)


# -- vectors, twists, wrenches ----------------------------------------------------------------


def vector3(v):
    """geometry_msgs Vector3 / Point -> [x, y, z]."""
    return [v.x, v.y, v.z]


def fill_vector3(msg, v):
    """Write three floats into a Vector3 / Point in place; returns it."""
    msg.x, msg.y, msg.z = (float(c) for c in v)
    return msg


def twist_array(tw):
    """geometry_msgs/Twist -> (6,) ``(vx, vy, vz, wx, wy, wz)``."""
    return np.array(vector3(tw.linear) + vector3(tw.angular))


def fill_twist(tw, v):
    """Write a (6,) ``(linear, angular)`` into a Twist (or Accel) in place; returns it."""
    fill_vector3(tw.linear, v[:3])
    fill_vector3(tw.angular, v[3:])
    return tw


def wrench_arrays(w):
    """geometry_msgs/Wrench -> (force (3,), torque (3,))."""
    return np.array(vector3(w.force)), np.array(vector3(w.torque))


def fill_wrench(w, force, torque):
    """Write force and torque (3,) each into a Wrench in place; returns it."""
    fill_vector3(w.force, force)
    fill_vector3(w.torque, torque)
    return w


# -- rotations and poses ----------------------------------------------------------------------


def quat_wxyz(q):
    """geometry_msgs/Quaternion -> [w, x, y, z] (not checked)."""
    return [q.w, q.x, q.y, q.z]


def fill_quaternion(msg, q_wxyz):
    """Write ``(w, x, y, z)`` into a geometry_msgs/Quaternion in place; returns it."""
    msg.w, msg.x, msg.y, msg.z = (float(c) for c in q_wxyz)
    return msg


def unit_quaternion(q_wxyz, field='orientation'):
    """The normalised (4,) quaternion; InputError unless finite and unit within
    ``QUAT_UNIT_TOL``."""
    q = np.asarray(q_wxyz, dtype=float)
    if not np.all(np.isfinite(q)):
        raise InputError(f'{field} (w, x, y, z) {q.tolist()} is not finite')
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > rotations.QUAT_UNIT_TOL:
        raise InputError(f'{field} (w, x, y, z) {q.tolist()} has norm {norm:.6g}; expected a '
                         f'unit quaternion (within {rotations.QUAT_UNIT_TOL})')
    return q / norm


def _matrix(position, q_wxyz, field, position_name):
    p = np.asarray(position, dtype=float)
    if not np.all(np.isfinite(p)):
        raise InputError(f'{field}.{position_name} {p.tolist()} m is not finite')
    R = rotations.quat_to_matrix(unit_quaternion(q_wxyz, f'{field}.orientation'
                                                 if position_name == 'position'
                                                 else f'{field}.rotation'))
    return rotations.make_transform(R, p)


def pose_matrix(pose, field='pose'):
    """geometry_msgs/Pose -> 4x4 transform (orientation checked and normalised)."""
    return _matrix(vector3(pose.position), quat_wxyz(pose.orientation), field, 'position')


def transform_matrix(tf, field='transform'):
    """geometry_msgs/Transform -> 4x4 transform (rotation checked and normalised)."""
    return _matrix(vector3(tf.translation), quat_wxyz(tf.rotation), field, 'translation')


def fill_pose(pose, T):
    """Write the 4x4 transform ``T`` into a geometry_msgs/Pose in place; returns it."""
    p, o = pose.position, pose.orientation
    p.x, p.y, p.z = T[:3, 3].tolist()
    o.w, o.x, o.y, o.z = rotations.quat_from_matrix(T[:3, :3]).tolist()
    return pose


def pose_msg(T):
    """A new geometry_msgs/Pose of the 4x4 transform ``T``."""
    return fill_pose(Pose(), T)


def fill_transform(tf, T):
    """Write the 4x4 transform ``T`` into a geometry_msgs/Transform in place; returns it."""
    fill_vector3(tf.translation, T[:3, 3])
    fill_quaternion(tf.rotation, rotations.quat_from_matrix(T[:3, :3]))
    return tf


def yaw(q):
    """Heading (rad) of a geometry_msgs/Quaternion: the z-y-x yaw (L9's psi for a planar
    vehicle), as :func:`robolab_ros.rotations.yaw_from_quat`."""
    w, x, y, z = q.w, q.x, q.y, q.z
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def fill_yaw(q, heading):
    """Write the rotation by ``heading`` rad about z into a geometry_msgs/Quaternion."""
    return fill_quaternion(q, rotations.quat_from_yaw(heading))


# -- planar paths ---------------------------------------------------------------------------


def path_arrays(msg, checked=False):
    """(x, y, heading) arrays (m, m, rad) of a nav_msgs/Path's poses (heading = yaw).

    With ``checked`` (a receiver that uses the headings) every orientation must be a unit
    quaternion (:func:`unit_quaternion`; an unnormalised or zero one has no meaningful yaw)
    and every position finite, else InputError naming ``poses[i]``.
    """
    n = len(msg.poses)
    x, y, h = np.empty(n), np.empty(n), np.empty(n)
    for i, ps in enumerate(msg.poses):
        x[i], y[i] = ps.pose.position.x, ps.pose.position.y
        if checked:
            if not (math.isfinite(x[i]) and math.isfinite(y[i])):
                raise InputError(f'poses[{i}].pose.position ({x[i]}, {y[i]}) m is not finite')
            check_coordinates(x[i:i + 1], y[i:i + 1], i)
            unit_quaternion(quat_wxyz(ps.pose.orientation), f'poses[{i}].pose.orientation')
        h[i] = yaw(ps.pose.orientation)
    return x, y, h


def check_coordinates(x, y, first=0):
    """InputError naming ``poses[i]`` when a finite coordinate is beyond
    :data:`MAX_COORDINATE` (non-finite ones are left to the caller's own message)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    far = np.flatnonzero((np.abs(x) > MAX_COORDINATE) & np.isfinite(x)
                         | (np.abs(y) > MAX_COORDINATE) & np.isfinite(y))
    if far.size:
        i = int(far[0])
        raise InputError(f'poses[{first + i}].pose.position ({x[i]:g}, {y[i]:g}) m is beyond '
                         f'{MAX_COORDINATE:g} m')


def path_msg(x, y, heading, frame_id, stamp):
    """A nav_msgs/Path of planar points, orientations = heading (the inverse of
    :func:`path_arrays`)."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    for xi, yi, hi in zip(x, y, heading):
        ps = PoseStamped(header=msg.header)
        ps.pose.position.x, ps.pose.position.y = float(xi), float(yi)
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(hi / 2.0), math.cos(hi / 2.0)
        msg.poses.append(ps)
    return msg


# -- endpoint trajectories --------------------------------------------------------------------


def endpoint_trajectory_arrays(msg):
    """(times (N,), poses (N, 4, 4), twists (N, 6) or None, accels (N, 6) or None) of a
    trajectory_msgs/MultiDOFJointTrajectory of one endpoint (``transforms[0]`` etc. of every
    point); raises InputError naming the field and value."""
    if not msg.points:
        raise InputError('points is empty; expected at least one point')
    times, poses, twists, accels = [], [], [], []
    for k, pt in enumerate(msg.points):
        if not pt.transforms:
            raise InputError(f'points[{k}].transforms is empty; expected the endpoint pose')
        poses.append(transform_matrix(pt.transforms[0], f'points[{k}].transforms[0]'))
        times.append(seconds(pt.time_from_start))
        if pt.velocities:
            twists.append(twist_array(pt.velocities[0]))
        if pt.accelerations:
            accels.append(twist_array(pt.accelerations[0]))
    n = len(poses)
    for name, rows in (('velocities', twists), ('accelerations', accels)):
        if rows and len(rows) != n:
            raise InputError(f'{len(rows)} of {n} points have {name}; give them on every '
                             f'point or on none')
    return (np.array(times), np.array(poses), np.array(twists) if twists else None,
            np.array(accels) if accels else None)


def endpoint_trajectory_msg(times, poses, twists=None, accels=None, t_start=0.0, frame='',
                            endpoint='endpoint'):
    """The MultiDOFJointTrajectory of timed endpoint points (the inverse of
    :func:`endpoint_trajectory_arrays`); ``t_start`` (s, sim time) goes to ``header.stamp``
    (0: start on receipt)."""
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame
    fill_time(msg.header.stamp, t_start)
    msg.joint_names = [endpoint]
    for k, t in enumerate(times):
        pt = MultiDOFJointTrajectoryPoint(transforms=[fill_transform(Transform(), poses[k])])
        if twists is not None:
            pt.velocities = [fill_twist(Twist(), twists[k])]
        if accels is not None:
            pt.accelerations = [fill_twist(Twist(), accels[k])]
        fill_time(pt.time_from_start, t)
        msg.points.append(pt)
    return msg
