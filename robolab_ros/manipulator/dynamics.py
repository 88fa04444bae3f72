"""Dynamic simulation of a manipulator (6.5), (6.8), (6.9): the main loop and its integrators.

The plant is any forward-dynamics function ``qdd = accel(q, qd, tau)``: the closed-form
2-DoF model (:func:`robolab_ros.manipulator.planar.planar_forward_dynamics`), or a URDF robot
through pinocchio's ABA (:meth:`RobotModel.aba`). Each step integrates (6.9)

    qd <- qd + dt qdd,   q <- q + dt qd

either by semi-implicit Euler, which uses the new qd for q (first order; symplectic, so
energy-bounded, only for a constant inertia, not for an arm whose M depends on q), or by
classical 4th-order Runge-Kutta (energy error O(dt^4)). The torque is held
constant over a step (zero-order hold, as a digital controller applies it).
"""

from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import DimensionError, InputError, check_finite

METHODS = ('semi_implicit_euler', 'rk4')


def semi_implicit_euler_step(accel, q, qd, tau, dt):
    """One step of (6.9): qd1 = qd + dt accel(q, qd, tau), q1 = q + dt qd1. Returns (q1, qd1)."""
    qd1 = qd + dt * accel(q, qd, tau)
    return q + dt * qd1, qd1


def rk4_step(accel, q, qd, tau, dt):
    """One classical Runge-Kutta step of d/dt (q, qd) = (qd, accel(q, qd, tau))."""
    a1 = accel(q, qd, tau)
    q2, qd2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
    a2 = accel(q2, qd2, tau)
    q3, qd3 = q + 0.5 * dt * qd2, qd + 0.5 * dt * a2
    a3 = accel(q3, qd3, tau)
    q4, qd4 = q + dt * qd3, qd + dt * a3
    a4 = accel(q4, qd4, tau)
    q1 = q + dt / 6.0 * (qd + 2 * qd2 + 2 * qd3 + qd4)
    qd1 = qd + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q1, qd1


_STEPS = {'semi_implicit_euler': semi_implicit_euler_step, 'rk4': rk4_step}


class ArmSimulator:
    """A simulated arm: state (q, qd), advanced by :meth:`update` with a torque (6.8), (6.9).

    Parameters
    ----------
    accel : callable (q, qd, tau) -> qdd
        Forward dynamics, rad/s^2.
    q0, qd0 : array_like (n,)
        Initial state, rad and rad/s.
    method : str
        ``'semi_implicit_euler'`` or ``'rk4'``.
    """

    def __init__(self, accel, q0, qd0=None, method='rk4'):
        if method not in METHODS:
            raise InputError(f'method must be one of {METHODS}; got {method!r}')
        self.accel = accel
        self.method = method
        self._step = _STEPS[method]
        self._q0 = check_finite('q0', q0).reshape(-1).copy()
        n = len(self._q0)
        self._qd0 = np.zeros(n) if qd0 is None else check_finite('qd0', qd0).reshape(-1).copy()
        if self._qd0.shape != (n,):
            raise DimensionError(f'qd0 has length {len(self._qd0)}; expected {n}')
        self.n = n
        self.reset()

    def reset(self, q0=None, qd0=None):
        """Back to the initial state (or to a new one); time to 0."""
        if q0 is not None:
            self._q0 = self._state('q0', q0)
        if qd0 is not None:
            self._qd0 = self._state('qd0', qd0)
        self.q = self._q0.copy()
        self.qd = self._qd0.copy()
        self.t = 0.0

    def _state(self, name, value):
        arr = check_finite(name, value)
        if arr.shape != (self.n,):
            raise DimensionError(f'{name} has shape {arr.shape}; expected ({self.n},)')
        return arr.copy()

    def update(self, tau, dt):
        """Advance by ``dt`` s with joint torque ``tau`` (N m, held over the step).

        Returns (q, qd) after the step.
        """
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f'dt must be finite and > 0 s; got {dt!r}')
        tau = self._state('tau', tau) if tau is not None else np.zeros(self.n)
        self.q, self.qd = self._step(self.accel, self.q, self.qd, tau, dt)
        self.t += dt
        return self.q, self.qd


@dataclass(frozen=True)
class SimulationResult:
    """Sampled trajectory of :func:`simulate`: t (N+1,), q and qd (N+1, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray


def simulate(accel, q0, qd0, dt, duration, controller=None, method='rk4'):
    """The main loop of (6.5): a fixed-step for-loop over ``duration`` s.

    Parameters
    ----------
    accel : callable (q, qd, tau) -> qdd
        Forward dynamics.
    q0, qd0 : array_like (n,)
        Initial state.
    dt, duration : float
        Step and total time, s (``round(duration / dt)`` steps).
    controller : callable (t, q, qd) -> tau, optional
        Torque law evaluated once per step (default: zero torque).
    method : str
        ``'semi_implicit_euler'`` or ``'rk4'``.
    """
    sim = ArmSimulator(accel, q0, qd0, method=method)
    steps = int(round(float(duration) / float(dt)))
    if steps < 1:
        raise InputError(f'duration {duration!r} s must hold at least one step of {dt!r} s')
    t = np.arange(steps + 1) * float(dt)
    Q = np.empty((steps + 1, sim.n))
    QD = np.empty((steps + 1, sim.n))
    Q[0], QD[0] = sim.q, sim.qd
    zero = np.zeros(sim.n)
    step, q, qd = sim._step, sim.q, sim.qd
    for k in range(steps):
        tau = zero if controller is None else np.asarray(controller(t[k], q, qd), dtype=float)
        q, qd = step(accel, q, qd, tau, dt)
        Q[k + 1], QD[k + 1] = q, qd
    return SimulationResult(t, Q, QD)


def forward_dynamics(model, q, qd, tau, f_ext=None):
    """(6.8) for a URDF robot: qdd = M^-1 (tau - C qd - G - J^T F_ext), rad/s^2, by ABA.

    Parameters
    ----------
    model : RobotModel
    q, qd, tau : array_like (n,)
        rad, rad/s, N m.
    f_ext : array_like (6,) or (3,), optional
        Force (and moment) the endpoint applies to the environment, base-frame axes, N (N m):
        the F of (6.6); (3,) is a pure force at the endpoint.
    """
    if f_ext is None:
        return model.aba(q, qd, tau)
    f = check_finite('f_ext', f_ext)
    if f.shape not in ((3,), (6,)):
        raise DimensionError(f'f_ext has shape {f.shape}; expected (3,) or (6,) (N, N m)')
    J = model.jacobian(q)[:len(f)]
    return model.aba(q, qd, np.asarray(tau, dtype=float) - J.T @ f)
