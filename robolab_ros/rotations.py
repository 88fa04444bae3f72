"""Poses and rotations: rotation matrices, Euler angles, axis-angle, quaternions, SE(3) (L1, L8.1).

The four orientation descriptions of 1.1.2 and the pose (1.4), with the conversions between
them, the orientation error of 8.1 and SLERP (8.27):

===========================  ============================================  ===============
family                       functions                                     notes
===========================  ============================================  ===============
rotation matrix (1.3)        ``validate_rotation``, ``is_rotation``,       1.1.6, (1.3)
                             ``project_to_so3``, ``rot_x/y/z``, ``skew``
Euler angles                 ``euler_to_matrix``, ``matrix_to_euler``      1.1.3
axis-angle                   ``axis_angle_to_matrix``,                     1.1.4, (8.12),
                             ``matrix_to_axis_angle``, ``rotation_vector``, (8.13)
                             ``rotation_from_vector``
unit quaternion (1.2)        ``quat_*``, ``slerp``, ``yaw_from_quat``      1.1.5, (8.22)-
                                                                           (8.27)
homogeneous transform (1.4)  ``make_transform``, ``compose``,              (1.4), (7.3)-
                             ``inverse_transform``, ``transform_points``   (7.7)
orientation error            ``orientation_error``                         (8.14)-(8.21)
===========================  ============================================  ===============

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

import math
from typing import NamedTuple

import numpy as np

from robolab_ros.errors import DimensionError, InputError

CHECK_TOL = 1e-6
"""Orthonormality tolerance (max |R^T R - I|) for matrix inputs of the conversions."""

QUAT_UNIT_TOL = 1e-2
"""Max | |q|^2 - 1 | of a quaternion that stands for a rotation (tf2 uses the same 0.01)."""

LOCK_TOL = 1e-9
"""Default gimbal-lock threshold of :func:`matrix_to_euler` (rad from the singular angle)."""

SLERP_EPS = 1e-8
"""Below this angle between quaternions (rad) :func:`slerp` uses normalised lerp."""

_I3 = np.eye(3)
_AXES = 'xyz'


# ----------------------------------------------------------------------------------------------
# input checks
# ----------------------------------------------------------------------------------------------

def _as_float(name, value):
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f'{name} must be numeric; got {value!r}') from exc


def _check_finite(name, arr, unit=''):
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = f'[{", ".join(str(int(b)) for b in bad)}]' if arr.ndim else ''
        raise InputError(f'{name} must be finite; got {arr[tuple(bad)]} at {name}{where}{unit}')


def _parse(name, value, tail, what, unit=''):
    """(arr, flat): ``value`` as a finite float array of shape ``tail`` or ``(n,) + tail``.

    ``flat`` is the row-major list of floats of a single item (the fast scalar path), None for
    a stack.
    """
    arr = _as_float(name, value)
    if arr.shape == tail:
        flat = arr.ravel().tolist()
        if not math.isfinite(sum(flat)):      # NaN/inf (or an overflow, which is checked)
            _check_finite(name, arr, unit)
        return arr, flat
    if arr.ndim != len(tail) + 1 or arr.shape[1:] != tail:
        want = f'{tail} or (n, {", ".join(str(t) for t in tail)})'
        raise DimensionError(f'{name} has shape {arr.shape}; expected {want} ({what})')
    _check_finite(name, arr, unit)
    return arr, None


def _as_stack(name, value, tail, what, unit=''):
    return _parse(name, value, tail, what, unit)[0]


def _vec3(name, value, unit=''):
    return _parse(name, value, (3,), 'a 3-vector or a stack of them', unit)


def _as_vec3(name, value, unit=''):
    return _vec3(name, value, unit)[0]


def _angle(name, value):
    """(arr, x): ``x`` the float of a scalar angle (fast path), else ``arr`` of shape (n,)."""
    if isinstance(value, (float, int)):
        x = float(value)
        if not math.isfinite(x):
            raise InputError(f'{name} must be finite; got {x} rad')
        return None, x
    arr = _as_float(name, value)
    if arr.ndim == 0:
        return _angle(name, float(arr))
    if arr.ndim > 1:
        raise DimensionError(f'{name} has shape {arr.shape}; expected a scalar or (n,) (rad)')
    _check_finite(name, arr, ' rad')
    return arr, None


def _as_angle(name, value):
    arr, x = _angle(name, value)
    return np.asarray(x) if arr is None else arr


def _det3(R):
    """Determinant of (..., 3, 3) by the triple product (cheaper than LAPACK for one 3x3)."""
    return (R[..., 0, 0] * (R[..., 1, 1] * R[..., 2, 2] - R[..., 1, 2] * R[..., 2, 1])
            - R[..., 0, 1] * (R[..., 1, 0] * R[..., 2, 2] - R[..., 1, 2] * R[..., 2, 0])
            + R[..., 0, 2] * (R[..., 1, 0] * R[..., 2, 1] - R[..., 1, 1] * R[..., 2, 0]))


def _dev_det1(f):
    """max |R^T R - I| and det R of one row-major flat 3x3."""
    a, b, c, d, e, g, h, i, j = f
    dev = max(abs(a * a + d * d + h * h - 1.0), abs(b * b + e * e + i * i - 1.0),
              abs(c * c + g * g + j * j - 1.0), abs(a * b + d * e + h * i),
              abs(a * c + d * g + h * j), abs(b * c + e * g + i * j))
    return dev, a * (e * j - g * i) - b * (d * j - g * h) + c * (d * i - e * h)


def _rotation_error(label, dev, det, tol):
    if not dev <= tol:
        extra = f', and det = {det:.6g} < 0' if det < 0 else ''
        raise InputError(f'{label} is not orthonormal: max |R^T R - I| = {dev:.3e} > tol '
                         f'{tol:.1e}{extra}')
    raise InputError(f'{label} has det = {det:.6g} (a reflection, not a rotation)')


def _check_rotation(name, R, tol):
    """(arr, flat) of a rotation matrix or stack, as :func:`_parse`; raises like validate."""
    arr, f = _parse(name, R, (3, 3), 'a rotation matrix or a stack of them')
    if f is not None:
        dev, det = _dev_det1(f)
        if dev > tol or det < 0:
            _rotation_error(name, dev, det, tol)
        return arr, f
    # (a contiguous transpose makes the stacked matmul several times faster)
    gram = np.ascontiguousarray(np.swapaxes(arr, -1, -2)) @ arr
    dev = np.abs(gram - _I3).max(axis=(-2, -1), initial=0.0)
    det = _det3(arr)
    bad = (dev > tol) | (det < 0)
    if np.any(bad):
        k = int(np.argmax(bad))
        _rotation_error(f'{name}[{k}]', float(dev[k]), float(det[k]), tol)
    return arr, None


def _mat(flat):
    return np.array(flat).reshape(3, 3)


def _mm1(A, B):
    """Product of two row-major flat 3x3 (lists)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return [a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8]


def _mmt1(A, B):
    """A B^T of two row-major flat 3x3 (lists)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return [a0 * b0 + a1 * b1 + a2 * b2, a0 * b3 + a1 * b4 + a2 * b5, a0 * b6 + a1 * b7 + a2 * b8,
            a3 * b0 + a4 * b1 + a5 * b2, a3 * b3 + a4 * b4 + a5 * b5, a3 * b6 + a4 * b7 + a5 * b8,
            a6 * b0 + a7 * b1 + a8 * b2, a6 * b3 + a7 * b4 + a8 * b5, a6 * b6 + a7 * b7 + a8 * b8]


def validate_rotation(R, tol=1e-9, name='R'):
    """
    Return ``R`` as a float array if it is a rotation matrix, else raise :class:`InputError`.

    A rotation matrix (1.3) is orthonormal, ``R^T R = I``, with ``det R = +1`` (1.1.6).

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)
        Candidate rotation matrix (or stack), dimensionless.
    tol : float
        Allowed max-abs deviation ``max |R^T R - I|``.
    name : str
        Argument name used in the error message.

    Returns
    -------
    ndarray
        ``R`` as a float array of the same shape.

    Raises
    ------
    DimensionError
        Not (3, 3) or (n, 3, 3).
    InputError
        NaN/inf, not orthonormal (the message gives the max deviation), or a reflection
        (det = -1).

    Examples
    --------
    >>> validate_rotation(np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    robolab_ros.errors.InputError: R has det = -1 (a reflection, not a rotation)
    """
    return _check_rotation(name, R, tol)[0]


def is_rotation(R, tol=1e-9):
    """
    True when ``R`` is a (3, 3) rotation matrix: finite, ``max |R^T R - I| <= tol``, det +1.

    Never raises; a stack ``(n, 3, 3)`` is True only if every matrix is a rotation.

    Examples
    --------
    >>> is_rotation(rot_z(0.3)), is_rotation(2 * np.eye(3)), is_rotation(np.eye(4))
    (True, False, False)
    """
    try:
        validate_rotation(R, tol)
    except InputError:
        return False
    return True


def _rotation(name, R):
    return _check_rotation(name, R, CHECK_TOL)[0]


def project_to_so3(R):
    """
    Nearest rotation matrix to ``R`` in the Frobenius norm (SVD polar projection).

    ``R = U S V^T``  ->  ``U diag(1, 1, det(U V^T)) V^T``, so the result has det +1 even
    when ``R`` is near a reflection.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)
        Approximately orthonormal matrix (e.g. accumulated rounding, float32 data).

    Returns
    -------
    ndarray, same shape
        Rotation matrix (orthonormal to ~1e-15, det +1).

    Raises
    ------
    InputError
        NaN/inf, or rank < 2 (then the nearest rotation is not unique).

    Examples
    --------
    >>> Rn = project_to_so3(rot_z(0.5) + 1e-3)
    >>> is_rotation(Rn), bool(np.abs(Rn - rot_z(0.5)).max() < 2e-3)
    (True, True)
    """
    arr = _as_stack('R', R, (3, 3), 'a 3x3 matrix or a stack of them')
    U, S, Vt = np.linalg.svd(arr)
    if np.any(S[..., 1] <= 1e-12 * np.maximum(S[..., 0], 1e-300)):
        raise InputError(f'R has singular values {np.round(S, 6).tolist()}; rank < 2, so the '
                         'nearest rotation is not unique')
    d = np.sign(_det3(U @ Vt))
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def skew(v):
    """
    Skew-symmetric matrix ``[v]x`` with ``[v]x w = v x w``.

    Parameters
    ----------
    v : array_like, (3,) or (n, 3)

    Returns
    -------
    ndarray, (3, 3) or (n, 3, 3)

    Examples
    --------
    >>> print(skew([1.0, 2.0, 3.0]))
    [[ 0. -3.  2.]
     [ 3.  0. -1.]
     [-2.  1.  0.]]
    """
    v, f = _vec3('v', v)
    if f is not None:
        x, y, z = f
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    S = np.zeros(v.shape[:-1] + (3, 3))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    S[..., 0, 1], S[..., 0, 2] = -z, y
    S[..., 1, 0], S[..., 1, 2] = z, -x
    S[..., 2, 0], S[..., 2, 1] = -y, x
    return S


def _cross(a, b):
    """a x b over the last axis (np.cross is several times slower for single vectors)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


# ----------------------------------------------------------------------------------------------
# elementary rotations
# ----------------------------------------------------------------------------------------------

def _rot_axis(axis, a):
    """Rotation by ``a`` (scalar or (n,)) about principal axis 0, 1 or 2."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def _rot1(axis, a):
    """Row-major flat list of the rotation by the float ``a`` about axis 0, 1 or 2."""
    c, s = math.cos(a), math.sin(a)
    if axis == 0:
        return [1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c]
    if axis == 1:
        return [c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c]
    return [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]


def _rot(axis, a):
    arr, x = _angle('a', a)
    return _mat(_rot1(axis, x)) if arr is None else _rot_axis(axis, arr)


def rot_x(a):
    """
    Rotation by ``a`` rad about x: ``[[1, 0, 0], [0, c, -s], [0, s, c]]``.

    ``a`` may be a scalar, giving (3, 3), or an (n,) array, giving (n, 3, 3).

    Examples
    --------
    >>> print(np.round(rot_x(np.pi / 2), 6) + 0)
    [[ 1.  0.  0.]
     [ 0.  0. -1.]
     [ 0.  1.  0.]]
    """
    return _rot(0, a)


def rot_y(a):
    """
    Rotation by ``a`` rad about y: ``[[c, 0, s], [0, 1, 0], [-s, 0, c]]``.

    Examples
    --------
    >>> print(np.round(rot_y(np.pi / 2), 6) + 0)
    [[ 0.  0.  1.]
     [ 0.  1.  0.]
     [-1.  0.  0.]]
    """
    return _rot(1, a)


def rot_z(a):
    """
    Rotation by ``a`` rad about z: ``[[c, -s, 0], [s, c, 0], [0, 0, 1]]``.

    Examples
    --------
    >>> print(np.round(rot_z(np.pi / 2), 6) + 0)
    [[ 0. -1.  0.]
     [ 1.  0.  0.]
     [ 0.  0.  1.]]
    """
    return _rot(2, a)


# ----------------------------------------------------------------------------------------------
# Euler angles (1.1.3)
# ----------------------------------------------------------------------------------------------

class EulerResult(NamedTuple):
    """Result of :func:`matrix_to_euler`.

    Attributes
    ----------
    angles : ndarray, (3,) or (n, 3)
        The three angles in ``seq`` order, rad.
    gimbal_lock : bool or ndarray of bool (n,)
        True where the middle angle is within ``lock_tol`` of its singular value; there the
        first and third angles are not separately defined, and the documented choice is made.
    """

    angles: np.ndarray
    gimbal_lock: object


def _parse_seq(seq):
    """(i, j, k, proper, eps): axis indices, k = the axis not in {i, j}, eps = parity(i, j, k)."""
    if not isinstance(seq, str) or len(seq) != 3 or any(ch not in _AXES for ch in seq):
        if isinstance(seq, str) and len(seq) == 3 and all(ch in 'xyzXYZ' for ch in seq):
            raise InputError(f'seq {seq!r}: use lowercase letters and the extrinsic flag '
                             "(scipy's upper case = intrinsic rule is not used here)")
        raise InputError(f"seq must be 3 letters from 'xyz', like 'zyx' or 'zxz'; got {seq!r}")
    if seq[0] == seq[1] or seq[1] == seq[2]:
        raise InputError(f'seq {seq!r} repeats an axis in consecutive rotations; valid: 6 '
                         "Tait-Bryan ('xyz', 'zyx', ...) and 6 proper Euler ('zxz', ...)")
    i, j = _AXES.index(seq[0]), _AXES.index(seq[1])
    k = 3 - i - j
    eps = 1.0 if (j - i) % 3 == 1 else -1.0
    return i, j, k, seq[0] == seq[2], eps


def euler_to_matrix(angles, seq, extrinsic=False):
    """
    Rotation matrix of three Euler angles (1.1.3).

    Intrinsic (rotations about the current, rotated axes): ``R = R_a(t1) R_b(t2) R_c(t3)``
    for ``seq = 'abc'``. Extrinsic (about the fixed starting axes, 1.1.3): the first rotation
    is applied first, i.e. ``R = R_c(t3) R_b(t2) R_a(t1)``; so extrinsic 'abc' equals
    intrinsic 'cba' with the angles reversed.

    Parameters
    ----------
    angles : array_like, (3,) or (n, 3)
        ``(t1, t2, t3)`` in rad, in ``seq`` order.
    seq : str
        Three lowercase axis letters: Tait-Bryan ('xyz', 'xzy', 'yxz', 'yzx', 'zxy', 'zyx')
        or proper Euler ('xyx', 'xzx', 'yxy', 'yzy', 'zxz', 'zyz').
    extrinsic : bool
        Fixed-axes convention instead of the default moving axes.

    Returns
    -------
    ndarray, (3, 3) or (n, 3, 3)

    Examples
    --------
    Roll-pitch-yaw about fixed x, y, z is intrinsic z-y-x:

    >>> a = [0.1, 0.2, 0.3]
    >>> bool(np.allclose(euler_to_matrix(a, 'xyz', extrinsic=True),
    ...                  euler_to_matrix(a[::-1], 'zyx')))
    True
    >>> bool(np.allclose(euler_to_matrix([0.3, 0.2, 0.1], 'zyx'),
    ...                  rot_z(0.3) @ rot_y(0.2) @ rot_x(0.1)))
    True
    """
    _parse_seq(seq)
    ang, f = _vec3('angles', angles, ' rad')
    axes = [_AXES.index(ch) for ch in seq]
    if f is not None:
        Rs = [_rot1(ax, x) for ax, x in zip(axes, f)]
        if extrinsic:
            return _mat(_mm1(_mm1(Rs[2], Rs[1]), Rs[0]))
        return _mat(_mm1(_mm1(Rs[0], Rs[1]), Rs[2]))
    Rs = [_rot_axis(ax, ang[..., n]) for n, ax in enumerate(axes)]
    if extrinsic:
        return Rs[2] @ Rs[1] @ Rs[0]
    return Rs[0] @ Rs[1] @ Rs[2]


def matrix_to_euler(R, seq, extrinsic=False, lock_tol=LOCK_TOL):
    """
    Euler angles of a rotation matrix, for all 12 sequences (1.1.3), with gimbal-lock flag.

    Ranges: Tait-Bryan ``t2`` in [-pi/2, pi/2], proper Euler ``t2`` in [0, pi], ``t1`` and
    ``t3`` in [-pi, pi]. Away from gimbal lock this is the unique solution in these ranges
    (the same as scipy's ``as_euler``; scipy writes intrinsic as upper case).

    Method: ``t2`` from the well-conditioned atan2 of one row; ``t1`` from two entries of
    one column; ``t3`` from ``R_a(t1)^T R`` (Mike Day's compensation), so that
    ``euler_to_matrix(matrix_to_euler(R))`` reproduces ``R`` to rounding even next to the
    singularity, where ``t1`` alone is ill-conditioned.

    Gimbal lock (the loss of a DoF of 1.1.3): Tait-Bryan ``|cos t2| <= lock_tol`` (t2 = +-pi/2),
    proper Euler ``|sin t2| <= lock_tol`` (t2 = 0 or pi). Then only ``t1 +- t3`` is defined;
    the choice made is: **the last returned angle ``angles[2]`` is set to 0 and
    ``angles[0]`` absorbs the rotation** (for both conventions; scipy makes the same
    choice), and ``gimbal_lock`` is True. Never NaN. The reconstruction error of a flagged
    matrix is at most about ``lock_tol``.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)
        Rotation matrix (orthonormal to ``CHECK_TOL``).
    seq : str
        See :func:`euler_to_matrix`.
    extrinsic : bool
        Fixed-axes convention.
    lock_tol : float
        Gimbal-lock threshold, rad from the singular middle angle.

    Returns
    -------
    EulerResult
        ``(angles, gimbal_lock)``; ``angles`` (3,) or (n, 3) rad.

    Examples
    --------
    >>> res = matrix_to_euler(euler_to_matrix([0.3, -0.2, 0.1], 'zyx'), 'zyx')
    >>> print(np.round(res.angles, 12) + 0, res.gimbal_lock)
    [ 0.3 -0.2  0.1] False
    >>> res = matrix_to_euler(euler_to_matrix([0.3, np.pi / 2, 0.1], 'zyx'), 'zyx')
    >>> print(np.round(res.angles, 6) + 0, res.gimbal_lock)
    [0.2      1.570796 0.      ] True
    """
    _parse_seq(seq)
    i, j, k, proper, eps = _parse_seq(seq[::-1] if extrinsic else seq)
    R, f = _check_rotation('R', R, CHECK_TOL)
    if f is not None:
        return _euler1(f, i, j, k, proper, eps, extrinsic, lock_tol)
    if proper:
        sb = np.hypot(R[..., i, j], R[..., i, k])
        b = np.arctan2(sb, R[..., i, i])
        lock = sb <= lock_tol
        a_free = np.arctan2(R[..., j, i], -eps * R[..., k, i])
    else:
        cb = np.hypot(R[..., i, i], R[..., i, j])
        b = np.arctan2(eps * R[..., i, k], cb)
        lock = cb <= lock_tol
        a_free = np.arctan2(-eps * R[..., j, k], R[..., k, k])
    if extrinsic:
        # the returned last angle is the first intrinsic one: zero it, t3 absorbs
        a = np.where(lock, 0.0, a_free)
    else:
        # at lock R = R_i(t1') R_j(t2): column j is R_i(t1') e_j = cos e_j + eps sin e_k
        a = np.where(lock, np.arctan2(eps * R[..., k, j], R[..., j, j]), a_free)
    # row j of M = R_i(a)^T R, which is row j of R_j(b) R_c(c) = row j of R_c(c)
    ca, sa = np.cos(a)[..., None], np.sin(a)[..., None]
    m = ca * R[..., j, :] + eps * sa * R[..., k, :]
    if proper:
        c = np.arctan2(-eps * m[..., k], m[..., j])
    else:
        c = np.arctan2(eps * m[..., i], m[..., j])
    if not extrinsic:
        c = np.where(lock, 0.0, c)
    angles = np.stack([a, b, c], axis=-1)
    if extrinsic:
        angles = angles[..., ::-1]
    return EulerResult(np.ascontiguousarray(angles) + 0.0, lock)


def _euler1(f, i, j, k, proper, eps, extrinsic, lock_tol):
    """matrix_to_euler of one row-major flat matrix (the same steps in floats)."""
    def g(r, c):
        return f[3 * r + c]

    if proper:
        sb = math.hypot(g(i, j), g(i, k))
        b = math.atan2(sb, g(i, i))
        lock = sb <= lock_tol
    else:
        cb = math.hypot(g(i, i), g(i, j))
        b = math.atan2(eps * g(i, k), cb)
        lock = cb <= lock_tol
    if lock:
        a = 0.0 if extrinsic else math.atan2(eps * g(k, j), g(j, j))
    elif proper:
        a = math.atan2(g(j, i), -eps * g(k, i))
    else:
        a = math.atan2(-eps * g(j, k), g(k, k))
    ca, sa = math.cos(a), eps * math.sin(a)
    mj = ca * g(j, j) + sa * g(k, j)
    if lock and not extrinsic:
        c = 0.0
    elif proper:
        c = math.atan2(-eps * (ca * g(j, k) + sa * g(k, k)), mj)
    else:
        c = math.atan2(eps * (ca * g(j, i) + sa * g(k, i)), mj)
    angles = (c, b, a) if extrinsic else (a, b, c)
    return EulerResult(np.array(angles) + 0.0, lock)


# ----------------------------------------------------------------------------------------------
# axis-angle (1.1.4, 8.12-8.13) and the rotation vector
# ----------------------------------------------------------------------------------------------

def _unit_axis(axis, angle):
    """Normalised axis; a zero axis is allowed only with a zero angle (then x is used)."""
    n = np.linalg.norm(axis, axis=-1)
    zero = n <= 1e-12
    if angle.ndim == 1 and axis.ndim == 2 and angle.shape[0] != axis.shape[0]:
        raise DimensionError(f'angle has shape {angle.shape}; expected ({axis.shape[0]},) to '
                             f'match axis {axis.shape}')
    if np.any(zero & (angle != 0)):
        _zero_axis(float(np.min(n)))
    safe = np.where(zero[..., None], np.array([1.0, 0.0, 0.0]), axis)
    return safe / np.where(zero, 1.0, n)[..., None]


def _zero_axis(n):
    raise InputError(f'axis has norm {n:.3g} with a nonzero angle; a rotation axis must be a '
                     'nonzero 3-vector (norm > 1e-12)')


def _unit_axis1(f, angle):
    """Unit axis (floats) of a flat 3-vector; zero only with a zero angle (then x)."""
    n = math.hypot(*f)
    if n <= 1e-12:
        if angle != 0:
            _zero_axis(n)
        return 1.0, 0.0, 0.0
    return f[0] / n, f[1] / n, f[2] / n


def _rodrigues1(rx, ry, rz, th):
    """Flat R = I + sin [r]x + (1 - cos) [r]x^2 for a unit axis, floats."""
    s, v = math.sin(th), 2.0 * math.sin(0.5 * th) ** 2
    xy, xz, yz = v * rx * ry, v * rx * rz, v * ry * rz
    return [1.0 - v * (ry * ry + rz * rz), xy - s * rz, xz + s * ry,
            xy + s * rz, 1.0 - v * (rx * rx + rz * rz), yz - s * rx,
            xz - s * ry, yz + s * rx, 1.0 - v * (rx * rx + ry * ry)]


def axis_angle_to_matrix(axis, angle):
    """
    Rotation by ``angle`` about ``axis`` (Rodrigues' formula, 1.1.4; the inverse of (8.12)).

    ``R = I + sin(theta) [r]x + (1 - cos(theta)) [r]x^2``, with ``1 - cos = 2 sin^2(theta/2)``
    (no cancellation at tiny angles).

    Parameters
    ----------
    axis : array_like, (3,) or (n, 3)
        Rotation axis ``r`` in the reference frame, any nonzero length (it is normalised). A
        zero axis is an error unless ``angle == 0`` (then the identity).
    angle : float or array_like (n,)
        ``theta``, rad, right-handed about ``axis``.

    Returns
    -------
    ndarray, (3, 3) or (n, 3, 3)

    Examples
    --------
    >>> print(np.round(axis_angle_to_matrix([0, 0, 2], np.pi / 2), 6) + 0)
    [[ 0. -1.  0.]
     [ 1.  0.  0.]
     [ 0.  0.  1.]]
    """
    ax, f = _vec3('axis', axis)
    th_arr, th = _angle('angle', angle)
    if f is not None and th_arr is None:
        return _mat(_rodrigues1(*_unit_axis1(f, th), th))
    th = np.asarray(th) if th_arr is None else th_arr
    r = _unit_axis(ax, th)
    if th.ndim == 1 and r.ndim == 1:
        r = np.broadcast_to(r, th.shape + (3,))
    K = skew(r)
    s = np.sin(th)[..., None, None]
    v = (2.0 * np.sin(0.5 * th) ** 2)[..., None, None]
    return _I3 + s * K + v * (K @ K)


def matrix_to_axis_angle(R):
    """
    Axis and angle of a rotation matrix, ``angle`` in [0, pi] ((8.12), (8.13), stabilised).

    (8.13) ``theta = acos((tr R - 1) / 2)`` loses all digits of a small angle (theta = 1e-10
    gives 0) and (8.12) divides by ``sin(theta)``, which vanishes at 0 and at pi. This goes
    through Shepperd's quaternion (:func:`quat_from_matrix`, w >= 0): ``theta = 2 atan2(|v|,
    w)`` and ``r = v / |v|``, the same values as (8.12)-(8.13) where those are well
    conditioned. Near pi the axis comes from the symmetric part (largest diagonal first) and
    its sign from the skew part, so ``r theta`` is continuous up to pi. At exactly pi, ``r`` and
    ``-r`` are the same rotation and either may be returned.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)

    Returns
    -------
    axis : ndarray, (3,) or (n, 3)
        Unit axis. At the identity (``|v| = 0``) the axis is undefined and ``(1, 0, 0)`` is
        returned; for tiny angles the axis is accurate to about ``1e-16 / theta``.
    angle : float or ndarray (n,)
        rad, in [0, pi].

    Examples
    --------
    >>> axis, angle = matrix_to_axis_angle(rot_z(np.pi / 2))
    >>> print(np.round(axis, 12) + 0, round(angle, 12))
    [0. 0. 1.] 1.570796326795
    """
    R, f = _check_rotation('R', R, CHECK_TOL)
    if f is not None:
        axis, angle = _axis_angle1(*_shepperd1(f))
        return np.array(axis), angle
    return _quat_axis_angle(_shepperd(R))


def _axis_angle1(w, x, y, z):
    """(axis, angle in [0, pi]) of a unit quaternion with w >= 0, floats."""
    n = math.hypot(x, y, z)
    angle = 2.0 * math.atan2(n, w)
    if n == 0.0:
        return (1.0, 0.0, 0.0), angle
    return (x / n, y / n, z / n), angle


def _quat_axis_angle(q):
    """(axis, angle in [0, pi]) of unit quaternions with w >= 0."""
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, q[..., 0])
    zero = n == 0.0
    axis = np.where(zero[..., None], np.array([1.0, 0.0, 0.0]),
                    v / np.where(zero, 1.0, n)[..., None])
    return axis, (float(angle) if angle.ndim == 0 else angle)


def rotation_vector(R):
    """
    Rotation vector ``r theta`` of ``R`` (the log map of SO(3)), ``|r theta|`` in [0, pi].

    From Shepperd's quaternion ``(w, v)``: ``2 atan2(|v|, w) v / |v|``, which needs no axis
    and is accurate to rounding near 0; near pi see :func:`matrix_to_axis_angle`.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)

    Returns
    -------
    ndarray, (3,) or (n, 3), rad

    Examples
    --------
    >>> print(np.round(rotation_vector(rot_x(0.25)), 12) + 0)
    [0.25 0.   0.  ]
    """
    R, f = _check_rotation('R', R, CHECK_TOL)
    if f is not None:
        w, x, y, z = _shepperd1(f)
        n = math.hypot(x, y, z)
        scale = 2.0 * math.atan2(n, w) / n if n > 0.0 else 2.0
        return np.array([scale * x, scale * y, scale * z])
    return _quat_rotvec(_shepperd(R))


def _quat_rotvec(q):
    """theta r from unit quaternions with w >= 0: 2 atan2(|v|, w) / |v| * v, safe at v = 0."""
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, q[..., 0])
    # angle / n -> 2 as n -> 0 (w = 1 there)
    scale = np.where(n > 0, angle / np.where(n > 0, n, 1.0), 2.0)
    return scale[..., None] * v


def rotation_from_vector(rv):
    """
    Rotation matrix of a rotation vector ``r theta`` (the exp map; Rodrigues, 1.1.4).

    ``R = I + (sin t / t) K + ((1 - cos t) / t^2) K^2`` with ``K = [rv]x``, ``t = |rv|``,
    evaluated as ``sinc`` terms so it is exact at ``rv = 0`` and has no cancellation for tiny
    ``t``.

    Parameters
    ----------
    rv : array_like, (3,) or (n, 3)
        Rotation vector, rad (any length; ``t`` beyond pi wraps around).

    Returns
    -------
    ndarray, (3, 3) or (n, 3, 3)

    Examples
    --------
    >>> bool(np.allclose(rotation_from_vector([0, 0.5, 0]), rot_y(0.5)))
    True
    """
    rv, f = _vec3('rv', rv, ' rad')
    if f is not None:
        x, y, z = f
        t = math.hypot(x, y, z)
        a = math.sin(t) / t if t > 0.0 else 1.0                       # sin t / t
        b = 0.5 * (math.sin(0.5 * t) / (0.5 * t)) ** 2 if t > 0.0 else 0.5  # (1 - cos t) / t^2
        xy, xz, yz = b * x * y, b * x * z, b * y * z
        return _mat([1.0 - b * (y * y + z * z), xy - a * z, xz + a * y,
                     xy + a * z, 1.0 - b * (x * x + z * z), yz - a * x,
                     xz - a * y, yz + a * x, 1.0 - b * (x * x + y * y)])
    t = np.linalg.norm(rv, axis=-1)
    K = skew(rv)
    a = np.sinc(t / np.pi)[..., None, None]                     # sin t / t
    b = (0.5 * np.sinc(t / (2 * np.pi)) ** 2)[..., None, None]  # (1 - cos t) / t^2
    return _I3 + a * K + b * (K @ K)


# ----------------------------------------------------------------------------------------------
# unit quaternions (1.1.5, 8.22-8.27)
# ----------------------------------------------------------------------------------------------

def _as_quat(name, q):
    return _quat(name, q)[0]


def _quat(name, q):
    return _parse(name, q, (4,), 'a quaternion (w, x, y, z) or a stack of them')


def _not_unit(name, n2):
    raise InputError(f'{name} has norm {math.sqrt(n2):.6g}; expected a unit quaternion (w, x, '
                     f'y, z) (|q|^2 within {QUAT_UNIT_TOL} of 1); call quat_normalize first')


def _unit_quat1(name, f):
    """Normalised flat quaternion (floats), see QUAT_UNIT_TOL."""
    w, x, y, z = f
    n2 = w * w + x * x + y * y + z * z
    if abs(n2 - 1.0) > QUAT_UNIT_TOL:
        _not_unit(name, n2)
    n = math.sqrt(n2)
    return w / n, x / n, y / n, z / n


def _unit_quat(name, q):
    """Normalised quaternion; zero or far-from-unit norms are errors (see QUAT_UNIT_TOL)."""
    q, f = _quat(name, q)
    if f is not None:
        return np.array(_unit_quat1(name, f))
    n2 = np.sum(q * q, axis=-1)
    if np.any(np.abs(n2 - 1.0) > QUAT_UNIT_TOL):
        _not_unit(name, float(n2[int(np.argmax(np.abs(n2 - 1.0)))]))
    return q / np.sqrt(n2)[..., None]


def quat_normalize(q):
    """
    ``q / |q|`` (8.22: a quaternion must be normalised before it stands for a rotation).

    Parameters
    ----------
    q : array_like, (4,) or (n, 4)
        Quaternion(s) ``(w, x, y, z)``, any nonzero norm.

    Raises
    ------
    InputError
        Norm below 1e-12 (no direction), NaN/inf.

    Examples
    --------
    >>> print(quat_normalize([2.0, 0.0, 0.0, 0.0]))
    [1. 0. 0. 0.]
    """
    q, f = _quat('q', q)
    n = math.hypot(*f) if f is not None else np.linalg.norm(q, axis=-1)
    if np.any(n < 1e-12):
        raise InputError(f'q has norm {float(np.min(n)):.3g}; a zero quaternion has no '
                         'direction and cannot be normalised')
    if f is not None:
        return np.array([c / n for c in f])
    return q / n[..., None]


def quat_multiply(q1, q2):
    """
    Hamilton product ``q1 q2`` (the rotation ``q2`` followed by ``q1`` in the reference frame).

    ``(w1 w2 - v1.v2,  w1 v2 + w2 v1 + v1 x v2)``; matches ``R(q1 q2) = R(q1) R(q2)``.
    Works for any quaternions (no normalisation); (4,) and (n, 4) broadcast.

    Examples
    --------
    >>> i, j = [0, 1, 0, 0], [0, 0, 1, 0]
    >>> print(quat_multiply(i, j))   # i j = k
    [0. 0. 0. 1.]
    """
    a, fa = _quat('q1', q1)
    b, fb = _quat('q2', q2)
    if fa is not None and fb is not None:
        return np.array(_qmul1(fa, fb))
    _check_pair('q1', a, 'q2', b)
    w1, v1 = a[..., :1], a[..., 1:]
    w2, v2 = b[..., :1], b[..., 1:]
    w = w1 * w2 - np.sum(v1 * v2, axis=-1, keepdims=True)
    v = w1 * v2 + w2 * v1 + _cross(v1, v2)
    return np.concatenate([w, v], axis=-1)


def _qmul1(a, b):
    """Hamilton product of two quaternions given as 4 floats each."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def _check_pair(na, a, nb, b):
    if a.ndim == 2 and b.ndim == 2 and a.shape[0] != b.shape[0]:
        raise DimensionError(f'{na} has shape {a.shape} and {nb} {b.shape}; stacks must have '
                             'the same length n (or one of them is a single item)')


def quat_conjugate(q):
    """
    Conjugate ``(w, -x, -y, -z)``; for a unit quaternion, the inverse rotation.

    Examples
    --------
    >>> print(quat_conjugate([1.0, 2.0, 3.0, 4.0]))
    [ 1. -2. -3. -4.]
    """
    q, f = _quat('q', q)
    if f is not None:
        return np.array([f[0], -f[1], -f[2], -f[3]])
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_rotate(q, v):
    """
    Rotate vector(s) ``v`` by ``q``: ``q (0, v) q*`` = ``R(q) v``.

    Evaluated as ``t = 2 u x v``, ``v' = v + w t + u x t`` (``q = (w, u)``, normalised first).

    Parameters
    ----------
    q : array_like, (4,) or (n, 4)
        Unit quaternion(s) ``(w, x, y, z)``.
    v : array_like, (3,) or (n, 3)
        Vector(s) in the rotated frame, any unit.

    Returns
    -------
    ndarray, (3,) or (n, 3)
        The vector(s) in the reference frame, same unit.

    Examples
    --------
    >>> q = quat_from_axis_angle([0, 0, 1], np.pi / 2)
    >>> print(np.round(quat_rotate(q, [1.0, 0.0, 0.0]), 12) + 0)
    [0. 1. 0.]
    """
    q, fq = _quat('q', q)
    v, fv = _vec3('v', v)
    if fq is not None and fv is not None:
        w, ux, uy, uz = _unit_quat1('q', fq)
        vx, vy, vz = fv
        tx, ty, tz = 2 * (uy * vz - uz * vy), 2 * (uz * vx - ux * vz), 2 * (ux * vy - uy * vx)
        return np.array([vx + w * tx + uy * tz - uz * ty,
                         vy + w * ty + uz * tx - ux * tz,
                         vz + w * tz + ux * ty - uy * tx])
    q = _unit_quat('q', q)
    _check_pair('q', q, 'v', v)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def quat_from_matrix(R):
    """
    Unit quaternion ``(w, x, y, z)`` of a rotation matrix, Shepperd's method, ``w >= 0``.

    (8.23)-(8.26) take every component from its own square root, which loses precision when
    that component is small and, at theta = pi, zeroes a component through ``sgn(0) = 0``
    (erratum; (8.26)'s ``r_2`` means ``r22``). Shepperd's method takes the square root only
    of the largest of ``1 + tr R, 1 + 2 r11 - tr R, 1 + 2 r22 - tr R, 1 + 2 r33 - tr R``
    (= 4 w^2, 4 x^2, 4 y^2, 4 z^2; the largest is >= 1) and the other three components from
    the off-diagonal sums and differences divided by it. The result is then negated if
    ``w < 0`` and normalised.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)
        Rotation matrix (orthonormal to ``CHECK_TOL``).

    Returns
    -------
    ndarray, (4,) or (n, 4)
        Unit quaternion with ``w >= 0``.

    Examples
    --------
    Half a turn about (1, 1, 0) / sqrt(2); the literal (8.24)-(8.26) return zero there, since
    every ``sgn(r32 - r23)`` is ``sgn(0) = 0``:

    >>> R = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    >>> print(np.round(quat_from_matrix(R), 6) + 0)
    [0.       0.707107 0.707107 0.      ]
    >>> print(quat_from_matrix_notes(R) + 0)
    [0. 0. 0. 0.]
    """
    R, f = _check_rotation('R', R, CHECK_TOL)
    if f is not None:
        return np.array(_shepperd1(f))
    return _shepperd(R)


def _shepperd1(f):
    """Shepperd's method on one row-major flat rotation (floats), w >= 0, unit."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = f
    tr = r00 + r11 + r22
    d = (1.0 + tr, 1.0 + 2 * r00 - tr, 1.0 + 2 * r11 - tr, 1.0 + 2 * r22 - tr)
    k = d.index(max(d))                         # first maximum, as numpy's argmax
    if k == 0:
        c = (d[0], r21 - r12, r02 - r20, r10 - r01)
    elif k == 1:
        c = (r21 - r12, d[1], r01 + r10, r02 + r20)
    elif k == 2:
        c = (r02 - r20, r01 + r10, d[2], r12 + r21)
    else:
        c = (r10 - r01, r02 + r20, r12 + r21, d[3])
    s = 0.5 / math.sqrt(d[k])                   # c = 4 q_k q, sqrt(d_k) = 2 q_k
    if c[0] < 0:
        s = -s
    w, x, y, z = c[0] * s, c[1] * s, c[2] * s, c[3] * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


def _shepperd(R):
    """Shepperd's method on a float (..., 3, 3) rotation array, no checks."""
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = r00 + r11 + r22
    d = np.stack([1.0 + tr, 1.0 + 2 * r00 - tr, 1.0 + 2 * r11 - tr, 1.0 + 2 * r22 - tr], -1)
    k = np.argmax(d, axis=-1)
    s21 = R[..., 2, 1] - R[..., 1, 2]
    s02 = R[..., 0, 2] - R[..., 2, 0]
    s10 = R[..., 1, 0] - R[..., 0, 1]
    p01 = R[..., 0, 1] + R[..., 1, 0]
    p02 = R[..., 0, 2] + R[..., 2, 0]
    p12 = R[..., 1, 2] + R[..., 2, 1]
    h = np.sqrt(np.take_along_axis(d, k[..., None], -1)[..., 0])  # d_k = 4 q_k^2, h = 2 q_k
    # each row: 4 q_k times (w, x, y, z); rows for k = w, x, y, z
    cand = np.stack([np.stack([d[..., 0], s21, s02, s10], -1),
                     np.stack([s21, d[..., 1], p01, p02], -1),
                     np.stack([s02, p01, d[..., 2], p12], -1),
                     np.stack([s10, p02, p12, d[..., 3]], -1)], -2)
    q = np.take_along_axis(cand, k[..., None, None], -2)[..., 0, :] / (2.0 * h[..., None])
    q = np.where(q[..., :1] < 0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_from_matrix_notes(R):
    """
    (8.23)-(8.26) literally (with ``r_2`` read as ``r22``): for teaching, not for use.

    ``q0 = sqrt(r11 + r22 + r33 + 1) / 2``, ``q1 = sgn(r32 - r23) sqrt(r11 - r22 - r33 + 1) / 2``
    and so on. Loses precision where a component is small and returns a wrong (even zero)
    quaternion at theta = pi, where the skew parts vanish. Use :func:`quat_from_matrix`.
    Negative square-root arguments from rounding are clipped to 0.

    Parameters
    ----------
    R : array_like, (3, 3) or (n, 3, 3)

    Returns
    -------
    ndarray, (4,) or (n, 4)
    """
    R = _rotation('R', R)
    r11, r22, r33 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    sq = lambda x: 0.5 * np.sqrt(np.maximum(x, 0.0))  # noqa: E731
    return np.stack([sq(r11 + r22 + r33 + 1),
                     np.sign(R[..., 2, 1] - R[..., 1, 2]) * sq(r11 - r22 - r33 + 1),
                     np.sign(R[..., 0, 2] - R[..., 2, 0]) * sq(r22 - r33 - r11 + 1),
                     np.sign(R[..., 1, 0] - R[..., 0, 1]) * sq(r33 - r11 - r22 + 1)], -1)


def quat_to_matrix(q):
    """
    Rotation matrix of a unit quaternion ``(w, x, y, z)`` (normalised first).

    ``R = I + 2 w [u]x + 2 [u]x^2`` for ``q = (w, u)``, i.e. the usual
    ``[[1 - 2(y^2 + z^2), 2(xy - wz), 2(xz + wy)], ...]``.

    Parameters
    ----------
    q : array_like, (4,) or (n, 4)

    Returns
    -------
    ndarray, (3, 3) or (n, 3, 3)

    Examples
    --------
    >>> print(np.round(quat_to_matrix([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]), 12) + 0)
    [[ 0. -1.  0.]
     [ 1.  0.  0.]
     [ 0.  0.  1.]]
    """
    q, f = _quat('q', q)
    if f is not None:
        return _mat(_quat_matrix1(*_unit_quat1('q', f)))
    q = _unit_quat('q', q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _quat_matrix1(w, x, y, z):
    """Row-major flat rotation matrix of a unit quaternion, floats."""
    return [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]


def quat_from_axis_angle(axis, angle):
    """
    ``q = (cos(theta/2), sin(theta/2) r)`` (1.1.5: the quaternion encodes axis and angle).

    No sign canonicalisation: an angle in (pi, 2 pi) gives ``w < 0`` (the same rotation as
    ``-q``).

    Parameters
    ----------
    axis : array_like, (3,) or (n, 3)
        Nonzero axis (normalised); zero only with ``angle == 0``.
    angle : float or array_like (n,)
        rad.

    Returns
    -------
    ndarray, (4,) or (n, 4)

    Examples
    --------
    >>> print(np.round(quat_from_axis_angle([0, 0, 1], np.pi), 12) + 0)
    [0. 0. 0. 1.]
    """
    ax, f = _vec3('axis', axis)
    th_arr, th = _angle('angle', angle)
    if f is not None and th_arr is None:
        rx, ry, rz = _unit_axis1(f, th)
        s = math.sin(0.5 * th)
        return np.array([math.cos(0.5 * th), s * rx, s * ry, s * rz])
    th = np.asarray(th) if th_arr is None else th_arr
    r = _unit_axis(ax, th)
    h = 0.5 * th
    v = np.sin(h)[..., None] * r
    w = np.broadcast_to(np.cos(h), v.shape[:-1])
    return np.concatenate([w[..., None], v], axis=-1)


def quat_to_axis_angle(q):
    """
    Axis and angle of a unit quaternion, angle in [0, pi] (``q`` and ``-q`` are one rotation).

    ``theta = 2 atan2(|v|, |w|)``, ``r = sign(w) v / |v|``: accurate near 0 and near pi. The
    axis at the identity is undefined; ``(1, 0, 0)`` is returned.

    Parameters
    ----------
    q : array_like, (4,) or (n, 4)

    Returns
    -------
    axis : ndarray, (3,) or (n, 3)
    angle : float or ndarray (n,), rad

    Examples
    --------
    >>> axis, angle = quat_to_axis_angle([0.0, 0.0, -1.0, 0.0])
    >>> print(axis + 0, round(angle, 12))
    [ 0. -1.  0.] 3.14159265359
    """
    q, f = _quat('q', q)
    if f is not None:
        w, x, y, z = _unit_quat1('q', f)
        if w < 0:
            w, x, y, z = -w, -x, -y, -z
        axis, angle = _axis_angle1(w, x, y, z)
        return np.array(axis), angle
    q = _unit_quat('q', q)
    q = np.where(q[..., :1] < 0, -q, q)
    return _quat_axis_angle(q)


def slerp(q0, q1, s):
    """
    Spherical linear interpolation from ``q0`` (s = 0) to ``q1`` (s = 1), (8.27) corrected.

    ``q(s) = sin((1 - s) theta) / sin(theta) q0 + sin(s theta) / sin(theta) q1`` with
    ``theta`` the angle between the quaternions as 4-vectors (half the rotation angle
    between the orientations), computed as ``2 atan2(|q0 - q1|, |q0 + q1|)`` (acos loses
    digits near 1). Corrections to the notes (DESIGN.md errata): if ``q0 . q1 < 0``, ``q1`` is
    negated so that the short way is taken (``theta <= pi/2``, rotation <= pi); if
    ``theta < SLERP_EPS`` the normalised linear interpolation is used (0/0 otherwise). The
    rotation angle from ``q0`` grows at the constant rate ``2 theta`` per unit ``s``.

    Parameters
    ----------
    q0, q1 : array_like (4,)
        Unit quaternions ``(w, x, y, z)`` (normalised first).
    s : float or array_like (n,)
        Interpolation parameter in [0, 1] (1e-12 of rounding outside is clipped).

    Returns
    -------
    ndarray, (4,) for a scalar ``s`` or (n, 4)
        Unit quaternion(s); ``s = 1`` gives ``q1`` or ``-q1`` (the same rotation).

    Examples
    --------
    Halfway between the identity and 90 deg about z is 45 deg about z:

    >>> q = slerp([1, 0, 0, 0], quat_from_axis_angle([0, 0, 1], np.pi / 2), 0.5)
    >>> bool(np.allclose(q, quat_from_axis_angle([0, 0, 1], np.pi / 4)))
    True
    """
    (qa, fa), (qb, fb) = _quat('q0', q0), _quat('q1', q1)
    for name, q, f in (('q0', qa, fa), ('q1', qb, fb)):
        if f is None:
            raise DimensionError(f'{name} has shape {q.shape}; expected (4,) (one quaternion)')
    a0, a1, a2, a3 = _unit_quat1('q0', fa)
    b0, b1, b2, b3 = _unit_quat1('q1', fb)
    if a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 < 0.0:          # the short way
        b0, b1, b2, b3 = -b0, -b1, -b2, -b3
    theta = 2.0 * math.atan2(math.hypot(a0 - b0, a1 - b1, a2 - b2, a3 - b3),
                             math.hypot(a0 + b0, a1 + b1, a2 + b2, a3 + b3))
    s_arr, t = _angle('s', s)
    if s_arr is None:
        if not -1e-12 <= t <= 1 + 1e-12:
            raise InputError(f's must lie in [0, 1]; got {t!r}')
        t = min(max(t, 0.0), 1.0)
        if theta < SLERP_EPS:
            ca, cb = 1.0 - t, t
        else:
            st = math.sin(theta)
            ca, cb = math.sin((1.0 - t) * theta) / st, math.sin(t * theta) / st
        q = [ca * a0 + cb * b0, ca * a1 + cb * b1, ca * a2 + cb * b2, ca * a3 + cb * b3]
        if theta < SLERP_EPS:
            n = math.hypot(*q)
            q = [x / n for x in q]
        return np.array(q)
    out = (s_arr < -1e-12) | (s_arr > 1 + 1e-12)
    if np.any(out):
        raise InputError(f's must lie in [0, 1]; got {float(s_arr[out][0])!r}')
    t_ = np.clip(s_arr, 0.0, 1.0)[:, None]
    a, b = np.array([a0, a1, a2, a3]), np.array([b0, b1, b2, b3])
    if theta < SLERP_EPS:
        q = (1.0 - t_) * a + t_ * b
        return q / np.linalg.norm(q, axis=-1, keepdims=True)
    return (np.sin((1.0 - t_) * theta) * a + np.sin(t_ * theta) * b) / math.sin(theta)


def quat_to_xyzw(q):
    """
    ``(w, x, y, z)`` -> ``(x, y, z, w)`` (geometry_msgs/Quaternion, scipy order).

    Examples
    --------
    >>> print(quat_to_xyzw([1.0, 2.0, 3.0, 4.0]))
    [2. 3. 4. 1.]
    """
    q, f = _quat('q', q)
    if f is not None:
        return np.array([f[1], f[2], f[3], f[0]])
    return q[..., [1, 2, 3, 0]]


def quat_from_xyzw(q):
    """
    ``(x, y, z, w)`` (geometry_msgs/Quaternion, scipy) -> ``(w, x, y, z)``.

    Examples
    --------
    >>> print(quat_from_xyzw([2.0, 3.0, 4.0, 1.0]))
    [1. 2. 3. 4.]
    """
    q, f = _parse('q', q, (4,), 'a quaternion (x, y, z, w) or a stack of them')
    if f is not None:
        return np.array([f[3], f[0], f[1], f[2]])
    return q[..., [3, 0, 1, 2]]


def yaw_from_quat(q):
    """
    Heading of a quaternion: the z-y-x yaw ``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``, rad.

    Equal to ``matrix_to_euler(quat_to_matrix(q), 'zyx').angles[0]`` (= ``atan2(r21, r11)``)
    away from pitch = +-pi/2; for a planar vehicle (roll = pitch = 0) it is the heading psi
    of L9. Not defined at pitch = +-pi/2 (both arguments vanish).

    Parameters
    ----------
    q : array_like, (4,) or (n, 4)
        Unit quaternion(s) ``(w, x, y, z)`` (normalised first).

    Returns
    -------
    float or ndarray (n,), rad in [-pi, pi]

    Examples
    --------
    >>> round(yaw_from_quat(quat_from_yaw(2.5)), 12)
    2.5
    """
    q, f = _quat('q', q)
    if f is not None:
        w, x, y, z = _unit_quat1('q', f)
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    q = _unit_quat('q', q)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw):
    """
    Quaternion ``(cos(yaw/2), 0, 0, sin(yaw/2))`` of a rotation by ``yaw`` rad about z.

    Parameters
    ----------
    yaw : float or array_like (n,)
        Heading, rad.

    Returns
    -------
    ndarray, (4,) or (n, 4)

    Examples
    --------
    >>> print(np.round(quat_from_yaw(np.pi / 2), 6) + 0)
    [0.707107 0.       0.       0.707107]
    """
    arr, x = _angle('yaw', yaw)
    if arr is None:
        return np.array([math.cos(0.5 * x), 0.0, 0.0, math.sin(0.5 * x)])
    q = np.zeros(arr.shape + (4,))
    q[:, 0], q[:, 3] = np.cos(0.5 * arr), np.sin(0.5 * arr)
    return q


# ----------------------------------------------------------------------------------------------
# homogeneous transforms (1.4, 7.3-7.7)
# ----------------------------------------------------------------------------------------------

_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])


def _as_transform(name, T):
    return _transform(name, T)[0]


def _transform(name, T):
    """(arr, flat) of a homogeneous transform: shape, finite, bottom row exactly 0 0 0 1."""
    arr = _as_float(name, T)
    if arr.shape != (4, 4):
        raise DimensionError(f'{name} has shape {arr.shape}; expected (4, 4) homogeneous '
                             'transform')
    f = arr.ravel().tolist()
    if not math.isfinite(sum(f)):
        _check_finite(name, arr)
    if f[12:] != [0.0, 0.0, 0.0, 1.0]:
        raise InputError(f'{name} has bottom row {f[12:]}; expected [0, 0, 0, 1] (1.4)')
    return arr, f


def _rot_of(name, f, tol):
    """Row-major flat rotation block of a flat transform, checked."""
    R = [f[0], f[1], f[2], f[4], f[5], f[6], f[8], f[9], f[10]]
    dev, det = _dev_det1(R)
    if dev > tol or det < 0:
        _rotation_error(f'{name}[:3, :3]', dev, det, tol)
    return R


def validate_transform(T, tol=CHECK_TOL, name='T'):
    """
    Return ``T`` as a float (4, 4) array if it is a homogeneous transform (1.4), else raise.

    Checks shape, finiteness, bottom row exactly ``[0, 0, 0, 1]`` and the rotation block with
    :func:`validate_rotation` at ``tol``.

    Examples
    --------
    >>> validate_transform(np.eye(4)).shape
    (4, 4)
    """
    arr, f = _transform(name, T)
    _rot_of(name, f, tol)
    return arr


def make_transform(R=None, p=None):
    """
    Homogeneous transform ``T = [[R, p], [0, 0, 0, 1]]`` (1.4), (7.3).

    Parameters
    ----------
    R : array_like (3, 3), optional
        Rotation of the child frame in the parent frame (default identity), checked to
        ``CHECK_TOL``.
    p : array_like (3,), optional
        Origin of the child frame in the parent frame, m (default zero).

    Returns
    -------
    ndarray (4, 4)

    Examples
    --------
    >>> print(make_transform(p=[1.0, 2.0, 3.0]))
    [[1. 0. 0. 1.]
     [0. 1. 0. 2.]
     [0. 0. 1. 3.]
     [0. 0. 0. 1.]]
    """
    T = np.eye(4)
    if R is not None:
        R, f = _check_rotation('R', R, CHECK_TOL)
        if f is None:
            raise DimensionError(f'R has shape {R.shape}; expected (3, 3)')
        T[:3, :3] = R
    if p is not None:
        p, f = _vec3('p', p, ' m')
        if f is None:
            raise DimensionError(f'p has shape {p.shape}; expected (3,) (m)')
        T[:3, 3] = p
    return T


def compose(*Ts):
    """
    Product ``T1 T2 ... Tk`` of homogeneous transforms, (7.5), (7.7).

    ``compose(T_0_1, T_1_2, T_2_3)`` is ``T_0_3`` (7.7). Associative (7.5), not commutative
    (7.6). No arguments give the identity (an empty chain).

    Examples
    --------
    >>> T = compose(make_transform(rot_z(np.pi / 2)), make_transform(p=[1.0, 0.0, 0.0]))
    >>> print(np.round(T[:3, 3], 12) + 0)
    [0. 1. 0.]
    """
    out = np.eye(4)
    for n, T in enumerate(Ts):
        out = out @ _as_transform(f'Ts[{n}]', T)
    return out


def inverse_transform(T):
    """
    Inverse of a homogeneous transform by (7.4): ``[[R^T, -R^T p], [0, 0, 0, 1]]``.

    Only valid for a rotation block, which is checked (to ``CHECK_TOL``); no general matrix
    inverse is taken.

    Examples
    --------
    >>> T = make_transform(rot_z(0.3), [1.0, 2.0, 3.0])
    >>> bool(np.allclose(compose(T, inverse_transform(T)), np.eye(4)))
    True
    """
    _, f = _transform('T', T)
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = _rot_of('T', f, CHECK_TOL)
    px, py, pz = f[3], f[7], f[11]
    return np.array([[r0, r3, r6, -(r0 * px + r3 * py + r6 * pz)],
                     [r1, r4, r7, -(r1 * px + r4 * py + r7 * pz)],
                     [r2, r5, r8, -(r2 * px + r5 * py + r8 * pz)],
                     [0.0, 0.0, 0.0, 1.0]])


def transform_points(T, pts):
    """
    Map point(s) from the child frame to the parent frame: ``R p + t``.

    Parameters
    ----------
    T : array_like (4, 4)
    pts : array_like (3,) or (n, 3)
        Points in the child frame, m.

    Returns
    -------
    ndarray, (3,) or (n, 3), m

    Examples
    --------
    >>> T = make_transform(rot_z(np.pi / 2), [1.0, 0.0, 0.0])
    >>> print(np.round(transform_points(T, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), 12) + 0)
    [[1. 1. 0.]
     [1. 0. 1.]]
    """
    T, f = _transform('T', T)
    P, fp = _vec3('pts', pts, ' m')
    if fp is not None:
        x, y, z = fp
        return np.array([f[0] * x + f[1] * y + f[2] * z + f[3],
                         f[4] * x + f[5] * y + f[6] * z + f[7],
                         f[8] * x + f[9] * y + f[10] * z + f[11]])
    return P @ T[:3, :3].T + T[:3, 3]


def transform_rotation(T):
    """The rotation block ``R`` (3, 3) of ``T`` (a copy)."""
    return _as_transform('T', T)[:3, :3].copy()


def transform_translation(T):
    """The translation ``p`` (3,) of ``T``, m (a copy)."""
    return _as_transform('T', T)[:3, 3].copy()


# ----------------------------------------------------------------------------------------------
# orientation error (8.14)-(8.21)
# ----------------------------------------------------------------------------------------------

class OrientationError(NamedTuple):
    """Result of :func:`orientation_error`.

    Attributes
    ----------
    e : ndarray (3,)
        Orientation error ``e_O`` in the reference (world) frame, dimensionless (``r sin``).
    theta : float
        Angle of ``R_ref R_act^T`` (8.15), rad, in [0, pi].
    valid : bool
        The method's validity condition holds ((8.14) or (8.19)-(8.21)).
    reason : str
        Empty when valid; otherwise names the violated condition with its value.
    """

    e: np.ndarray
    theta: float
    valid: bool
    reason: str


def orientation_error(R_ref, R_act, method='axis_angle'):
    """
    Orientation error ``e_O`` between a reference and an actual orientation, (8.14)-(8.21).

    ``method='axis_angle'``: ``R(theta, r) = R_ref R_act^T`` (8.15), ``e_O = r sin(theta)``
    (8.14), valid for ``|theta| < pi/2``.

    ``method='cross'``: with the columns ``R = [n s a]`` (8.16), (8.17),
    ``e_O = 1/2 (n_act x n_ref + s_act x s_ref + a_act x a_ref)`` (8.18), valid when
    ``n_act.n_ref >= 0``, ``s_act.s_ref >= 0``, ``a_act.a_ref >= 0`` (8.19)-(8.21).

    The two vectors are identical, not only to first order: ``sum_i act_i x ref_i`` is the
    axial vector of ``R_ref R_act^T - R_act R_ref^T = 2 sin(theta) [r]x``. For small errors
    ``e_O`` is the world-frame rotation vector of ``R_ref R_act^T`` to first order. Their
    validity conditions differ: (8.19)-(8.21) fail for every theta > 2 pi/3 but can hold
    up to 2 pi/3 for axes between the frame axes, beyond pi/2 where ``r sin(theta)`` has
    started to shrink.

    Parameters
    ----------
    R_ref, R_act : array_like (3, 3)
        Reference and actual orientation in the same (world) frame.
    method : {'axis_angle', 'cross'}

    Returns
    -------
    OrientationError
        ``(e, theta, valid, reason)``.

    Examples
    --------
    >>> err = orientation_error(rot_z(0.5), np.eye(3))
    >>> print(np.round(err.e, 6) + 0, round(err.theta, 6), err.valid)
    [0.       0.       0.479426] 0.5 True
    >>> err = orientation_error(rot_z(2.0), np.eye(3), method='cross')
    >>> err.valid, err.reason.split(';')[0]
    (False, 'n_act^T n_ref = -0.416147 < 0, (8.19) violated')
    """
    if method not in ('axis_angle', 'cross'):
        raise InputError(f"method must be 'axis_angle' or 'cross'; got {method!r}")
    fr = _check_rotation('R_ref', R_ref, CHECK_TOL)[1]
    fa = _check_rotation('R_act', R_act, CHECK_TOL)[1]
    for name, f, M in (('R_ref', fr, R_ref), ('R_act', fa, R_act)):
        if f is None:
            raise DimensionError(f'{name} has shape {np.shape(M)}; expected (3, 3)')
    (rx, ry, rz), theta = _axis_angle1(*_shepperd1(_mmt1(fr, fa)))   # (8.15)
    if method == 'axis_angle':
        st = math.sin(theta)
        valid = theta < math.pi / 2
        reason = '' if valid else (f'theta = {theta:.6g} rad >= pi/2, (8.14) needs '
                                   '-pi/2 < theta < pi/2')
        return OrientationError(np.array([rx * st, ry * st, rz * st]), theta, valid, reason)
    # columns n, s, a: column c of a flat row-major matrix is f[c], f[c + 3], f[c + 6]
    e = [0.0, 0.0, 0.0]
    dots = []
    for c in range(3):
        ax, ay, az = fa[c], fa[c + 3], fa[c + 6]
        bx, by, bz = fr[c], fr[c + 3], fr[c + 6]
        e[0] += ay * bz - az * by
        e[1] += az * bx - ax * bz
        e[2] += ax * by - ay * bx
        dots.append(ax * bx + ay * by + az * bz)
    reasons = [f'{c}_act^T {c}_ref = {d:.6g} < 0, ({eq}) violated'
               for c, d, eq in zip('nsa', dots, ('8.19', '8.20', '8.21')) if d < 0]
    return OrientationError(0.5 * np.array(e), theta, not reasons, '; '.join(reasons))
