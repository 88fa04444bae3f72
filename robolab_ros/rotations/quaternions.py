"""Unit quaternions (1.1.5, (8.22)-(8.27)): products, conversions, SLERP, planar yaw.

Quaternions are ``(w, x, y, z)``; ``quat_to_xyzw`` / ``quat_from_xyzw`` convert to the
``(x, y, z, w)`` order of ROS messages and scipy. The quaternion -> (axis, angle) kernels
(``_axis_angle1``, ``_quat_axis_angle``) and Shepperd's method live here and serve
:mod:`robolab_ros.rotations.axis_angle` and the orientation error too.
"""

import math

import numpy as np

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.rotations._checks import (CHECK_TOL, _angle, _check_rotation, _parse,
                                           _rotation, _unit_axis, _unit_axis1, _vec3)
from robolab_ros.rotations.matrices import _cross, _mat

QUAT_UNIT_TOL = 1e-2
"""Max | |q|^2 - 1 | of a quaternion that stands for a rotation (tf2 uses the same 0.01)."""

SLERP_EPS = 1e-8
"""Below this angle between quaternions (rad) :func:`slerp` uses normalised lerp."""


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
