"""Axis-angle (1.1.4, (8.12)-(8.13)) and the rotation vector (the exp and log maps of SO(3))."""

import math

import numpy as np

from robolab_ros.rotations._checks import (CHECK_TOL, _I3, _angle, _check_rotation, _unit_axis,
                                           _unit_axis1, _vec3)
from robolab_ros.rotations.matrices import _mat, skew
from robolab_ros.rotations.quaternions import (_axis_angle1, _quat_axis_angle, _shepperd,
                                               _shepperd1)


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
    >>> from robolab_ros.rotations import rot_z
    >>> axis, angle = matrix_to_axis_angle(rot_z(np.pi / 2))
    >>> print(np.round(axis, 12) + 0, round(angle, 12))
    [0. 0. 1.] 1.570796326795
    """
    R, f = _check_rotation('R', R, CHECK_TOL)
    if f is not None:
        axis, angle = _axis_angle1(*_shepperd1(f))
        return np.array(axis), angle
    return _quat_axis_angle(_shepperd(R))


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
    >>> from robolab_ros.rotations import rot_x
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
    >>> from robolab_ros.rotations import rot_y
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
