"""A URDF robot through pinocchio: kinematics and dynamics of a serial arm (L4, L6, L7).

:class:`RobotModel` is a thin wrapper that keeps pinocchio's split: ``model`` is the
description, ``data`` the workspace, and the frames are looked up by name once, at
construction. Every method validates ``q`` (length and finiteness) and calls one pinocchio
algorithm:

======================  ========================================  ================
method                  what                                      notes' equation
======================  ========================================  ================
``fk``                  T_base_tip, 4x4                           (7.7)
``jacobian``            6xn, rows [v; w], LOCAL_WORLD_ALIGNED     (4.6), (7.12)
``mass_matrix``         M(q), CRBA, symmetric                     (6.5)
``gravity``             G(q)                                      (6.5)
``nonlinear_effects``   C(q, qd) qd + G(q)                        (6.5)
``coriolis_matrix``     C(q, qd) with C qd the Coriolis/centrif.  (6.5)
``rnea``                tau = M qdd + C qd + G (inverse dyn.)     (6.5), (6.6)
``aba``                 qdd = M^-1 (tau - C qd - G) (forward)     (6.8)
``manipulability_``     dw/dq of w = sqrt(det(J J^T)) from the    (5.1)
``gradient``            kinematic Hessian dJ/dq
======================  ========================================  ================

:meth:`endpoint_state` is the per-tick form of a controller: T_base_tip, J and Jdot qd from one
kinematics pass (``forwardKinematics`` with ``qdd = 0``, ``computeJointJacobians``), instead of
one pass per quantity.

Validation is cheap on the per-tick path (a float array of the right length whose sum is finite
passes at once; anything else gets the full check and a message naming the argument), so the
methods can be called from a control loop.

The base frame is the URDF's root link (pinocchio's ``universe``); gravity is (0, 0, -9.81)
m/s^2 in it. The URDF base is fixed (pinocchio's default for ``buildModelFromUrdf``).
"""

import math

import numpy as np
import pinocchio as pin

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.inverses import thin_svd
from robolab_ros.manipulator.task_priority import (manipulability_gradient_serial,
                                                 weighted_pinv_transpose)

GRAVITY = np.array([0.0, 0.0, -9.81])
_EMPTY = np.zeros(0)


def _is_actuated_1dof(joint):
    """True for a revolute or prismatic joint (one position, one velocity)."""
    return joint.nq == 1 and joint.nv == 1


class RobotModel:
    """Kinematics and dynamics of a fixed-base serial robot loaded from a URDF.

    Build it with :meth:`from_urdf`. The joint order of ``q`` is the URDF's (pinocchio's
    depth-first order, which for a serial chain is the order from base to tip).

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
        The description and the workspace (one ``data`` per ``RobotModel``: not thread-safe).
    joint_names : tuple of str
        Actuated joints, in ``q`` order.
    nq : int
        Number of joints (= number of velocities).
    lower, upper : ndarray (nq,)
        Position limits from the URDF, rad or m.
    velocity_limit, effort_limit : ndarray (nq,)
        Velocity (rad/s or m/s) and effort (N m or N) limits from the URDF.
    tip_frame : str
        Name of the endpoint frame; with a tool offset the endpoint is a frame
        ``tip_frame + '_tool'`` added to the model at that offset.
    tool_offset : ndarray (3,)
        Endpoint position in the tip frame, m (zeros without a tool).
    """

    def __init__(self, model, tip_frame, tool_offset=None):
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            if not _is_actuated_1dof(joint):
                raise InputError(
                    f'joint {model.names[jid]!r} is a {joint.shortname()} with nq={joint.nq}, '
                    f'nv={joint.nv}; RobotModel takes revolute and prismatic joints only '
                    f'(nq = nv = 1)')
        if not model.existFrame(tip_frame):
            names = [f.name for f in model.frames]
            raise InputError(f'tip_frame {tip_frame!r} is not a frame of the model; '
                             f'frames are {names}')
        model.gravity = pin.Motion(GRAVITY, np.zeros(3))
        self.tip_frame = tip_frame
        self.tool_offset = np.zeros(3)
        tip_id = model.getFrameId(tip_frame)
        if tool_offset is not None:
            offset = np.asarray(tool_offset, dtype=float)
            if offset.shape != (3,):
                raise DimensionError(f'tool_offset has shape {offset.shape}; expected (3,) '
                                     f'(m, in frame {tip_frame!r})')
            if not np.all(np.isfinite(offset)):
                raise InputError(f'tool_offset must be finite; got {offset.tolist()} m')
            self.tool_offset = offset.copy()
            tip = model.frames[tip_id]
            placement = tip.placement * pin.SE3(np.eye(3), offset)
            tool = pin.Frame(tip_frame + '_tool', tip.parentJoint, tip_id, placement,
                             pin.FrameType.OP_FRAME)
            tip_id = model.addFrame(tool, False)
        self.model = model
        self.data = model.createData()
        self.tip_frame_id = tip_id
        self.joint_names = tuple(model.names[1:])
        self.nq = model.nq
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self.effort_limit = np.array(model.effortLimit, dtype=float)
        self._lower_idx = np.tril_indices(self.nq, -1)
        self._shape = (self.nq,)
        self._zeros = np.zeros(self.nq)
        self._crba_full = self._crba_fills_both_triangles()
        self._hessian_layout = None             # probed on first use, see _read_hessian
        self._frame_ids = {}
        self._placed = {}                       # frame id -> on the endpoint's chain
        self._joint_frame_ids = [model.getFrameId(n, pin.FrameType.JOINT)
                                 for n in self.joint_names]

    @classmethod
    def from_urdf(cls, path, tip_frame, joint_names=None, tool_offset=None):
        """Load a fixed-base robot from the URDF file ``path``.

        Parameters
        ----------
        path : str
            URDF file.
        tip_frame : str
            Endpoint frame (a link or joint name of the URDF), e.g. ``'lbr_iiwa_link_7'``.
        joint_names : sequence of str, optional
            Joints to keep, in URDF order; the others are locked at zero (pinocchio's
            ``buildReducedModel``). Default: every revolute/prismatic joint of the URDF.
        tool_offset : array_like (3,), optional
            Endpoint position in ``tip_frame``, m (a tool centre point).
        """
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError, OSError) as exc:
            raise InputError(f'path {path!r}: pinocchio cannot load this URDF: {exc}') from exc
        if joint_names is not None:
            model = cls._reduce(model, tuple(joint_names))
        return cls(model, tip_frame, tool_offset=tool_offset)

    @staticmethod
    def _reduce(model, joint_names):
        urdf_order = list(model.names[1:])
        unknown = [n for n in joint_names if n not in urdf_order]
        if unknown:
            raise InputError(f'joint_names {unknown} are not joints of the URDF; '
                             f'joints are {urdf_order}')
        kept_in_order = [n for n in urdf_order if n in joint_names]
        if list(joint_names) != kept_in_order:
            raise InputError(f'joint_names {list(joint_names)} must follow the URDF order '
                             f'{kept_in_order}')
        lock = [model.getJointId(n) for n in urdf_order if n not in joint_names]
        if not lock:
            return model
        return pin.buildReducedModel(model, lock, pin.neutral(model))

    def _crba_fills_both_triangles(self):
        """True when this pinocchio's ``crba`` returns the whole symmetric M as a new array
        (pinocchio 4 does; older versions fill the upper triangle only), probed once at a
        configuration inside the limits."""
        lo = np.where(np.isfinite(self.lower), self.lower, -1.0)
        hi = np.where(np.isfinite(self.upper), self.upper, 1.0)
        q = lo + (hi - lo) * np.linspace(0.3, 0.7, self.nq)
        M = pin.crba(self.model, self.data, q)
        fresh = not np.shares_memory(M, pin.crba(self.model, self.data, q))
        return bool(fresh and np.array_equal(M, M.T))

    # -- validation --------------------------------------------------------------------
    def _vec(self, name, value, n=None):
        """``value`` as a float vector of length ``n`` (default nq), finite, or raise."""
        arr = np.asarray(value, dtype=float)
        # the per-tick path: the right shape and a finite sum (NaN and inf propagate into
        # it; a finite array whose sum overflows takes the full check below)
        if arr.shape == (self._shape if n is None else (n,)) and \
                math.isfinite(sum(arr.tolist())):
            return arr
        n = self.nq if n is None else n
        if arr.shape != (n,):
            got = arr.shape[0] if arr.ndim == 1 else f'shape {arr.shape}'
            raise DimensionError(f'{name} has length {got}; expected {n} '
                                 f'(joints {list(self.joint_names)})')
        if not np.all(np.isfinite(arr)):
            raise InputError(f'{name} must be finite; got {arr.tolist()}')
        return arr

    def frame_id(self, frame_name):
        """Pinocchio id of ``frame_name`` (looked up once, then cached)."""
        fid = self._frame_ids.get(frame_name)
        if fid is None:
            if not self.model.existFrame(frame_name):
                names = [f.name for f in self.model.frames]
                raise InputError(f'frame_name {frame_name!r} is not a frame of the model; '
                                 f'frames are {names}')
            fid = self.model.getFrameId(frame_name)
            self._frame_ids[frame_name] = fid
        return fid

    # -- kinematics --------------------------------------------------------------------
    def fk(self, q):
        """Endpoint pose ``T_base_tip`` (4x4, m), tool offset included (7.7).

        Parameters
        ----------
        q : array_like (nq,)
            Joint positions, rad (revolute) or m (prismatic).
        """
        q = self._vec('q', q)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tip_frame_id).homogeneous

    def endpoint_state(self, q, qd=None):
        """T_base_tip (4x4), the endpoint Jacobian J (6 x nq) and, with ``qd``, Jdot qd (6,),
        from one kinematics pass: what a control tick needs, (7.7), (4.6), (7.12).

        J is :meth:`jacobian`'s (rows [v; w], LOCAL_WORLD_ALIGNED). ``Jdot qd`` is the
        classical acceleration [a; alpha] of the endpoint at zero joint acceleration (base
        frame axes, m/s^2 and rad/s^2), the drift term of xdd = J qdd + Jdot qd.

        Parameters
        ----------
        q : array_like (nq,)
            Joint positions, rad (revolute) or m (prismatic).
        qd : array_like (nq,), optional
            Joint velocities, rad/s.

        Returns
        -------
        (T, J) without ``qd``, (T, J, jdot_qd) with it.
        """
        q = self._vec('q', q)
        return self._endpoint_state(q, None if qd is None else self._vec('qd', qd))

    def _endpoint_state(self, q, qd):
        """:meth:`endpoint_state` of checked ``q``, ``qd`` (a controller's tick checks them
        once)."""
        model, data, fid = self.model, self.data, self.tip_frame_id
        if qd is None:
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            return data.oMf[fid].homogeneous, J                  # oMf[fid] set by the call
        pin.forwardKinematics(model, data, q, qd, self._zeros)
        pin.computeJointJacobians(model, data)                   # on the placements above
        T = pin.updateFramePlacement(model, data, fid).homogeneous
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        return T, J, acc.vector.copy()       # a copy while acc lives (eigenpy storage)

    def frame_pose(self, q, frame_name):
        """Pose ``T_base_frame`` (4x4, m) of any frame of the model (a link or joint name)."""
        fid = self.frame_id(frame_name)
        q = self._vec('q', q)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def _placed_frame_pose(self, q, frame_name):
        """:meth:`frame_pose` at a checked q right after :meth:`endpoint_state` at the same
        q: from the joint placements that pass left, without forward kinematics of its own,
        when the frame hangs on a joint of the endpoint's chain (the joints that pass
        places); otherwise :meth:`frame_pose`."""
        fid = self.frame_id(frame_name)
        placed = self._placed.get(fid)
        if placed is None:
            chain = self.model.supports[self.model.frames[self.tip_frame_id].parentJoint]
            placed = self._placed[fid] = self.model.frames[fid].parentJoint in list(chain)
        if not placed:
            return self.frame_pose(q, frame_name)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def jacobian(self, q):
        """Endpoint Jacobian, 6 x nq, rows [v; w] (4.6), (7.12).

        ``v`` is the velocity of the endpoint point (tool offset included) and ``w`` the
        angular velocity, both in base-frame axes (pinocchio's LOCAL_WORLD_ALIGNED), m/s and
        rad/s per unit joint velocity.
        """
        return self.frame_jacobian(q, None)

    def frame_jacobian(self, q, frame_name):
        """Jacobian 6 x nq (rows [v; w], LOCAL_WORLD_ALIGNED) of the origin of ``frame_name``.

        ``frame_name=None`` is the endpoint. Use it for secondary endpoints, e.g. the elbow
        (5.1).
        """
        fid = self.tip_frame_id if frame_name is None else self.frame_id(frame_name)
        q = self._vec('q', q)
        return pin.computeFrameJacobian(self.model, self.data, q, fid,
                                        pin.LOCAL_WORLD_ALIGNED)

    def manipulability_gradient(self, q):
        """dw/dq of Yoshikawa's w(q) = sqrt(det(J J^T)) of the endpoint Jacobian, (nq,).

        Jacobi's formula dw/dq_i = w tr(J^+ dJ/dq_i) with pinocchio's kinematic Hessian
        dJ/dq (``computeJointKinematicHessians``), w J^+T from the SVD of J; the closed form
        :func:`~robolab_ros.manipulator.task_priority.manipulability_gradient_serial` where
        the Hessian cannot be read (see :meth:`_read_hessian`). ``qdot_N = k dw/dq`` moves
        the arm away from singularities in the null space (5.1).
        """
        q = self._vec('q', q)
        J = self._endpoint_state(q, None)[1]
        return self._manipulability_gradient(q, J, thin_svd(J))

    def _manipulability_gradient(self, q, J, svd):
        """:meth:`manipulability_gradient` of a checked q, its Jacobian J and thin SVD."""
        if self._hessian_layout is None:
            self._hessian_layout = self._probe_hessian_layout()
        if self._hessian_layout is False:
            return manipulability_gradient_serial(J, svd)
        return self._read_hessian(q, weighted_pinv_transpose(svd), self._hessian_layout)

    def _read_hessian(self, q, A, layout):
        """sum_kj A_kj dJ_kj/dq_i from pinocchio's frame kinematic Hessian at q (read as
        ``layout``, see :meth:`_hessian_flat`)."""
        n = self.nq
        return np.dot(self._hessian_flat(q, layout).reshape(n, 6 * n), A.T.ravel())

    def _hessian_flat(self, q, layout):
        """The endpoint's kinematic Hessian at q, flat, dJ_kj/dq_i at (i nq + j) 6 + k.

        pinocchio 4's Python binding hands the column-major (6, nv, nv) tensor over as a
        C-ordered array of the same shape ('raw': the memory is [i][j][k]); a binding with
        proper strides gives H[k, j, i] ('logical')."""
        model, data = self.model, self.data
        pin.computeJointKinematicHessians(model, data, q)        # FK and joint Jacobians too
        H = pin.getFrameKinematicHessian(model, data, self.tip_frame_id,
                                         pin.LOCAL_WORLD_ALIGNED)
        if layout == 'raw':
            return H.reshape(-1)
        return np.ascontiguousarray(H.transpose(2, 1, 0)).reshape(-1)

    def _kinematic_hessian_flat(self, q):
        """:meth:`_hessian_flat` at a checked q in the layout probed for this pinocchio, or an
        empty array where it cannot be read (the closed form then)."""
        layout = self._hessian_layout
        if layout is None:
            layout = self._hessian_layout = self._probe_hessian_layout()
        return self._hessian_flat(q, layout) if layout else _EMPTY

    def _probe_hessian_layout(self):
        """Which reading of the kinematic Hessian matches the closed-form gradient at a
        configuration inside the limits: 'raw', 'logical', or False (use the closed form)."""
        lo = np.where(np.isfinite(self.lower), self.lower, -1.0)
        hi = np.where(np.isfinite(self.upper), self.upper, 1.0)
        q = lo + (hi - lo) * np.linspace(0.35, 0.65, self.nq)
        J = self._endpoint_state(q, None)[1]
        U, s, Vt = thin_svd(J)
        ref = manipulability_gradient_serial(J, (U, s, Vt))
        A = np.dot(U * (np.prod(s) / s), Vt) if s[-1] > 0 else None
        scale = max(float(np.abs(ref).max()), 1e-12)
        for layout in ('raw', 'logical'):
            try:
                got = self._read_hessian(q, A, layout)
            except (RuntimeError, ValueError, TypeError):
                continue
            if A is not None and np.allclose(got, ref, rtol=0.0, atol=1e-9 * scale):
                return layout
        return False

    def joint_positions(self, q):
        """Origins of every joint and of the endpoint in the base frame, (nq + 1, 3), m."""
        q = self._vec('q', q)
        pin.forwardKinematics(self.model, self.data, q)
        pts = [np.array(self.data.oMi[j].translation) for j in range(1, self.model.njoints)]
        tip = pin.updateFramePlacement(self.model, self.data, self.tip_frame_id)
        pts.append(np.array(tip.translation))
        return np.array(pts)

    # -- dynamics (6.5), (6.8) ---------------------------------------------------------
    def mass_matrix(self, q):
        """Joint-space inertia M(q), nq x nq, kg m^2 (CRBA), symmetric positive definite."""
        return self._mass_matrix(self._vec('q', q))

    def _mass_matrix(self, q):
        """:meth:`mass_matrix` of a checked ``q``."""
        M = pin.crba(self.model, self.data, q)
        if not self._crba_full:                  # upper triangle filled only, or data.M
            M = np.array(M)
            M[self._lower_idx] = M.T[self._lower_idx]
        return M

    def gravity(self, q):
        """Gravity torques G(q), (nq,), N m (or N)."""
        q = self._vec('q', q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def nonlinear_effects(self, q, v):
        """C(q, qd) qd + G(q), (nq,), N m; ``v`` = qd in rad/s."""
        q = self._vec('q', q)
        v = self._vec('v', v)
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def coriolis_matrix(self, q, v):
        """Coriolis matrix C(q, qd), nq x nq, so that C(q, qd) qd is the velocity term of (6.5).

        Pinocchio's factorisation, for which dM/dt - 2C is skew-symmetric.
        """
        q = self._vec('q', q)
        v = self._vec('v', v)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def rnea(self, q, v, a):
        """Inverse dynamics tau = M(q) qdd + C(q, qd) qd + G(q), (nq,), N m (6.5)."""
        q = self._vec('q', q)
        v = self._vec('v', v)
        a = self._vec('a', a)
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def aba(self, q, v, tau):
        """Forward dynamics qdd = M^-1 (tau - C qd - G), (nq,), rad/s^2 (6.8)."""
        q = self._vec('q', q)
        v = self._vec('v', v)
        tau = self._vec('tau', tau)
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def kinetic_energy(self, q, v):
        """T = 1/2 qd^T M(q) qd, J (6.1)."""
        q = self._vec('q', q)
        v = self._vec('v', v)
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q):
        """V(q) = -sum m_i g . c_i, J, zero with every centre of mass at base height (6.1)."""
        q = self._vec('q', q)
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    # -- helpers -----------------------------------------------------------------------
    def within_limits(self, q, margin=0.0):
        """True when every joint is inside [lower + margin, upper - margin]."""
        q = self._vec('q', q)
        return bool(np.all(q >= self.lower + margin) and np.all(q <= self.upper - margin))

    def random_configuration(self, rng, size=None):
        """Uniform random q inside the limits; ``size`` rows if given, shape (size, nq)."""
        shape = (self.nq,) if size is None else (int(size), self.nq)
        return rng.uniform(self.lower, self.upper, size=shape)

    def __repr__(self):
        return (f'RobotModel({self.model.name!r}, nq={self.nq}, tip_frame={self.tip_frame!r}, '
                f'tool_offset={self.tool_offset.tolist()})')
