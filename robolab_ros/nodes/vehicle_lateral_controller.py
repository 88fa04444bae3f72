"""vehicle_lateral_controller: steers the vehicle along ``/plan`` (L10 10.2, 10.4).

At ``control_rate`` (a timer on the node clock: sim time in a simulated graph) it projects
the vehicle onto ``/plan`` with :class:`~robolab_ros.vehicle.lateral.PathTracker` (a nearest-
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
  (10.4.1, :class:`~robolab_ros.vehicle.lateral.AutoSwitchController`).

Speed: ``speed`` until the end comes within braking distance, then sqrt(2 decel d) (d the
distance of the CoG to the end), 0 once the end is reached: the vehicle stops there.
Without fresh ``/odom`` (``odom_timeout``) it commands a stop.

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
from robolab_ros.nodes.params import Param, declare_all, non_negative, one_of, positive
from robolab_ros.nodes.joint_states import stamp_seconds
from robolab_ros.nodes.runtime import run_node
from robolab_ros.ros.diagnostics import OK, WARN, NodeDiagnostics
from robolab_ros.ros.topics import (BICYCLE_REFERENCE, LANE_VISIBLE, LATERAL_DIAGNOSTICS,
                                    LATERAL_MODE, LEAD_VEHICLE, ODOM, PLAN)
from robolab_ros.nodes.vehicle_planner import arrays_from_path_msg, plan_qos
from robolab_ros.vehicle.bicycle import RACECAR, yaw_rate_from_steer
from robolab_ros.vehicle.lateral import (AutoSwitchController, PathController,
                                         PathControllerParams, PathTracker, PreviewController,
                                         PreviewParams, Stanley, StanleyParams, SwitchParams,
                                         preview_offset_from_target)
from robolab_ros.vehicle.planning import approach_speed, path_from_poses, point_in_body

LAWS = ('stanley', 'path', 'preview', 'auto')

#: Fields of /vehicle_lateral_controller/diagnostics, in order. t: sim time (s); y_e, psi_e:
#: CoG lateral (m, left +) and heading (rad) error against /plan; delta: commanded steering
#: (rad, left +); kappa: path curvature at the CoG's projection (1/m); s, distance_to_end:
#: arc length of that projection and what is left (m); speed_cmd, u: commanded and measured
#: speed (m/s); mode: MODE_CODES; y_e_front: front-axle lateral error (m); y_m: preview
#: offset used (m, NaN when none); odom_age: now - /odom stamp (s); saturated: 1 when delta
#: was clipped to max_steer.
DIAGNOSTICS_LAYOUT = ('t', 'y_e', 'psi_e', 'delta', 'kappa', 's', 'distance_to_end',
                      'speed_cmd', 'u', 'mode', 'y_e_front', 'y_m', 'odom_age', 'saturated')
MODE_CODES = {'stanley': 0, 'path': 1, 'preview': 2, 'hold': 3, 'stopped': 4}

PARAMETERS = {
    'law': Param('path', 'lateral control law', one_of(*LAWS)),
    'control_rate': Param(50.0, 'control ticks per second of sim time, Hz', positive),
    'speed': Param(2.0, 'cruise speed, m/s', positive),
    'decel': Param(1.0, 'deceleration for the stop at the end of /plan, m/s^2', positive),
    'end_tolerance': Param(0.02, 'distance to the end at which the vehicle counts as arrived, m',
                           non_negative),
    'wheelbase': Param(RACECAR.L, 'L, rear axle to front axle, m', positive),
    'lr': Param(RACECAR.lr, 'rear axle to CoG, m', positive),
    'max_steer': Param(RACECAR.max_steer, 'steering limit, rad', positive),
    'stanley_k': Param(2.5, 'Stanley cross-track gain k, 1/s', positive),
    'stanley_k_soft': Param(1.0, 'Stanley softening speed, m/s', positive),
    'path_k_y': Param(1.0, 'path controller lateral gain k_y, rad/m', positive),
    'path_x_la': Param(0.5, 'path controller look-ahead x_la, m (k_psi = k_y x_la)',
                       non_negative),
    'k_us': Param(0.03, 'understeer gradient K_us of the feedforward (10.14), rad '
                  '(identified from circle runs of the racecar, see README)',
                  lambda v: None if math.isfinite(v) else 'a finite number'),
    'sideslip_feedforward': Param(True, 'add the sideslip term -k_psi beta_ss of (10.13)'),
    'preview_k_ym': Param(0.5, 'preview gain k_ym, rad/m', positive),
    'preview_x_la': Param(1.0, "look-ahead of law 'preview' without a lead vehicle, m",
                          positive),
    'switch_t_return': Param(0.5, "'auto': lane visible this long before returning to path "
                             'control, s', non_negative),
    'switch_t_blend': Param(0.5, "'auto': bumpless-transfer fade time, s", non_negative),
    'lead_timeout': Param(0.3, '/lead_vehicle older than this is not used, s', positive),
    'lane_timeout': Param(0.3, 'a /lane_visible false holds this long, s', positive),
    'odom_timeout': Param(0.5, '/odom older than this: command a stop, s', positive),
    'search_ahead': Param(1.0, 'projection search window per tick, m (> distance per tick)',
                          positive),
}


class VehicleLateralController(Node):
    def __init__(self):
        super().__init__('vehicle_lateral_controller')
        p = self.p = declare_all(self, PARAMETERS)
        if not p.lr < p.wheelbase:
            raise InputError(f"parameter 'lr' = {p.lr} m must be < 'wheelbase' = "
                             f'{p.wheelbase} m')
        per_tick = p.speed / p.control_rate
        if not p.search_ahead > per_tick:
            raise InputError(f"parameter 'search_ahead' = {p.search_ahead} m must exceed the "
                             f'distance per tick speed / control_rate = {per_tick:.3f} m')
        vehicle = dataclasses.replace(RACECAR, lf=p.wheelbase - p.lr, lr=p.lr,
                                      max_steer=p.max_steer)
        path_params = dataclasses.replace(
            PathControllerParams.from_vehicle(vehicle, p.path_k_y, p.path_x_la,
                                              sideslip_feedforward=p.sideslip_feedforward),
            k_us=p.k_us)
        self.stanley = Stanley(StanleyParams(p.stanley_k, p.stanley_k_soft, p.wheelbase,
                                             p.max_steer))
        self.path_law = PathController(path_params)
        self.preview = PreviewController(PreviewParams(p.preview_k_ym, p.preview_x_la,
                                                       p.max_steer))
        self.switch = AutoSwitchController(self.path_law, self.preview,
                                           SwitchParams(p.switch_t_return, p.switch_t_blend,
                                                        p.max_steer))
        self.path = self.tracker = self.front_tracker = None
        self.odom = None            # (t, x, y, psi, u)
        self.lead = None            # (t, x, y) in base_link
        self.lane_false_at = None   # sim time of the last /lane_visible false
        self.last_tick = None
        self.finished = False
        self.waiting_logged = False

        self.ref_pub = self.create_publisher(
            TwistStamped, BICYCLE_REFERENCE,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.diag_pub = self.create_publisher(Float64MultiArray, LATERAL_DIAGNOSTICS, 10)
        self.mode_pub = self.create_publisher(String, LATERAL_MODE, 10)
        # only the latest state matters: keep one, so a controller starved of CPU on a loaded
        # machine works on fresh odometry instead of a growing backlog (reliable, as published)
        latest = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Odometry, ODOM, self._on_odom, latest)
        self.create_subscription(PathMsg, PLAN, self._on_plan, plan_qos())
        self.create_subscription(PointStamped, LEAD_VEHICLE, self._on_lead, latest)
        self.create_subscription(Bool, LANE_VISIBLE, self._on_lane, 10)
        self.create_timer(1.0 / p.control_rate, self._tick)
        self.diag = NodeDiagnostics(self, report=self._report)
        self.get_logger().info(f"law {p.law!r} at {p.control_rate} Hz, {p.speed} m/s")

    def _report(self):
        if self.odom is None:
            return WARN, 'no /odom yet', {}
        if self.path is None:
            return WARN, 'no /plan yet', {}
        return OK, 'finished the path' if self.finished else f'law {self.p.law}', {}

    # -- inputs ----------------------------------------------------------------------------
    def _on_odom(self, msg):
        pose, tw = msg.pose.pose, msg.twist.twist
        q = pose.orientation
        values = (pose.position.x, pose.position.y, q.x, q.y, q.z, q.w, tw.linear.x)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'dropped /odom: non-finite pose/twist {values}',
                                   throttle_duration_sec=1.0)
            return
        psi = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        self.odom = (stamp_seconds(msg.header.stamp), pose.position.x, pose.position.y, psi,
                     tw.linear.x)

    def _on_plan(self, msg):
        try:
            x, y, h = arrays_from_path_msg(msg)
            path = path_from_poses(x, y, h)
        except InputError as exc:
            self.get_logger().error(f'rejected /plan ({len(msg.poses)} poses): {exc}; keeping '
                                    f'the last plan')
            return
        self.path = path
        self.tracker = PathTracker(path, self.p.search_ahead, self.p.end_tolerance)
        self.front_tracker = PathTracker(path, self.p.search_ahead, self.p.end_tolerance)
        self.tracker.reset(None)        # global search on the first update: start anywhere
        self.front_tracker.reset(None)
        self.switch.reset()
        self.finished = False
        self.get_logger().info(f'new /plan: {x.size} poses, {path.length:.2f} m')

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
        self.lead = (stamp_seconds(msg.header.stamp), x, y)

    def _on_lane(self, msg):
        if not msg.data:
            self.lane_false_at = self.get_clock().now().nanoseconds * 1e-9

    # -- control ---------------------------------------------------------------------------
    def _tick(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        dt = 1.0 / self.p.control_rate if self.last_tick is None else now - self.last_tick
        if dt <= 0:
            return  # the clock did not move (or went back: a restarted sim)
        self.last_tick = now
        if self.odom is None or self.path is None:
            if not self.waiting_logged:
                self.get_logger().info('waiting for /odom and /plan')
                self.waiting_logged = True
            return
        p = self.p
        t_odom, x, y, psi, u = self.odom
        odom_age = now - t_odom
        if odom_age > p.odom_timeout:
            self.get_logger().warn(f'/odom is {odom_age:.2f} s old: commanding a stop',
                                   throttle_duration_sec=1.0)
            self._publish(0.0, 0.0)
            return
        c, s = math.cos(psi), math.sin(psi)
        proj = self.tracker.update(x + p.lr * c, y + p.lr * s, psi)
        fx, fy = self.stanley.front_axle(x, y, psi)
        front = self.front_tracker.update(fx, fy, psi)
        lead_ym = None
        if self.lead is not None and now - self.lead[0] <= p.lead_timeout:
            lead_ym = preview_offset_from_target(self.lead[2])
        y_m = lead_ym

        if p.law == 'stanley':
            cmd = self.stanley.update(front.y_e, front.psi_e, u, dt)
        elif p.law == 'path':
            cmd = self.path_law.update(proj.y_e, proj.psi_e, proj.curvature, u, dt)
        elif p.law == 'preview':
            if y_m is None:
                y_m = self._path_preview_offset(x + p.lr * c, y + p.lr * s, psi)
            cmd = self.preview.update(y_m, dt)
        else:
            lane = self.lane_false_at is None or now - self.lane_false_at > p.lane_timeout
            errors = (proj.y_e, proj.psi_e, proj.curvature) if lane else None
            cmd = self.switch.update(dt, u, path_errors=errors, y_m=lead_ym)

        if proj.at_end and not self.finished:
            self.finished = True
            self.get_logger().info(f'reached the end of /plan ({proj.distance_to_end:.3f} m to '
                                   f'go, {proj.distance_past_end:.3f} m past): stopping')
        v = 0.0 if self.finished else approach_speed(p.speed, p.decel, proj.distance_to_end)
        mode = 'stopped' if self.finished else cmd.mode
        self._publish(v, cmd.delta)
        diag = (now, proj.y_e, proj.psi_e, cmd.delta, proj.curvature, proj.s,
                proj.distance_to_end, v, u, MODE_CODES[mode], front.y_e,
                math.nan if y_m is None else y_m, odom_age, float(cmd.saturated))
        self.diag_pub.publish(Float64MultiArray(
            layout=_LAYOUT, data=[float(d) for d in diag]))
        self.mode_pub.publish(String(data=mode))

    def _path_preview_offset(self, xc, yc, psi):
        """y_m (m) of the path point preview_x_la ahead of the CoG's projection (10.18)."""
        px, py, _, _ = self.tracker.point_ahead(self.p.preview_x_la)
        return preview_offset_from_target(point_in_body((xc, yc, psi), (px, py))[1])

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
