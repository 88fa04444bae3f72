"""Joint-space control of a manipulator: bring every joint to a goal (L3.3).

The reference moves from the current position towards the goal at most at ``max_velocity``
per joint (a rate limiter, so a far goal does not saturate the motors), and a feedback law
per command interface tracks it:

- position interface (3.3.1, position-controlled motor): the command is the reference plus
  a per-joint PID correction on the tracking error, so the motor's own stiffness does the
  work and the integral removes the droop gravity leaves;
- velocity interface: the command is the reference velocity plus a per-joint PID on the
  position error;
- effort interface (3.6, torque-controlled motor): PD with gravity compensation from the
  robot model (pinocchio), the PD weighted by the joint-space inertia,
  tau = G(q) + M(q) (Kp (q_r - q) + Kd (qd_r - qd)), Kp in 1/s^2 and Kd in 1/s per joint.
  The weighting matters on the iiwa: M(q) spans 0.001 to 3 kg m^2, and constant diagonal
  gains fast enough for the shoulder make the coupled wrist modes unstable at a 2 ms tick
  with a few ms of transport delay (the largest eigenvalue of M^-1 Kd times the tick must
  stay well below 1). With M(q) in the loop every joint behaves as a unit mass.

Pure numpy; the ``joint_controller`` node converts messages and calls :meth:`update`.
"""

from dataclasses import dataclass

import numpy as np

from robolab_ros.control.pid import PID
from robolab_ros.errors import InputError, check_finite

INTERFACES = ('position', 'velocity', 'effort')


@dataclass(frozen=True)
class JointControlParams:
    """Gains per joint (arrays of n) for one command interface.

    Attributes
    ----------
    interface : str
        'position', 'velocity' or 'effort'.
    kp, ki, kd : ndarray (n,)
        PID gains of the position/velocity interfaces (kp 1/s for velocity commands,
        dimensionless for position commands; ki 1/s or 1/s^2; kd s or dimensionless).
    effort_kp, effort_kd : ndarray (n,)
        PD gains of the effort interface in acceleration units, 1/s^2 and 1/s (multiplied
        by M(q)); omega_n^2 and 2 zeta omega_n of each joint's closed loop.
    max_velocity : ndarray (n,)
        Speed of the reference towards the goal, rad/s.
    """

    interface: str
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    effort_kp: np.ndarray
    effort_kd: np.ndarray
    max_velocity: np.ndarray

    def __post_init__(self):
        if self.interface not in INTERFACES:
            raise InputError(f'interface {self.interface!r}; expected one of {INTERFACES}')
        n = len(self.max_velocity)
        for name in ('kp', 'ki', 'kd', 'effort_kp', 'effort_kd', 'max_velocity'):
            value = check_finite(name, getattr(self, name))
            if value.shape != (n,):
                raise InputError(f'{name} has {value.size} values; expected {n} (one per joint)')
            if np.any(value < 0):
                raise InputError(f'{name} must be >= 0; got {value.tolist()}')
            object.__setattr__(self, name, value)
        if np.any(self.max_velocity <= 0):
            raise InputError(f'max_velocity must be > 0 rad/s; got {self.max_velocity.tolist()}')


class JointGoalController:
    """Rate-limited joint reference plus the feedback law of the chosen interface.

    Parameters
    ----------
    params : JointControlParams
    gravity : callable q -> G(q) (n,), N*m, or None
        Gravity torques of the robot model; required for the effort interface.
    mass_matrix : callable q -> M(q) (n, n), kg*m^2, or None
        Joint-space inertia; required for the effort interface.
    """

    def __init__(self, params, gravity=None, mass_matrix=None):
        if params.interface == 'effort' and (gravity is None or mass_matrix is None):
            raise InputError('gravity, mass_matrix: the effort interface needs the robot '
                             'model G(q) and M(q)')
        self.params = params
        self.gravity = gravity
        self.mass_matrix = mass_matrix
        self.n = len(params.max_velocity)
        self.pid = PID(params.kp, params.ki, params.kd)
        self.goal = None
        self.q_ref = None

    def reset(self):
        self.pid.reset()
        self.goal = None
        self.q_ref = None

    def set_goal(self, q_goal):
        """New joint goal, rad (n,). The reference starts from where it is now."""
        q_goal = check_finite('q_goal', q_goal)
        if q_goal.shape != (self.n,):
            raise InputError(f'q_goal has {q_goal.size} values; expected {self.n}')
        self.goal = q_goal.copy()

    def update(self, q, qd, dt):
        """One control tick: measured q (rad), qd (rad/s), tick length dt (s) -> command.

        The command is rad (position), rad/s (velocity) or N*m (effort). Without a goal the
        controller holds the first measured position.
        """
        q = check_finite('q', q)
        qd = check_finite('qd', qd)
        if not (dt > 0 and np.isfinite(dt)):
            raise InputError(f'dt must be a finite number > 0 s; got {dt}')
        if self.q_ref is None:
            self.q_ref = q.copy()
        if self.goal is None:
            self.goal = q.copy()
        step = np.clip(self.goal - self.q_ref, -self.params.max_velocity * dt,
                       self.params.max_velocity * dt)
        self.q_ref = self.q_ref + step
        qd_ref = step / dt
        p = self.params
        if p.interface == 'position':
            return self.q_ref + self.pid.update(self.q_ref, q, dt)
        if p.interface == 'velocity':
            return qd_ref + self.pid.update(self.q_ref, q, dt)
        accel = p.effort_kp * (self.q_ref - q) + p.effort_kd * (qd_ref - qd)
        return self.gravity(q) + self.mass_matrix(q) @ accel

    @property
    def goal_reached_reference(self):
        """True once the reference has arrived at the goal (the arm may still settle)."""
        return self.goal is not None and self.q_ref is not None and \
            bool(np.all(self.q_ref == self.goal))
