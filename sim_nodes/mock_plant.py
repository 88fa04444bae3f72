"""manipulator_plant, mocked: ideal integration of the commands, no physics, no pybullet.

``robolab launch manipulator --plant mock`` starts this in the plant's place, under the
plant's name and with its parameters (those without physics are read and ignored), as
ros2_control's mock components and nav2's loopback simulator stand in for a robot: run the
controllers on a machine without pybullet, or against another robot's description.

- position interface: the joints are where the last valid command put them (clipped to the
  URDF's position limits), the velocity is the change over the period;
- velocity interface: the commanded velocities (clipped to the URDF's velocity limits) are
  integrated over each period, stopping at the position limits;
- effort interface: refused at start (one line): torques need a dynamics model, the PyBullet
  plant has one;
- effort is reported as 0; there is no wrist sensor and no contact.

Time: sim time, from 0, published on ``/clock`` at ``clock_rate``; it stays at 0 until the
graph is ready (``ready_subscribers``, INTERFACES.md "Start of a graph") and then advances
one period per period of wall time. The safety rules (bad commands dropped with a warning,
hold after ``command_timeout``) are :class:`robolab_ros.ros.driver.JointDriver`'s.

vehicle_plant, mocked (``robolab launch vehicle --plant mock``; by hand ``python -m
sim_nodes.mock_plant --ros-args -r __node:=vehicle_plant``: the node name picks the mock):
the kinematic bicycle of the rear-axle centre (base_link), integrated exactly over each
period (an arc of curvature tan(delta) / L), no tyres, no slip, no physics
(:class:`MockCar`):

- the speed and the steering are where the last valid reference puts them, at once
  (delta = atan(omega L / v), clipped to ``max_steer`` / ``max_speed`` with a warning);
- braked from the start until the first reference, and after ``reference_timeout`` without
  a valid one: the speed falls at ``brake_deceleration`` (5 m/s^2, about the racecar's
  tyre friction limit, mu g) to 0, the steering holds;
- ``/odom`` (base_link in ``odom``, twist in base_link: the mean over the last period) and
  ``/vehicle/joint_states`` (the steering hinges at the Ackermann angles of delta, each
  wheel rolling at the speed of its centre) at ``odom_rate``, ``/clock`` at ``clock_rate``,
  ``/lead_vehicle`` and ``/lane_visible`` at ``sensor_rate`` as the PyBullet plant simulates
  them (:class:`LeadVehicle`), on the same topics with the same QoS and frames;
- the wheelbase and tracks come from the URDF's joint origins (``robot_description``);
  the plant's physics parameters (forces, ``time_step``) are read and ignored, and it runs
  at real time (``real_time_factor`` other than 1 is ignored, with one line).

Sim time starts at once (the PyBullet car plant does not wait for the graph either). The
safety rules are :class:`robolab_ros.ros.driver.VehicleDriver`'s.
"""

import math
import os
import sys

import numpy as np
import pinocchio as pin  # before the node exists: whoever finds its topics finds it running
from rosgraph_msgs.msg import Clock

from robolab_ros.errors import InputError
from robolab_ros.ros.conversions import path_arrays
from robolab_ros.ros.driver import JointDriver, VehicleDriver, wait_until_ready
from robolab_ros.ros.params import Param, ParameterError, positive
from robolab_ros.ros.qos import CLOCK_QOS
from robolab_ros.ros.runtime import make_executor, run_node
from robolab_ros.ros.topics import CLOCK
from robolab_ros.robots import pybullet_data_path, resolve_urdf
from robolab_ros.vehicle.bicycle import ackermann_wheel_angles
from robolab_ros.vehicle.path import PathTracker
from robolab_ros.vehicle.planning import path_from_poses, point_in_body
from sim_nodes.parameters import MANIPULATOR_PLANT, VEHICLE_PLANT

# the car mock's parameters: the PyBullet car plant's, and what stands for its physics
MOCK_VEHICLE = dict(VEHICLE_PLANT, brake_deceleration=Param(
    5.0, 'mock: deceleration while braking, m/s^2 (about mu g of the racecar, mu = 0.5)',
    positive))


class MockArm:
    """The joints of a mock arm (no ROS): ``step(dt)`` applies the command of the period."""

    def __init__(self, q0, lower, upper, velocity_limit, interface):
        if interface not in ('position', 'velocity'):
            raise ParameterError(f"parameter 'command_interface' = {interface!r}: the mock "
                                 "plant integrates position and velocity commands only; "
                                 "torques need a dynamics model (use --plant sim)")
        self.interface = interface
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.vmax = np.asarray(velocity_limit, float)
        self.q = np.clip(np.asarray(q0, float), self.lower, self.upper)
        self.qd = np.zeros_like(self.q)
        self.command = None

    def step(self, dt):
        if self.command is None:                         # holding
            self.qd = np.zeros_like(self.q)
            return
        if self.interface == 'position':
            q = np.clip(self.command, self.lower, self.upper)
            self.qd = (q - self.q) / dt
            self.q = q
            return
        v = np.clip(self.command, -self.vmax, self.vmax)
        q = np.clip(self.q + v * dt, self.lower, self.upper)
        self.qd = (q - self.q) / dt
        self.q = q


class MockPlant(JointDriver):
    """The mock arm behind the plant's topics, on its own sim time."""

    def __init__(self, **node_kwargs):
        self.t = 0.0
        super().__init__('manipulator_plant', parameters=MANIPULATOR_PLANT, **node_kwargs)
        from robolab_ros.manipulator.model import RobotModel
        model = RobotModel.from_urdf(resolve_urdf(self.p.robot_description), self.p.tip_frame,
                                     joint_names=self.joints)
        if len(self.p.initial_positions) != len(self.joints):
            raise ParameterError(
                f"parameter 'initial_positions' has {len(self.p.initial_positions)} values; "
                f"expected {len(self.joints)} (one per entry of 'joints')")
        self.arm = MockArm(self.p.initial_positions, model.lower, model.upper,
                           model.velocity_limit, self.p.command_interface)
        self.clock_pub = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        self.clock_msg = Clock()
        self.clock_every = max(1, int(round(self.p.publish_rate / self.p.clock_rate)))
        self.k = 0
        self.get_logger().info(f'mock arm: {self.p.command_interface} commands integrated '
                               f'ideally, /joint_states at {self.p.publish_rate:g} Hz')

    # -- JointDriver ------------------------------------------------------------------------
    def now(self):
        return self.t

    def read(self):
        return self.arm.q, self.arm.qd, np.zeros_like(self.arm.q)

    def write(self, command):
        self.arm.command = command

    def hold(self):
        self.arm.command = self.arm.q.copy() if self.arm.interface == 'position' else None

    def tick(self):
        self.k += 1
        self.t = self.k * self.period
        self.arm.step(self.period)
        if self.k % self.clock_every == 0:
            self.publish_clock()

    def publish_clock(self):
        c = self.clock_msg.clock
        c.sec, c.nanosec = divmod(int(round(self.t * 1e9)), 1_000_000_000)
        self.clock_pub.publish(self.clock_msg)

def spin(node):
    executor = make_executor(node.context)
    executor.add_node(node)
    node.publish_clock()
    wait_until_ready(node, executor)
    node.run(executor)


# -- the car -------------------------------------------------------------------------------------

class MockCar:
    """The kinematic bicycle of a car's rear-axle centre (no ROS, no physics).

    ``command`` is (speed m/s, steering rad) or None (braking: the speed falls at
    ``brake_deceleration`` to 0, the steering holds). :meth:`step` moves the car along the
    arc of curvature kappa = tan(delta) / L for the period (exact: heading change kappa s,
    chord s sinc); the twist is the mean over the period. Wheels: the rear ones at
    (0, +-B_r/2), the steered ones at (L, +-B/2) of base_link, each rolling the distance its
    centre moves, s (1 -+ kappa B_r / 2) and s hypot(1 -+ kappa B / 2, kappa L).
    """

    def __init__(self, pose, wheelbase, track, rear_track, wheel_radius,
                 brake_deceleration):
        self.x, self.y, self.yaw = (float(v) for v in pose)
        self.L, self.B, self.Br = float(wheelbase), float(track), float(rear_track)
        self.r, self.decel = float(wheel_radius), float(brake_deceleration)
        self.speed = self.steer = 0.0
        self.command = None                               # braked until told otherwise
        self.twist = (0.0, 0.0, 0.0)
        self.steer_angles = np.zeros(2)                   # left, right hinge
        self.steer_rates = np.zeros(2)
        self.wheel_angles = np.zeros(4)                   # rear left, right; front left, right
        self.wheel_rates = np.zeros(4)

    def step(self, dt):
        v0 = self.speed
        if self.command is None:
            v1 = math.copysign(max(0.0, abs(v0) - self.decel * dt), v0)
            t_move = min(dt, abs(v0) / self.decel)       # braked to rest within the period
            s = 0.5 * (v0 + math.copysign(max(0.0, abs(v0) - self.decel * t_move), v0)) \
                * t_move
        else:
            v1, self.steer = (float(c) for c in self.command)
            s = v1 * dt
        self.speed = v1
        kappa = math.tan(self.steer) / self.L
        dpsi = kappa * s
        chord = s * float(np.sinc(dpsi / (2.0 * math.pi)))   # sin(dpsi/2) / (dpsi/2)
        self.x += chord * math.cos(self.yaw + 0.5 * dpsi)
        self.y += chord * math.sin(self.yaw + 0.5 * dpsi)
        self.yaw += dpsi
        self.twist = (s / dt, 0.0, dpsi / dt)
        half, half_r = 0.5 * kappa * self.B, 0.5 * kappa * self.Br
        rolled = s / self.r * np.array([1.0 - half_r, 1.0 + half_r,
                                        math.hypot(1.0 - half, kappa * self.L),
                                        math.hypot(1.0 + half, kappa * self.L)])
        self.wheel_angles += rolled
        self.wheel_rates = rolled / dt
        angles = np.array(ackermann_wheel_angles(self.steer, self.L, self.B))
        self.steer_rates = (angles - self.steer_angles) / dt
        self.steer_angles = angles

    def pose(self):
        return self.x, self.y, self.yaw

    def joints(self):
        """(q, qd) of the hinges (left, right), rear wheels (left, right), front wheels."""
        return (np.concatenate([self.steer_angles, self.wheel_angles]),
                np.concatenate([self.steer_rates, self.wheel_rates]))


class LeadVehicle:
    """vehicle_plant's simulated preceding vehicle and camera, without ROS: the lead drives
    ``/plan`` ``headway`` m of arc ahead of the ego vehicle's projection onto it; the camera
    sees the lane except while that arc length lies in [``blocked_from``,
    ``blocked_until``) with a lead vehicle."""

    def __init__(self, enabled, headway, blocked_from, blocked_until):
        self.enabled, self.headway = enabled, headway
        self.blocked = (blocked_from, blocked_until)
        self.plan = self.tracker = None

    def set_plan(self, x, y, heading):
        self.plan = path_from_poses(x, y, heading)      # raises InputError on a bad plan
        self.tracker = PathTracker(self.plan, search_ahead=2.0)
        self.tracker.reset(None)

    def sense(self, x, y, yaw):
        """(lane visible, the lead's (x, y) in base_link or None)."""
        if self.tracker is None:     # no /plan yet: nothing to drive on, nothing to block
            return True, None
        s = self.tracker.update(float(x), float(y), float(yaw)).s
        blocked = self.blocked[0] <= s < self.blocked[1]
        if not self.enabled:
            return True, None
        lx, ly, _, _ = self.plan.sample(s + self.headway)
        return not blocked, point_in_body((x, y, yaw), (lx, ly))


def vehicle_geometry(urdf, steering, drive):
    """(wheelbase, steered track, rear track) in m from the URDF's joint origins at rest:
    the hinges' mean x ahead of the driven wheels' and the left-right distances."""
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    for param, names in (('steering_joints', steering), ('drive_joints', drive)):
        missing = [n for n in names if not model.existJointName(n)]
        if missing or len(names) != 2:
            raise ParameterError(f'parameter {param!r} = {list(names)}: expected 2 joints '
                                 f'(left, right) of {os.path.basename(urdf)}')
    hinge = [data.oMi[model.getJointId(n)].translation for n in steering]
    rear = [data.oMi[model.getJointId(n)].translation for n in drive]
    wheelbase = float(0.5 * (hinge[0][0] + hinge[1][0] - rear[0][0] - rear[1][0]))
    if not wheelbase > 0:
        raise ParameterError(f"parameter 'steering_joints': hinges lie {wheelbase} m ahead of "
                             "the 'drive_joints'; expected a front-steered car")
    return wheelbase, float(abs(hinge[0][1] - hinge[1][1])), float(abs(rear[0][1] - rear[1][1]))


class MockVehicle(VehicleDriver):
    """The mock car behind the PyBullet car plant's topics, on its own sim time."""

    def __init__(self, **node_kwargs):
        from nav_msgs.msg import Path as PathMsg
        from geometry_msgs.msg import PointStamped
        from std_msgs.msg import Bool

        from robolab_ros.ros.qos import PLAN_QOS
        from robolab_ros.ros.topics import LANE_VISIBLE, LEAD_VEHICLE, PLAN
        self.t = 0.0
        self.k = 0
        super().__init__('vehicle_plant', parameters=MOCK_VEHICLE, joints=(), **node_kwargs)
        p = self.p
        if len(p.free_joints) != 2:
            raise ParameterError(f"parameter 'free_joints' = {list(p.free_joints)}: expected "
                                 '2 joints (left, right front wheel)')
        name = p.robot_description
        urdf = os.path.join(pybullet_data_path(), name, f'{name}.urdf') \
            if name in ('racecar', 'husky') else resolve_urdf(name)
        self.wheelbase, track, rear_track = vehicle_geometry(urdf, p.steering_joints,
                                                             p.drive_joints)
        self.js_msg.name = self.joint_names = (list(p.steering_joints) + list(p.drive_joints)
                                               + list(p.free_joints))
        self.car = MockCar(p.initial_pose, self.wheelbase, track, rear_track, p.wheel_radius,
                           p.brake_deceleration)
        self.lead = LeadVehicle(p.lead_vehicle, p.lead_headway, p.lane_blocked_from,
                                p.lane_blocked_until)
        self.dt = self.period
        self.clock_pub = self.create_publisher(Clock, CLOCK, CLOCK_QOS)
        self.clock_msg = Clock()
        self.clock_every = max(1, int(round(p.odom_rate / p.clock_rate)))
        self.sensor_every = max(1, int(round(p.odom_rate / p.sensor_rate)))
        self.lane_pub = self.create_publisher(Bool, LANE_VISIBLE, 10)
        self.lead_pub = self.create_publisher(PointStamped, LEAD_VEHICLE, 10)
        self.lane_msg, self.lead_msg = Bool(), PointStamped()
        self.lead_msg.header.frame_id = 'base_link'
        self.create_subscription(PathMsg, PLAN, self._on_plan, PLAN_QOS)
        log = self.get_logger()
        if p.real_time_factor != 1.0:
            log.warn(f'real_time_factor {p.real_time_factor}: the mock runs at real time')
        log.info(f'mock car: kinematic bicycle, wheelbase {self.wheelbase:.4f} m, track '
                 f'{track:.4f} m, /odom at {p.odom_rate:g} Hz; braked until the first '
                 'reference')

    # -- VehicleDriver ------------------------------------------------------------------------
    def now(self):
        return self.t

    def read(self):
        return (*self.car.pose(), *self.car.twist)

    def read_joints(self):
        q, qd = self.car.joints()
        return q, qd, np.zeros_like(q)

    def write(self, speed, steer):
        self.car.command = (speed, steer)

    def brake(self):
        self.car.command = None

    def tick(self):
        self.k += 1
        self.t = self.k * self.dt
        self.car.step(self.dt)

    def publish_state(self):
        """The state, then /clock (a sim-time timer woken by it finds the state of the same
        instant), then the sensors when due."""
        super().publish_state()
        if self.k % self.clock_every == 0:
            self.publish_clock()
        if self.k % self.sensor_every:
            return
        visible, lead = self.lead.sense(*self.car.pose())
        self.lane_msg.data = visible
        self.lane_pub.publish(self.lane_msg)
        if lead is not None:
            m = self.lead_msg
            m.header.stamp.sec, m.header.stamp.nanosec = self.stamp()
            m.point.x, m.point.y = lead
            self.lead_pub.publish(m)

    def stamp(self):
        return divmod(int(round(self.t * 1e9)), 1_000_000_000)

    def publish_clock(self):
        c = self.clock_msg.clock
        c.sec, c.nanosec = self.stamp()
        self.clock_pub.publish(self.clock_msg)

    def _on_plan(self, msg):
        try:
            self.lead.set_plan(*path_arrays(msg, checked=True))
        except InputError as exc:
            self.get_logger().warn(f'ignored /plan for the lead vehicle: {exc}')


def spin_vehicle(node):
    node.publish_state()          # the car at t = 0, and /clock
    node.run()


def mocked_node(argv):
    """The plant a ``-r __node:=NAME`` remap in ``argv`` names: 'vehicle_plant' or (default)
    'manipulator_plant'."""
    for a in argv or ():
        for key in ('__node:=', '__name:='):
            if a.startswith(key):
                return a[len(key):]
    return 'manipulator_plant'


def main(args=None):
    if mocked_node(sys.argv if args is None else args) == 'vehicle_plant':
        return run_node(MockVehicle, args, spin_fn=spin_vehicle)
    return run_node(MockPlant, args, spin_fn=spin)


if __name__ == '__main__':
    sys.exit(main())
