"""vehicle_lateral_controller: steers the vehicle along ``/plan`` (L10 10.2, 10.4).

At ``control_rate`` (a timer on the node clock: sim time in a simulated graph) it projects
the vehicle onto ``/plan`` with :class:`~robolab_ros.vehicle.path.PathTracker` (a nearest-
point search that never jumps backwards and handles the path's end), runs the law chosen by
``law`` and publishes the ``/bicycle_steering_controller/reference`` (TwistStamped:
``linear.x`` speed, ``angular.z`` = u tan(delta) / L) and its diagnostics.

Reference points. ``/odom`` gives the pose of base_link, the rear-axle centre. The path and
preview laws use the CoG, ``lr`` ahead of it (the notes' y_e, 10.2.1); Stanley uses the front
axle, ``wheelbase`` ahead, with its own tracker (10.5).

Laws (``law``):

- ``stanley``: delta = -psi_e - atan(k y_e / (k_soft + u)) at the front axle (10.5,
  corrected);
- ``path``: delta = -k_y (y_e + x_la psi_e) + delta_ff, with the curvature feedforward
  (L + K_us u^2 / g) kappa and (``sideslip_feedforward``) the sideslip term (10.13)-(10.16);
- ``preview``: delta = -k_ym y_m (10.17), y_m the lateral offset of the lead vehicle
  (``/lead_vehicle``, in base_link) when it is fresh, else of the path point ``preview_x_la``
  ahead of the CoG;
- ``auto``: the path law while the lane is visible (``/lane_visible`` not false), the
  preview law on the lead vehicle while it is not, switched bumplessly with hysteresis
  (10.4.1, :class:`~robolab_ros.vehicle.lateral.AutoSwitchController`);
- ``lqr``: delta = -K(u) x + delta_ff (10.11)-(10.13) on x = (y_e, y_e_dot, psi_e,
  psi_e_dot), K the discrete LQR of the error model (10.6)-(10.10) sampled at
  ``control_rate``, weights ``lqr_q``, ``lqr_r``, scheduled over ``model_speeds``;
- ``mpc``: the error model's MPC over ``mpc_horizon`` ticks with the hard limits
  ``max_steer`` and ``mpc_max_steer_rate``, weights ``mpc_q``, ``mpc_r``, ``mpc_r_rate``,
  warm-started each tick.

The vehicle model of ``lqr`` and ``mpc`` is the racecar preset with ``wheelbase``, ``lr``,
``max_steer`` and the front cornering stiffness that gives it ``k_us`` (9.54), so the model
and the feedforward share one K_us. The gains and QPs are made at start (read-only
parameters).

Speed: ``speed`` until the end comes within braking distance, then sqrt(2 decel d) (d the
distance of the CoG to the end), 0 once the end is reached: the vehicle stops there.
Without fresh ``/odom`` (``odom_timeout``) it commands a stop.

A ``/plan`` in another frame than ``/odom``'s, with a non-finite point or an orientation that
is not a unit quaternion (its heading would be meaningless) is rejected with one line
(repeated: one a second) and the last plan stays. So is an ``/odom`` with a non-finite value,
another ``header.frame_id`` than the first one's, a ``child_frame_id`` other than
base_link, a non-unit orientation, or one the loop's REP-105 continuity gate refuses
(stamped before the last one taken, a position jump, a speed beyond 50 m/s; a run of them
re-anchors it: :class:`~robolab_ros.vehicle.lateral_loop.OdometryGate`): the last odometry
stays.

Diagnostics, every tick: ``/vehicle_lateral_controller/diagnostics`` (std_msgs/
Float64MultiArray, the layout of :data:`DIAGNOSTICS_LAYOUT`, also in ``layout.dim[0].label``)
and ``/vehicle_lateral_controller/mode`` (std_msgs/String: the active law, ``hold`` or
``stopped``).
"""

import dataclasses
import math
import sys

from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import (Bool, Float64MultiArray, MultiArrayDimension, MultiArrayLayout,
                          String)

from robolab_ros.errors import InputError
from robolab_ros.ros.params import (Param, declare_all, finite_list, non_negative, one_of,
                                    positive)
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import OK, WARN, NodeDiagnostics
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.qos import PLAN_QOS
from robolab_ros.ros.topics import (BICYCLE_REFERENCE, LANE_VISIBLE, LATERAL_DIAGNOSTICS,
                                    LATERAL_MODE, LEAD_VEHICLE, ODOM, PLAN)
from robolab_ros.vehicle.bicycle import (RACECAR, front_stiffness_for_understeer,
                                         yaw_rate_from_steer)
from robolab_ros.vehicle.lateral import (AutoSwitchController, LateralLQR, LateralLQRParams,
                                         LateralMPC, LateralMPCParams, PathController,
                                         PathControllerParams, PreviewController,
                                         PreviewParams, Stanley, StanleyParams, SwitchParams)
from robolab_ros.vehicle.lateral_loop import DIAGNOSTICS_LAYOUT, LAWS, LateralLoop
from robolab_ros.vehicle.planning import path_from_poses

def _weights(v):
    return None if finite_list(4)(v) is None and min(v) >= 0 else '4 finite weights >= 0'


def _horizon(v):
    return None if 1 <= v <= 200 else 'an integer in 1..200'


def _speeds(v):
    ok = finite_list()(v) is None and len(v) >= 1 and v[0] > 0 and \
        all(b > a for a, b in zip(v, v[1:]))
    return None if ok else 'a non-empty increasing list of speeds > 0'


PARAMETERS = {
    'law': Param('path', 'lateral control law', one_of(*LAWS)),
    'control_rate': Param(50.0, 'control ticks per second of sim time, Hz', positive),
    'speed': Param(2.0, 'cruise speed, m/s', positive, live=True),
    'decel': Param(1.0, 'deceleration for the stop at the end of /plan, m/s^2', positive,
                   live=True),
    'end_tolerance': Param(0.02, 'distance to the end at which the vehicle counts as arrived, m',
                           non_negative, live=True),
    'wheelbase': Param(RACECAR.L, 'L, rear axle to front axle, m', positive),
    'lr': Param(RACECAR.lr, 'rear axle to CoG, m', positive),
    'max_steer': Param(RACECAR.max_steer, 'steering limit, rad', positive),
    'stanley_k': Param(2.5, 'Stanley cross-track gain k, 1/s', positive, live=True),
    'stanley_k_soft': Param(1.0, 'Stanley softening speed, m/s', positive, live=True),
    'path_k_y': Param(1.0, 'path controller lateral gain k_y, rad/m', positive, live=True),
    'path_x_la': Param(0.5, 'path controller look-ahead x_la, m (k_psi = k_y x_la)',
                       non_negative, live=True),
    'k_us': Param(RACECAR.K_us, 'understeer gradient K_us of the feedforward (10.14) and of '
                  "the 'lqr'/'mpc' model, rad (identified by tools/identify_kus.py)",
                  lambda v: None if math.isfinite(v) else 'a finite number', live=True),
    'sideslip_feedforward': Param(True, 'add the sideslip term -k_psi beta_ss of (10.13)',
                                  live=True),
    'preview_k_ym': Param(0.5, 'preview gain k_ym, rad/m', positive, live=True),
    'preview_x_la': Param(1.0, "look-ahead of law 'preview' without a lead vehicle, m",
                          positive, live=True),
    'switch_t_return': Param(0.5, "'auto': lane visible this long before returning to path "
                             'control, s', non_negative, live=True),
    'switch_t_blend': Param(0.5, "'auto': bumpless-transfer fade time, s", non_negative,
                            live=True),
    'lead_timeout': Param(0.3, '/lead_vehicle older than this is not used, s', positive,
                          live=True),
    'lane_timeout': Param(0.3, 'a /lane_visible false holds this long, s', positive, live=True),
    'odom_timeout': Param(0.5, '/odom older than this: command a stop, s', positive, live=True),
    'search_ahead': Param(1.0, 'projection search window per tick, m (> distance per tick)',
                          positive, live=True),
    'lqr_q': Param([4.0, 0.0, 1.0, 0.0], "'lqr': diagonal weights on (y_e, y_e_dot, psi_e, "
                   'psi_e_dot), 1/m^2, s^2/m^2, 1/rad^2, s^2/rad^2', _weights),
    'lqr_r': Param(1.0, "'lqr': steering weight, 1/rad^2", positive),
    'mpc_q': Param([4.0, 0.0, 1.0, 0.0], "'mpc': diagonal weights on the deviation of (y_e, "
                   'y_e_dot, psi_e, psi_e_dot) from the steady state of the curve', _weights),
    'mpc_r': Param(1.0, "'mpc': weight on the steering's deviation from its steady state, "
                   '1/rad^2', positive),
    'mpc_r_rate': Param(1.0, "'mpc': weight on the steering change per tick, 1/rad^2",
                        positive),
    'mpc_horizon': Param(25, "'mpc': prediction horizon, ticks (1..200)", _horizon),
    'mpc_max_steer_rate': Param(2.0, "'mpc': steering-rate limit, rad/s (a hard constraint)",
                                positive),
    'model_speeds': Param([0.5, 1.0, 1.5, 2.0, 2.5, 3.0], "'lqr'/'mpc': increasing speeds, "
                          'm/s, at which the error model is sampled (gains interpolated, the '
                          'nearest QP used)', _speeds),
}


#: LateralLoop attributes that are parameters of the same name (live: from the next tick;
#: search_ahead and end_tolerance from the next /plan, when the trackers are made)
_LOOP_PARAMETERS = ('speed', 'decel', 'preview_x_la', 'lead_timeout', 'lane_timeout',
                    'odom_timeout', 'search_ahead', 'end_tolerance')


def check_parameters(p):
    """The cross-checks of the parameters, at start and on every live change."""
    if not p.lr < p.wheelbase:
        raise InputError(f"parameter 'lr' = {p.lr} m must be < 'wheelbase' = "
                         f'{p.wheelbase} m')
    per_tick = p.speed / p.control_rate
    if not p.search_ahead > per_tick:
        raise InputError(f"parameter 'search_ahead' = {p.search_ahead} m must exceed the "
                         f'distance per tick speed / control_rate = {per_tick:.3f} m')


def model_vehicle(p):
    """The racecar preset with the parameters' geometry, steering limit and K_us (its front
    cornering stiffness from (9.54)): the model of the 'lqr' and 'mpc' laws."""
    vehicle = dataclasses.replace(RACECAR, lf=p.wheelbase - p.lr, lr=p.lr,
                                  max_steer=p.max_steer)
    return dataclasses.replace(vehicle,
                               c_alpha_f=front_stiffness_for_understeer(vehicle, p.k_us))


def model_laws(p):
    """(LateralLQR or None, LateralMPC or None): the law ``p.law`` needs, made now (gains
    and QPs at start); their validation raises InputError."""
    dt, speeds = 1.0 / p.control_rate, tuple(p.model_speeds)
    if p.law == 'lqr':
        return LateralLQR(model_vehicle(p), LateralLQRParams(
            q=tuple(p.lqr_q), r=p.lqr_r, speeds=speeds, max_steer=p.max_steer, dt=dt)), None
    if p.law == 'mpc':
        return None, LateralMPC(model_vehicle(p), LateralMPCParams(
            q=tuple(p.mpc_q), r=p.mpc_r, r_rate=p.mpc_r_rate, horizon=p.mpc_horizon, dt=dt,
            max_steer=p.max_steer, max_steer_rate=p.mpc_max_steer_rate, speeds=speeds))
    return None, None


def law_params(p):
    """(StanleyParams, PathControllerParams, PreviewParams, SwitchParams) of the parameters;
    their own validation raises InputError."""
    vehicle = dataclasses.replace(RACECAR, lf=p.wheelbase - p.lr, lr=p.lr,
                                  max_steer=p.max_steer)
    path_params = dataclasses.replace(
        PathControllerParams.from_vehicle(vehicle, p.path_k_y, p.path_x_la,
                                          sideslip_feedforward=p.sideslip_feedforward),
        k_us=p.k_us)
    return (StanleyParams(p.stanley_k, p.stanley_k_soft, p.wheelbase, p.max_steer),
            path_params, PreviewParams(p.preview_k_ym, p.preview_x_la, p.max_steer),
            SwitchParams(p.switch_t_return, p.switch_t_blend, p.max_steer))


class VehicleLateralController(Node):
    def __init__(self):
        super().__init__('vehicle_lateral_controller')
        p = self.p = declare_all(self, PARAMETERS, apply=self._apply)
        check_parameters(p)
        stanley_params, path_params, preview_params, switch_params = law_params(p)
        stanley = Stanley(stanley_params)
        path_law = PathController(path_params)
        preview = PreviewController(preview_params)
        switch = AutoSwitchController(path_law, preview, switch_params)
        lqr, mpc = model_laws(p)
        self.loop = LateralLoop(p.law, stanley, path_law, preview, switch, lr=p.lr, lqr=lqr,
                                mpc=mpc, **{name: getattr(p, name) for name in _LOOP_PARAMETERS})
        self.last_tick = None
        self.waiting_logged = False
        self.rejections = KindThrottle()   # the same rejection repeated: one line a second
        self.odom_frame = 'odom'           # /plan is in the frame of /odom (INTERFACES.md)

        self.ref_pub = self.create_publisher(
            TwistStamped, BICYCLE_REFERENCE,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.diag_pub = self.create_publisher(Float64MultiArray, LATERAL_DIAGNOSTICS, 10)
        self.mode_pub = self.create_publisher(String, LATERAL_MODE, 10)
        # only the latest state matters: keep one, so a controller starved of CPU on a loaded
        # machine works on fresh odometry instead of a growing backlog (reliable, as published)
        latest = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Odometry, ODOM, self._on_odom, latest)
        self.create_subscription(PathMsg, PLAN, self._on_plan, PLAN_QOS)
        self.create_subscription(PointStamped, LEAD_VEHICLE, self._on_lead, latest)
        self.create_subscription(Bool, LANE_VISIBLE, self._on_lane, 10)
        self.create_timer(1.0 / p.control_rate, self._tick)
        self.diag = NodeDiagnostics(self, report=self._report)
        self.get_logger().info(f"law {p.law!r} at {p.control_rate} Hz, {p.speed} m/s")

    def _apply(self, new, changes):
        """Live tuning (ros/params.py): the start checks, new parameters of the laws
        (stateless, so nothing to carry over; the auto switch keeps its mode, timers and
        blend), the loop's speed and timeouts; from the next tick on. A new ``k_us`` remakes
        the 'lqr'/'mpc' law on the new model (the MPC keeps its last steering angle)."""
        check_parameters(new)
        stanley, path, preview, switch = law_params(new)
        loop = self.loop
        if 'k_us' in changes and new.law in ('lqr', 'mpc'):
            lqr, mpc = model_laws(new)
            if mpc is not None:
                mpc.delta_prev = loop.mpc.delta_prev
            loop.lqr, loop.mpc = lqr, mpc
        loop.stanley.params, loop.path_law.params = stanley, path
        loop.preview.params, loop.switch.params = preview, switch
        for name in _LOOP_PARAMETERS:
            setattr(loop, name, getattr(new, name))

    def _report(self):
        if self.loop.odom is None:
            return WARN, 'no /odom yet', {}
        if self.loop.path is None:
            return WARN, 'no /plan yet', {}
        return OK, 'finished the path' if self.loop.finished else f'law {self.p.law}', {}

    # -- inputs ----------------------------------------------------------------------------
    def _on_odom(self, msg):
        pose, tw = msg.pose.pose, msg.twist.twist
        q = pose.orientation
        values = (pose.position.x, pose.position.y, q.x, q.y, q.z, q.w, tw.linear.x,
                  tw.linear.y, tw.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'dropped /odom: non-finite pose/twist {values}',
                                   throttle_duration_sec=1.0)
            return
        try:
            frame, child = msg.header.frame_id, msg.child_frame_id
            if self.loop.odom is not None and frame not in ('', self.odom_frame):
                raise InputError(f'header.frame_id {frame!r}; expected {self.odom_frame!r}')
            if child not in ('', 'base_link'):
                raise InputError(f"child_frame_id {child!r}; expected 'base_link'")
            conversions.unit_quaternion((q.w, q.x, q.y, q.z), 'pose.orientation')
            self.loop.set_odometry(conversions.seconds(msg.header.stamp), pose.position.x,
                                   pose.position.y, conversions.yaw(q), tw.linear.x,
                                   tw.linear.y, tw.angular.z)
        except InputError as exc:   # the last odometry taken stays; one line a second a kind
            self.diag.add('dropped /odom')
            self.rejections(self.get_logger().warn, f'dropped /odom: {exc}', kind='/odom')
            return
        self.odom_frame = frame or self.odom_frame

    def _on_plan(self, msg):
        try:
            frame = msg.header.frame_id
            if frame not in ('', self.odom_frame):
                raise InputError(f'header.frame_id {frame!r}; expected {self.odom_frame!r} '
                                 '(the frame of /odom)')
            path = path_from_poses(*conversions.path_arrays(msg, checked=True))
        except InputError as exc:
            self.rejections(self.get_logger().error, f'rejected /plan ({len(msg.poses)} '
                            f'poses): {exc}; keeping the last plan', kind='/plan')
            return
        self.loop.set_path(path)
        self.get_logger().info(f'new /plan: {len(msg.poses)} poses, {path.length:.2f} m')

    def _on_lead(self, msg):
        x, y = msg.point.x, msg.point.y
        if not (math.isfinite(x) and math.isfinite(y)):
            self.get_logger().warn(f'dropped /lead_vehicle: non-finite point ({x}, {y})',
                                   throttle_duration_sec=1.0)
            return
        if msg.header.frame_id not in ('', 'base_link'):
            self.get_logger().warn(f"dropped /lead_vehicle: frame {msg.header.frame_id!r}; "
                                   f"expected 'base_link'", throttle_duration_sec=1.0)
            return
        self.loop.set_lead(conversions.seconds(msg.header.stamp), x, y)

    def _on_lane(self, msg):
        if not msg.data:
            self.loop.lane_not_visible(self.get_clock().now().nanoseconds * 1e-9)

    # -- control ---------------------------------------------------------------------------
    def _tick(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        dt = 1.0 / self.p.control_rate if self.last_tick is None else now - self.last_tick
        if dt <= 0:
            if dt < 0:
                # the clock went back (a /clock stamped in the future before, a restarted
                # sim): tick on from the new time instead of waiting until it passes the old
                self.last_tick = now
            return
        self.last_tick = now
        tick = self.loop.update(now, dt)
        if tick is None:
            if not self.waiting_logged:
                self.get_logger().info('waiting for /odom and /plan')
                self.waiting_logged = True
            return
        if tick.odom_age is not None:
            self.get_logger().warn(f'/odom is {tick.odom_age:.2f} s old: commanding a stop',
                                   throttle_duration_sec=1.0)
        if tick.reached_end:
            self.get_logger().info(tick.reached_end)
        self._publish(tick.speed, tick.delta)
        if tick.diagnostics is not None:
            self.diag_pub.publish(Float64MultiArray(layout=_LAYOUT,
                                                    data=list(tick.diagnostics)))
            self.mode_pub.publish(String(data=tick.mode))

    def _publish(self, v, delta):
        msg = TwistStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'base_link'
        msg.twist.linear.x = float(v)
        msg.twist.angular.z = float(yaw_rate_from_steer(delta, v, self.p.wheelbase))
        self.ref_pub.publish(msg)


_LAYOUT = MultiArrayLayout(dim=[MultiArrayDimension(
    label=','.join(DIAGNOSTICS_LAYOUT), size=len(DIAGNOSTICS_LAYOUT),
    stride=len(DIAGNOSTICS_LAYOUT))])


def main(args=None):
    return run_node(VehicleLateralController, args)


if __name__ == '__main__':
    sys.exit(main())
