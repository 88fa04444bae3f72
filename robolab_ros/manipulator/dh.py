"""Denavit-Hartenberg chains (7.1)-(7.7) and the velocity-propagation Jacobian (7.8)-(7.12).

Two conventions:

* ``'standard'`` (the notes' (7.1), (7.2)): frame i sits on the axis of joint i + 1 and
  ^{i-1}T_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i); joint i turns about
  (or slides along) z_{i-1}.
* ``'modified'`` (Craig): frame i sits on the axis of joint i and
  ^{i-1}T_i = Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i); joint i turns
  about z_i. A row of the table then holds (a_{i-1}, alpha_{i-1}, d_i, theta_i).

A revolute joint's variable is theta_i = theta + q_i (``theta`` is the joint offset), a
prismatic joint's d_i = d + q_i. Frames are named 0 (the chain's base, after an optional
fixed ``T_base``) to n; the endpoint is frame n times an optional fixed ``T_tool``.

The Jacobian (7.12) with the erratum fixed: for joint i with axis z and origin t (z_{i-1},
t_{i-1} in the standard convention, z_i, t_i in the modified one) and endpoint t_n,

    revolute:  J_v,i = z x (t_n - t),  J_w,i = z
    prismatic: J_v,i = z,              J_w,i = 0

rows [v; w] in base-frame axes, v the velocity of the endpoint point (pinocchio's
LOCAL_WORLD_ALIGNED convention).
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.robots import IIWA_JOINT_LIMITS

REVOLUTE = 'revolute'
PRISMATIC = 'prismatic'


@dataclass(frozen=True)
class DHLink:
    """One row of a DH table (7.1.1).

    Parameters
    ----------
    a : float
        Link length, m (a_i standard; a_{i-1} modified).
    alpha : float
        Link twist, rad (alpha_i standard; alpha_{i-1} modified).
    d : float
        Link offset along z, m; for a prismatic joint the offset added to q.
    theta : float
        Joint angle about z, rad; for a revolute joint the offset added to q.
    joint : str
        ``'revolute'`` or ``'prismatic'``.
    lower, upper : float
        Joint limits on q, rad or m (default unlimited).
    name : str
        Joint name (for messages).
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    joint: str = REVOLUTE
    lower: float = -np.inf
    upper: float = np.inf
    name: str = ''

    def __post_init__(self):
        if self.joint not in (REVOLUTE, PRISMATIC):
            raise InputError(f"joint must be 'revolute' or 'prismatic'; got {self.joint!r}")
        for field in ('a', 'alpha', 'd', 'theta'):
            if not math.isfinite(getattr(self, field)):
                raise InputError(f'DH parameter {field} must be finite; got '
                                 f'{getattr(self, field)!r}')
        if not self.lower < self.upper:
            raise InputError(f'joint {self.name!r}: lower limit {self.lower} must be below '
                             f'upper limit {self.upper}')


def joint_vector(q, joint_names, name='q'):
    """``q`` as a finite float array with one value per joint, or a DimensionError /
    InputError naming ``name``, the lengths and the joints."""
    arr = np.asarray(q, dtype=float)
    n = len(joint_names)
    if arr.shape != (n,):
        got = arr.shape[0] if arr.ndim == 1 else f'shape {arr.shape}'
        raise DimensionError(f'{name} has length {got}; expected {n} '
                             f'(joints {list(joint_names)})')
    if not np.all(np.isfinite(arr)):
        raise InputError(f'{name} must be finite; got {arr.tolist()}')
    return arr


def dh_standard(a, alpha, d, theta):
    """^{i-1}T_i = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha), 4x4 (7.1), (7.2)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def dh_modified(a, alpha, d, theta):
    """Craig's ^{i-1}T_i = Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d],
                     [0.0, 0.0, 0.0, 1.0]])


class DHChain:
    """A serial chain described by a DH table; FK to every frame and the Jacobian.

    The interface (``nq``, ``lower``, ``upper``, ``fk``, ``jacobian``) is the one
    :func:`robolab_ros.manipulator.ik.solve_ik` uses, so a DH chain can be solved like a
    :class:`~robolab_ros.manipulator.model.RobotModel`.

    Parameters
    ----------
    links : sequence of DHLink
        The table, base to tip.
    convention : str
        ``'standard'`` (7.2) or ``'modified'`` (Craig).
    T_base : array_like (4, 4), optional
        Fixed pose of frame 0 in the base (world) frame.
    T_tool : array_like (4, 4), optional
        Fixed pose of the endpoint in frame n.
    """

    def __init__(self, links, convention='standard', T_base=None, T_tool=None):
        self.links = tuple(links)
        if not self.links or not all(isinstance(lk, DHLink) for lk in self.links):
            raise InputError('links must be a non-empty sequence of DHLink')
        if convention not in ('standard', 'modified'):
            raise InputError(f"convention must be 'standard' or 'modified'; got {convention!r}")
        self.convention = convention
        self.T_base = _transform('T_base', T_base)
        self.T_tool = _transform('T_tool', T_tool)
        self.nq = len(self.links)
        self.joint_names = tuple(lk.name or f'q{i + 1}' for i, lk in enumerate(self.links))
        self.lower = np.array([lk.lower for lk in self.links])
        self.upper = np.array([lk.upper for lk in self.links])
        self._link_tf = dh_standard if convention == 'standard' else dh_modified
        self._prismatic = np.array([lk.joint == PRISMATIC for lk in self.links])
        self._params = [(lk.a, lk.alpha, lk.d, lk.theta, lk.joint == PRISMATIC)
                        for lk in self.links]

    def _q(self, q):
        return joint_vector(q, self.joint_names)

    def link_transform(self, i, qi):
        """^{i-1}T_i (4x4) of link i = 1..n at joint value ``qi`` (rad or m) (7.2)."""
        a, alpha, d, theta, prismatic = self._params[i - 1]
        if prismatic:
            return self._link_tf(a, alpha, d + qi, theta)
        return self._link_tf(a, alpha, d, theta + qi)

    def frames(self, q):
        """^{base}T_i for i = 0..n, shape (n + 1, 4, 4) (7.7); the tool is not included."""
        q = self._q(q)
        out = np.empty((self.nq + 1, 4, 4))
        out[0] = T = self.T_base
        for i in range(1, self.nq + 1):
            T = T @ self.link_transform(i, q[i - 1])
            out[i] = T
        return out

    def fk(self, q):
        """Endpoint pose ^{base}T_tool = T_base ^0T_1 ... ^{n-1}T_n T_tool, 4x4 (7.7)."""
        return self.frames(q)[-1] @ self.T_tool

    def joint_axes(self, q):
        """Axis z (n, 3) and origin t (n, 3) of every joint in the base frame, plus the pose
        of the endpoint: (z, t, T_base_tool)."""
        F = self.frames(q)
        axis_frames = F[:-1] if self.convention == 'standard' else F[1:]
        return axis_frames[:, :3, 2], axis_frames[:, :3, 3], F[-1] @ self.T_tool

    def jacobian(self, q):
        """Geometric Jacobian by velocity propagation, 6 x n, rows [v; w] (7.8)-(7.12).

        Revolute: [z x (t_n - t); z]; prismatic: [z; 0] (the angular column of a revolute
        joint is z_{i-1}, the notes' erratum). m/s and rad/s per unit joint velocity.
        """
        z, t, T = self.joint_axes(q)
        J = np.empty((6, self.nq))
        # revolute: v = w x r (8.1) with w = z per unit joint rate, r from the axis to the tip
        J[:3] = np.where(self._prismatic[:, None], z, np.cross(z, T[:3, 3] - t)).T
        J[3:] = np.where(self._prismatic[:, None], 0.0, z).T
        return J

    def within_limits(self, q):
        """True when lower <= q <= upper for every joint."""
        q = self._q(q)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))

    def random_configuration(self, rng, size=None):
        """Uniform random q inside the limits (unlimited revolute joints: [-pi, pi])."""
        lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
        shape = (self.nq,) if size is None else (int(size), self.nq)
        return rng.uniform(lo, hi, size=shape)


def _transform(name, T):
    if T is None:
        return np.eye(4)
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise DimensionError(f'{name} has shape {arr.shape}; expected (4, 4)')
    if not np.all(np.isfinite(arr)):
        raise InputError(f'{name} must be finite')
    R = arr[:3, :3]
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
            and np.allclose(arr[3], [0, 0, 0, 1])):
        raise InputError(f'{name} must be a homogeneous transform (rotation part orthonormal, '
                         f'det +1, last row [0 0 0 1])')
    return arr.copy()


def standard_to_modified(links):
    """The same chain in Craig's convention: (modified links, T_tool) with equal FK.

    Regrouping (7.1): Rz(t1) Tz(d1) [Tx(a1) Rx(al1) Rz(t2) Tz(d2)] ... [Tx(a_{n-1}) Rx(al_{n-1})
    Rz(tn) Tz(dn)] Tx(an) Rx(aln): modified row i holds (a_{i-1}, alpha_{i-1}, d_i, theta_i)
    with a_0 = alpha_0 = 0, and the last Tx(a_n) Rx(alpha_n) becomes a fixed tool transform.
    """
    links = tuple(links)
    out = []
    prev_a, prev_alpha = 0.0, 0.0
    for lk in links:
        out.append(DHLink(prev_a, prev_alpha, lk.d, lk.theta, lk.joint, lk.lower, lk.upper,
                          lk.name))
        prev_a, prev_alpha = lk.a, lk.alpha
    return tuple(out), dh_modified(prev_a, prev_alpha, 0.0, 0.0)


# -- the default 7-DoF KUKA LBR iiwa (pybullet_data kuka_iiwa/model.urdf) ------------------
# Derived from the URDF's joint origins and axes at q = 0 (all axes 'z' of their joint frame):
#   joint 1 at z = 0.1575 on the base, axis +z;      joint 2 at +0.2025 (z = 0.36), axis +y;
#   joint 3 at +0.2045 along link 2's y (= world z), axis +z;  joint 4 at +0.2155 (z = 0.78),
#   axis -y;  joint 5 at +0.1845 (z = 0.9645), axis +z;  joint 6 at +0.2155 (z = 1.18), axis
#   +y;  joint 7 at +0.081 (z = 1.261), axis +z; link_7's origin is the endpoint.
# Consecutive axes intersect (at z = 0.36, 0.36, 0.78, 0.78, 1.18, 1.18), so every a_i = 0;
# the d_i are the distances between those intersection points: 0.36, 0, 0.42, 0, 0.4, 0, and
# 0.081 from the last one to link_7's origin. z_{i-1} points along the URDF axis of joint i
# (so q is the URDF's q, no sign flips or offsets), every x_i = world +x at q = 0, and
# alpha_i is the twist about x_i from z_{i-1} to z_i: z->+y is -pi/2, +y->z is +pi/2,
# z->-y is +pi/2, -y->z is -pi/2. Endpoint position equals link_7's origin; the orientation
# differs from link_7's by one constant rotation.
_IIWA_DH = ((0.0, -np.pi / 2, 0.36), (0.0, np.pi / 2, 0.0), (0.0, np.pi / 2, 0.42),
            (0.0, -np.pi / 2, 0.0), (0.0, -np.pi / 2, 0.4), (0.0, np.pi / 2, 0.0),
            (0.0, 0.0, 0.081))  # (a m, alpha rad, d m); theta_i = q_i


def iiwa_dh_links():
    """Standard DH table (7.1.1) of pybullet_data's KUKA LBR iiwa, base to link_7's origin."""
    return tuple(DHLink(a, alpha, d, 0.0, REVOLUTE, -lim, lim, f'lbr_iiwa_joint_{i + 1}')
                 for i, ((a, alpha, d), lim) in enumerate(zip(_IIWA_DH, IIWA_JOINT_LIMITS)))


def iiwa_dh_chain(convention='standard'):
    """The iiwa as a :class:`DHChain`: its endpoint is the origin of ``lbr_iiwa_link_7``.

    ``convention='modified'`` gives the same chain in Craig's convention (by
    :func:`standard_to_modified`).
    """
    links = iiwa_dh_links()
    if convention == 'standard':
        return DHChain(links, 'standard')
    if convention == 'modified':
        mod, T_tool = standard_to_modified(links)
        return DHChain(mod, 'modified', T_tool=T_tool)
    raise InputError(f"convention must be 'standard' or 'modified'; got {convention!r}")
