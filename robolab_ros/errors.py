"""Error types shared by the whole core.

Every message names the argument, what was expected and what came, with units
(python-control's ``ControlDimension(ValueError)`` is the model).
"""

import math


class InputError(ValueError):
    """A value passed into the core is invalid (names the field and the value)."""


class DimensionError(InputError):
    """An array has the wrong shape (names the array and both shapes)."""


class NotConvergedError(RuntimeError):
    """An iterative solver ran out of iterations; carries the residual."""

    def __init__(self, message, residual=float('nan')):
        super().__init__(message)
        self.residual = residual


def check_finite(name, value):
    """Raise :class:`InputError` naming ``name`` when ``value`` holds NaN or inf."""
    import numpy as np

    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f'{name} must be finite; got {arr.tolist()}')
    return arr


def check_finite_scalars(**values):
    """Raise :class:`InputError` naming the first keyword whose value is NaN or inf.

    For scalars on a per-tick path (``math.isfinite``, no array), e.g.
    ``check_finite_scalars(x=x, y=y, psi=psi)``.
    """
    for k, v in values.items():
        if not math.isfinite(v):
            raise InputError(f'{k} must be finite; got {v}')


def check_shape(name, value, shape):
    """Return ``value`` as a float array of ``shape`` or raise :class:`DimensionError`.

    ``shape`` may hold ``None`` for a free dimension.
    """
    import numpy as np

    arr = np.asarray(value, dtype=float)
    ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
    if not ok:
        want = tuple('n' if s is None else s for s in shape)
        raise DimensionError(f'{name} has shape {arr.shape}; expected {want}')
    return arr
