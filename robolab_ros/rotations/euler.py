"""Euler angles (1.1.3): all 12 sequences, intrinsic or extrinsic, with a gimbal-lock flag."""

import math
from typing import NamedTuple

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.rotations._checks import CHECK_TOL, _check_rotation, _vec3
from robolab_ros.rotations.matrices import _mat, _mm1, _rot1, _rot_axis

LOCK_TOL = 1e-9
"""Default gimbal-lock threshold of :func:`matrix_to_euler` (rad from the singular angle)."""

_AXES = 'xyz'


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

    >>> from robolab_ros.rotations import rot_x, rot_y, rot_z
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
