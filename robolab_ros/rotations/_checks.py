"""Input checks shared by the rotations modules: shapes, finiteness, rotation matrices, axes.

The parsers return ``(arr, flat)``: the input as a float array and, for a single item, the
row-major list of its floats that the scalar fast paths compute on (``None`` for a stack).
Errors name the argument, the expected and the received shape or value, with units.
"""

import math

import numpy as np

from robolab_ros.errors import DimensionError, InputError

CHECK_TOL = 1e-6
"""Orthonormality tolerance (max |R^T R - I|) for matrix inputs of the conversions."""

_I3 = np.eye(3)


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


def _rotation(name, R):
    return _check_rotation(name, R, CHECK_TOL)[0]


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
