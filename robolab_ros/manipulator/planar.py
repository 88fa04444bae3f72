"""The notes' planar 2-DoF arm: kinematics (4.1)-(4.5), analytic IK, Lagrangian dynamics (6.1).

Coordinates are the notes': (x, y) in the arm's plane, y up (gravity -y), q1 from the x axis,
q2 relative to link 1, both counter-clockwise. The shipped URDF
(``robolab_ros/manipulator/urdf/planar_2dof.urdf``) is the same arm in the x-z plane of its
base link: the notes' (x, y) are its (x, z).

Dynamics model (6.1): point masses m1 at joint 2 (carried by link 1) and m2 at the endpoint,
massless links, no friction, gravity g along -y. Each point mass may carry a small rotational
inertia (``i1``, ``i2``, kg m^2, about the joint-axis direction through the mass) because a
simulator needs one; with ``i1 = i2 = 0`` the model is the notes' exactly.
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError


class OutOfReachError(InputError):
    """An endpoint target lies outside the reachable annulus |l1 - l2| <= r <= l1 + l2."""


@dataclass(frozen=True)
class Planar2DofParams:
    """Geometry and masses of the planar 2-DoF arm; the defaults are the shipped URDF's.

    Parameters
    ----------
    l1, l2 : float
        Link lengths, m (joint 1 -> joint 2, joint 2 -> endpoint).
    m1, m2 : float
        Point masses at joint 2 and at the endpoint, kg.
    i1, i2 : float
        Rotational inertia of each point mass about its own joint-axis line, kg m^2
        (1e-4 in the URDF, 0 in the notes).
    g : float
        Gravity, m/s^2, acting along -y.
    """

    l1: float = 0.5
    l2: float = 0.4
    m1: float = 2.0
    m2: float = 1.0
    i1: float = 1e-4
    i2: float = 1e-4
    g: float = 9.81

    def __post_init__(self):
        for name in ('l1', 'l2'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f'{name} must be a finite length > 0 m; got {value!r}')
        for name in ('m1', 'm2', 'i1', 'i2', 'g'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f'{name} must be finite and >= 0; got {value!r}')
        if self.m2 + self.i2 <= 0 or self.m1 + self.m2 + self.i1 <= 0:
            raise InputError('the arm needs mass: m2 + i2 > 0 and m1 + m2 + i1 > 0')


DEFAULT_PARAMS = Planar2DofParams()


def _vec2(name, value, unit):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise DimensionError(f'{name} has shape {arr.shape}; expected (2,) ({unit})')
    if not (math.isfinite(arr[0]) and math.isfinite(arr[1])):
        raise InputError(f'{name} must be finite; got {arr.tolist()} {unit}')
    return arr


# -- kinematics (4.1)-(4.5) -------------------------------------------------------------
def planar_fk(q, params=DEFAULT_PARAMS, orientation=False):
    """Endpoint position (x, y), m, from joint angles q (rad) (4.1)-(4.3); with
    ``orientation=True`` the endpoint pose (x, y, phi).

    phi (rad) is the angle of link 2 (the endpoint frame's x axis) from the x axis,
    q1 + q2 wrapped into [-pi, pi] (atan2 of its sine and cosine).

    Examples
    --------
    >>> planar_fk([0.0, np.pi / 2]).round(12).tolist()
    [0.5, 0.4]
    >>> planar_fk([np.pi / 2, np.pi / 2], orientation=True).round(12).tolist()
    [-0.4, 0.5, 3.14159265359]
    """
    q1, q2 = _vec2('q', q, 'rad')
    l1, l2 = params.l1, params.l2
    q12 = q1 + q2
    c12, s12 = np.cos(q12), np.sin(q12)
    xy = [l1 * np.cos(q1) + l2 * c12, l1 * np.sin(q1) + l2 * s12]
    if orientation:
        return np.array(xy + [np.arctan2(s12, c12)])
    return np.array(xy)


def planar_elbow(q, params=DEFAULT_PARAMS):
    """Position (x1, y1) of joint 2 (the elbow), m: the first term of (4.1), (4.2)."""
    q1, _ = _vec2('q', q, 'rad')
    return params.l1 * np.array([np.cos(q1), np.sin(q1)])


def planar_jacobian(q, params=DEFAULT_PARAMS):
    """Analytic Jacobian dx/dq, 2x2, m/rad (4.4), (4.5)."""
    q1, q2 = _vec2('q', q, 'rad')
    l1, l2 = params.l1, params.l2
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],
                     [l1 * c1 + l2 * c12, l2 * c12]])


def planar_ik_both(x, params=DEFAULT_PARAMS, tol=1e-12):
    """Both joint solutions for endpoint position ``x`` (m): (q_elbow_up, q_elbow_down).

    ``elbow up`` has q2 <= 0 (the elbow lies counter-clockwise of the base-endpoint line),
    ``elbow down`` has q2 >= 0. On the workspace boundary the two coincide. From the law of
    cosines on (4.3): cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2),
    q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2).

    Raises
    ------
    OutOfReachError
        When r = |x| is outside [|l1 - l2|, l1 + l2] by more than ``tol`` m.
    """
    x = _vec2('x', x, 'm')
    l1, l2 = params.l1, params.l2
    r = float(np.hypot(x[0], x[1]))
    r_min, r_max = abs(l1 - l2), l1 + l2
    if r > r_max + tol or r < r_min - tol:
        raise OutOfReachError(f'x = {x.tolist()} m is at distance {r:.6g} m from the base; '
                              f'the arm reaches [{r_min:.6g}, {r_max:.6g}] m')
    c2 = np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    solutions = []
    for q2 in (-np.arccos(c2), np.arccos(c2)):
        q1 = np.arctan2(x[1], x[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        solutions.append(np.array([np.arctan2(np.sin(q1), np.cos(q1)), q2]))
    return solutions[0], solutions[1]


def planar_ik(x, params=DEFAULT_PARAMS, elbow='up'):
    """One analytic IK solution of (4.3): ``elbow='up'`` (q2 <= 0) or ``'down'`` (q2 >= 0).

    Raises :class:`OutOfReachError` for a target outside the workspace.

    Examples
    --------
    >>> planar_ik(planar_fk([0.3, 0.8]), elbow='down').round(12).tolist()
    [0.3, 0.8]
    """
    if elbow not in ('up', 'down'):
        raise InputError(f"elbow must be 'up' or 'down'; got {elbow!r}")
    up, down = planar_ik_both(x, params)
    return up if elbow == 'up' else down


# -- dynamics (6.1)-(6.5) ---------------------------------------------------------------
def planar_mass_matrix(q, params=DEFAULT_PARAMS):
    """M(q), 2x2, kg m^2, of the point-mass arm from the kinetic energy of (6.1), (6.2).

    T = 1/2 m1 |v1|^2 + 1/2 m2 |v2|^2 (+ 1/2 i1 qd1^2 + 1/2 i2 (qd1 + qd2)^2), so
    M11 = m1 l1^2 + m2 (l1^2 + l2^2 + 2 l1 l2 cos q2) + i1 + i2,
    M12 = m2 (l2^2 + l1 l2 cos q2) + i2, M22 = m2 l2^2 + i2.
    """
    _, q2 = _vec2('q', q, 'rad')
    p = params
    c2 = np.cos(q2)
    m11 = p.m1 * p.l1 ** 2 + p.m2 * (p.l1 ** 2 + p.l2 ** 2 + 2 * p.l1 * p.l2 * c2) + p.i1 + p.i2
    m12 = p.m2 * (p.l2 ** 2 + p.l1 * p.l2 * c2) + p.i2
    m22 = p.m2 * p.l2 ** 2 + p.i2
    return np.array([[m11, m12], [m12, m22]])


def planar_coriolis_matrix(q, qd, params=DEFAULT_PARAMS):
    """Coriolis matrix C(q, qd), 2x2 (Christoffel symbols of M), so dM/dt - 2C is skew.

    With h = -m2 l1 l2 sin q2: C = [[h qd2, h (qd1 + qd2)], [-h qd1, 0]].
    """
    _, q2 = _vec2('q', q, 'rad')
    qd1, qd2 = _vec2('qd', qd, 'rad/s')
    h = -params.m2 * params.l1 * params.l2 * np.sin(q2)
    return np.array([[h * qd2, h * (qd1 + qd2)], [-h * qd1, 0.0]])


def planar_coriolis(q, qd, params=DEFAULT_PARAMS):
    """The velocity term C(q, qd) of (6.5) as the notes write it: a torque vector, N m.

    C = [-m2 l1 l2 sin q2 (2 qd1 qd2 + qd2^2), m2 l1 l2 sin q2 qd1^2].
    """
    _, q2 = _vec2('q', q, 'rad')
    qd1, qd2 = _vec2('qd', qd, 'rad/s')
    k = params.m2 * params.l1 * params.l2 * np.sin(q2)
    return np.array([-k * (2 * qd1 * qd2 + qd2 ** 2), k * qd1 ** 2])


def planar_gravity(q, params=DEFAULT_PARAMS):
    """G(q) = dV/dq, N m, with V = m1 g y1 + m2 g y2 (6.1).

    G1 = (m1 + m2) g l1 cos q1 + m2 g l2 cos(q1 + q2), G2 = m2 g l2 cos(q1 + q2).
    """
    q1, q2 = _vec2('q', q, 'rad')
    p = params
    c1, c12 = np.cos(q1), np.cos(q1 + q2)
    return np.array([(p.m1 + p.m2) * p.g * p.l1 * c1 + p.m2 * p.g * p.l2 * c12,
                     p.m2 * p.g * p.l2 * c12])


def planar_inverse_dynamics(q, qd, qdd, params=DEFAULT_PARAMS):
    """tau = M(q) qdd + C(q, qd) + G(q), N m (6.5): the Lagrange equations (6.3)-(6.4) of
    L = T - V (6.1), (6.2), worked out for this arm."""
    qdd = _vec2('qdd', qdd, 'rad/s^2')
    return (planar_mass_matrix(q, params) @ qdd + planar_coriolis(q, qd, params)
            + planar_gravity(q, params))


def planar_forward_dynamics(q, qd, tau, params=DEFAULT_PARAMS):
    """qdd = M(q)^-1 (tau - C(q, qd) - G(q)), rad/s^2 (6.8) without external force.

    The same M, C, G as :func:`planar_mass_matrix`, :func:`planar_coriolis`,
    :func:`planar_gravity`, in scalar arithmetic with a closed-form 2x2 solve (it runs four
    times per RK4 step).
    """
    q1, q2 = _vec2('q', q, 'rad')
    qd1, qd2 = _vec2('qd', qd, 'rad/s')
    t1, t2 = _vec2('tau', tau, 'N m')
    p = params
    c2, s2 = math.cos(q2), math.sin(q2)
    c1, c12 = math.cos(q1), math.cos(q1 + q2)
    m11 = p.m1 * p.l1 ** 2 + p.m2 * (p.l1 ** 2 + p.l2 ** 2 + 2 * p.l1 * p.l2 * c2) + p.i1 + p.i2
    m12 = p.m2 * (p.l2 ** 2 + p.l1 * p.l2 * c2) + p.i2
    m22 = p.m2 * p.l2 ** 2 + p.i2
    k = p.m2 * p.l1 * p.l2 * s2
    g2 = p.m2 * p.g * p.l2 * c12
    r1 = t1 + k * (2 * qd1 * qd2 + qd2 * qd2) - (p.m1 + p.m2) * p.g * p.l1 * c1 - g2
    r2 = t2 - k * qd1 * qd1 - g2
    det = m11 * m22 - m12 * m12
    return np.array([(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det])


def planar_energy(q, qd, params=DEFAULT_PARAMS):
    """Total energy T + V, J, with V = 0 at y = 0 (6.1)."""
    qd = _vec2('qd', qd, 'rad/s')
    q1, q2 = _vec2('q', q, 'rad')
    p = params
    kinetic = 0.5 * qd @ planar_mass_matrix(q, params) @ qd
    potential = p.g * ((p.m1 + p.m2) * p.l1 * np.sin(q1) + p.m2 * p.l2 * np.sin(q1 + q2))
    return float(kinetic + potential)
