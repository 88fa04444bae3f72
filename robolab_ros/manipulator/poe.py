"""Product-of-exponentials kinematics (L7 §7.1, "another is the product of exponentials").

Instead of one DH frame per link (7.1)-(7.2), every joint is described by its screw axis in
the base frame at the home configuration q = 0, and the endpoint by its home pose M (7.3):

    T(q) = e^[S_1] q_1  e^[S_2] q_2  ...  e^[S_n] q_n  M          (space form)
         = M  e^[B_1] q_1  ...  e^[B_n] q_n,   B_i = Ad_{M^-1} S_i  (body form)

a product of homogeneous transforms, associative and not commutative (7.5)-(7.7). No frames
need placing on the links and no DH table is needed: a joint is its axis direction w and a
point p on it (revolute: S = (-w x p, w)), or its direction (prismatic: S = (w, 0)).

Conventions
-----------
- Twists and screws are (v, w): linear part first, as pinocchio's Motion and the project's
  Jacobian rows [v; w]. (ModernRobotics writes (w, v).) [S] is the 4x4 se(3) matrix
  [[skew(w), v], [0, 0]] and the adjoint of T = (R, p) maps (v, w) to (R v + p x R w, R w).
- :meth:`PoEChain.space_jacobian` is pinocchio's WORLD Jacobian (spatial twist, v of the
  point at the base origin), :meth:`PoEChain.body_jacobian` its LOCAL one, and
  :meth:`PoEChain.jacobian` the geometric Jacobian of (7.8)-(7.12): v of the endpoint point
  and w, base-frame axes (LOCAL_WORLD_ALIGNED), the one of
  :class:`~robolab_ros.manipulator.dh.DHChain` and
  :class:`~robolab_ros.manipulator.model.RobotModel`.
- Units: m, rad; the interface (``nq``, ``lower``, ``upper``, ``fk``, ``jacobian``) is the one
  :func:`robolab_ros.manipulator.ik.solve_ik` uses.

Example
-------
The iiwa at home is straight up: link_7's origin 1.261 m above the base; turning joint 2 (a
horizontal axis 0.36 m up) by 90 degrees lays the arm along +x.

>>> chain = iiwa_poe_chain()
>>> chain.fk(np.zeros(7))[:3, 3].round(6).tolist()
[0.0, 0.0, 1.261]
>>> chain.fk([0, np.pi / 2, 0, 0, 0, 0, 0])[:3, 3].round(6).tolist()
[0.901, 0.0, 0.36]
"""

import math

import numpy as np

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dh import PRISMATIC, joint_vector
from robolab_ros.robots import IIWA_JOINT_LIMITS

__all__ = ['skew', 'twist_matrix', 'exp_twist', 'adjoint', 'screw_revolute', 'screw_prismatic',
           'PoEChain', 'iiwa_poe_chain']

_UNIT_TOL = 1e-9


def skew(w):
    """The 3x3 skew-symmetric matrix [w] with [w] x = w x x."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def twist_matrix(S):
    """The 4x4 se(3) matrix [S] = [[skew(w), v], [0, 0]] of a twist S = (v, w)."""
    S = np.asarray(S, dtype=float)
    out = np.zeros((4, 4))
    out[:3, :3] = skew(S[3:])
    out[:3, 3] = S[:3]
    return out


def _screw(name, S):
    S = np.asarray(S, dtype=float)
    if S.shape != (6,):
        raise DimensionError(f'{name} has shape {S.shape}; expected (6,) (v, w)')
    if not np.all(np.isfinite(S)):
        raise InputError(f'{name} must be finite; got {S.tolist()}')
    nw, nv = np.linalg.norm(S[3:]), np.linalg.norm(S[:3])
    if not (abs(nw - 1.0) <= _UNIT_TOL or (nw <= _UNIT_TOL and abs(nv - 1.0) <= _UNIT_TOL)):
        raise InputError(f'{name} = {S.tolist()} is not a screw axis: |w| must be 1 '
                         f'(revolute) or w = 0 with |v| = 1 (prismatic); got |w| = {nw:.6g}, '
                         f'|v| = {nv:.6g}')
    return S


def exp_twist(S, theta):
    """e^[S] theta, 4x4, of a unit screw axis S = (v, w) turned by theta (rad or m).

    Closed form (Rodrigues): |w| = 1: R = I + sin(theta) [w] + (1 - cos(theta)) [w]^2,
    p = (I theta + (1 - cos(theta)) [w] + (theta - sin(theta)) [w]^2) v; w = 0 (prismatic):
    R = I, p = v theta. Equal to the matrix exponential of [S] theta (2.8).
    """
    v, w = S[:3], S[3:]
    T = np.eye(4)
    if not w.any():
        T[:3, 3] = v * theta
        return T
    W = skew(w)
    W2 = W @ W
    s, c = math.sin(theta), math.cos(theta)
    T[:3, :3] = np.eye(3) + s * W + (1.0 - c) * W2
    T[:3, 3] = (theta * np.eye(3) + (1.0 - c) * W + (theta - s) * W2) @ v
    return T


def adjoint(T):
    """6x6 adjoint of T = (R, p) acting on twists (v, w): [[R, [p] R], [0, R]]."""
    R, p = T[:3, :3], T[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = Ad[3:, 3:] = R
    Ad[:3, 3:] = skew(p) @ R
    return Ad


def _inverse(T):
    """Inverse of a homogeneous transform (7.4)."""
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


def screw_revolute(axis, point):
    """Screw (v, w) = (-w x p, w) of a revolute joint about the unit ``axis`` w through ``point``
    p (m), both in the base frame at home."""
    w = np.asarray(axis, dtype=float)
    w = w / np.linalg.norm(w)
    return np.concatenate([-np.cross(w, np.asarray(point, dtype=float)), w])


def screw_prismatic(axis):
    """Screw (v, w) = (v, 0) of a prismatic joint sliding along the unit ``axis`` v."""
    v = np.asarray(axis, dtype=float)
    return np.concatenate([v / np.linalg.norm(v), np.zeros(3)])


class PoEChain:
    """A serial chain in product-of-exponentials form (§7.1): home pose M and space screws.

    Parameters
    ----------
    M : array (4, 4)
        Endpoint pose in the base frame at q = 0 (7.3).
    screws : array (n, 6)
        Space-frame screw axes (v, w) of joints 1..n at q = 0, base to tip.
    joint_names : sequence of str, optional
    lower, upper : array (n,), optional
        Joint limits (rad or m); default unlimited.
    """

    def __init__(self, M, screws, joint_names=None, lower=None, upper=None):
        M = np.asarray(M, dtype=float)
        if M.shape != (4, 4) or not np.all(np.isfinite(M)):
            raise DimensionError(f'M has shape {M.shape}; expected a finite (4, 4) transform')
        R = M[:3, :3]
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
                and np.allclose(M[3], [0, 0, 0, 1])):
            raise InputError('M must be a homogeneous transform (rotation part orthonormal, '
                             'det +1, last row [0 0 0 1])')
        S = np.asarray(screws, dtype=float)
        if S.ndim != 2 or S.shape[1] != 6 or S.shape[0] < 1:
            raise DimensionError(f'screws has shape {S.shape}; expected (n, 6) with n >= 1')
        self.screws = np.array([_screw(f'screws[{i}]', s) for i, s in enumerate(S)])
        self.M = M.copy()
        self.nq = S.shape[0]
        self.joint_names = tuple(joint_names or (f'q{i + 1}' for i in range(self.nq)))
        if len(self.joint_names) != self.nq:
            raise DimensionError(f'joint_names has {len(self.joint_names)} names; expected '
                                 f'{self.nq} (one per screw)')
        self.lower = np.full(self.nq, -np.inf) if lower is None else np.asarray(lower, float)
        self.upper = np.full(self.nq, np.inf) if upper is None else np.asarray(upper, float)
        if self.lower.shape != (self.nq,) or self.upper.shape != (self.nq,):
            raise DimensionError(f'lower and upper have shapes {self.lower.shape}, '
                                 f'{self.upper.shape}; expected ({self.nq},)')
        self.body_screws = self.screws @ adjoint(_inverse(self.M)).T

    @classmethod
    def from_dh(cls, chain):
        """The same chain from a :class:`~robolab_ros.manipulator.dh.DHChain`: each joint's
        axis z and origin t at q = 0 (in the base frame) give its screw; M = fk(0)."""
        q0 = np.zeros(chain.nq)
        z, t, T = chain.joint_axes(q0)
        screws = [screw_prismatic(zi) if lk.joint == PRISMATIC else screw_revolute(zi, ti)
                  for zi, ti, lk in zip(z, t, chain.links)]
        return cls(T, screws, chain.joint_names, chain.lower, chain.upper)

    @classmethod
    def from_robot_model(cls, model):
        """The chain of a :class:`~robolab_ros.manipulator.model.RobotModel` (a URDF through
        pinocchio): at q = 0 the columns of the WORLD-frame Jacobian are the space screws
        (a joint's twist with unit rate), and M is the endpoint pose."""
        import pinocchio as pin

        q0 = np.zeros(model.nq)
        pin.computeJointJacobians(model.model, model.data, q0)
        pin.updateFramePlacements(model.model, model.data)
        S = pin.getFrameJacobian(model.model, model.data, model.tip_frame_id, pin.WORLD).T
        return cls(model.fk(q0), S, model.joint_names, model.lower, model.upper)

    def _q(self, q):
        return joint_vector(q, self.joint_names)

    def _products(self, q):
        """e^[S_1]q_1 ... e^[S_i]q_i for i = 0..n (n + 1, 4, 4)."""
        out = np.empty((self.nq + 1, 4, 4))
        out[0] = T = np.eye(4)
        for i, (S, qi) in enumerate(zip(self.screws, q)):
            T = T @ exp_twist(S, qi)
            out[i + 1] = T
        return out

    def fk(self, q):
        """Endpoint pose T_base_tool(q) = e^[S_1]q_1 ... e^[S_n]q_n M, 4x4 (§7.1, (7.7))."""
        return self._products(self._q(q))[-1] @ self.M

    def fk_body(self, q):
        """The same pose in body form, M e^[B_1]q_1 ... e^[B_n]q_n, 4x4."""
        T = self.M.copy()
        for B, qi in zip(self.body_screws, self._q(q)):
            T = T @ exp_twist(B, qi)
        return T

    def space_jacobian(self, q):
        """J_s (6 x n): column i = Ad(e^[S_1]q_1 ... e^[S_(i-1)]q_(i-1)) S_i, spatial twists
        (v, w) per unit joint rate (pinocchio's WORLD)."""
        P = self._products(self._q(q))
        return np.column_stack([adjoint(P[i]) @ S for i, S in enumerate(self.screws)])

    def body_jacobian(self, q):
        """J_b = Ad(T^-1) J_s (6 x n): twists in the endpoint frame (pinocchio's LOCAL)."""
        q = self._q(q)
        return adjoint(_inverse(self.fk(q))) @ self.space_jacobian(q)

    def jacobian(self, q):
        """Geometric Jacobian (6 x n), rows [v; w] (7.8)-(7.12): v of the endpoint point,
        base-frame axes; from J_s by v = v_s + w x p (p the endpoint position)."""
        q = self._q(q)
        Js = self.space_jacobian(q)
        p = self.fk(q)[:3, 3]
        J = Js.copy()
        J[:3] += np.cross(Js[3:].T, p).T
        return J

    def within_limits(self, q):
        """True when lower <= q <= upper for every joint."""
        q = self._q(q)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))


# -- the 7-DoF KUKA LBR iiwa of pybullet_data (kuka_iiwa/model.urdf) ------------------------
# Read off the URDF at q = 0 by composing its joint origins: joint i's axis (each URDF axis is
# its joint frame's z) and a point on it, in the base frame lbr_iiwa_link_0 (m). Link_7's frame
# at home is the base's orientation at height 1.261 m.
_IIWA_JOINTS = (((0, 0, 1), 0.1575), ((0, 1, 0), 0.36), ((0, 0, 1), 0.5645),
                ((0, -1, 0), 0.78), ((0, 0, 1), 0.9645), ((0, 1, 0), 1.18),
                ((0, 0, 1), 1.261))

def iiwa_poe_chain():
    """The iiwa in PoE form, endpoint = the frame of ``lbr_iiwa_link_7`` (origin and axes).

    Unlike :func:`~robolab_ros.manipulator.dh.iiwa_dh_chain`, whose endpoint frame differs
    from link_7's by a constant rotation, this gives link_7's full pose, as the URDF does.
    """
    screws = [screw_revolute(w, (0.0, 0.0, h)) for w, h in _IIWA_JOINTS]
    M = np.eye(4)
    M[2, 3] = 1.261
    lim = np.array(IIWA_JOINT_LIMITS)
    return PoEChain(M, screws, tuple(f'lbr_iiwa_joint_{i}' for i in range(1, 8)), -lim, lim)
