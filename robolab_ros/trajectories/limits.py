"""Limit checks on trajectories (L8): position, velocity, acceleration and jerk.

A violation is a :class:`LimitViolation` (an :class:`~robolab_ros.errors.InputError`) that
names the joint, the quantity, the limit, the value and the time.

Example
-------
>>> from robolab_ros.trajectories.profiles import CubicProfile
>>> lim = JointLimits(velocity=[1.0])
>>> try:
...     check_limits(CubicProfile([0.0], [2.0], 2.0), lim, joint_names=['elbow'])
... except LimitViolation as e:
...     print(e.joint, e.quantity, e.limit, round(e.value, 3), round(e.time, 3))
elbow velocity 1.0 1.5 1.0
"""

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.profiles import PiecewisePolynomial, Trajectory

QUANTITIES = ('position', 'velocity', 'acceleration', 'jerk')
_UNITS = {'position': 'rad', 'velocity': 'rad/s', 'acceleration': 'rad/s^2', 'jerk': 'rad/s^3'}


class LimitViolation(InputError):
    """A trajectory leaves a joint limit.

    Attributes
    ----------
    joint : str
        Joint name (or ``'joint <index>'``).
    joint_index : int
    quantity : str
        ``'position'``, ``'velocity'``, ``'acceleration'`` or ``'jerk'``.
    limit : float
        The bound that is exceeded (the lower or upper bound for position, else the
        magnitude limit).
    value : float
        The offending value (signed).
    time : float
        When it happens (s): the first sample, or the exact time on a profile.
    """

    def __init__(self, joint, joint_index, quantity, limit, value, time):
        self.joint, self.joint_index, self.quantity = joint, joint_index, quantity
        self.limit, self.value, self.time = float(limit), float(value), float(time)
        unit = _UNITS[quantity]
        if quantity == 'position':
            side = 'below the lower' if value < limit else 'above the upper'
            what = f'{side} limit {limit:.6g} {unit}'
        else:
            what = f'beyond the limit |{quantity}| <= {limit:.6g} {unit}'
        super().__init__(f'{joint}: {quantity} {value:.6g} {unit} at t = {time:.6g} s is {what}')


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits; any field ``None`` is not checked.

    Attributes
    ----------
    lower, upper : array (n,), optional
        Position bounds (rad).
    velocity, acceleration, jerk : array (n,) or float, optional
        Magnitude limits (rad/s, rad/s^2, rad/s^3), positive.
    """

    lower: Optional[np.ndarray] = None
    upper: Optional[np.ndarray] = None
    velocity: Optional[np.ndarray] = None
    acceleration: Optional[np.ndarray] = None
    jerk: Optional[np.ndarray] = None

    def __post_init__(self):
        for name in ('lower', 'upper', 'velocity', 'acceleration', 'jerk'):
            v = getattr(self, name)
            if v is None:
                continue
            a = np.atleast_1d(np.asarray(v, dtype=float))
            if a.ndim != 1 or np.any(np.isnan(a)):
                raise InputError(f'JointLimits.{name} must be a scalar or (n,) without NaN; '
                                 f'got {np.asarray(v).tolist()}')
            if name not in ('lower', 'upper') and np.any(a <= 0):
                raise InputError(f'JointLimits.{name} must be positive; got {a.tolist()}')
            object.__setattr__(self, name, a)
        if self.lower is not None and self.upper is not None and \
                np.any(np.broadcast_arrays(self.lower, self.upper)[0] > self.upper):
            raise InputError(f'JointLimits.lower {self.lower.tolist()} exceeds upper '
                             f'{self.upper.tolist()}')


def _joint_name(names, j):
    return names[j] if names is not None else f'joint {j}'


def _as_2d(x, name):
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise DimensionError(f'{name} has shape {a.shape}; expected (N, n) or (N,)')
    return a


def _bound(value, n, name):
    a = np.asarray(value, dtype=float)
    if a.size not in (1, n):
        raise DimensionError(f'JointLimits.{name} has {a.size} entries; expected 1 or {n}')
    return np.broadcast_to(a, (n,))


def limit_violations(trajectory, limits, *, joint_names: Optional[Sequence[str]] = None,
                     rtol=1e-9, atol=1e-12):
    """Every violated (joint, quantity) pair with its worst value.

    Parameters
    ----------
    trajectory : Trajectory or PiecewisePolynomial
        A sampled trajectory is checked at its samples (jerk from ``qddd`` when present,
        else by finite differences of ``qdd``); a profile is checked exactly (extrema of
        each polynomial segment).
    limits : JointLimits
    joint_names : sequence of str, optional
        Names used in the messages; default ``'joint <i>'``.
    rtol, atol : float
        A value counts as a violation when it exceeds ``limit + atol + rtol * |limit|``.

    Returns
    -------
    list of LimitViolation
        Sorted by time; for each (joint, quantity) the value farthest beyond the limit, at
        the first time the limit is crossed (samples) or where the extremum is (profile).
    """
    if not isinstance(limits, JointLimits):
        raise InputError(f'limits must be a JointLimits; got {type(limits).__name__}')
    if isinstance(trajectory, PiecewisePolynomial):
        return _profile_violations(trajectory, limits, joint_names, rtol, atol)
    if not isinstance(trajectory, Trajectory):
        raise InputError('trajectory must be a Trajectory or a PiecewisePolynomial profile; '
                         f'got {type(trajectory).__name__}')
    t = np.asarray(trajectory.t, dtype=float)
    arrays = {'position': _as_2d(trajectory.q, 'q'), 'velocity': _as_2d(trajectory.qd, 'qd'),
              'acceleration': _as_2d(trajectory.qdd, 'qdd')}
    n = arrays['position'].shape[1]
    if limits.jerk is not None:
        if trajectory.qddd is not None:
            arrays['jerk'] = _as_2d(trajectory.qddd, 'qddd')
        elif t.size >= 2:
            arrays['jerk'] = np.gradient(arrays['acceleration'], t, axis=0)
    if joint_names is not None and len(joint_names) != n:
        raise DimensionError(f'joint_names has {len(joint_names)} names; expected {n}')
    out = []
    for quantity, x in arrays.items():
        for j in range(n):
            for bound, val, idx in _sample_checks(limits, quantity, x[:, j], j, n, rtol, atol):
                out.append(LimitViolation(_joint_name(joint_names, j), j, quantity, bound, val,
                                          t[idx]))
    out.sort(key=lambda v: v.time)
    return out


def _sample_checks(limits, quantity, x, j, n, rtol, atol):
    """(limit, worst value, index of first crossing) for one joint and quantity."""
    found = []
    if quantity == 'position':
        if limits.lower is not None:
            lo = _bound(limits.lower, n, 'lower')[j]
            bad = x < lo - atol - rtol * abs(lo)
            if np.any(bad):
                found.append((lo, float(x.min()), int(np.argmax(bad))))
        if limits.upper is not None:
            hi = _bound(limits.upper, n, 'upper')[j]
            bad = x > hi + atol + rtol * abs(hi)
            if np.any(bad):
                found.append((hi, float(x.max()), int(np.argmax(bad))))
        return found
    lim = getattr(limits, quantity)
    if lim is None:
        return found
    lim = _bound(lim, n, quantity)[j]
    bad = np.abs(x) > lim + atol + rtol * lim
    if np.any(bad):
        k = int(np.argmax(np.abs(x)))
        found.append((lim, float(x[k]), int(np.argmax(bad))))
    return found


def _profile_violations(p, limits, names, rtol, atol):
    n = p.n_joints
    if names is not None and len(names) != n:
        raise DimensionError(f'joint_names has {len(names)} names; expected {n}')
    out = []
    if limits.lower is not None or limits.upper is not None:
        qmin, tmin, qmax, tmax = p.value_range(0)
        for j in range(n):
            if limits.lower is not None:
                lo = _bound(limits.lower, n, 'lower')[j]
                if qmin[j] < lo - atol - rtol * abs(lo):
                    out.append(LimitViolation(_joint_name(names, j), j, 'position', lo, qmin[j],
                                              tmin[j]))
            if limits.upper is not None:
                hi = _bound(limits.upper, n, 'upper')[j]
                if qmax[j] > hi + atol + rtol * abs(hi):
                    out.append(LimitViolation(_joint_name(names, j), j, 'position', hi, qmax[j],
                                              tmax[j]))
    for order, quantity in ((1, 'velocity'), (2, 'acceleration'), (3, 'jerk')):
        lim = getattr(limits, quantity)
        if lim is None:
            continue
        lim = _bound(lim, n, quantity)
        vmin, tmin, vmax, tmax = p.value_range(order)
        jump, t_jump = p.jumps(order - 1)
        for j in range(n):
            big_max = abs(vmax[j]) >= abs(vmin[j])
            val, tt = (vmax[j], tmax[j]) if big_max else (vmin[j], tmin[j])
            scale = max(abs(vmin[j]), abs(vmax[j]), 1.0)
            if abs(jump[j]) > 1e-9 * scale:
                # the lower derivative jumps: this one is unbounded at the boundary
                val, tt = np.copysign(np.inf, jump[j]), t_jump[j]
            if abs(val) > lim[j] + atol + rtol * lim[j]:
                out.append(LimitViolation(_joint_name(names, j), j, quantity, lim[j], val, tt))
    out.sort(key=lambda v: v.time)
    return out


def check_limits(trajectory, limits, *, joint_names=None, rtol=1e-9, atol=1e-12):
    """Raise the earliest :class:`LimitViolation` of ``trajectory``, or return it unchanged.

    See :func:`limit_violations` for the arguments.
    """
    found = limit_violations(trajectory, limits, joint_names=joint_names, rtol=rtol, atol=atol)
    if found:
        raise found[0]
    return trajectory
