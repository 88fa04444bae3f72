"""When a new plan takes over from the motion in progress: the trajectory generator's policy
on the graph clock, without DDS (the ``trajectory_generator`` node converts and publishes).

A path arrives (:meth:`HandOver.request`); it is planned from the commanded state
``lead`` s after the newest joint state, so the controller -- which lets a trajectory stamped
in the future wait for its stamp -- switches exactly where the old and new motions agree. The
plan is handed over on the next joint state if its start is still at least ``margin`` ahead
of the graph clock; if planning took longer, it is planned again with twice the lead, up to
``max_attempts`` times, and then dropped (the present motion goes on). A handed-over plan is
sent again every ``resend_period`` s of graph time until shortly before its start: a matched
subscription is no proof that the controllers have matched (a bag recorder counts too), and
a copy that arrives before the start replaces the waiting trajectory with itself.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from robolab_ros.errors import InputError
from robolab_ros.trajectories.planning import PlanRejected, joint_path_waypoints

MAX_ATTEMPTS = 4
# s: the joint states that queued while planning lag the graph clock by up to this much
QUEUE_MARGIN_S = 0.03
RESEND_PERIOD_S = 0.05  # s of graph time between copies of a trajectory before its start


@dataclass
class JointPath:
    """Untimed joint waypoints: ``names`` (a subset of the joints) and rows of positions;
    ``through``: passed without stopping (a via path). Build it with :meth:`checked`."""

    names: list
    rows: object
    through: bool = False

    @classmethod
    def checked(cls, names, rows, joints, through=False):
        """Raises PlanRejected naming the field: names not distinct joints of ``joints``,
        no rows, or a row that is not one finite position per name."""
        names = list(names)
        unknown = [x for x in names if x not in joints]
        if not names or unknown or len(set(names)) != len(names):
            raise PlanRejected(f'joint_names {names}: expected distinct names from '
                               f'{list(joints)}')
        if not len(rows):
            raise PlanRejected('joint path has no points')
        out = []
        for i, row in enumerate(rows):
            pos = np.asarray(row, dtype=float).reshape(-1)
            if pos.size != len(names) or not np.all(np.isfinite(pos)):
                raise PlanRejected(f'points[{i}].positions {pos.tolist()}: expected '
                                   f'{len(names)} finite values')
            out.append(pos)
        return cls(names, np.array(out), through)


@dataclass
class PosePath:
    """Endpoint poses (4x4, base frame) to reach by straight lines, one after another."""

    poses: list


@dataclass
class Step:
    """What the node does after one call: publish a new plan, send the last one again, or
    log why a path was rejected, dropped, or is waiting for a subscriber."""

    publish: object = None             # a trajectories.generation.Plan
    resend: bool = False
    rejected: Optional[str] = None
    dropped: Optional[str] = None
    waiting: bool = False


class HandOver:
    """The plan / hand-over / retry / resend policy of the module docstring.

    Parameters
    ----------
    generator : robolab_ros.trajectories.generation.TrajectoryGenerator
    joints : list of str
        The generator's joint order (a :class:`JointPath` may name a subset).
    lead_time : float
        s between the newest joint state and a plan's start.
    """

    def __init__(self, generator, joints, lead_time, margin=QUEUE_MARGIN_S,
                 max_attempts=MAX_ATTEMPTS, resend_period=RESEND_PERIOD_S):
        self.gen = generator
        self.joints = list(joints)
        self.lead_time = float(lead_time)
        self.margin = float(margin)
        self.max_attempts = int(max_attempts)
        self.resend_period = float(resend_period)
        self.t = None            # newest joint-state stamp, s
        self.q = None            # newest measured position
        self.path = None         # the latest path, until it is handed over or given up
        self.plan = None         # planned, waiting for the hand-over check
        self.sent = None         # (t_start, t_sent) of the plan being resent
        self.lead = self.lead_time
        self.attempts = 0
        self.current = True      # False from stale() until the next observed state

    @property
    def busy(self):
        """True while a path is handled or a plan resent (the node then watches the state)."""
        return (self.t is None or self.path is not None or self.plan is not None
                or self.sent is not None)

    def status(self):
        if self.path is not None or self.plan is not None:
            return 'planning a path'
        if self.sent is not None:
            return 'sending a trajectory until it starts'
        return 'idle'

    def request(self, path, subscribed=True):
        """A new path (:class:`JointPath` or :class:`PosePath`); replaces one not yet handed
        over. ``subscribed``: whether the controllers' trajectory topic has a subscriber."""
        self.path, self.plan = path, None
        self.lead, self.attempts = self.lead_time, 0
        return self._try_plan(subscribed)

    def observe(self, t, q):
        """Take the newest joint state (stamp s, positions) without acting on it."""
        if self.t is None:
            self.gen.start_state(t, q)   # the rest position
        self.t, self.q = t, q
        self.current = True

    def stale(self):
        """The newest state known is old (the node stopped watching the state between
        paths): a path waits for the next observed state before it is planned, so no plan
        starts at an old stamp's time."""
        self.current = False

    def state(self, t, q, subscribed=True):
        """The newest joint state (stamp s, positions): hand over, plan, or resend."""
        self.observe(t, q)
        step = Step(resend=self._resend_due())
        if self.plan is not None:
            self._hand_over(step, subscribed)
        elif self.path is not None:
            self._merge(step, self._try_plan(subscribed))
        return step

    @staticmethod
    def _merge(step, other):
        for name in ('publish', 'rejected', 'dropped', 'waiting'):
            if getattr(other, name):
                setattr(step, name, getattr(other, name))

    def _try_plan(self, subscribed):
        if self.t is None or not self.current:
            return Step()                # planned on the next joint state
        if not subscribed:
            return Step(waiting=True)
        t_start = self.t + self.lead
        try:
            if isinstance(self.path, JointPath):
                q_cmd = self.gen.start_state(t_start, self.q, self.t)[0]
                waypoints = joint_path_waypoints(self.path.names, self.path.rows, self.joints,
                                                 q_cmd)
                plan = self.gen.plan_joints(t_start, self.q, waypoints, self.t,
                                            through=self.path.through)
            else:
                plan = self.gen.plan_poses(t_start, self.q, self.path.poses, self.t)
        except (PlanRejected, InputError) as exc:
            self.path = None
            return Step(rejected=str(exc))
        self.plan = plan
        return Step()

    def _hand_over(self, step, subscribed):
        plan, self.plan = self.plan, None
        if self.t + self.margin < plan.t_start:
            self.gen.accept(plan)
            self.path = None
            self.sent = (plan.t_start, self.t)
            step.publish = plan
            step.resend = False
            return
        self.attempts += 1
        if self.attempts >= self.max_attempts:
            self.path = None
            step.dropped = (f'planning took longer than {self.lead:.3f} s {self.attempts} '
                            'times')
            return
        self.lead *= 2.0
        self._merge(step, self._try_plan(subscribed))

    def _resend_due(self):
        if self.sent is None:
            return False
        t_start, t_sent = self.sent
        if self.t >= t_start - self.resend_period:
            self.sent = None
            return False
        if self.t - t_sent >= self.resend_period:
            self.sent = (t_start, self.t)
            return True
        return False
