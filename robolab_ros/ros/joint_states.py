"""Reading sensor_msgs/JointState in a node's own joint order: one helper for every node.

A JointState names its joints; the order of ``name`` is the publisher's. The reader maps it to
the node's ``joints`` once (again whenever the names change) and rejects, with one throttled
warning naming the field and values, a message that lacks a joint, has short position or
velocity arrays, or holds NaN/inf. Nothing here decides what a node does with a rejected
state (they all skip it and keep their last valid one).
"""

import numpy as np

from robolab_ros.ros.conversions import seconds


class JointStateReader:
    """``read(msg) -> (t, q, qd)`` in ``joints`` order, or None for a rejected message."""

    def __init__(self, joints, logger):
        self.joints = list(joints)
        self.logger = logger
        self._names = None
        self._order = None

    def read(self, msg, velocity=True):
        """Stamp (s), positions and velocities (``qd`` is None with ``velocity=False``)."""
        names = tuple(msg.name)
        if names != self._names:
            try:
                self._order = [names.index(j) for j in self.joints]
            except ValueError:
                self._names = None
                self.logger.warn(f'/joint_states names {list(names)} do not hold '
                                 f'{self.joints}', throttle_duration_sec=1.0)
                return None
            self._names = names
        try:
            q = np.asarray(msg.position, dtype=float)[self._order]
            qd = np.asarray(msg.velocity, dtype=float)[self._order] if velocity else None
        except IndexError:
            self.logger.warn(f'/joint_states has {len(msg.position)} positions and '
                             f'{len(msg.velocity)} velocities; expected {len(names)} '
                             f'{"each" if velocity else "positions"}',
                             throttle_duration_sec=1.0)
            return None
        if not (np.all(np.isfinite(q)) and (qd is None or np.all(np.isfinite(qd)))):
            self.logger.warn(f'/joint_states holds non-finite values: position {q.tolist()}'
                             + (f', velocity {qd.tolist()}' if velocity else ''),
                             throttle_duration_sec=1.0)
            return None
        return seconds(msg.header.stamp), q, qd
