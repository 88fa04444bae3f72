"""The vehicle lateral controller's loop: inputs, law choice and the stop policy per tick
(L10 10.2-10.5), without DDS (the ``vehicle_lateral_controller`` node converts and
publishes).

Per tick the vehicle is projected onto the plan twice -- its CoG (``lr`` ahead of the rear
axle: the path and preview laws' y_e, 10.2.1) and its front axle (Stanley, 10.5), each with
its own :class:`~robolab_ros.vehicle.path.PathTracker` -- and the law chosen by ``law``
gives the steering angle:

- ``stanley``: Stanley at the front axle;
- ``path``: the path controller with curvature (and sideslip) feedforward;
- ``preview``: delta = -k_ym y_m (10.17) on the lead vehicle while its position is fresh,
  else on the plan point ``preview_x_la`` ahead of the CoG (10.18);
- ``auto``: the path law while the lane is visible, the preview law on the lead vehicle
  while it is not, switched bumplessly (:class:`~robolab_ros.vehicle.lateral.
  AutoSwitchController`);
- ``lqr``: full-state feedback (10.12) on the CoG errors and their rates with the discrete
  LQR's gains and the feedforward (10.13) (:class:`~robolab_ros.vehicle.lateral.LateralLQR`);
- ``mpc``: the error model's MPC with steering and steering-rate limits, warm-started each
  tick (:class:`~robolab_ros.vehicle.lateral.LateralMPC`).

The error rates of ``lqr`` and ``mpc`` come from the odometry's twist: the CoG's lateral
speed v = v_base + lr r (base_link is the rear-axle centre) and the yaw rate r give
y_e_dot and psi_e_dot by the path-frame kinematics (10.9)-(10.10)
(:func:`~robolab_ros.vehicle.lateral.error_rates`); a driver that reports no lateral speed
(v_base = 0) leaves out the sideslip.

Speed: ``speed`` until the end of the plan is within braking distance, then
sqrt(2 decel d), and 0 once the end is reached (the vehicle stops there and stays). Odometry
older than ``odom_timeout`` commands a stop.

Odometry is continuous (REP-105: the odom frame has no discrete jumps), so
:class:`OdometryGate` refuses a state stamped before the last one taken, one whose position
jumped more than ``max_jump`` from it, or whose speed is beyond ``max_speed``, unless such
states keep coming (a clock reset, a relocalised driver): then it re-anchors on them. The
node parses (finite values, the frame, a unit quaternion), the gate judges continuity.
"""

import math
from dataclasses import dataclass
from typing import Optional

from robolab_ros.errors import InputError
from robolab_ros.vehicle.lateral import error_rates, preview_offset_from_target
from robolab_ros.vehicle.path import PathTracker
from robolab_ros.vehicle.planning import approach_speed, point_in_body

LAWS = ('stanley', 'path', 'preview', 'auto', 'lqr', 'mpc')

#: Fields of :attr:`LateralTick.diagnostics`, in order. t: sim time (s); y_e, psi_e: CoG
#: lateral (m, left +) and heading (rad) error against the plan; delta: commanded steering
#: (rad, left +); kappa: path curvature at the CoG's projection (1/m); s, distance_to_end:
#: arc length of that projection and what is left (m); speed_cmd, u: commanded and measured
#: speed (m/s); mode: MODE_CODES; y_e_front: front-axle lateral error (m); y_m: preview
#: offset used (m, NaN when none); odom_age: now - odometry stamp (s); saturated: 1 when
#: delta was clipped to max_steer.
DIAGNOSTICS_LAYOUT = ('t', 'y_e', 'psi_e', 'delta', 'kappa', 's', 'distance_to_end',
                      'speed_cmd', 'u', 'mode', 'y_e_front', 'y_m', 'odom_age', 'saturated')
MODE_CODES = {'stanley': 0, 'path': 1, 'preview': 2, 'hold': 3, 'stopped': 4, 'lqr': 5,
              'mpc': 6}


@dataclass
class LateralTick:
    """One tick's outcome: the command, and what the node reports."""

    speed: float                       # commanded speed, m/s
    delta: float                       # commanded steering angle, rad
    mode: str = 'hold'                 # a key of MODE_CODES
    diagnostics: Optional[tuple] = None  # DIAGNOSTICS_LAYOUT values, None without a plan
    reached_end: Optional[str] = None  # set on the tick the end is reached: what happened
    odom_age: Optional[float] = None   # set when the odometry is stale (a stop)


class OdometryGate:
    """REP-105 continuity for the odometry a controller acts on, without ROS.

    :meth:`check` ``(t, x, y, u)`` returns quietly for a state to take and raises
    :class:`InputError` naming the field for one to refuse: stamped before the last state
    taken, its position farther from it than ``max_jump`` m plus ``max_speed`` m/s times the
    time between them, or ``|u|`` above ``max_speed`` m/s. A refused state that is
    continuous with the refused states before it (by the same rule) extends their run; once
    :attr:`RUN` of them have come with no state taken in between, the gate re-anchors on
    them: the clock was reset, the driver relocalised, or the last state taken was itself
    the bad one (a future stamp). A stray bad state among good ones never gets that far.
    """

    RUN = 10

    def __init__(self, max_jump=0.5, max_speed=50.0):
        self.max_jump, self.max_speed = max_jump, max_speed
        self.last = None          # (t, x, y) of the last state taken
        self._run = []            # consecutive refused states, continuous with each other

    def check(self, t, x, y, u):
        if abs(u) > self.max_speed:
            raise InputError(f'twist.linear.x = {u:.6g} m/s is beyond {self.max_speed:g} m/s')
        if self.last is None:
            self.last = (t, x, y)
            return
        reason = self._discontinuity(self.last, t, x, y)
        if reason is None:
            self.last, self._run = (t, x, y), []
            return
        run = self._run
        if run and self._discontinuity(run[-1], t, x, y) is not None:
            run.clear()
        run.append((t, x, y))
        if len(run) >= self.RUN:
            self.last, self._run = (t, x, y), []
            return
        raise InputError(reason)

    def _discontinuity(self, last, t, x, y):
        t0, x0, y0 = last
        if t < t0:
            return f'header.stamp {t:.6f} s is {t0 - t:.6f} s before the last /odom taken'
        jump, bound = math.hypot(x - x0, y - y0), self.max_jump + self.max_speed * (t - t0)
        if jump > bound:
            return (f'pose.position ({x:.6g}, {y:.6g}) m is {jump:.6g} m from the last /odom '
                    f'taken {t - t0:.3f} s before (at most {bound:.3g} m)')
        return None


class LateralLoop:
    """State and policy of the lateral controller (the module docstring).

    ``stanley``, ``path_law``, ``preview`` and ``switch`` are the laws of
    :mod:`robolab_ros.vehicle.lateral`, built from the node's parameters, and so are ``lqr``
    (a LateralLQR) and ``mpc`` (a LateralMPC), needed only by their laws; the other keyword
    arguments are the node's parameters of the same names (m, s, m/s, m/s^2).
    """

    def __init__(self, law, stanley, path_law, preview, switch, *, lr, speed, decel,
                 preview_x_la, lead_timeout, lane_timeout, odom_timeout, search_ahead,
                 end_tolerance, lqr=None, mpc=None):
        if law not in LAWS:
            raise ValueError(f'law {law!r}; expected one of {LAWS}')
        if (law == 'lqr' and lqr is None) or (law == 'mpc' and mpc is None):
            raise ValueError(f'law {law!r} needs its controller object; got None')
        self.law = law
        self.lqr, self.mpc = lqr, mpc
        self.stanley, self.path_law, self.preview, self.switch = (stanley, path_law, preview,
                                                                  switch)
        self.lr, self.speed, self.decel = lr, speed, decel
        self.preview_x_la = preview_x_la
        self.lead_timeout, self.lane_timeout = lead_timeout, lane_timeout
        self.odom_timeout = odom_timeout
        self.search_ahead, self.end_tolerance = search_ahead, end_tolerance
        self.path = self.tracker = self.front_tracker = None
        self.odom = None            # (t, x, y, psi, u, v, r)
        self.gate = OdometryGate()
        self.lead = None            # (t, x, y) in base_link
        self.lane_false_at = None   # time of the last "lane not visible"
        self.finished = False

    # -- inputs ----------------------------------------------------------------------------
    def set_path(self, path):
        """A new plan (:class:`~robolab_ros.vehicle.path.Path`): both projections search
        it globally on the next tick (the vehicle may start anywhere), the switch starts on
        the path law, and a finished run starts again."""
        self.path = path
        self.tracker = PathTracker(path, self.search_ahead, self.end_tolerance)
        self.front_tracker = PathTracker(path, self.search_ahead, self.end_tolerance)
        self.tracker.reset(None)
        self.front_tracker.reset(None)
        self.switch.reset()
        self.finished = False

    def set_odometry(self, t, x, y, psi, u, v=0.0, r=0.0):
        """Rear-axle pose (m, m, rad), forward and lateral speed (m/s) and yaw rate (rad/s),
        stamped t s. Raises :class:`InputError` for a state :attr:`gate` refuses (the last
        one taken stays)."""
        self.gate.check(t, x, y, u)
        self.odom = (t, x, y, psi, u, v, r)

    def set_lead(self, t, x, y):
        """The lead vehicle's position in base_link (m), stamped t s."""
        self.lead = (t, x, y)

    def lane_not_visible(self, t):
        """The camera reported the lane hidden at time t s."""
        self.lane_false_at = t

    @property
    def ready(self):
        return self.odom is not None and self.path is not None

    # -- the tick --------------------------------------------------------------------------
    def update(self, now, dt):
        """One control tick at time ``now`` s, ``dt`` s after the last; None until odometry
        and a plan have come."""
        if not self.ready:
            return None
        t_odom, x, y, psi, u, v, r = self.odom
        odom_age = now - t_odom
        if odom_age > self.odom_timeout:
            return LateralTick(0.0, 0.0, odom_age=odom_age)
        c, s = math.cos(psi), math.sin(psi)
        xc, yc = x + self.lr * c, y + self.lr * s
        proj = self.tracker.update(xc, yc, psi)
        front = self.front_tracker.update(*self.stanley.front_axle(x, y, psi), psi)
        lead_ym = None
        if self.lead is not None and now - self.lead[0] <= self.lead_timeout:
            lead_ym = preview_offset_from_target(self.lead[2])
        y_m = lead_ym
        if self.law == 'stanley':
            cmd = self.stanley.update(front.y_e, front.psi_e, u, dt)
        elif self.law == 'path':
            cmd = self.path_law.update(proj.y_e, proj.psi_e, proj.curvature, u, dt)
        elif self.law in ('lqr', 'mpc'):
            y_e_dot, psi_e_dot = error_rates(v + self.lr * r, r, u, proj.psi_e,
                                             proj.curvature, proj.y_e)   # (10.9)-(10.10)
            law = self.lqr if self.law == 'lqr' else self.mpc
            cmd = law.update(proj.y_e, y_e_dot, proj.psi_e, psi_e_dot, proj.curvature, u, dt)
        elif self.law == 'preview':
            if y_m is None:
                px, py, _, _ = self.tracker.point_ahead(self.preview_x_la)
                y_m = preview_offset_from_target(point_in_body((xc, yc, psi), (px, py))[1])
            cmd = self.preview.update(y_m, dt)
        else:
            lane = self.lane_false_at is None or now - self.lane_false_at > self.lane_timeout
            errors = (proj.y_e, proj.psi_e, proj.curvature) if lane else None
            cmd = self.switch.update(dt, u, path_errors=errors, y_m=lead_ym)
        reached = None
        if proj.at_end and not self.finished:
            self.finished = True
            reached = (f'reached the end of /plan ({proj.distance_to_end:.3f} m to go, '
                       f'{proj.distance_past_end:.3f} m past): stopping')
        v = 0.0 if self.finished else approach_speed(self.speed, self.decel,
                                                      proj.distance_to_end)
        mode = 'stopped' if self.finished else cmd.mode
        diag = (now, proj.y_e, proj.psi_e, cmd.delta, proj.curvature, proj.s,
                proj.distance_to_end, v, u, MODE_CODES[mode], front.y_e,
                math.nan if y_m is None else y_m, odom_age, float(cmd.saturated))
        return LateralTick(v, cmd.delta, mode, tuple(float(d) for d in diag), reached)
