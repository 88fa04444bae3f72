"""Reading sensor_msgs/JointState in a node's own joint order: one helper for every node.

A JointState names its joints; the order of ``name`` is the publisher's. The reader maps it to
the node's ``joints`` once (again whenever the names change) and rejects, with one throttled
warning naming the field and values, a message that lacks a joint, has short position or
velocity arrays, or holds NaN/inf. Nothing here decides what a node does with a rejected
state (they all skip it and keep their last valid one).
"""

import numpy as np

from robolab_ros.ros.cdr import JointStateBytes


class JointStateReader:
    """``read(msg) -> (t, q, qd)`` in ``joints`` order, or None for a rejected message;
    ``read_raw(raw)`` the same from the message's CDR bytes (a ``raw=True`` subscription,
    :mod:`robolab_ros.ros.cdr`), what the 500 Hz controllers use."""

    def __init__(self, joints, logger):
        self.joints = list(joints)
        self.logger = logger
        self._names = None
        self._order = None
        self._bytes = JointStateBytes()

    def read(self, msg, velocity=True, effort=False):
        """Stamp (s), positions and velocities (``qd`` is None with ``velocity=False``); with
        ``effort=True`` the efforts as a fourth item (None when the message has none)."""
        stamp = msg.header.stamp
        return self._checked(stamp.sec, stamp.nanosec, tuple(msg.name), msg.position,
                             msg.velocity, msg.effort, velocity, effort)

    def read_raw(self, raw, velocity=True, effort=False):
        """:meth:`read` of the bytes of a JointState."""
        return self._checked(*self._bytes.read(raw), velocity, effort)

    def _checked(self, sec, nanosec, names, position, velocity_, effort_, velocity, effort):
        if names != self._names:
            try:
                self._order = np.array([names.index(j) for j in self.joints], dtype=np.intp)
            except ValueError:
                self._names = None
                self.logger.warn(f'/joint_states names {list(names)} do not hold '
                                 f'{self.joints}', throttle_duration_sec=1.0)
                return None
            self._names = names
        try:
            q = np.asarray(position, dtype=float)[self._order]
            qd = np.asarray(velocity_, dtype=float)[self._order] if velocity else None
        except IndexError:
            self.logger.warn(f'/joint_states has {len(position)} positions and '
                             f'{len(velocity_)} velocities; expected {len(names)} '
                             f'{"each" if velocity else "positions"}',
                             throttle_duration_sec=1.0)
            return None
        if not (np.isfinite(q).all() and (qd is None or np.isfinite(qd).all())):
            self.logger.warn(f'/joint_states holds non-finite values: position {q.tolist()}'
                             + (f', velocity {qd.tolist()}' if velocity else ''),
                             throttle_duration_sec=1.0)
            return None
        t = sec + nanosec * 1e-9
        if not effort:
            return t, q, qd
        tau = np.asarray(effort_, dtype=float)
        tau = tau[self._order] if len(tau) == len(names) else None
        return t, q, qd, tau
