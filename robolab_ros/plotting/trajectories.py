"""Trajectory-profile plots (L8): position, velocity, acceleration and jerk with the limits.

The samples are the profile's own (:meth:`PiecewisePolynomial.sampled`, exact polynomial
derivatives); the limits drawn are the ones the profile was built with.

Example
-------
>>> d = profile_data('scurve', 0.0, 1.0, v_max=1.0, a_max=2.0, j_max=10.0)
>>> round(float(d.trajectory.t[-1]), 6) == round(d.profile.duration, 6), d.limits[0]
(True, 1.0)
"""

from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.plotting.figure import new_figure
from robolab_ros.trajectories.profiles import CubicProfile, QuinticProfile, \
    TrapezoidalProfile, Trajectory
from robolab_ros.trajectories.scurve import SCurveProfile

__all__ = ['PROFILES', 'ProfileData', 'make_profile', 'profile_data', 'plot_profile']

PROFILES = ('scurve', 'quintic', 'cubic', 'trapezoidal')
QUANTITIES = (('position', 'q (rad)'), ('velocity', 'q̇ (rad/s)'),
              ('acceleration', 'q̈ (rad/s²)'), ('jerk', 'q⃛ (rad/s³)'))


def make_profile(kind, q0, q1, v_max, a_max, j_max=None):
    """A minimum-time rest-to-rest profile of ``kind`` (one of :data:`PROFILES`)."""
    if kind == 'scurve':
        if j_max is None:
            raise InputError('an scurve profile needs j_max (rad/s^3)')
        return SCurveProfile(q0, q1, v_max, a_max, j_max)
    if kind == 'quintic':
        return QuinticProfile.from_limits(q0, q1, v_max, a_max, j_max=j_max)
    if kind == 'cubic':
        return CubicProfile.from_limits(q0, q1, v_max, a_max, j_max=j_max)
    if kind == 'trapezoidal':
        return TrapezoidalProfile(q0, q1, v_max=v_max, a_max=a_max)
    raise InputError(f'unknown profile {kind!r}; expected one of {", ".join(PROFILES)}')


@dataclass(frozen=True)
class ProfileData:
    """A sampled profile and its limits (v_max, a_max, j_max; None = not limited)."""

    kind: str
    profile: object
    trajectory: Trajectory
    limits: tuple


def profile_data(kind, q0, q1, v_max, a_max, j_max=None, dt=None):
    """Sample :func:`make_profile` every ``dt`` s (default: 1000 samples over its duration)."""
    p = make_profile(kind, q0, q1, v_max, a_max, j_max)
    dt = p.duration / 1000 if dt is None else dt
    return ProfileData(kind=kind, profile=p, trajectory=p.sampled(dt),
                       limits=(v_max, a_max, j_max))


def plot_profile(d, title=None):
    """Four stacked axes: q, q̇, q̈ and jerk against t, the limits as dashed ± lines."""
    fig, axes = new_figure(4, 1, size=(7.0, 8.0), sharex=True)
    tr = d.trajectory
    series = (tr.q, tr.qd, tr.qdd, tr.qddd)
    for k, (ax, (name, label), y) in enumerate(zip(axes, QUANTITIES, series)):
        if y is not None:
            ax.plot(tr.t, y, color='C0', gid=name)
        limit = d.limits[k - 1] if k else None
        if limit is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit, color='C3', ls='--', lw=1.0,
                           gid=f'{name}_limit')
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    if d.kind == 'trapezoidal':
        axes[3].set_title('jerk is impulsive at the ramp corners (not drawn)', fontsize=8)
    axes[-1].set_xlabel('t (s)')
    axes[0].set_title(title or f'{d.kind} profile, T = {d.profile.duration:.4g} s')
    return fig


def limit_lines(fig, name):
    """The y values of the limit lines drawn for ``name`` (for checks)."""
    from robolab_ros.plotting.figure import find_artist

    return sorted(float(np.asarray(a.get_ydata())[0]) for a in find_artist(fig, f'{name}_limit'))
