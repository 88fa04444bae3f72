"""Joint control laws (L3.3, 3.6, 6.5): PID with a reference model for the position and
velocity interfaces; PD + gravity (3.6), inertia-weighted PD + G and computed torque for the
effort interface. References: pinocchio's RNEA (tau = M a + C qd + G), closed-form second-order
responses, closed-loop simulation of the iiwa by pinocchio's ABA (forward dynamics (6.8)) at a
2 ms tick with one tick of delay, and the step-response metrics of the LTI core.
"""

import contextlib
import os
import time

import numpy as np
import pytest

from robolab_ros.control.joint_control import (JointControlParams, JointTrackingController,
                                               ReferenceModel, diagonal_pd_gains,
                                               pd_loop_spectral_radius, predicted_step_metrics,
                                               second_order_gains)
from robolab_ros.control.lti import step_metrics
from robolab_ros.errors import DimensionError, InputError
from robolab_ros.robots import IIWA_READY
from robolab_ros.trajectories.profiles import QuinticProfile

READY = np.array(IIWA_READY)
DT = 0.002


def params(interface, law='computed_torque', n=7, **kw):
    base = dict(kp=[0.1] * n, ki=[1.0] * n, kd=[0.0] * n, effort_law=law,
                effort_kp=[100.0] * n, effort_kd=[20.0] * n, pd_kp=[50.0] * n, pd_kd=[5.0] * n,
                reference_omega_n=[10.0] * n)
    base.update(kw)
    return JointControlParams(interface, **base)


# --------------------------------------------------------------------------- the laws

def test_position_and_velocity_laws_without_reference_model_are_jtc_pid():
    n = 2
    p = params('position', n=n, kp=[2.0, 0.5], ki=[10.0, 0.0], kd=[0.1, 0.2],
               reference_omega_n=[0.0, 0.0], integrate_below=np.inf)
    c = JointTrackingController(p)
    q_d, qd_d = np.array([1.0, -1.0]), np.array([0.5, 0.0])
    q, qd = np.array([0.8, -0.9]), np.array([0.3, 0.1])
    e, e_dot = q_d - q, qd_d - qd
    u1 = c.update(q_d, qd_d, np.zeros(n), q, qd, 0.01)
    np.testing.assert_allclose(u1, q_d + [2, 0.5] * e + [10 * 0.01, 0] * e + [0.1, 0.2] * e_dot)
    u2 = c.update(q_d, qd_d, np.zeros(n), q, qd, 0.01)          # the integral grows
    np.testing.assert_allclose(u2 - u1, [10 * 0.01 * e[0], 0.0])
    v = JointTrackingController(params('velocity', n=n, kp=[3.0, 3.0], ki=[0, 0], kd=[0, 0],
                                       reference_omega_n=[0, 0]))
    np.testing.assert_allclose(v.update(q_d, qd_d, np.zeros(n), q, qd, 0.01), qd_d + 3 * e)


def test_the_integral_acts_only_while_the_reference_is_at_rest():
    p = params('position', n=2, kp=[0.0, 0.0], ki=[10.0, 10.0], kd=[0.0, 0.0],
               reference_omega_n=[0.0, 0.0], integrate_below=0.01)
    c = JointTrackingController(p)
    q_d, qd_d = np.array([1.0, 1.0]), np.array([0.5, 0.005])    # joint 0 moving, 1 at rest
    q = np.zeros(2)
    for _ in range(10):
        u = c.update(q_d, qd_d, np.zeros(2), q, np.zeros(2), 0.01)
    np.testing.assert_allclose(u - q_d, [0.0, 10 * 10 * 0.01 * 1.0])


def test_effort_laws_against_pinocchio_rnea(iiwa):
    rng = np.random.default_rng(3)
    q = READY + rng.normal(0, 0.2, 7)
    qd = rng.normal(0, 0.5, 7)
    q_d, qd_d, qdd_d = q + rng.normal(0, 0.05, 7), rng.normal(0, 0.5, 7), rng.normal(0, 1, 7)
    e, e_dot = q_d - q, qd_d - qd
    ct = JointTrackingController(params('effort', 'computed_torque'), iiwa)
    # computed torque = M (qdd_d + Kd e_dot + Kp e) + C qd + G = RNEA(q, qd, a)
    np.testing.assert_allclose(ct.update(q_d, qd_d, qdd_d, q, qd, DT),
                               iiwa.rnea(q, qd, qdd_d + 20 * e_dot + 100 * e), atol=1e-9)
    ipd = JointTrackingController(params('effort', 'inertia_pd'), iiwa)
    np.testing.assert_allclose(ipd.update(q_d, qd_d, qdd_d, q, qd, DT),
                               iiwa.rnea(q, np.zeros(7), 20 * e_dot + 100 * e), atol=1e-9)
    pdg = JointTrackingController(params('effort', 'pd_gravity'), iiwa)
    np.testing.assert_allclose(pdg.update(q_d, qd_d, qdd_d, q, qd, DT),
                               iiwa.rnea(q, np.zeros(7), np.zeros(7)) + 50 * e + 5 * e_dot,
                               atol=1e-9)


def test_effort_laws_against_crba_coriolis_and_gravity_and_without_rnea(iiwa):
    """Computed torque M a + C qd + G and inertia-weighted PD G + M a from pinocchio's CRBA,
    Coriolis matrix and gravity (not RNEA), on the RNEA path and on a model that offers only
    gravity, mass_matrix and nonlinear_effects."""
    class NoRnea:
        def __init__(self, model):
            self.gravity, self.mass_matrix = model.gravity, model.mass_matrix
            self.nonlinear_effects = model.nonlinear_effects

    rng = np.random.default_rng(4)
    q = READY + rng.normal(0, 0.2, 7)
    qd = rng.normal(0, 0.5, 7)
    q_d, qd_d, qdd_d = q + rng.normal(0, 0.05, 7), rng.normal(0, 0.5, 7), rng.normal(0, 1, 7)
    e, e_dot = q_d - q, qd_d - qd
    M, C, G = iiwa.mass_matrix(q), iiwa.coriolis_matrix(q, qd), iiwa.gravity(q)
    expected = {'computed_torque': M @ (qdd_d + 20 * e_dot + 100 * e) + C @ qd + G,
                'inertia_pd': G + M @ (20 * e_dot + 100 * e)}
    for law, tau in expected.items():
        for model in (iiwa, NoRnea(iiwa)):
            c = JointTrackingController(params('effort', law), model)
            np.testing.assert_allclose(c.update(q_d, qd_d, qdd_d, q, qd, DT), tau, atol=1e-9)


# --------------------------------------------------------------------------- reference model

def test_reference_model_passes_a_consistent_trajectory_and_shapes_a_step():
    prof = QuinticProfile([0.0, 1.0], [1.0, -0.5], 1.5)
    ref = ReferenceModel([10.0, 10.0])
    t = np.arange(0.0, 2.0, DT)
    q, qd, qdd = prof.sample(t)
    r = np.array([ref.update(q[k], qd[k], qdd[k], DT)[0] for k in range(t.size)])
    assert np.abs(r - q).max() < 1e-3                     # follows without lag
    step = ReferenceModel([10.0, 0.0])
    y = np.array([step.update(np.array([1.0, 1.0]) if k else np.zeros(2), np.zeros(2),
                              np.zeros(2), DT)[0] for k in range(1500)])
    tt = np.arange(1500) * DT - DT
    closed = 1.0 - (1.0 + 10.0 * tt) * np.exp(-10.0 * tt)   # critically damped, omega_n 10
    assert np.abs(y[1:, 0] - closed[1:]).max() < 0.02
    np.testing.assert_array_equal(y[1:, 1], 1.0)            # omega_n = 0: passed through


# --------------------------------------------------------------------------- closed loop

def simulate(model, ctrl, q0, q_goal, T=2.0, delay_ticks=1, substeps=2):
    """The iiwa by pinocchio ABA (semi-implicit Euler, 1 ms), torques applied delay_ticks
    control ticks after the state they were computed from; returns t, q (per tick)."""
    q, qd = q0.copy(), np.zeros(model.nq)
    queue = [model.gravity(q0)] * delay_ticks
    h = DT / substeps
    ts, qs = [0.0], [q.copy()]
    for k in range(int(T / DT)):
        queue.append(ctrl.update(q_goal, np.zeros(model.nq), np.zeros(model.nq), q, qd, DT))
        tau = queue.pop(0)
        for _ in range(substeps):
            qd = qd + h * model.aba(q, qd, tau)
            q = q + h * qd
        if not np.all(np.abs(q) < 1e3):
            break                                   # diverged: stop before overflow
        ts.append((k + 1) * DT)
        qs.append(q.copy())
    return np.array(ts), np.array(qs)


@pytest.mark.parametrize('law', ['computed_torque', 'inertia_pd'])
def test_effort_step_response_meets_the_prediction(iiwa, law):
    p = params('effort', law)
    goal = READY.copy()
    goal[3] += 0.2
    t, q = simulate(iiwa, JointTrackingController(p, iiwa), READY, goal)
    m = step_metrics(t, q[:, 3], final_value=goal[3], reference=goal[3])
    pred = predicted_step_metrics(p)[3]
    assert pred.overshoot_percent == pytest.approx(0.0, abs=1e-6)
    assert pred.settling_time == pytest.approx(5.834 / 10.0, rel=1e-3)   # critical damping
    assert m.overshoot_percent < 2.0
    assert m.settling_time == pytest.approx(pred.settling_time, rel=0.1)
    others = np.delete(q - READY, 3, axis=1)
    assert np.abs(others).max() < (2e-3 if law == 'computed_torque' else 2e-2)


def test_predicted_overshoot_matches_the_underdamped_closed_form():
    zeta = 0.3
    kp, kd = second_order_gains(8.0, zeta)
    p = params('effort', effort_kp=[kp] * 7, effort_kd=[kd] * 7)
    m = predicted_step_metrics(p, duration=4.0, dt=1e-3)[0]
    assert m.overshoot_percent == pytest.approx(
        100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)), rel=1e-3)
    pos = predicted_step_metrics(params('position', reference_omega_n=[0.0] * 7))
    assert pos == [None] * 7


def test_pd_gravity_stable_range_from_the_spectral_radius_and_simulation(iiwa):
    M = iiwa.mass_matrix(READY)
    rho = pd_loop_spectral_radius
    # equal gains: damping beyond ~0.47 N m s/rad is unstable with one tick of delay
    assert rho(M, np.full(7, 10.0), np.full(7, 0.4), DT, 1) < 1.0
    assert rho(M, np.full(7, 10.0), np.full(7, 0.6), DT, 1) > 1.0
    # per-joint gains scaled by M_jj: stable to omega_n ~ 26 rad/s at the ready pose
    for wn, stable in ((20.0, True), (35.0, False)):
        K, D = diagonal_pd_gains(M, wn)
        assert (rho(M, K, D, DT, 1) < 1.0) == stable
    # the inertia-weighted law stays stable at omega_n = 100 with two ticks of delay
    kp, kd = second_order_gains(100.0)
    assert rho(M, M * kp, M * kd, DT, 2) < 1.0
    # the radius agrees with the nonlinear arm: a disturbance decays or grows
    goal = READY + 0.01
    for D, grows in ((0.3, False), (0.8, True)):
        p = params('effort', 'pd_gravity', pd_kp=[10.0] * 7, pd_kd=[D] * 7)
        t, q = simulate(iiwa, JointTrackingController(p, iiwa), READY, goal, T=0.6)
        late = np.abs(q[-50:] - goal).max()
        assert (late > 0.05 or t[-1] < 0.6 - DT / 2) == grows, (D, late)


def test_ready_scaled_pd_gains_lose_stability_elsewhere_but_inertia_weighting_does_not(iiwa):
    M0 = iiwa.mass_matrix(READY)
    K, D = diagonal_pd_gains(M0, 10.0)
    kp, kd = second_order_gains(10.0)
    rng = np.random.default_rng(0)
    diag, weighted = [], []
    for _ in range(60):
        M = iiwa.mass_matrix(iiwa.random_configuration(rng))
        diag.append(pd_loop_spectral_radius(M, K, D, DT, 1))
        weighted.append(pd_loop_spectral_radius(M, M * kp, M * kd, DT, 1))
    assert 0.0 < np.mean(np.array(diag) > 1.0) < 0.4
    assert max(weighted) < 1.0


def test_spectral_radius_of_a_unit_mass_matches_the_closed_form():
    # no delay, K = 0, D: the velocity decays by exp(-D dt) per tick (ZOH of xdot = -D x)
    r = pd_loop_spectral_radius(np.eye(1), [0.0], [5.0], 0.01, 0)
    assert r == pytest.approx(1.0, abs=1e-12)          # the position mode is marginal
    kp, kd = second_order_gains(4.0, 0.5)
    r = pd_loop_spectral_radius(np.eye(1), [kp], [kd], 1e-4, 0)
    assert r == pytest.approx(np.exp(-0.5 * 4.0 * 1e-4), rel=1e-6)   # |pole| = e^{-zeta wn dt}


# --------------------------------------------------------------------------- bad inputs

def test_bad_parameters_and_inputs_are_named():
    with pytest.raises(InputError, match='interface'):
        params('torque')
    with pytest.raises(InputError, match='effort_law'):
        params('effort', 'pid')
    with pytest.raises(InputError, match='ki has 2 values; expected 7'):
        params('position', ki=[1.0, 1.0])
    with pytest.raises(InputError, match='pd_kd must be >= 0'):
        params('effort', pd_kd=[-1.0] * 7)
    with pytest.raises(InputError, match='reference_zeta'):
        params('position', reference_zeta=0.0)
    with pytest.raises(InputError, match='integrate_below'):
        params('position', integrate_below=0.0)
    with pytest.raises(InputError, match='model'):
        JointTrackingController(params('effort'))
    c = JointTrackingController(params('position'))
    z = np.zeros(7)
    with pytest.raises(DimensionError, match='q_d has shape'):
        c.update(np.zeros(6), z, z, z, z, DT)
    with pytest.raises(InputError, match='qd must be finite'):
        c.update(z, z, z, z, np.full(7, np.nan), DT)
    with pytest.raises(InputError, match='dt'):
        c.update(z, z, z, z, z, 0.0)
    with pytest.raises(InputError, match='omega_n'):
        ReferenceModel([-1.0])
    with pytest.raises(DimensionError, match='M has shape'):
        pd_loop_spectral_radius(np.ones((2, 3)), [1, 1], [1, 1], DT)


# --------------------------------------------------------------------------- PID, limits

SERVO_T, DROOP = 0.1, 0.5       # first-order servo q' = (q_c - q)/T - w: droop w T = 0.05 rad
LIMIT, GOAL = 1.0, 0.9


def _servo_loop(anti_windup, dt=DT, duration=3.0):
    """The position-interface PID (no reference model) on a first-order servo with a droop,
    q' = (u - q)/T - w, discretised exactly (zero-order hold); the goal is 0.1 rad below the
    upper limit of the command, so the command sits at the limit during the rise."""
    p = params('position', n=1, kp=[1.0], ki=[5.0], kd=[0.0], reference_omega_n=[0.0],
               integrate_below=np.inf, anti_windup=anti_windup)
    c = JointTrackingController(p, limits=([-LIMIT], [LIMIT]))
    a = np.exp(-dt / SERVO_T)
    q = np.zeros(1)
    zero = np.zeros(1)
    qs, us = [], []
    for _ in range(int(round(duration / dt))):
        u = c.update(np.array([GOAL]), zero, zero, q, zero, dt)
        qs.append(q[0])
        us.append(u[0])
        q = a * q + (1 - a) * (u - DROOP * SERVO_T)          # exact ZOH step of the servo
    return np.arange(len(qs)) * dt, np.array(qs), np.array(us)


def _servo_reference(anti_windup, t):
    """The same loop in continuous time by scipy's solve_ivp: state (q, I),
    I' = Ki e, held where the command is beyond the limit and e pushes it further ('clamp'),
    or driven back by k_aw (sat(u) - u) ('back_calculation', k_aw = Ki/Kp = 1/tau_I)."""
    from scipy.integrate import solve_ivp
    kp, ki = 1.0, 5.0

    def f(_, x):
        q, i = x
        e = GOAL - q
        u = GOAL + kp * e + i
        us = min(max(u, -LIMIT), LIMIT)
        di = ki * e
        if anti_windup == 'clamp' and u != us and di * (u - us) > 0:
            di = 0.0
        elif anti_windup == 'back_calculation':
            di += (ki / kp) * (us - u)
        return [(us - q) / SERVO_T - DROOP, di]
    sol = solve_ivp(f, (0.0, t[-1]), [0.0, 0.0], t_eval=t, max_step=1e-3, rtol=1e-8,
                    atol=1e-10)
    return sol.y[0]


def test_a_joint_saturated_at_its_limit_recovers_without_the_windup_overshoot():
    over = {}
    for aw in ('none', 'clamp', 'back_calculation'):
        t, q, u = _servo_loop(aw)
        q_ref = _servo_reference(aw, t)
        assert np.all(u <= LIMIT)                                # the clamp holds
        assert np.sum(u == LIMIT) * DT > 0.15                    # saturated for a while
        # the 500 Hz loop follows the continuous one within O(dt) of the servo's speed
        assert np.max(np.abs(q - q_ref)) < 0.01, aw
        over[aw] = (q.max() - GOAL, q_ref.max() - GOAL)
        assert abs(q[-1] - GOAL) < 2e-3, aw                     # all settle on the goal
    print({k: f'{v[0] * 1e3:.1f} mrad (continuous {v[1] * 1e3:.1f})' for k, v in over.items()})
    none, clamp, back = over['none'][0], over['clamp'][0], over['back_calculation'][0]
    assert none > 0.04                      # wound up: the command stays at the limit
    assert clamp < 0.25 * none and back < 0.5 * none
    # the reference loop agrees on the ordering and the sizes
    assert over['none'][1] == pytest.approx(none, abs=3e-3)
    assert over['clamp'][1] == pytest.approx(clamp, abs=3e-3)


def test_the_derivative_term_filters_the_measured_velocity_error():
    """Velocity interface, P = I = 0: the D term is Kd e_dot / (tau_f s + 1) of the measured
    velocity error; a step of the measured velocity from 0 to v gives -Kd v (1 - e^{-t/tau_f})
    (closed form); tau_f = 0 gives -Kd v at once."""
    kd, tau, v, dt = 0.4, 0.01, 0.5, 1e-4
    c = JointTrackingController(params('velocity', n=1, kp=[0.0], ki=[0.0], kd=[kd],
                                       reference_omega_n=[0.0], tau_f=tau))
    z = np.zeros(1)
    c.update(z, z, z, z, z, dt)
    t = np.arange(1, 1001) * dt
    u = np.array([c.update(z, z, z, z, np.array([v]), dt)[0] for _ in t])
    ref = -kd * v * (1 - np.exp(-t / tau))
    assert np.max(np.abs(u - ref)) < 2 * kd * v * dt / tau
    raw = JointTrackingController(params('velocity', n=1, kp=[0.0], ki=[0.0], kd=[kd],
                                         reference_omega_n=[0.0]))
    raw.update(z, z, z, z, z, dt)
    assert raw.update(z, z, z, z, np.array([v]), dt)[0] == pytest.approx(-kd * v)


def test_commands_beyond_the_urdf_limits_are_clamped_to_them(iiwa):
    rng = np.random.default_rng(5)
    for interface, lo, hi in (('position', iiwa.lower, iiwa.upper),
                              ('velocity', -iiwa.velocity_limit, iiwa.velocity_limit)):
        c = JointTrackingController(params(interface, kp=[50.0] * 7, ki=[20.0] * 7,
                                           kd=[1.0] * 7, tau_f=0.005), iiwa)
        np.testing.assert_array_equal(c.lower, lo)
        np.testing.assert_array_equal(c.upper, hi)
        beyond = 0
        for _ in range(300):
            q_d = rng.uniform(1.2 * iiwa.lower, 1.2 * iiwa.upper)
            q = rng.uniform(iiwa.lower, iiwa.upper)
            u = c.update(q_d, rng.normal(0, 5, 7), np.zeros(7), q, rng.normal(0, 5, 7), DT)
            assert np.all(u >= lo) and np.all(u <= hi)
            beyond += np.sum((u == lo) | (u == hi))
        assert beyond > 100                 # the unlimited law would have gone beyond
    # explicit limits, and a joint without a URDF velocity limit (0) is not limited
    fake = type('M', (), dict(lower=-np.ones(2), upper=np.ones(2),
                              velocity_limit=np.array([2.0, 0.0])))()
    v = JointTrackingController(params('velocity', n=2, kp=[100.0] * 2,
                                       reference_omega_n=[0.0] * 2), fake)
    np.testing.assert_allclose(v.update(np.ones(2), np.zeros(2), np.zeros(2), -np.ones(2),
                                        np.zeros(2), DT), [2.0, 200.0 + 2.0 * 1.0 * DT])
    with pytest.raises(InputError, match='lower'):
        JointTrackingController(params('position', n=1), limits=([1.0], [0.0]))
    with pytest.raises(InputError, match='anti_windup'):
        params('position', anti_windup='conditional')


# --------------------------------------------------------------------------- the node's clock

@contextlib.contextmanager
def node_in_process(node_cls, **parameters):
    """One of our nodes built in this process on a domain of its own (``parameters`` override
    its defaults), and a probe node on the same context to subscribe to what it publishes.
    No executor spins the node: the test calls its callbacks with real CDR bytes. Yields
    (node, probe, executor of the probe)."""
    import rclpy
    import rclpy.node
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from robolab_ros.launch.domains import reserve_domain_id
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=reserve_domain_id())
    orig = rclpy.node.Node.__init__
    overrides = [Parameter(k, value=v) for k, v in parameters.items()]

    def init(self, name, **kw):
        kw.setdefault('context', ctx)         # helper nodes pass their node's context
        kw.setdefault('parameter_overrides', overrides)
        orig(self, name, **kw)
    rclpy.node.Node.__init__ = init
    try:
        node = node_cls()
    finally:
        rclpy.node.Node.__init__ = orig
    probe = rclpy.create_node('probe', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    try:
        yield node, probe, executor
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def joint_state_bytes(t, q, names=None):
    """The CDR bytes of a sensor_msgs/JointState stamped ``t`` s at positions ``q``."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from robolab_ros.robots import IIWA_JOINTS
    m = JointState(name=list(names or IIWA_JOINTS), position=[float(x) for x in q],
                   velocity=[0.0] * len(q), effort=[0.0] * len(q))
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
    return serialize_message(m)


class Received:
    """Messages of one topic, received by a real subscription of the probe node."""

    def __init__(self, probe, executor, msg_type, topic, field='data'):
        self.rows = []
        self.executor = executor
        probe.create_subscription(msg_type, topic,
                                  lambda m: self.rows.append(getattr(m, field)), 1000)

    def spin(self, timeout=0.0):
        self.executor.spin_once(timeout_sec=timeout)

    def settle(self, quiet=0.5, timeout=20.0):
        """Spin until nothing new came for ``quiet`` s; returns the count."""
        deadline = time.monotonic() + timeout
        n, since = len(self.rows), time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - since < quiet:
            self.spin(0.02)
            if len(self.rows) != n:
                n, since = len(self.rows), time.monotonic()
        return len(self.rows)


@contextlib.contextmanager
def joint_controller():
    """The joint controller (defaults: position interface) in this process and the
    commands it publishes, received: (node, :class:`Received`)."""
    from std_msgs.msg import Float64MultiArray

    from robolab_ros.nodes.joint_controller import JointController
    with node_in_process(JointController) as (node, probe, executor):
        commands = Received(probe, executor, Float64MultiArray,
                            '/forward_position_controller/commands')
        assert _wait_matched(node.pub, executor)
        yield node, commands


def _trajectory(q_goal, seconds):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from robolab_ros.robots import IIWA_JOINTS
    pt = JointTrajectoryPoint(positions=[float(x) for x in q_goal], velocities=[0.0] * 7,
                              time_from_start=Duration(sec=int(seconds),
                                                       nanosec=int(seconds % 1 * 1e9)))
    return JointTrajectory(joint_names=list(IIWA_JOINTS), points=[pt])


def _drive(node, commands, t0, n, q, stale=None):
    """``n`` joint states 2 ms apart from ``t0`` s to the controller, each at the position
    it last wanted (a plant that tracks perfectly, so the test does not depend on when the
    commands arrive); ``stale(k)`` -> the stamp of a copy of the state sent before state k,
    or None. Returns (the next stamp, q)."""
    for k in range(n):
        t = t0 + 0.002 * k
        if stale is not None and stale(k) is not None:
            node._on_state(joint_state_bytes(stale(k), q))
        node._on_state(joint_state_bytes(t, q))
        commands.spin()
        wanted = node.traj_exec.desired_position()
        if wanted is not None:
            q = wanted
    return t0 + 0.002 * n, q


@pytest.mark.parametrize('jump', ['future', 'reset'])
def test_joint_controller_acts_again_after_its_clock_went_back(jump):
    """A /joint_states stamped 1000 s ahead (the fuzz's), or a clock reset to 0: every later
    state looked old and the controller stopped commanding for good. Now it re-anchors on
    the new time within max_input_gap (0.25 s = 125 states at 500 Hz) and commands every
    state again; the trajectory under way (stamped on the clock left behind) is given up
    and its position held -- no jump -- and the next trajectory runs on the new clock."""
    with joint_controller() as (node, commands):
        t, q = _drive(node, commands, 20.0, 50, READY)
        goal = READY + np.array([0.2, 0, 0, 0, 0, 0, 0])
        node._on_trajectory(_trajectory(goal, 1.0))
        t, q = _drive(node, commands, t, 100, q)
        before = commands.settle()
        held = np.array(commands.rows[-1])
        assert 0.005 < held[0] - READY[0] < 0.15          # under way
        bad = t + 1000.0 if jump == 'future' else None
        if bad is not None:
            node._on_state(joint_state_bytes(bad, q))
        t = t if jump == 'future' else 0.5                 # a reset: the clock starts again
        t, q = _drive(node, commands, t, 400, q)
        after = commands.settle() - before
        # the bad state itself may be acted on: it carries the measured position
        assert after >= 400 - 125 - 20, after
        rows = np.array(commands.rows[before:])
        assert np.max(np.abs(rows - held)) < 0.01          # held, no jump back or on
        # the diagnostics say so; the jump ahead is a gap, not 500 000 skipped states
        counts = node.diag.counts
        assert counts['joint states clock re-anchored'] == 1, counts
        assert counts.get('skipped joint states', 0) < 10, counts
        # a new trajectory on the new clock runs to its goal
        goal2 = held + np.array([0, 0.05, 0, 0, 0, 0, 0])
        node._on_trajectory(_trajectory(goal2, 0.3))
        t, q = _drive(node, commands, t, 500, q)
        commands.settle()
        np.testing.assert_allclose(commands.rows[-1], goal2, atol=2e-3)


def test_joint_controller_ignores_stale_copies_among_fresh_states():
    """Out-of-order copies (stamped 10 ms back) among fresh states are ignored, never taken
    for a clock reset: the trajectory goes on to its goal and each fresh state gets one
    command."""
    with joint_controller() as (node, commands):
        t, q = _drive(node, commands, 20.0, 20, READY)
        goal = READY + np.array([0.0, 0.0, 0.1, 0, 0, 0, 0])
        node._on_trajectory(_trajectory(goal, 0.5))
        n0 = commands.settle()
        t, q = _drive(node, commands, t, 600, q, stale=lambda k: t - 0.01 + 0.002 * k)
        assert commands.settle() - n0 == 600
        np.testing.assert_allclose(commands.rows[-1], goal, atol=2e-3)


def test_joint_controller_refuses_a_trajectory_beyond_max_trajectory_duration():
    """time_from_start = 2^31 - 1 s (the fuzz's int32 max) was accepted: a 68-year move.
    Refused with one line naming the field and the value; the hold goes on."""
    with joint_controller() as (node, commands):
        lines = []
        node.lines = lambda fn, text: lines.append(text)
        t, q = _drive(node, commands, 20.0, 20, READY)
        far = READY + np.array([0.5, 0, 0, 0, 0, 0, 0])
        msg = _trajectory(far, 0)
        msg.points[0].time_from_start.sec = 2**31 - 1
        node._on_trajectory(msg)
        msg = _trajectory(far, 1.0)
        msg.header.stamp.sec = 2**31 - 1          # a start 68 years ahead
        node._on_trajectory(msg)
        assert not node.traj_exec.active and not node.traj_exec.waiting
        assert any('points[0].time_from_start is 2.14748e+09 s' in ln and
                   'max_trajectory_duration 3600' in ln for ln in lines), lines
        assert any('header.stamp is 2.14748e+09 s' in ln for ln in lines), lines
        n0 = commands.settle()
        _drive(node, commands, t, 100, q)
        commands.settle()
        np.testing.assert_allclose(np.array(commands.rows[n0:]), np.tile(READY, (100, 1)),
                                   atol=1e-6)


def _wait_matched(pub, executor, timeout=10.0):
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return pub.get_subscription_count() > 0


def test_a_first_point_nanoseconds_after_the_start_does_not_throw_the_arm():
    """The fuzz's burst of /goal_joints at the current pose: the generator published a
    plan 50 ns long as one point at time_from_start = 50 ns; interpolating from the state
    to it over 50 ns asked for ~1e8 rad/s^2, whose feed-forward threw the command to a
    joint limit (the arm moved 0.58 rad). Now such a point is taken at the start: the
    commands stay at the pose."""
    with joint_controller() as (node, commands):
        t, q = _drive(node, commands, 20.0, 50, READY)
        near = READY + np.array([-6.6e-8, -1.1e-9, 0.0, -2.4e-7, -5.2e-8, -2.1e-7, 5.8e-8])
        msg = _trajectory(near, 0)
        msg.points[0].time_from_start.nanosec = 50
        node._on_trajectory(msg)
        n0 = commands.settle()
        _drive(node, commands, t, 200, q)
        commands.settle()
        rows = np.array(commands.rows[n0:])
        assert len(rows) == 200
        assert np.max(np.abs(rows - READY)) < 1e-3, np.max(np.abs(rows - READY), axis=0)
