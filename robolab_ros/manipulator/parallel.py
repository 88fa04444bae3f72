"""Parallel robots (5.2), (5.3): Gruebler's mobility formula and a planar legged platform.

Gruebler (5.3): M = m (N - 1 - J) + sum_i f_i, with m the DoF of the space (3 planar,
6 spatial), N the bodies (ground included), J the joints, f_i the DoF of joint i; it assumes
independent constraints.

The planar platform: k legs, leg n from a base joint b_n (on the ground) to a platform
joint p_n (fixed in the platform frame), each leg revolute - prismatic (actuated) - revolute.
The endpoint pose is x = (x, y, phi) of the platform frame in the base frame, and (5.2)
x = b_n + l_n + p_n gives the leg vector l_n = x + R(phi) p_n - b_n and the leg length
|l_n| (inverse kinematics, closed form). The forward kinematics (leg lengths -> pose) has no
closed form in general and several solutions; :meth:`PlanarLeggedPlatform.forward` solves it
numerically from many starts and returns every distinct solution found.

With k RPR legs Gruebler gives M = 3 (N = 2 + 2k bodies, J = 3k joints of one DoF): the
notes' two-leg robot has three pose DoF and two actuated legs, so its pose follows from the
leg lengths only once the platform orientation phi is known (the notes' "x also implies a
constraint on the orientation"): ``forward(lengths, phi=...)``. With three legs (3-RPR) the
three leg lengths fix the pose, with up to six solutions.
"""

from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite

PLANAR = 3
SPATIAL = 6

# joint DoF f_i
REVOLUTE = 1
PRISMATIC = 1
UNIVERSAL = 2
CYLINDRICAL = 2
SPHERICAL = 3


def grubler(m, n_bodies, joint_dofs):
    """Endpoint (mobility) DoF M = m (N - 1 - J) + sum f_i (5.3).

    The DoF count (1.1) made explicit: the N - 1 moving bodies could have m (N - 1) DoF, and
    each joint removes m - f_i of them (its constraints).

    Parameters
    ----------
    m : int
        DoF of the space: 3 (planar) or 6 (spatial).
    n_bodies : int
        N, the number of bodies including the ground (base).
    joint_dofs : sequence of int
        f_i of each of the J joints.

    Examples
    --------
    Planar four-bar: 4 bodies, 4 revolute joints.

    >>> grubler(PLANAR, 4, [REVOLUTE] * 4)
    1

    Stewart platform: ground, platform and 6 legs of 2 bodies; per leg U-P-S.

    >>> grubler(SPATIAL, 14, [UNIVERSAL, PRISMATIC, SPHERICAL] * 6)
    6
    """
    if m not in (PLANAR, SPATIAL):
        raise InputError(f'm must be 3 (planar) or 6 (spatial); got {m!r}')
    dofs = [int(f) for f in joint_dofs]
    if int(n_bodies) < 1:
        raise InputError(f'n_bodies must be >= 1 (the ground counts); got {n_bodies!r}')
    if any(f < 1 or f >= m for f in dofs):
        raise InputError(f'every joint DoF must be in 1..{m - 1}; got {dofs}')
    return m * (int(n_bodies) - 1 - len(dofs)) + sum(dofs)


def planar_legged_mobility(n_legs):
    """Gruebler for k planar RPR legs between ground and a platform: 3 for any k >= 2."""
    return grubler(PLANAR, 2 + 2 * int(n_legs), [REVOLUTE, PRISMATIC, REVOLUTE] * int(n_legs))


@dataclass(frozen=True)
class PlatformPose:
    """A planar platform pose: position (x, y) in m and orientation phi in rad."""

    x: float
    y: float
    phi: float

    def as_array(self):
        return np.array([self.x, self.y, self.phi])


class PlanarLeggedPlatform:
    """Planar parallel robot with k RPR legs (5.2).

    Parameters
    ----------
    base_points : array_like (k, 2)
        b_n, base joint of each leg in the base frame, m.
    platform_points : array_like (k, 2)
        P_n, platform joint of each leg in the platform frame, m.
    """

    def __init__(self, base_points, platform_points):
        b = check_finite('base_points', base_points)
        p = check_finite('platform_points', platform_points)
        if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 2:
            raise DimensionError(f'base_points has shape {b.shape}; expected (k, 2), k >= 2')
        if p.shape != b.shape:
            raise DimensionError(f'platform_points has shape {p.shape}; expected {b.shape}')
        self.base_points = b
        self.platform_points = p
        self.n_legs = b.shape[0]

    def leg_vectors(self, pose):
        """l_n = x - b_n - p_n = x + R(phi) P_n - b_n, (k, 2), m: (5.2) solved for the leg."""
        x, y, phi = _pose(pose)
        c, s = np.cos(phi), np.sin(phi)
        R = np.array([[c, -s], [s, c]])
        return np.array([x, y]) + self.platform_points @ R.T - self.base_points

    def inverse(self, pose):
        """Leg lengths |l_n| (k,), m, for the platform pose (x, y, phi) (5.2)."""
        return np.linalg.norm(self.leg_vectors(pose), axis=1)

    def _solve_batch(self, Z, L2, phi, iters=60):
        """Levenberg-Marquardt on every start at once: rows of Z are (x, y[, phi]) guesses.

        Residual per leg: |l_n|^2 - L_n^2 (polynomial in x, y, cos phi, sin phi).
        """
        b, p = self.base_points, self.platform_points
        lam = np.full(len(Z), 1e-3)
        for _ in range(iters):
            ph = Z[:, 2] if phi is None else np.full(len(Z), phi)
            c, s = np.cos(ph)[:, None], np.sin(ph)[:, None]
            Rp = np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], -1)
            lv = Z[:, None, :2] + Rp - b                       # (S, k, 2) leg vectors
            F = np.sum(lv ** 2, -1) - L2                       # (S, k)
            J = [2 * lv[..., 0], 2 * lv[..., 1]]
            if phi is None:
                dRp = np.stack([-Rp[..., 1], Rp[..., 0]], -1)  # d(R p)/dphi
                J.append(2 * np.sum(lv * dRp, -1))
            J = np.stack(J, -1)                                # (S, k, u)
            JT = np.swapaxes(J, 1, 2)
            A = JT @ J
            g = (JT @ F[..., None])[..., 0]
            u = A.shape[-1]
            step = np.linalg.solve(A + lam[:, None, None] * np.eye(u), g[..., None])[..., 0]
            Z_new = Z.copy()
            Z_new[:, :u] -= step
            ph_n = Z_new[:, 2] if phi is None else ph
            c, s = np.cos(ph_n)[:, None], np.sin(ph_n)[:, None]
            Rp_n = np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], -1)
            F_new = np.sum((Z_new[:, None, :2] + Rp_n - b) ** 2, -1) - L2
            better = np.sum(F_new ** 2, -1) < np.sum(F ** 2, -1)
            Z = np.where(better[:, None], Z_new, Z)
            lam = np.where(better, lam * 0.3, lam * 10.0)
        return Z

    def forward(self, lengths, phi=None, tol=1e-9, n_starts=256, rng=None, dedup_tol=1e-6):
        """Every pose found with the given leg lengths: a numerical solve from many starts.

        Levenberg-Marquardt from ``n_starts`` random guesses at once (vectorised), then the
        distinct converged poses.

        Parameters
        ----------
        lengths : array_like (k,)
            Leg lengths, m.
        phi : float, optional
            Known platform orientation, rad. Required when the legs alone do not fix the
            pose (k < 3; Gruebler M = 3 > k actuated legs).
        tol : float
            A solution must reproduce ``lengths`` to ``tol`` m.
        n_starts : int
            Random initial guesses (inside the disc the legs can reach).
        rng : numpy.random.Generator, optional
            Source of the starts (default a fixed seed).
        dedup_tol : float
            Poses closer than this (m, rad) count as one.

        Returns
        -------
        list of PlatformPose
            Distinct solutions, sorted by (phi, x, y); empty when none was found (the lengths
            are not assemblable).
        """
        L = check_finite('lengths', lengths)
        if L.shape != (self.n_legs,):
            raise DimensionError(f'lengths has shape {L.shape}; expected ({self.n_legs},)')
        if np.any(L < 0):
            raise InputError(f'lengths must be >= 0 m; got {L.tolist()}')
        n_free = 3 if phi is None else 2
        if self.n_legs < n_free:
            raise InputError(f'{self.n_legs} legs fix only {self.n_legs} of the 3 pose DoF '
                             f'(Gruebler M = 3); give phi')
        if phi is not None and not np.isfinite(phi):
            raise InputError(f'phi must be finite; got {phi!r} rad')
        rng = np.random.default_rng(0) if rng is None else rng
        centre = self.base_points.mean(axis=0)
        radius = float(L.max() + np.linalg.norm(self.platform_points, axis=1).max()
                       + np.linalg.norm(self.base_points - centre, axis=1).max())
        S = int(n_starts)
        r = radius * np.sqrt(rng.uniform(size=S))
        a = rng.uniform(-np.pi, np.pi, size=S)
        Z = np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a),
                             rng.uniform(-np.pi, np.pi, size=S) if phi is None
                             else np.full(S, float(phi))])
        Z = self._solve_batch(Z, L ** 2, None if phi is None else float(phi))
        found = []
        for z in Z:
            z[2] = np.arctan2(np.sin(z[2]), np.cos(z[2]))
            if np.max(np.abs(self.inverse(z) - L)) > tol:
                continue
            if any(_pose_distance(z, f) < dedup_tol for f in found):
                continue
            found.append(z)
        found.sort(key=lambda z: (round(z[2], 6), round(z[0], 6), round(z[1], 6)))
        return [PlatformPose(*map(float, z)) for z in found]


def _pose(pose):
    arr = check_finite('pose', pose.as_array() if isinstance(pose, PlatformPose) else pose)
    if arr.shape != (3,):
        raise DimensionError(f'pose has shape {arr.shape}; expected (3,) (x m, y m, phi rad)')
    return arr


def _pose_distance(a, b):
    dphi = np.arctan2(np.sin(a[2] - b[2]), np.cos(a[2] - b[2]))
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]), abs(dphi))
