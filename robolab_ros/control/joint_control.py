"""Joint-space control of a manipulator: track a desired joint state (L3.3, L6).

The desired state (q_d, qd_d, qdd_d) comes from the executed trajectory
(:mod:`robolab_ros.trajectories.execution`); a feedback law per command interface turns it
into the motor command. With e = q_d - q and e_dot = qd_d - qd:

- position interface (§3.3.1, position-controlled motor, I = K (q_c - q_m) (3.3)): the
  command is the reference position plus a per-joint PID correction (2.28),
  q_c = sat(r + Kp e + Ki int(e) dt + Kd e_dot) with e = r - q, so the motor's own stiffness
  does the work and the integral removes any droop gravity leaves;
- velocity interface: joint_trajectory_controller's law on the reference,
  qd_c = sat(r_dot + Kp e + Ki int(e) dt + Kd e_dot) (velocity feed-forward plus PID (2.28)).

  The PID is :class:`robolab_ros.control.pid.PID`, one object for all joints: the D term is
  Kd e_dot / (tau_f s + 1), the measured velocity error filtered with the time constant
  ``tau_f`` (0: unfiltered), and ``sat`` limits the command to the URDF's limits, the
  position command to [lower, upper] and the velocity command to +-velocity, with
  anti-windup (``anti_windup``: 'clamp' stops the integrator while the command is at a limit
  and the error pushes further, 'back_calculation' bleeds it off, 'none' lets it wind up),
  so a joint held at a limit recovers without the overshoot of a wound-up integral.

  The integral is conditional: a joint's error is integrated only while its reference is
  (nearly) at rest, |r_dot| < ``integrate_below``. While the reference moves, the measured
  position lags it by the loop's transport delay, and integrating that lag winds up (a step
  overshoots and settles slowly back); the droop the integral is for shows at rest.

  The reference r of these two interfaces is the desired state passed through a
  :class:`ReferenceModel`, r_ddot = qdd_d + Kd_r (qd_d - r_dot) + Kp_r (q_d - r): a
  trajectory that starts where r is passes unchanged (r = q_d), a step of q_d becomes the
  critically damped response of omega_n (settling in 5.8 / omega_n). Without it a step goes
  straight to the motor's servo, which saturates at its effort limit and overshoots
  (joint_trajectory_controller forwards the step all the same; ``reference_omega_n = 0``
  does that here);
- effort interface (§3.3.2, torque-controlled motor), three laws on the desired state
  itself (e = q_d - q):

  ``'pd_gravity'`` (3.6), PD plus gravity compensation with constant diagonal gains,
  tau = G(q) + Kq e + Dq e_dot (Kq in N m/rad, Dq in N m s/rad per joint);

  ``'inertia_pd'``, the same PD weighted by the joint-space inertia,
  tau = G(q) + M(q) (Kp e + Kd e_dot) (Kp in 1/s^2, Kd in 1/s);

  ``'computed_torque'`` (6.5), tau = M(q) (qdd_d + Kd e_dot + Kp e) + C(q, qd) qd + G(q):
  the error obeys e_ddot + Kd e_dot + Kp e = 0 exactly when the model is exact.

Why the inertia weighting: a 7-DoF arm's M(q) spans orders of magnitude from the wrist to
the shoulder. Constant diagonal gains fast enough for the shoulder make the light, coupled
wrist modes unstable at a ms control tick with a few ms of transport delay: the damping
term of the lightest mode must satisfy roughly Dq dt / m < 1. With M(q) in the loop every
joint behaves as a unit mass and one Kp, Kd (omega_n^2, 2 zeta omega_n) fit all joints.
:func:`pd_loop_spectral_radius` evaluates the sampled, delayed PD loop linearised at a
configuration, so the stable gain range of ``'pd_gravity'`` is computed rather than guessed
(the iiwa's ranges: README, "joint_controller"). Use 'pd_gravity' near the pose its gains
were scaled for (:func:`diagonal_pd_gains`), and the inertia-weighted laws for motion.

Pure numpy; the ``joint_controller`` node converts messages and calls :meth:`update`. The
effort laws are each one inverse dynamics evaluation where the model offers ``rnea``
(computed torque is RNEA(q, qd, a), inertia-weighted PD + G is RNEA(q, 0, a)), and the
per-tick inputs get a cheap screen (shape and a finite sum) with the full check and its
message only when it trips.
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.control.pid import ANTI_WINDUP, PID
from robolab_ros.errors import DimensionError, InputError, check_finite

INTERFACES = ('position', 'velocity', 'effort')
EFFORT_LAWS = ('computed_torque', 'inertia_pd', 'pd_gravity')


@dataclass(frozen=True)
class JointControlParams:
    """Gains per joint (arrays of n) of the chosen interface and law.

    Attributes
    ----------
    interface : str
        'position', 'velocity' or 'effort'.
    kp, ki, kd : ndarray (n,)
        PID gains of the position/velocity interfaces. Position commands: kp dimensionless,
        ki 1/s, kd s; velocity commands: kp 1/s, ki 1/s^2, kd dimensionless.
    effort_law : str
        'computed_torque', 'inertia_pd' or 'pd_gravity'.
    effort_kp, effort_kd : ndarray (n,)
        Gains of 'computed_torque' and 'inertia_pd' in acceleration units, 1/s^2 and 1/s
        (multiplied by M(q)): omega_n^2 and 2 zeta omega_n of each joint's error dynamics.
    pd_kp, pd_kd : ndarray (n,)
        Gains Kq (N m/rad) and Dq (N m s/rad) of 'pd_gravity' (3.6).
    reference_omega_n : ndarray (n,)
        Natural frequency (rad/s) of the reference model of the position and velocity
        interfaces; 0 passes the desired state straight through.
    reference_zeta : float
        Its damping ratio.
    integrate_below : float
        The PID integrates a joint's error only while its reference speed is below this,
        rad/s (inf: always).
    tau_f : float or ndarray (n,)
        Time constant of the PID's derivative filter, s (>= 0; 0: no filter).
    anti_windup : str
        'clamp', 'back_calculation' or 'none' (:class:`robolab_ros.control.pid.PID`).
    """

    interface: str
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    effort_law: str = 'computed_torque'
    effort_kp: np.ndarray = None
    effort_kd: np.ndarray = None
    pd_kp: np.ndarray = None
    pd_kd: np.ndarray = None
    reference_omega_n: np.ndarray = None
    reference_zeta: float = 1.0
    integrate_below: float = 0.01
    tau_f: np.ndarray = 0.0
    anti_windup: str = 'clamp'

    def __post_init__(self):
        if self.interface not in INTERFACES:
            raise InputError(f'interface {self.interface!r}; expected one of {INTERFACES}')
        if self.effort_law not in EFFORT_LAWS:
            raise InputError(f'effort_law {self.effort_law!r}; expected one of {EFFORT_LAWS}')
        n = np.asarray(self.kp).size
        if not (np.isfinite(self.reference_zeta) and self.reference_zeta > 0):
            raise InputError(f'reference_zeta must be > 0; got {self.reference_zeta}')
        if not self.integrate_below > 0:
            raise InputError(f'integrate_below must be > 0 rad/s; got {self.integrate_below}')
        if self.anti_windup not in ANTI_WINDUP:
            raise InputError(f'anti_windup {self.anti_windup!r}; expected one of {ANTI_WINDUP}')
        if np.ndim(self.tau_f) == 0 and self.tau_f is not None:
            object.__setattr__(self, 'tau_f', np.full(n, float(self.tau_f)))
        for name in ('kp', 'ki', 'kd', 'effort_kp', 'effort_kd', 'pd_kp', 'pd_kd',
                     'reference_omega_n', 'tau_f'):
            raw = getattr(self, name)
            value = np.zeros(n) if raw is None else check_finite(name, raw).reshape(-1)
            if value.shape != (n,):
                raise InputError(f'{name} has {value.size} values; expected {n} (one per joint)')
            if np.any(value < 0):
                raise InputError(f'{name} must be >= 0; got {value.tolist()}')
            object.__setattr__(self, name, value)

    @property
    def n(self):
        return self.kp.size


class ReferenceModel:
    """A unit mass per joint under computed-torque PD that follows the desired state:
    r_ddot = qdd_d + Kd (qd_d - r_dot) + Kp (q_d - r), Kp = omega_n^2, Kd = 2 zeta omega_n.

    Each tick advances r from the previous tick with the acceleration of the previous tick's
    desired state held over the tick (exact for a constant acceleration), so a desired state
    sampled at the ticks is followed with an error of the order of jerk * dt / Kp; a step of
    q_d starts to act one tick later. It starts on the first desired state it sees. Joints
    with omega_n = 0 pass q_d, qd_d, qdd_d through.

    Parameters
    ----------
    omega_n : array (n,)
        rad/s, >= 0.
    zeta : float
    """

    def __init__(self, omega_n, zeta=1.0):
        self.set_gains(omega_n, zeta)
        self.reset()

    def set_gains(self, omega_n, zeta=1.0):
        """Change omega_n (rad/s, (n,)) and zeta between ticks, keeping the state (r, r_dot):
        the reference stays continuous, only its acceleration from the next tick on
        changes. A joint switched to omega_n = 0 jumps to its desired state."""
        omega_n = check_finite('omega_n', omega_n).reshape(-1)
        if np.any(omega_n < 0):
            raise InputError(f'omega_n must be >= 0 rad/s; got {omega_n.tolist()}')
        if getattr(self, 'omega_n', None) is not None and omega_n.shape != self.omega_n.shape:
            raise DimensionError(f'omega_n has {omega_n.size} values; expected '
                                 f'{self.omega_n.size}')
        self.omega_n = omega_n
        self.kp, self.kd = second_order_gains(self.omega_n, zeta)
        self.on = self.omega_n > 0
        self._all_on = bool(self.on.all())

    def reset(self):
        """Forget the state: the next update starts on its desired state."""
        self.r = None
        self.r_dot = None
        self.a = None

    def _acceleration(self, q_d, qd_d, qdd_d):
        return qdd_d + self.kd * (qd_d - self.r_dot) + self.kp * (q_d - self.r)

    def update(self, q_d, qd_d, qdd_d, dt):
        """Advance one tick of ``dt`` s -> (r, r_dot, r_ddot) at the desired state's time."""
        q_d, qd_d, qdd_d = (np.asarray(x, dtype=float) for x in (q_d, qd_d, qdd_d))
        self._advance(q_d, qd_d, qdd_d, dt)
        return self.r.copy(), self.r_dot.copy(), self.a.copy()

    def _advance(self, q_d, qd_d, qdd_d, dt):
        """:meth:`update` of float arrays, the state updated in place of copies returned."""
        if self.r is None:
            self.r, self.r_dot = q_d.copy(), qd_d.copy()
        else:
            a = self.a
            r = self.r + self.r_dot * dt + a * (0.5 * dt * dt)
            r_dot = self.r_dot + a * dt
            if not self._all_on:
                r, r_dot = np.where(self.on, r, q_d), np.where(self.on, r_dot, qd_d)
            self.r, self.r_dot = r, r_dot
        a = self._acceleration(q_d, qd_d, qdd_d)
        self.a = a if self._all_on else np.where(self.on, a, qdd_d)


class JointTrackingController:
    """Feedback law of one command interface: desired joint state -> command.

    Parameters
    ----------
    params : JointControlParams
    model : object with ``gravity(q)``, ``mass_matrix(q)``, ``nonlinear_effects(q, qd)``
        The robot model (e.g. :class:`robolab_ros.manipulator.model.RobotModel`); required
        for the effort interface. Its ``lower``/``upper`` (rad) and ``velocity_limit``
        (rad/s), the URDF's ``<limit>``, bound the position and velocity commands.
    limits : (lower, upper) of arrays (n,), optional
        Command limits in the command's units instead of the model's (+-inf: none).

    Notes
    -----
    A URDF joint without a velocity limit has ``velocity_limit`` 0 in pinocchio; such a
    joint's velocity command is not limited (a limit of 0 would freeze it).
    """

    def __init__(self, params, model=None, limits=None):
        if params.interface == 'effort' and model is None:
            raise InputError('model: the effort interface needs the robot model (G(q), M(q), '
                             'C(q, qd) qd)')
        self.params = params
        self.model = model
        self.n = params.n
        self.reference = ReferenceModel(params.reference_omega_n, params.reference_zeta)
        self.lower, self.upper = self._limits(params.interface, model, limits)
        # the PID (2.28) of the position/velocity interfaces, all joints in one object: P on
        # e = r - q, D on the measured e_dot = r_dot - qd filtered by 1/(tau_f s + 1), the
        # reference r or r_dot as feed-forward inside the limits
        self.pid = PID(params.kp, params.ki, params.kd, tau_f=params.tau_f,
                       u_min=self.lower, u_max=self.upper, anti_windup=params.anti_windup)
        self._rnea = getattr(model, 'rnea', None)          # one call per effort tick
        self._zeros = np.zeros(self.n)
        self._shape = (self.n,)
        self._flags(params)
        self.reset()

    def _limits(self, interface, model, limits):
        n = self.n
        if limits is not None:
            lo, hi = (np.asarray(v, dtype=float).reshape(-1) for v in limits)
            if np.isnan(lo).any() or np.isnan(hi).any():
                raise InputError(f'command limits must be numbers (+-inf for none); got '
                                 f'{lo.tolist()}, {hi.tolist()}')
        elif model is not None and interface == 'position':
            lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
        elif model is not None and interface == 'velocity':
            v = np.asarray(model.velocity_limit, float)
            v = np.where(v > 0, v, np.inf)
            lo, hi = -v, v
        else:
            lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
        if lo.shape != (n,) or hi.shape != (n,):
            raise DimensionError(f'command limits have {lo.size} and {hi.size} values; '
                                 f'expected {n} (one per joint)')
        if np.any(lo > hi):
            raise InputError(f'command limits: lower {lo.tolist()} above upper {hi.tolist()}')
        return lo.copy(), hi.copy()

    def _flags(self, params):
        self._conditional = bool(np.isfinite(params.integrate_below))

    @property
    def integral(self):
        """The I term of the PID (2.28), in command units (n,)."""
        return self.pid.integral

    def reset(self):
        """Clear the integrator, the derivative filter and the reference model."""
        self.pid.reset()
        self.reference.reset()

    def set_params(self, params):
        """New gains between ticks, bumpless where the law allows it; the state is kept.

        The interface and the effort law stay (a new controller is a restart). PID
        (position/velocity interfaces, :meth:`PID.set_gains`): the integral absorbs the
        change of the P and D terms at the last tick's error and filtered rate,
        I += (Kp_old - Kp_new) e + (Kd_old - Kd_new) d, so Kp e + I + Kd d is continuous
        (control_toolbox's PID rescales its integral on a gain change for the same reason);
        the integral is stored in output units, so a change of Ki moves nothing. Where the
        new Ki is 0 there is no integrator to absorb the change (an offset that never decays
        would be worse) and the command steps by the gain change times the error, as it does
        for the effort laws (PD, no integrator). A new tau_f keeps the filter's state (no
        jump of D), a new anti-windup mode acts from the next tick. The reference model
        keeps its state (r, r_dot): a new omega_n or zeta changes its acceleration from the
        next tick on, not its position.

        Parameters
        ----------
        params : JointControlParams
            Same interface, effort law and number of joints.
        """
        old = self.params
        if params.interface != old.interface or params.effort_law != old.effort_law:
            raise InputError(f'interface/effort_law {params.interface!r}/'
                             f'{params.effort_law!r}: a running controller keeps '
                             f'{old.interface!r}/{old.effort_law!r}')
        if params.n != self.n:
            raise DimensionError(f'params have {params.n} joints; expected {self.n}')
        self.reference.set_gains(params.reference_omega_n, params.reference_zeta)
        self.pid.set_gains(params.kp, params.ki, params.kd, bumpless=True)
        self.pid.set_filter(params.tau_f)
        self.pid.anti_windup = params.anti_windup
        self.params = params
        self._flags(params)

    def _vec(self, name, v):
        arr = np.asarray(v, dtype=float)
        if arr.shape == (self.n,) and math.isfinite(sum(arr.tolist())):
            return arr                                    # the per-tick screen
        v = check_finite(name, v)
        if v.shape != (self.n,):
            raise DimensionError(f'{name} has shape {v.shape}; expected ({self.n},)')
        return v

    def _inputs(self, q_d, qd_d, qdd_d, q, qd):
        """The five inputs as float (n,) arrays, checked: one screen for all (shapes and a
        finite sum), the per-argument check and its message when it trips."""
        arrays = [np.asarray(x, dtype=float) for x in (q_d, qd_d, qdd_d, q, qd)]
        shape = self._shape
        if all(a.shape == shape for a in arrays) and \
                math.isfinite(sum(sum(a.tolist()) for a in arrays)):
            return arrays
        return [self._vec(name, v) for name, v in
                zip(('q_d', 'qd_d', 'qdd_d', 'q', 'qd'), (q_d, qd_d, qdd_d, q, qd))]

    def update(self, q_d, qd_d, qdd_d, q, qd, dt):
        """One tick: desired q_d (rad), qd_d (rad/s), qdd_d (rad/s^2), measured q, qd, tick
        dt (s) -> command (rad, rad/s or N m, (n,))."""
        q_d, qd_d, qdd_d, q, qd = self._inputs(q_d, qd_d, qdd_d, q, qd)
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError(f'dt must be a finite number > 0 s; got {dt}')
        p = self.params
        if p.interface != 'effort':
            ref = self.reference
            ref._advance(q_d, qd_d, qdd_d, dt)
            r, r_dot = ref.r, ref.r_dot
            # conditional integration: only while the reference is (nearly) at rest
            at_rest = np.abs(r_dot) < p.integrate_below if self._conditional else None
            # (2.28) with feed-forward, limited to the URDF's limits, anti-windup
            return self.pid.step(r - q, r_dot - qd, dt,
                                 r if p.interface == 'position' else r_dot, at_rest)
        e = q_d - q
        e_dot = qd_d - qd
        m = self.model
        if p.effort_law == 'pd_gravity':     # tau_load = G(q) (3.5) plus the PD of (3.6)
            return m.gravity(q) + p.pd_kp * e + p.pd_kd * e_dot
        if p.effort_law == 'inertia_pd':                 # G + M a = RNEA(q, 0, a)
            a = p.effort_kp * e + p.effort_kd * e_dot
            if self._rnea is not None:
                return self._rnea(q, self._zeros, a)
            return m.gravity(q) + m.mass_matrix(q) @ a
        # computed torque: M (qdd_d + Kd e_dot + Kp e) + C qd + G = RNEA(q, qd, a)
        a = qdd_d + p.effort_kd * e_dot + p.effort_kp * e
        if self._rnea is not None:
            return self._rnea(q, qd, a)
        return m.mass_matrix(q) @ a + m.nonlinear_effects(q, qd)


def second_order_gains(omega_n, zeta=1.0):
    """(Kp, Kd) = (omega_n^2, 2 zeta omega_n) of e_ddot + Kd e_dot + Kp e = 0 (2.3.2)."""
    omega_n = np.asarray(omega_n, dtype=float)
    return omega_n ** 2, 2.0 * zeta * omega_n


def diagonal_pd_gains(M, omega_n, zeta=1.0):
    """Gains (Kq, Dq) of 'pd_gravity' (3.6) scaled per joint by the diagonal of M:
    Kq_j = omega_n^2 M_jj (N m/rad), Dq_j = 2 zeta omega_n M_jj (N m s/rad)."""
    m = np.diag(check_finite('M', M))
    kp, kd = second_order_gains(omega_n, zeta)
    return kp * m, kd * m


def pd_loop_spectral_radius(M, Kq, Dq, dt, delay_ticks=1):
    """Spectral radius of the sampled PD loop tau = Kq e - Dq qd on M qdd = tau, linearised.

    The plant M qdd = tau (gravity compensated exactly, velocity terms neglected: the
    linearisation about rest at one configuration) is sampled with a zero-order hold of
    ``dt`` and the torque applied ``delay_ticks`` ticks after the state it is computed from.
    The loop is stable when the radius is below 1.

    Parameters
    ----------
    M : array (n, n)
        Joint-space inertia at the configuration (kg m^2).
    Kq, Dq : array (n,) or (n, n)
        Stiffness (N m/rad) and damping (N m s/rad); a vector is a diagonal gain; pass
        ``M @ diag(Kp)`` for the inertia-weighted law.
    dt : float
        Control tick (s).
    delay_ticks : int
        Whole ticks between the measurement and the torque taking effect (>= 0).

    Returns
    -------
    float
    """
    from scipy.linalg import expm

    M = check_finite('M', M)
    n = M.shape[0]
    if M.shape != (n, n):
        raise DimensionError(f'M has shape {M.shape}; expected (n, n)')
    K = np.diag(Kq) if np.ndim(Kq) == 1 else np.asarray(Kq, dtype=float)
    D = np.diag(Dq) if np.ndim(Dq) == 1 else np.asarray(Dq, dtype=float)
    d = int(delay_ticks)
    if d < 0 or not (dt > 0):
        raise InputError(f'dt must be > 0 s and delay_ticks >= 0; got {dt}, {delay_ticks}')
    Minv = np.linalg.inv(M)
    # continuous plant x = [q, qd], xdot = A x + B tau, discretised exactly (ZOH)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, n)), Minv])
    big = np.zeros((3 * n, 3 * n))
    big[:2 * n, :2 * n] = A * dt
    big[:2 * n, 2 * n:] = B * dt
    E = expm(big)
    Ad, Bd = E[:2 * n, :2 * n], E[:2 * n, 2 * n:]
    Kx = -np.hstack([K, D])           # tau_k = Kx x_{k - d}   (reference 0)
    # augmented state [x_k, tau_{k-1}, ..., tau_{k-d}]: tau applied at k is Kx x_{k-d}
    if d == 0:
        Acl = Ad + Bd @ Kx
    else:
        size = 2 * n + d * n
        Acl = np.zeros((size, size))
        Acl[:2 * n, :2 * n] = Ad
        Acl[:2 * n, 2 * n + (d - 1) * n:] = Bd              # apply the oldest stored torque
        Acl[2 * n:3 * n, :2 * n] = Kx                        # newest torque from x_k
        for i in range(1, d):
            Acl[2 * n + i * n:2 * n + (i + 1) * n, 2 * n + (i - 1) * n:2 * n + i * n] = \
                np.eye(n)
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))


def predicted_step_metrics(params, mass_diagonal=None, duration=3.0, dt=0.002,
                           settling_band=0.02):
    """Step response (2.3.2) each joint would have under the chosen law in the ideal case.

    Position/velocity interfaces: the reference model (a perfect servo follows it); effort,
    'computed_torque' and 'inertia_pd': e_ddot + Kd e_dot + Kp e = 0; 'pd_gravity':
    M_jj e_ddot + Dq e_dot + Kq e = 0 with ``mass_diagonal`` (kg m^2). The closed forms are
    the mass-spring-damper (2.20) of :class:`robolab_ros.control.lti.MassSpringDamper`.

    Returns
    -------
    list of StepMetrics or None per joint
        None where the law gives no model (reference_omega_n = 0: the servo alone decides).
    """
    from robolab_ros.control.lti import MassSpringDamper, step_metrics

    n = params.n
    if params.interface != 'effort':
        kp, kd = second_order_gains(params.reference_omega_n, params.reference_zeta)
        m = np.ones(n)
    elif params.effort_law == 'pd_gravity':
        if mass_diagonal is None:
            raise InputError("mass_diagonal: 'pd_gravity' needs the diagonal of M(q)")
        kp, kd, m = params.pd_kp, params.pd_kd, check_finite('mass_diagonal', mass_diagonal)
    else:
        kp, kd, m = params.effort_kp, params.effort_kd, np.ones(n)
    t = np.arange(0.0, duration + dt / 2, dt)
    out = []
    for j in range(n):
        if kp[j] <= 0:
            out.append(None)
            continue
        msd = MassSpringDamper(m[j], kd[j], kp[j])
        y = msd.state_space().response(t, u=np.full(t.size, kp[j])).y[:, 0]
        out.append(step_metrics(t, y, final_value=1.0, settling_band=settling_band))
    return out
