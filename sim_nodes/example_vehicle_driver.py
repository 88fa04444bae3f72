"""A driver for a made-up car SDK on the vehicle driver base class: the template for a real
car, standing in for the racecar behind ``robolab launch vehicle --plant none``.

Copy this file, replace ``FakeCarSDK`` by your car's library and keep the four calls:

    python -m sim_nodes.example_vehicle_driver   # in one shell (the car side)
    robolab launch vehicle --plant none          # in another (our side)

The base class (:class:`robolab_ros.ros.driver.VehicleDriver`) does everything the contract
asks of a car's driver (INTERFACES.md "Vehicle"): the bicycle steering controller's
reference (v, omega) checked (NaN/inf dropped with one warning a second) and turned into a
speed and a steering angle delta = atan(omega L / v) within ``max_speed`` / ``max_steer``,
braked until the first reference and after ``reference_timeout`` without one, ``/odom`` and
``/vehicle/joint_states`` at ``odom_rate`` stamped with the wall clock, and
``/diagnostics``. A driver only says how to read the odometry and the joints, how to drive
and how to brake.
"""

import math
import sys
import time

import numpy as np

from robolab_ros.ros.driver import VehicleDriver
from robolab_ros.ros.runtime import run_node


class FakeCarSDK:
    """Stands in for a car's vendor library (a motor controller with wheel encoders, a
    steering servo and an odometry estimate): the rear-axle centre moves as the kinematic
    bicycle of wheelbase ``L``, the speed follows its target as a first-order lag
    (``tau_speed`` s), the steering servo as another (``tau_steer`` s), the brake
    decelerates at ``brake_decel`` m/s^2; integrated on the wall clock."""

    def __init__(self, L=0.325, track=0.2, wheel_radius=0.05, tau_speed=0.05,
                 tau_steer=0.02, brake_decel=4.0):
        self.L, self.B, self.r = L, track, wheel_radius
        self.tau_speed, self.tau_steer, self.brake_decel = tau_speed, tau_steer, brake_decel
        self.x = self.y = self.yaw = 0.0
        self.v = self.steer = self.steer_rate = self.yaw_rate = 0.0
        self.target = (0.0, 0.0)
        self.braked = True
        self.wheels = np.zeros(4)          # encoder angles: rear left, right; front left, right
        self.wheel_rates = np.zeros(4)
        self.t = time.monotonic()

    def _advance(self):
        now = time.monotonic()
        dt, self.t = now - self.t, now
        if dt <= 0:
            return
        v0, steer0 = self.v, self.steer
        if self.braked:
            self.v = math.copysign(max(0.0, abs(v0) - self.brake_decel * dt), v0)
        else:
            self.v += (self.target[0] - v0) * (1.0 - math.exp(-dt / self.tau_speed))
            self.steer += (self.target[1] - self.steer) * (1.0 - math.exp(-dt / self.tau_steer))
        self.steer_rate = (self.steer - steer0) / dt
        s = 0.5 * (v0 + self.v) * dt
        kappa = math.tan(self.steer) / self.L
        self.x += s * math.cos(self.yaw + 0.5 * kappa * s)
        self.y += s * math.sin(self.yaw + 0.5 * kappa * s)
        self.yaw += kappa * s
        self.yaw_rate = self.v * kappa
        h = 0.5 * kappa * self.B
        rolled = s / self.r * np.array([1 - h, 1 + h, math.hypot(1 - h, kappa * self.L),
                                        math.hypot(1 + h, kappa * self.L)])
        self.wheels += rolled
        self.wheel_rates = rolled / dt

    def odometry(self):
        """x (m), y (m), heading (rad) since power-on; forward speed (m/s), yaw rate (rad/s)."""
        self._advance()
        return self.x, self.y, self.yaw, self.v, self.yaw_rate

    def steering(self):
        """Steering angle (rad, left +) and its rate (rad/s)."""
        return self.steer, self.steer_rate

    def encoders(self):
        """Wheel angles (rad) and rates (rad/s): rear left, rear right, front left, right."""
        return self.wheels.copy(), self.wheel_rates.copy()

    def drive(self, speed, steer):
        self._advance()
        self.braked = False
        self.target = (speed, steer)

    def brake(self):
        self._advance()
        self.braked = True


class ExampleVehicleDriver(VehicleDriver):
    """The car of :class:`FakeCarSDK` behind the bicycle steering controller's topics."""

    def __init__(self, **node_kwargs):
        super().__init__('vehicle_plant', **node_kwargs)
        self.sdk = FakeCarSDK(L=self.wheelbase)
        self.get_logger().info('example vehicle driver: FakeCarSDK connected; braked until '
                               'the first reference')

    def read(self):
        x, y, yaw, v, yaw_rate = self.sdk.odometry()
        return x, y, yaw, v, 0.0, yaw_rate

    def read_joints(self):
        # the two hinges both at the bicycle angle: this SDK has one steering servo
        wheels, rates = self.sdk.encoders()
        steer, steer_rate = self.sdk.steering()
        q = np.concatenate([[steer, steer], wheels])
        qd = np.concatenate([[steer_rate, steer_rate], rates])
        return q, qd, np.zeros_like(q)

    def write(self, speed, steer):
        self.sdk.drive(speed, steer)

    def brake(self):
        self.sdk.brake()


def main(args=None):
    return run_node(ExampleVehicleDriver, args, spin_fn=lambda node: node.run())


if __name__ == '__main__':
    sys.exit(main())
