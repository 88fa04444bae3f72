"""vehicle_planner: ``/route`` (coarse waypoints) -> ``/plan`` (dense smooth path with headings).

Subscribes ``/route`` (nav_msgs/Path in ``frame_id``, reliable, depth 1, transient local) and
publishes ``/plan`` (same QoS): the cubic spline through the waypoints resampled every
``spacing`` m (:func:`robolab_ros.vehicle.planning.spline_path`), each pose with the path's
heading as its orientation. With ``use_route_headings`` the first and last waypoint's
orientation (when it is a unit quaternion) clamp the spline's end tangents.

A route with fewer than two points, a NaN/inf coordinate or one beyond 1e6 m, repeated
consecutive points or a frame other than ``frame_id`` is rejected with one log line naming
it; the last plan stays.
A plan tighter than the vehicle can drive (curvature above tan(max_steer) / wheelbase) is
published with a warning.

``scenario`` publishes a preset at start (``straight``, ``circle``, ``double_lane_change`` --
ISO 3888-1 scaled by ``dlc_scale`` -- or ``slalom``), starting at ``start_pose``; a later
``/route`` replaces it. nav_msgs/Path carries no curvature: receivers recover it from the
headings (:func:`robolab_ros.vehicle.planning.path_from_poses`).
"""

import math
import sys

import numpy as np
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node

from robolab_ros.errors import InputError
from robolab_ros.ros.params import (Param, declare_all, finite_list, non_negative, one_of,
                                      positive)
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros import conversions
from robolab_ros.ros.diagnostics import NodeDiagnostics
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.qos import PLAN_QOS
from robolab_ros.ros.topics import PLAN, ROUTE
from robolab_ros.vehicle.planning import (SCENARIOS, max_curvature_for, scenario_path,
                                          spline_path, validate_route)

PARAMETERS = {
    'scenario': Param('none', 'preset plan published at start', one_of('none', *SCENARIOS)),
    'frame_id': Param('odom', 'frame of /route and /plan'),
    'spacing': Param(0.05, 'arc length between /plan poses, m', positive),
    'start_pose': Param([0.0, 0.0, 0.0], 'where presets start (x m, y m, heading rad)',
                        finite_list(3)),
    'straight_length': Param(10.0, "'straight': length, m", positive),
    'circle_radius': Param(2.0, "'circle': radius, m (the vehicle turns left)", positive),
    'circle_angle': Param(2.0 * math.pi, "'circle': arc, rad", positive),
    'dlc_scale': Param(0.1, "'double_lane_change': ISO 3888-1 scale (0.1 = 1:10 racecar: "
                       '12.5 m, 0.35 m offset)', positive),
    'slalom_spacing': Param(1.8, "'slalom': cone spacing, m", positive),
    'slalom_amplitude': Param(0.2, "'slalom': lateral offset at each cone, m", positive),
    'slalom_cones': Param(5, "'slalom': number of cones", lambda v: None if v >= 1 else '>= 1'),
    'lead_in': Param(1.0, "'slalom': straight before the first cone, m", positive),
    'use_route_headings': Param(False, 'clamp the end tangents to the first/last waypoint '
                                'orientation (off by default: an unset orientation is the '
                                'identity, heading 0)'),
    'wheelbase': Param(0.325, 'vehicle wheelbase for the curvature check, m', positive),
    'max_steer': Param(0.6, 'vehicle steering limit for the curvature check, rad', positive),
    'min_separation': Param(1e-3, 'waypoints closer than this are repeated, m', non_negative),
}


class VehiclePlanner(Node):
    def __init__(self):
        super().__init__('vehicle_planner')
        self.p = declare_all(self, PARAMETERS)
        self.kappa_max = max_curvature_for(self.p.wheelbase, self.p.max_steer)
        self.pub = self.create_publisher(PathMsg, PLAN, PLAN_QOS)
        self.rejections = KindThrottle()   # the same rejection repeated: one line a second
        self.create_subscription(PathMsg, ROUTE, self._on_route, PLAN_QOS)
        self.diag = NodeDiagnostics(self)
        if self.p.scenario != 'none':
            self._publish(self._preset(), f'scenario {self.p.scenario!r}')

    def _preset(self):
        p, name = self.p, self.p.scenario
        kw = {'straight': dict(length=p.straight_length),
              'circle': dict(radius=p.circle_radius, angle=p.circle_angle),
              'double_lane_change': dict(scale=p.dlc_scale),
              'slalom': dict(spacing_cones=p.slalom_spacing, amplitude=p.slalom_amplitude,
                             n_cones=p.slalom_cones, lead_in=p.lead_in)}[name]
        return scenario_path(name, spacing=p.spacing, start_pose=p.start_pose, **kw)

    def _on_route(self, msg):
        x, y, _ = conversions.path_arrays(msg)
        frames = [ps.header.frame_id for ps in msg.poses]
        try:
            conversions.check_coordinates(x, y)
            validate_route(x, y, msg.header.frame_id, self.p.frame_id, self.p.min_separation,
                           frames)
            ends = [None, None]
            if self.p.use_route_headings:
                for k, i in enumerate((0, -1)):
                    q = msg.poses[i].pose.orientation
                    try:       # a unit quaternion gives the heading, anything else none
                        conversions.unit_quaternion(conversions.quat_wxyz(q))
                        ends[k] = conversions.yaw(q)
                    except InputError:
                        pass
            path = spline_path(x, y, self.p.spacing, start_heading=ends[0],
                               end_heading=ends[1])
        except InputError as exc:
            self.rejections(self.get_logger().error, f'rejected /route ({len(msg.poses)} '
                            f'poses): {exc}; the last plan stays')
            return
        self._publish(path, f'/route of {len(msg.poses)} waypoints')

    def _publish(self, path, what):
        k = float(np.max(np.abs(path.curvature)))
        if k > self.kappa_max:
            self.get_logger().warn(f'plan from {what} has curvature {k:.3f} 1/m, tighter than '
                                   f'the vehicle can steer ({self.kappa_max:.3f} 1/m)')
        self.pub.publish(conversions.path_msg(path.x, path.y, path.heading, self.p.frame_id,
                                              self.get_clock().now().to_msg()))
        self.get_logger().info(f'published /plan from {what}: {path.s.size} poses, '
                               f'{path.length:.2f} m, max |kappa| {k:.3f} 1/m')


def main(args=None):
    return run_node(VehiclePlanner, args)


if __name__ == '__main__':
    sys.exit(main())
