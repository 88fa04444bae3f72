"""Endpoint (Cartesian) trajectories: what the endpoint controller follows.

A :class:`CartesianReference` is the reference pose, twist and twist rate at one instant; an
:class:`EndpointTrajectory` interpolates timed endpoint points (position by cubic Hermite on
the given or estimated twists, orientation by slerp, (8.22)-(8.27)); a
:class:`TimedTrajectory` starts one at an absolute time. Pure numpy: the nodes convert
``trajectory_msgs/MultiDOFJointTrajectory`` with :mod:`robolab_ros.ros.conversions`.
"""

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from robolab_ros import rotations
from robolab_ros.errors import DimensionError, InputError, check_finite, check_shape

@dataclass(frozen=True)
class CartesianReference:
    """Reference pose T (4x4, base frame), twist [v; w] (m/s, rad/s) and its rate (m/s^2,
    rad/s^2) at one instant.

    Checked when built (T a homogeneous transform to 1e-6, twist and rate six finite
    numbers each), so a control tick can trust it.
    """

    T: np.ndarray
    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self):
        T = rotations.validate_transform(self.T, tol=1e-6, name='T')
        object.__setattr__(self, 'T', np.array(T, dtype=float, copy=None))
        for name in ('twist', 'accel'):
            value = check_shape(name, check_finite(name, getattr(self, name)), (6,))
            object.__setattr__(self, name, value)

    @classmethod
    def hold(cls, T):
        """Stand still at pose T."""
        return cls(np.array(T, dtype=float), np.zeros(6), np.zeros(6))


def _reference(T, twist, accel):
    """A :class:`CartesianReference` of arrays made (and checked) by this module."""
    ref = object.__new__(CartesianReference)
    d = ref.__dict__                          # what a frozen dataclass's __init__ fills
    d['T'], d['twist'], d['accel'] = T, twist, accel
    return ref


class EndpointTrajectory:
    """Timed endpoint points (the content of a MultiDOFJointTrajectory) sampled at any time.

    Between points the position is a cubic Hermite curve through the points' positions and
    linear velocities, the orientation a cubic Hermite of the rotation vector from the
    segment's first orientation with the angular velocities as slopes; without velocities
    both are linear: positions, and orientations by SLERP (8.27). Twist and acceleration are
    linear interpolations (without given twists the twist is the slope of the
    interpolation). Before the first point the
    trajectory holds it; after the last one it holds the last pose at rest.

    What a sample needs per segment (orientations, the segment's rotation vector, the SLERP
    angle) is computed once here, vectorised over the points; :meth:`sample` is scalar
    arithmetic on it.

    Parameters
    ----------
    times : array_like (N,)
        Times from the trajectory start, s, strictly increasing, >= 0.
    poses : array_like (N, 4, 4)
        Endpoint poses in the base frame.
    twists, accels : array_like (N, 6), optional
        [v; w] in the base frame, m/s and rad/s (and their rates).
    """

    def __init__(self, times, poses, twists=None, accels=None):
        t = check_finite('times', times)
        if t.ndim != 1 or t.size == 0:
            raise DimensionError(f'times has shape {t.shape}; expected (N,) with N >= 1')
        if t[0] < 0:
            raise InputError(f'times must be >= 0 s (time from start); times[0] = {t[0]}')
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise InputError(f'times must increase strictly; times[{k}] = {t[k]} s, '
                             f'times[{k + 1}] = {t[k + 1]} s')
        n = t.size
        P = check_finite('poses', poses)
        if P.shape != (n, 4, 4):
            raise DimensionError(f'poses has shape {P.shape}; expected ({n}, 4, 4)')
        for k in range(n):
            rotations.validate_transform(P[k], tol=1e-6, name=f'poses[{k}]')
        self.times = t
        self.p = P[:, :3, 3].copy()
        self.quat = np.array([rotations.quat_from_matrix(P[k, :3, :3]) for k in range(n)])
        self.has_twists = twists is not None
        self.twists = self._rows('twists', twists, n)
        self.accels = self._rows('accels', accels, n)
        # per point: the pose (rotation from the quaternion); per segment: the rotation
        # vector of R_{k+1} R_k^T (Hermite) and the short-way SLERP quaternions and angle
        R = rotations.quat_to_matrix(self.quat)                      # (n, 3, 3)
        self._poses = np.zeros((n, 4, 4))
        self._poses[:, :3, :3] = R
        self._poses[:, :3, 3] = self.p
        self._poses[:, 3, 3] = 1.0
        phi = rotations.rotation_vector(R[1:] @ np.swapaxes(R[:-1], -1, -2)) if n > 1 \
            else np.zeros((0, 3))
        if not self.has_twists:
            self.twists = self._slopes(phi)
        self._rates = np.hstack([self.twists, self.accels])           # (n, 12)
        self._t = t.tolist()
        self._pl = self.p.tolist()
        self._twl = self.twists.tolist()
        self._Rl = R.reshape(n, 9).tolist()
        self._phil = phi.tolist()
        qa, qb = self.quat[:-1], self.quat[1:].copy()
        qb[np.einsum('ij,ij->i', qa, qb) < 0.0] *= -1.0                  # the short way
        self._qa, self._qb = qa.tolist(), qb.tolist()
        self._theta = (2.0 * np.arctan2(np.linalg.norm(qa - qb, axis=1),
                                        np.linalg.norm(qa + qb, axis=1))).tolist()

    @staticmethod
    def _rows(name, value, n):
        if value is None:
            return np.zeros((n, 6))
        arr = check_finite(name, value)
        if arr.shape != (n, 6):
            raise DimensionError(f'{name} has shape {arr.shape}; expected ({n}, 6)')
        return arr.copy()

    def _slopes(self, phi):
        """Piecewise-constant twists of the linear/SLERP interpolation (segment k's slope on
        point k; the last point at rest); ``phi`` (N-1, 3) the segments' rotation vectors."""
        tw = np.zeros((self.times.size, 6))
        dt = np.diff(self.times)[:, None]
        tw[:-1, :3] = (self.p[1:] - self.p[:-1]) / dt
        tw[:-1, 3:] = phi / dt
        return tw

    @property
    def duration(self):
        return float(self.times[-1])

    def sample(self, t):
        """:class:`CartesianReference` at ``t`` s from the trajectory start."""
        t = float(t)
        ts = self._t
        if t <= ts[0] or len(ts) == 1:
            k = 0 if t <= ts[0] else len(ts) - 1
            at_rest = t >= ts[-1] or k == 0 and t < ts[0]
            if at_rest:
                return _reference(self._poses[k].copy(), np.zeros(6), np.zeros(6))
            return _reference(self._poses[k].copy(), self.twists[k].copy(),
                              self.accels[k].copy())
        if t >= ts[-1]:
            return _reference(self._poses[-1].copy(), np.zeros(6), np.zeros(6))
        k = bisect_right(ts, t) - 1
        h = ts[k + 1] - ts[k]
        s = (t - ts[k]) / h
        p0x, p0y, p0z = self._pl[k]
        p1x, p1y, p1z = self._pl[k + 1]
        if self.has_twists:
            v0x, v0y, v0z, w0x, w0y, w0z = self._twl[k]
            v1x, v1y, v1z, w1x, w1y, w1z = self._twl[k + 1]
            h00, h10, h01, h11 = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s,
                                  -2 * s**3 + 3 * s**2, s**3 - s**2)
            a, b = h10 * h, h11 * h
            px = h00 * p0x + a * v0x + h01 * p1x + b * v1x
            py = h00 * p0y + a * v0y + h01 * p1y + b * v1y
            pz = h00 * p0z + a * v0z + h01 * p1z + b * v1z
            # the rotation vector from point k, a cubic Hermite with the angular velocities
            # as end slopes (world-frame w = d(phi)/dt to first order in phi)
            f1x, f1y, f1z = self._phil[k]
            x, y, z = (a * w0x + h01 * f1x + b * w1x, a * w0y + h01 * f1y + b * w1y,
                       a * w0z + h01 * f1z + b * w1z)
            # a segment of constant orientation (phi = 0) keeps R_k exactly
            R = self._Rl[k] if x == y == z == 0.0 else _mm(_rotation_from_vector(x, y, z),
                                                           self._Rl[k])
        else:
            px, py, pz = p0x + s * (p1x - p0x), p0y + s * (p1y - p0y), p0z + s * (p1z - p0z)
            R = _slerp_matrix(self._qa[k], self._qb[k], self._theta[k], s)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
        T = np.fromiter((r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz,
                         0.0, 0.0, 0.0, 1.0), float, 16).reshape(4, 4)
        if self.has_twists:                    # twist and rate interpolated in one go
            rates = np.dot((1 - s, s), self._rates[k:k + 2])
            return _reference(T, rates[:6], rates[6:])
        return _reference(T, self.twists[k].copy(), np.dot((1 - s, s), self.accels[k:k + 2]))


def _mm(A, B):
    """Product of two row-major flat 3x3 (lists of floats)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return [a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8]


def _rotation_from_vector(x, y, z):
    """Row-major flat rotation of the rotation vector (x, y, z), rad: Rodrigues (1.1.4) in
    the sinc form of :func:`robolab_ros.rotations.rotation_from_vector`."""
    t = math.sqrt(x * x + y * y + z * z)
    if t > 0.0:
        a = math.sin(t) / t                                        # sin t / t
        b = 0.5 * (math.sin(0.5 * t) / (0.5 * t)) ** 2             # (1 - cos t) / t^2
    else:
        a, b = 1.0, 0.5
    xy, xz, yz = b * x * y, b * x * z, b * y * z
    return [1.0 - b * (y * y + z * z), xy - a * z, xz + a * y,
            xy + a * z, 1.0 - b * (x * x + z * z), yz - a * x,
            xz - a * y, yz + a * x, 1.0 - b * (x * x + y * y)]


def _slerp_matrix(qa, qb, theta, s):
    """Row-major flat rotation of the SLERP (8.27) from unit ``qa`` to ``qb`` (already the
    short way, angle ``theta`` between them) at ``s``: :func:`robolab_ros.rotations.slerp`
    then :func:`robolab_ros.rotations.quat_to_matrix`."""
    a0, a1, a2, a3 = qa
    b0, b1, b2, b3 = qb
    if theta < rotations.SLERP_EPS:
        ca, cb = 1.0 - s, s
    else:
        st = math.sin(theta)
        ca, cb = math.sin((1.0 - s) * theta) / st, math.sin(s * theta) / st
    w, x, y, z = ca * a0 + cb * b0, ca * a1 + cb * b1, ca * a2 + cb * b2, ca * a3 + cb * b3
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]


class TimedTrajectory:
    """An :class:`EndpointTrajectory` started at an absolute time ``t_start`` (s, sim time),
    optionally preceded by the pose it starts from (when its first point is later than 0)."""

    def __init__(self, trajectory, t_start, start_reference=None):
        self.t_start = float(t_start)
        if start_reference is not None and trajectory.times[0] > 0:
            trajectory = _prepend(trajectory, start_reference)
        self.trajectory = trajectory

    def sample(self, t):
        return self.trajectory.sample(float(t) - self.t_start)

    def finished(self, t):
        return float(t) - self.t_start >= self.trajectory.duration

    def pause(self, seconds):
        """Stop this trajectory's clock for ``seconds`` (the inputs stopped while the robot
        held): it resumes where it was."""
        self.t_start += float(seconds)


def _prepend(traj, ref):
    times = np.concatenate([[0.0], traj.times])
    poses = [ref.T] + [rotations.make_transform(rotations.quat_to_matrix(q), p)
                       for q, p in zip(traj.quat, traj.p)]
    twists = np.vstack([np.zeros(6), traj.twists]) if traj.has_twists else None
    accels = np.vstack([np.zeros(6), traj.accels])
    return EndpointTrajectory(times, np.array(poses), twists, accels)
