"""Poses and rotations: rotation matrices, Euler angles, axis-angle, quaternions, SE(3) (L1, L8.1).

The four orientation descriptions of 1.1.2 and the pose (1.4), with the conversions between
them, the orientation error of 8.1 and SLERP (8.27), one module per description; every public
name is importable from here (``from robolab_ros import rotations; rotations.slerp(...)``):

===================================  ============================================  ===============
module: family                       functions                                     notes
===================================  ============================================  ===============
``matrices``: rotation matrix (1.3)  ``validate_rotation``, ``is_rotation``,       1.1.6, (1.3)
                                     ``project_to_so3``, ``rot_x/y/z``, ``skew``
``euler``: Euler angles              ``euler_to_matrix``, ``matrix_to_euler``      1.1.3
``axis_angle``: axis-angle           ``axis_angle_to_matrix``,                     1.1.4, (8.12),
                                     ``matrix_to_axis_angle``, ``rotation_vector``, (8.13)
                                     ``rotation_from_vector``
``quaternions``: quaternion (1.2)    ``quat_*``, ``slerp``, ``yaw_from_quat``      1.1.5, (8.22)-
                                                                                   (8.27)
``transforms``: transform (1.4)      ``make_transform``, ``compose``,              (1.4), (7.3)-
                                     ``inverse_transform``, ``transform_points``   (7.7)
``transforms``: orientation error    ``orientation_error``                         (8.14)-(8.21)
===================================  ============================================  ===============

The input checks they share (shapes, finiteness, rotation matrices, axes) are in ``_checks``.

Conventions (the whole core uses them):

- angles in rad; quaternions are ``(w, x, y, z)`` = ``(q0, q1, q2, q3)`` of (1.2), (8.22), with
  ``q = cos(theta/2) + sin(theta/2) (r_x i + r_y j + r_z k)``. ROS messages use
  ``(x, y, z, w)``: convert at the boundary with :func:`quat_to_xyzw` / :func:`quat_from_xyzw`.
- ``R`` maps coordinates in the rotated frame to the reference frame: ``v_ref = R @ v_body``
  (the columns of ``R`` are the rotated frame's axes ``n, s, a`` of (8.16)).
- A rotation-matrix argument may be one matrix ``(3, 3)`` or a stack ``(n, 3, 3)``, a quaternion
  ``(4,)`` or ``(n, 4)``, a vector ``(3,)`` or ``(n, 3)``; results keep the leading dimension.
  One item is computed on plain floats (a few us per call, for control loops), a stack with
  vectorised numpy (for batches); both paths are tested to agree to a few ulp.
  Transforms are single ``(4, 4)`` arrays (no operator overloading: :func:`compose`).
- Matrix inputs to the conversions must be rotations to ``CHECK_TOL`` (1e-6, loose enough for
  float32 sources such as PyBullet link poses); clean noisier matrices with
  :func:`project_to_so3` first. Quaternion inputs that stand for a rotation are normalised, and
  rejected when ``| |q|^2 - 1 | > QUAT_UNIT_TOL`` (0.01, tf2's tolerance) since such a
  quaternion is a bug, not rounding.

Errata (shared/DESIGN.md): (8.23)-(8.26) lose precision, and at theta = pi give a zero
quaternion (sgn(0) = 0), when the chosen component is small: :func:`quat_from_matrix` uses
Shepperd's method (largest of the trace and the diagonal first); the literal form is kept as
:func:`quat_from_matrix_notes` for teaching. (8.27): theta is the angle between the quaternions
(half the rotation angle), the short way is taken and a tiny theta falls back to normalised
linear interpolation.
"""

from robolab_ros.rotations._checks import CHECK_TOL
from robolab_ros.rotations.axis_angle import (axis_angle_to_matrix, matrix_to_axis_angle,
                                              rotation_from_vector, rotation_vector)
from robolab_ros.rotations.euler import LOCK_TOL, EulerResult, euler_to_matrix, matrix_to_euler
from robolab_ros.rotations.matrices import (is_rotation, project_to_so3, rot_x, rot_y, rot_z,
                                            skew, validate_rotation)
from robolab_ros.rotations.quaternions import (QUAT_UNIT_TOL, SLERP_EPS, quat_conjugate,
                                               quat_from_axis_angle, quat_from_matrix,
                                               quat_from_matrix_notes, quat_from_xyzw,
                                               quat_from_yaw, quat_multiply, quat_normalize,
                                               quat_rotate, quat_to_axis_angle, quat_to_matrix,
                                               quat_to_xyzw, slerp, yaw_from_quat)
from robolab_ros.rotations.transforms import (OrientationError, compose, inverse_transform,
                                              make_transform, orientation_error,
                                              transform_points, transform_rotation,
                                              transform_translation, validate_transform)

__all__ = [
    'CHECK_TOL', 'LOCK_TOL', 'QUAT_UNIT_TOL', 'SLERP_EPS',
    # matrices
    'validate_rotation', 'is_rotation', 'project_to_so3', 'skew', 'rot_x', 'rot_y', 'rot_z',
    # euler
    'EulerResult', 'euler_to_matrix', 'matrix_to_euler',
    # axis_angle
    'axis_angle_to_matrix', 'matrix_to_axis_angle', 'rotation_vector', 'rotation_from_vector',
    # quaternions
    'quat_normalize', 'quat_multiply', 'quat_conjugate', 'quat_rotate', 'quat_from_matrix',
    'quat_from_matrix_notes', 'quat_to_matrix', 'quat_from_axis_angle', 'quat_to_axis_angle',
    'slerp', 'quat_to_xyzw', 'quat_from_xyzw', 'yaw_from_quat', 'quat_from_yaw',
    # transforms
    'validate_transform', 'make_transform', 'compose', 'inverse_transform', 'transform_points',
    'transform_rotation', 'transform_translation', 'OrientationError', 'orientation_error',
]
