"""The arm's link transforms and the vehicle's pose as Foxglove ``FrameTransforms``.

:class:`LinkTransforms` does what robot_state_publisher does for ``/tf``: from the joint
positions of ``/joint_states`` and the URDF it gives the pose of every link in its parent
link (one transform per URDF joint, fixed joints included), here computed by pinocchio
through :class:`robolab_ros.manipulator.model.RobotModel`. Foxglove's 3D panel chains them
from the root link (``lbr_iiwa_link_0`` for the iiwa) and draws the URDF's meshes on them.

Quaternions leave the project's (w, x, y, z) convention here: foxglove and ROS messages
take (x, y, z, w).
"""

import math

import numpy as np
import pinocchio as pin
from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3

from robolab_ros.errors import InputError
from robolab_ros.manipulator.model import RobotModel


def _parent_body(model, fid):
    """Frame id of the link (BODY frame) a frame hangs from, None for the root link."""
    f = model.frames[fid].parentFrame
    while f != 0 and model.frames[f].type != pin.FrameType.BODY:
        f = model.frames[f].parentFrame
    return None if f == 0 else f


def timestamp(sec, nanosec):
    """A foxglove ``Timestamp`` of a ROS stamp (``sec``, ``nanosec``)."""
    return Timestamp(sec=int(sec), nsec=int(nanosec))


def frame_transform(parent, child, T, stamp):
    """A foxglove ``FrameTransform``: the pose ``T`` (4x4, m) of frame ``child`` in
    ``parent``, at ``stamp`` (a foxglove ``Timestamp``)."""
    x, y, z, w = pin.Quaternion(np.ascontiguousarray(T[:3, :3])).coeffs().tolist()
    tx, ty, tz = T[:3, 3].tolist()
    return FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                          translation=Vector3(x=tx, y=ty, z=tz),
                          rotation=Quaternion(x=x, y=y, z=z, w=w))


def pose_transform(parent, child, position, orientation_xyzw, stamp):
    """A foxglove ``FrameTransform`` of a pose given as position (x, y, z), m, and a
    quaternion (x, y, z, w), e.g. ``/odom``'s pose of ``base_link`` in ``odom``.

    Raises :class:`InputError` naming the value when it is not finite or the quaternion is
    zero; the quaternion is normalised.
    """
    p = [float(v) for v in position]
    q = [float(v) for v in orientation_xyzw]
    if not all(math.isfinite(v) for v in p + q):
        raise InputError(f'pose of {child!r} in {parent!r} must be finite; got position {p}, '
                         f'orientation (x, y, z, w) {q}')
    n = math.sqrt(sum(v * v for v in q))
    if n < 1e-9:
        raise InputError(f'orientation of {child!r} in {parent!r} is the zero quaternion')
    x, y, z, w = (v / n for v in q)
    return FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                          translation=Vector3(x=p[0], y=p[1], z=p[2]),
                          rotation=Quaternion(x=x, y=y, z=z, w=w))


class LinkTransforms:
    """Parent-link -> link transforms of a fixed-base URDF robot at joint positions ``q``.

    Parameters
    ----------
    robot : RobotModel
        The robot (its pinocchio model and data; the endpoint frame is not used).

    Attributes
    ----------
    root_frame : str
        The URDF's root link (the frame everything else hangs from).
    links : list of (str, str)
        (parent link, link) of every transform, in the order :meth:`transforms` returns them.
    joint_names : tuple of str
        The robot's joints, in ``q`` order.

    Examples
    --------
    >>> from robolab_ros.robots import iiwa_urdf_path
    >>> links = LinkTransforms.from_urdf(iiwa_urdf_path())
    >>> links.root_frame, len(links.links)
    ('lbr_iiwa_link_0', 7)
    >>> q, unknown = links.positions(['lbr_iiwa_joint_1', 'gripper'], [0.5, 0.1])
    >>> q.tolist(), unknown
    ([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], ['gripper'])
    >>> parent, child, T = links.transforms(q)[0]
    >>> parent, child, T[:3, 3].round(4).tolist()
    ('lbr_iiwa_link_0', 'lbr_iiwa_link_1', [0.0, 0.0, 0.1575])
    """

    def __init__(self, robot):
        model = robot.model
        self.robot = robot
        self._pairs = []
        roots = []
        for fid, frame in enumerate(model.frames):
            if frame.type != pin.FrameType.BODY:
                continue
            parent = _parent_body(model, fid)
            if parent is None:
                roots.append(frame.name)
            else:
                self._pairs.append((parent, fid))
        if len(roots) != 1:
            raise InputError(f'the URDF must have one root link; found {roots}')
        self.root_frame = roots[0]
        self.links = [(model.frames[p].name, model.frames[c].name) for p, c in self._pairs]
        self.joint_names = tuple(robot.joint_names)
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        self._q = pin.neutral(model)
        self._last_names = None
        self._last_map = None

    @classmethod
    def from_urdf(cls, path):
        """Load the URDF file ``path`` (every revolute and prismatic joint; InputError when
        pinocchio cannot load it or it has other moving joints)."""
        return cls(RobotModel.from_urdf(path, 'universe'))

    def positions(self, names, values):
        """Joint positions ``q`` (robot order) from a JointState's ``name`` and ``position``.

        Joints the message does not name keep their last value (zero at first). Returns
        ``(q, unknown)``, ``unknown`` the message's names that are not joints of the robot
        (ignored). Raises :class:`InputError` naming the joint for a non-finite position, or
        when the lengths differ; ``q`` is then unchanged.
        """
        names = tuple(names)
        values = list(values)
        if len(values) != len(names):
            raise InputError(f'JointState has {len(names)} names and {len(values)} '
                             'positions; expected as many positions as names')
        if names != self._last_names:
            self._last_map = [(i, self._index[n]) for i, n in enumerate(names)
                              if n in self._index]
            self._unknown = [n for n in names if n not in self._index]
            self._last_names = names
        q = self._q.copy()
        for i, j in self._last_map:
            v = float(values[i])
            if not math.isfinite(v):
                raise InputError(f'position of {names[i]} is {v}; expected a finite rad or m')
            q[j] = v
        self._q = q
        return q.copy(), list(self._unknown)

    def transforms(self, q):
        """[(parent link, link, T_parent_link 4x4)] at joint positions ``q`` (robot order)."""
        model, data = self.robot.model, self.robot.data
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,) or not np.all(np.isfinite(q)):
            raise InputError(f'q must be {self.robot.nq} finite joint positions '
                             f'{list(self.joint_names)}; got {q.tolist()}')
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        return [(self.links[k][0], self.links[k][1],
                 data.oMf[p].actInv(data.oMf[c]).homogeneous)
                for k, (p, c) in enumerate(self._pairs)]

    def frame_transforms(self, q, stamp):
        """The foxglove ``FrameTransforms`` of :meth:`transforms` at ``stamp``."""
        return FrameTransforms(transforms=[frame_transform(parent, child, T, stamp)
                                           for parent, child, T in self.transforms(q)])
