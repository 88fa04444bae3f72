"""Rotation matrices (1.3): the check of 1.1.6, the projection onto SO(3), ``skew``, ``rot_x/y/z``.

Also the float kernels of the scalar paths on row-major flat 3x3 lists (``_mm1``, ``_mmt1``).
"""

import math

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.rotations._checks import _angle, _as_stack, _check_rotation, _det3, _vec3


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
