"""Homogeneous transforms (1.4, (7.3)-(7.7)) and the orientation error ((8.14)-(8.21)).

Transforms are single (4, 4) arrays, composed with :func:`compose` (no operator overloading).
"""

import math
from typing import NamedTuple

import numpy as np

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.rotations._checks import (CHECK_TOL, _as_float, _check_finite,
                                           _check_rotation, _dev_det1, _rotation_error, _vec3)
from robolab_ros.rotations.matrices import _mmt1
from robolab_ros.rotations.quaternions import _axis_angle1, _shepperd1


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
    >>> from robolab_ros.rotations import rot_z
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
    >>> from robolab_ros.rotations import rot_z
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
    >>> from robolab_ros.rotations import rot_z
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
    >>> from robolab_ros.rotations import rot_z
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
