"""Seven-segment S-curve (jerk-limited) profiles (L8), minimum time for jerk, acceleration and
velocity limits.

Segments 1, 3, 5, 7 have constant jerk (+j, -j, -j, +j), segments 2 and 6 constant
acceleration (+a, -a) and segment 4 constant velocity, as the notes describe. For a
rest-to-rest move of distance D > 0 with limits (v, a, j) the minimum time is, with
``T_j`` the jerk-segment duration, ``T_a`` the constant-acceleration duration and ``T_v``
the cruise duration (T = 4 T_j + 2 T_a + T_v):

1. v and a reached (``v >= a^2/j`` and ``D >= v (v/a + a/j)``):
   ``T_j = a/j``, ``T_a = v/a - a/j``, ``T_v = D/v - v/a - a/j``; ``T = D/v + v/a + a/j``.
2. v reached, a not (``v < a^2/j`` and ``D >= 2 v sqrt(v/j)``):
   ``T_j = sqrt(v/j)``, ``T_a = 0``, ``T_v = D/v - 2 sqrt(v/j)``; ``T = D/v + 2 sqrt(v/j)``.
3. a reached, v not (``D >= 2 a^3/j^2`` and below the cruise thresholds above): peak velocity
   ``v_p = (a/2) (sqrt(a^2/j^2 + 4 D/a) - a/j)``, ``T_j = a/j``, ``T_a = v_p/a - a/j``,
   ``T_v = 0``; ``T = 2 (v_p/a + a/j) = a/j + sqrt(a^2/j^2 + 4 D/a)``.
4. neither (``D < 2 a^3/j^2`` and below the cruise thresholds): ``T_j = (D / (2 j))^(1/3)``,
   ``T_a = T_v = 0``; ``T = 4 (D / (2 j))^(1/3)``.

What is supported: rest-to-rest moves (zero velocity and acceleration at both ends), in
minimum time or stretched to a longer ``duration`` by time scaling (every joint's profile
``q(t) = q_min(t T_min / T)`` stays a 7-segment S-curve with velocity, acceleration and jerk
scaled by T_min/T, (T_min/T)^2, (T_min/T)^3, hence within the limits). Multi-joint moves
are synchronised the same way: the slowest joint sets T and the others are time-scaled to
it. Non-zero boundary velocities are not supported here; use
:class:`~robolab_ros.trajectories.profiles.QuinticProfile` (boundary velocity and
acceleration) to re-plan from a moving state.

Example
-------
>>> p = SCurveProfile(0.0, 1.0, v_max=1.0, a_max=2.0, j_max=10.0)    # regime 1
>>> round(p.duration, 6)                                              # 1/1 + 1/2 + 2/10
1.7
"""

import math

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.trajectories.profiles import (HOLD_DURATION, REL_TOL, PiecewisePolynomial,
                                               joint_vectors, positive_duration,
                                               positive_per_joint)

_JERK_SIGNS = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])


def _minimum_time_1d(D, v, a, j):
    """(T, T_j, T_a, T_v) of one joint, D >= 0, limits > 0 (scalar floats)."""
    if D <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    # acceleration phase that reaches v: a is reached when v >= a^2 / j
    if v * j >= a * a:
        tj, ta = a / j, v / a - a / j
    else:
        tj, ta = math.sqrt(v / j), 0.0
    d_cruise = v * (2.0 * tj + ta)      # distance of accelerating to v and back to rest
    if D >= d_cruise:                   # regimes 1 and 2: cruise at v
        tv = (D - d_cruise) / v
    elif D >= 2.0 * a ** 3 / (j * j):   # regime 3: a reached, v not
        r = a / j
        vp = 0.5 * a * (math.sqrt(r * r + 4.0 * D / a) - r)
        tj, ta, tv = r, max(vp / a - r, 0.0), 0.0
    else:                               # regime 4: neither
        tj, ta, tv = (D / (2.0 * j)) ** (1.0 / 3.0), 0.0, 0.0
    return 4.0 * tj + 2.0 * ta + tv, tj, ta, tv


def scurve_minimum_time(distance, v_max, a_max, j_max):
    """Minimum rest-to-rest duration and segment times of a 7-segment S-curve.

    Parameters
    ----------
    distance : float or array (n,)
        |q1 - q0| (rad); the sign is ignored.
    v_max, a_max, j_max : float or array (n,)
        Limits (rad/s, rad/s^2, rad/s^3), positive.

    Returns
    -------
    T, T_j, T_a, T_v : ndarray (n,)
        Total time, jerk-segment, constant-acceleration and cruise durations (s), with
        T = 4 T_j + 2 T_a + T_v (see the module docstring for the four regimes).
    """
    D, v, a, j = np.broadcast_arrays(np.abs(np.atleast_1d(np.asarray(distance, dtype=float))),
                                     np.asarray(v_max, float), np.asarray(a_max, float),
                                     np.asarray(j_max, float))
    if np.any(v <= 0) or np.any(a <= 0) or np.any(j <= 0):
        raise InputError(f'v_max, a_max, j_max must be positive; got {v.tolist()}, '
                         f'{a.tolist()}, {j.tolist()}')
    rows = [_minimum_time_1d(*x) for x in zip(D.tolist(), v.tolist(), a.tolist(), j.tolist())]
    return tuple(np.array(c, dtype=float) for c in zip(*rows))


class SCurveProfile(PiecewisePolynomial):
    """Seven-segment jerk-limited S-curve, rest to rest, minimum time or a given duration.

    Parameters
    ----------
    q0, q1 : float or array (n,)
        Start and end position (rad).
    v_max, a_max, j_max : float or array (n,)
        Velocity (rad/s), acceleration (rad/s^2) and jerk (rad/s^3) limits, positive.
    duration : float, optional
        Total time T (s), at least the minimum; default the minimum of the slowest joint.

    Attributes
    ----------
    minimum_duration : float
        The slowest joint's minimum time (s).
    joint_minimum_times : ndarray (n,)
        Each joint's own minimum time (s).
    segment_durations : ndarray (n, 7)
        Durations of the 7 segments of each joint after synchronisation (s).
    jerk_values : ndarray (n, 7)
        Signed jerk of each segment (rad/s^3).
    v_reached, a_reached : ndarray (n,) of bool
        Whether the joint's own minimum-time profile reaches v_max / a_max.
    """

    def __init__(self, q0, q1, v_max, a_max, j_max, *, duration=None):
        arr, scalar = joint_vectors(q0=q0, q1=q1)
        q0v, q1v = arr['q0'], arr['q1']
        n = q0v.size
        v = positive_per_joint('v_max', v_max, n)
        a = positive_per_joint('a_max', a_max, n)
        j = positive_per_joint('j_max', j_max, n)
        q0l, q1l = q0v.tolist(), q1v.tolist()
        vl, al, jl = v.tolist(), a.tolist(), j.tolist()
        mins = [_minimum_time_1d(abs(q1l[i] - q0l[i]), vl[i], al[i], jl[i]) for i in range(n)]
        T_i = [m[0] for m in mins]
        self.joint_minimum_times = np.array(T_i)
        self.minimum_duration = max(T_i)
        # a is reached when there is a constant-acceleration segment or the jerk segment ends
        # at a; v when there is a cruise or the acceleration phase ends at v
        self.a_reached = np.array([m[2] > 0 or (m[0] > 0 and abs(jl[i] * m[1] - al[i])
                                                <= 1e-12 * al[i]) for i, m in enumerate(mins)])
        self.v_reached = np.array([m[3] > 0 or (m[0] > 0 and abs(jl[i] * m[1] * (m[1] + m[2])
                                                              - vl[i]) <= 1e-12 * vl[i])
                                   for i, m in enumerate(mins)])
        if duration is None:
            T = self.minimum_duration if self.minimum_duration > 0 else HOLD_DURATION
        else:
            T = positive_duration(duration)
            if T < self.minimum_duration * (1 - REL_TOL):
                raise InputError(f'duration {T:.6g} s is shorter than the minimum '
                                 f'{self.minimum_duration:.6g} s of the S-curve for these '
                                 'limits')
        durs, jerks = [], []
        for i in range(n):
            Ti, tj, ta, tv = mins[i]
            if Ti > 0.0:
                k = T / Ti                               # time scale >= 1 (synchronisation)
                dur = [tj * k, ta * k, tj * k, tv * k, tj * k, ta * k, tj * k]
                dur[3] = max(dur[3] + T - sum(dur), 0.0)  # rounding: end exactly at T
                jk = math.copysign(jl[i], q1l[i] - q0l[i]) / k ** 3
                durs.append(dur)
                jerks.append((jk, 0.0, -jk, 0.0, -jk, 0.0, jk))
            else:
                durs.append((0.0, 0.0, 0.0, T, 0.0, 0.0, 0.0))
                jerks.append((0.0,) * 7)
        h = np.array(durs)
        jerk = np.array(jerks)
        self.segment_durations, self.jerk_values = h, jerk
        # integrate the state through the segments (piecewise-constant jerk); the start of
        # segment k sums the changes over segments 0..k-1 (exactly q0, 0, 0 for the first)
        jh = jerk * h
        acc0 = np.zeros((n, 7))
        vel0 = np.zeros((n, 7))
        pos0 = np.empty((n, 7))
        np.cumsum(jh[:, :-1], axis=1, out=acc0[:, 1:])
        dv = (acc0 + 0.5 * jh) * h
        np.cumsum(dv[:, :-1], axis=1, out=vel0[:, 1:])
        dq = (vel0 + (0.5 * acc0 + jh / 6.0) * h) * h
        pos0[:, 0] = q0v
        np.cumsum(dq[:, :-1], axis=1, out=pos0[:, 1:])
        pos0[:, 1:] += q0v[:, None]
        coeffs = np.stack([pos0, vel0, 0.5 * acc0, jerk / 6.0], axis=2)     # (n, 7, 4)
        breaks = np.zeros((n, 8))
        np.cumsum(h, axis=1, out=breaks[:, 1:])
        np.minimum(breaks, T, out=breaks)
        breaks[:, -1] = T
        super().__init__(breaks, coeffs, squeeze=scalar, _trusted=True)
        self.q_start, self.q_goal = q0v, q1v
