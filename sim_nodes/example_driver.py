"""A driver for a made-up vendor SDK on the driver base class: the template for a real arm.

Copy this file, replace ``FakeArmSDK`` by your vendor's SDK and keep the three calls:

    python -m sim_nodes.example_driver   # in one shell (the robot side)
    robolab launch manipulator --plant none   # in another (our side)

The base class (:class:`robolab_ros.ros.driver.JointDriver`) does everything the contract
asks of a driver (INTERFACES.md): ``/joint_states`` at ``publish_rate`` with stamps from
:meth:`JointDriver.now` (wall time: a real robot has no sim time), commands of the
``command_interface`` checked (NaN/inf or wrong length dropped with one warning a second),
the hold after ``command_timeout``, and ``/diagnostics``. A driver only says how to read the
joints, how to send a command and how to hold.
"""

import sys
import time

import numpy as np

from robolab_ros.robots import IIWA_READY
from robolab_ros.ros.driver import JointDriver
from robolab_ros.ros.runtime import run_node


class FakeArmSDK:
    """Stands in for a vendor's library: an arm whose joint servos follow their targets as
    first-order lags (time constant ``tau`` s), integrated on the wall clock."""

    def __init__(self, q0, tau=0.02):
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros_like(self.q)
        self.target = self.q.copy()
        self.tau = tau
        self.t = time.monotonic()
        self.braked = False

    def _advance(self):
        now = time.monotonic()
        dt, self.t = now - self.t, now
        if self.braked or dt <= 0:
            self.qd[:] = 0.0
            return
        step = (self.target - self.q) * (1.0 - np.exp(-dt / self.tau))
        self.q += step
        self.qd = step / dt

    def read_joints(self):
        """Positions (rad), velocities (rad/s) and motor torques (N m) of every joint."""
        self._advance()
        return self.q.copy(), self.qd.copy(), np.zeros_like(self.q)

    def send_positions(self, targets):
        self._advance()
        self.braked = False
        self.target = np.array(targets, dtype=float)

    def engage_brakes(self):
        self._advance()
        self.braked = True
        self.target = self.q.copy()


class ExampleDriver(JointDriver):
    """The arm of :class:`FakeArmSDK` behind the forward position controller's topics."""

    def __init__(self, **node_kwargs):
        super().__init__('manipulator_plant', **node_kwargs)
        if self.p.command_interface != 'position':
            from robolab_ros.ros.params import ParameterError
            raise ParameterError(f"parameter 'command_interface' = "
                                 f"{self.p.command_interface!r}: this SDK takes positions "
                                 "only; allowed: 'position'")
        self.sdk = FakeArmSDK(IIWA_READY)
        self.get_logger().info('example driver: FakeArmSDK connected')

    def read(self):
        return self.sdk.read_joints()

    def write(self, command):
        self.sdk.send_positions(command)

    def hold(self):
        self.sdk.engage_brakes()


def main(args=None):
    return run_node(ExampleDriver, args, spin_fn=lambda node: node.run())


if __name__ == '__main__':
    sys.exit(main())
