"""PID (2.28)-(2.29) and Ziegler-Nichols reaction-curve tuning (2.4.2)."""

import copy
import math

import numpy as np
import pytest
import scipy.signal as sig

from robolab_ros.control import lti
from robolab_ros.control.pid import PID
from robolab_ros.control.tuning import ziegler_nichols_reaction_curve, zn_gains
from robolab_ros.errors import DimensionError, InputError


# ---------------------------------------------------------------------------------------------
# the discrete law
# ---------------------------------------------------------------------------------------------

def test_proportional_and_integral_terms():
    pid = PID(2.0, ki=0.5)
    dt, e = 0.01, 0.4
    for k in range(1, 101):
        u = pid.update(1.0, 1.0 - e, dt)
        assert u == pytest.approx(2.0 * e + 0.5 * e * k * dt, rel=1e-12)  # backward rectangle
    assert isinstance(u, float)


def test_derivative_on_measurement_has_no_setpoint_kick():
    dt = 0.01
    on_meas = PID(1.0, kd=0.5)
    on_err = PID(1.0, kd=0.5, derivative_on_measurement=False)
    for pid in (on_meas, on_err):
        pid.update(0.0, 0.0, dt)
    assert on_meas.update(1.0, 0.0, dt) == pytest.approx(1.0)              # P only
    assert on_err.update(1.0, 0.0, dt) == pytest.approx(1.0 + 0.5 / dt)    # the kick
    err = PID(1.0, kd=0.5)
    err.update_error(0.0, dt)
    assert err.update_error(1.0, dt) == pytest.approx(1.0 + 0.5 / dt)
    # but a moving measurement is differentiated: measurement rising at 2/s -> D = -kd * 2
    pid = PID(0.0, kd=0.5)
    for k in range(5):
        u = pid.update(0.0, 2.0 * k * dt, dt)
    assert u == pytest.approx(-1.0)


def test_derivative_filter_matches_first_order_lag():
    kd, tau, a, dt = 2.0, 0.05, 3.0, 1e-4
    pid = PID(0.0, kd=kd, tau_f=tau)
    t = np.arange(0, 0.4, dt)
    u = np.array([pid.update(0.0, a * tk, dt) for tk in t])
    ref = -kd * a * (1 - np.exp(-t / tau))           # Kd s/(tau s + 1) on a ramp
    assert np.max(np.abs(u - ref)) < 2 * kd * a * dt / tau


def test_derivative_term_of_an_error_step_is_the_filtered_impulse():
    """D of a unit error step through Kd s / (tau_f s + 1): Kd / tau_f e^{-t / tau_f} (closed
    form); its area is Kd, the whole step, whatever the discretisation."""
    kd, tau, dt = 0.8, 0.02, 2e-5
    pid = PID(0.0, kd=kd, tau_f=tau, derivative_on_measurement=False)
    pid.update(0.0, 0.0, dt)                          # at rest before the step
    t = np.arange(0.0, 10 * tau, dt)
    d = np.array([pid.update(1.0, 0.0, dt) for _ in t])
    ref = kd / tau * np.exp(-t / tau)
    # backward Euler: d_k = Kd/(tau+dt) (tau/(tau+dt))^k, within O(dt/tau) of the closed form
    assert np.max(np.abs(d - ref)) < 2.0 * (kd / tau) * dt / tau
    assert np.max(np.abs(d - ref)) > 0.0
    assert d.sum() * dt == pytest.approx(kd * (1 - (tau / (tau + dt)) ** t.size), rel=1e-9)
    # without the filter the step is one tick of Kd / dt (the unfiltered derivative)
    raw = PID(0.0, kd=kd, derivative_on_measurement=False)
    raw.update(0.0, 0.0, dt)
    assert raw.update(1.0, 0.0, dt) == pytest.approx(kd / dt)
    assert raw.update(1.0, 0.0, dt) == 0.0


def test_a_measured_rate_is_filtered_by_the_first_order_lag():
    """update_error(rate=...): D = Kd rate / (tau_f s + 1); a rate step from 0 to a gives
    Kd a (1 - e^{-t/tau_f}); tau_f = 0 passes the rate (D = Kd rate, no differencing)."""
    kd, tau, a, dt = 1.5, 0.01, 2.0, 1e-5
    pid = PID(0.0, kd=kd, tau_f=tau)
    pid.update_error(0.0, dt, rate=0.0)
    t = np.arange(1, 3001) * dt
    d = np.array([pid.update_error(0.3, dt, rate=a) for _ in t])
    ref = kd * a * (1 - np.exp(-t / tau))
    assert np.max(np.abs(d - ref)) < 2.0 * kd * a * dt / tau
    plain = PID(0.0, kd=kd)
    assert plain.update_error(0.3, dt, rate=a) == pytest.approx(kd * a)    # first tick too
    # the trusted fast path is the same law
    x, y = PID(np.ones(3), 2.0, kd, tau_f=tau), PID(np.ones(3), 2.0, kd, tau_f=tau)
    rng = np.random.default_rng(1)
    for _ in range(50):
        e, r, ff = rng.standard_normal((3, 3))
        mask = rng.uniform(size=3) > 0.3
        np.testing.assert_array_equal(x.step(e, r, 0.002, ff, mask),
                                      y.update_error(e, 0.002, rate=r, feedforward=ff,
                                                     integrate=mask))


def test_feedforward_is_inside_the_limits_and_the_mask_holds_the_integrator():
    pid = PID(2.0, 10.0, u_min=-1.0, u_max=1.0)
    # u = sat(ff + Kp e + I): the feed-forward uses up the range
    assert pid.update_error(0.1, 0.01, feedforward=0.5) == pytest.approx(0.5 + 0.2 + 0.01)
    assert pid.update_error(0.1, 0.01, feedforward=0.9) == 1.0
    i_sat = pid.integral
    for _ in range(100):                      # saturated by the feed-forward: clamp holds I
        assert pid.update_error(0.1, 0.01, feedforward=0.9) == 1.0
    assert pid.integral == i_sat
    wound = PID(2.0, 10.0, u_min=-1.0, u_max=1.0, anti_windup='none')
    for _ in range(100):
        wound.update_error(0.1, 0.01, feedforward=0.9)
    assert wound.integral == pytest.approx(100 * 10.0 * 0.1 * 0.01)
    m = PID(np.zeros(2), np.ones(2))
    for _ in range(10):
        m.update_error(np.ones(2), 0.1, integrate=np.array([True, False]))
    np.testing.assert_allclose(m.integral, [1.0, 0.0])
    with pytest.raises(DimensionError, match='integrate'):
        m.update_error(np.ones(2), 0.1, integrate=np.ones(2))


def test_filter_and_anti_windup_change_between_ticks_without_a_jump():
    kd, tau, dt = 0.5, 0.02, 0.002
    a, b = PID(0.0, 0.0, kd, tau_f=tau), PID(0.0, 0.0, kd, tau_f=tau)
    rates = [math.sin(0.3 * k) for k in range(30)]
    d = rates[0]                               # the filter by hand: starts at the rate
    for r in rates:
        a.update_error(0.1, dt, rate=r)
        b.update_error(0.1, dt, rate=r)
        d = (tau * d + dt * r) / (tau + dt) if r is not rates[0] else d
    assert a.u_last == pytest.approx(kd * d, rel=1e-12)
    b.set_filter(0.2)                          # the state d stays, only the lag changes
    assert a.update_error(0.1, dt, rate=0.0) == pytest.approx(kd * tau / (tau + dt) * d)
    assert b.update_error(0.1, dt, rate=0.0) == pytest.approx(kd * 0.2 / (0.2 + dt) * d)
    b.anti_windup = 'none'
    assert b.anti_windup == 'none'
    with pytest.raises(InputError, match='anti_windup'):
        b.anti_windup = 'conditional'
    with pytest.raises(InputError, match='tau_f'):
        b.set_filter(-1.0)


def test_transfer_function_and_ideal_form():
    s = np.array([0.3 + 2j, 1.0, -0.5 + 0.1j])
    kp, ki, kd, tf = 3.0, 1.5, 0.4, 0.02
    C = PID(kp, ki, kd, tau_f=tf).transfer_function()
    assert np.allclose(C.evaluate(s), kp + ki / s + kd * s / (tf * s + 1))
    assert np.allclose(PID(kp, 0.0, kd).transfer_function().evaluate(s), kp + kd * s)
    tau_i, tau_d = 2.0, 0.25
    ideal = PID.from_ideal(kp, tau_i, tau_d)
    assert ideal.ki == pytest.approx(kp / tau_i) and ideal.kd == pytest.approx(kp * tau_d)
    assert np.allclose(ideal.transfer_function().evaluate(s),
                       kp * (1 + 1 / (tau_i * s) + tau_d * s))          # (2.29)
    assert PID.from_ideal(kp, math.inf).ki == 0.0
    with pytest.raises(InputError, match='tau_i'):
        PID.from_ideal(kp, 0.0)
    with pytest.raises(DimensionError):
        PID([1.0, 2.0]).transfer_function()


def test_discrete_pi_loop_converges_to_continuous_closed_loop():
    msd = lti.MassSpringDamper(1.0, 2.0, 2.0)
    kp, ki, dt = 3.0, 1.5, 1e-3
    Ad, Bd = msd.state_space().discretize(dt)
    pid = PID(kp, ki)
    t = np.arange(0, 10, dt)
    x = np.zeros(2)
    y = np.empty(t.size)
    for k in range(t.size):
        y[k] = x[0]
        u = pid.update(1.0, x[0], dt)
        x = Ad @ x + Bd[:, 0] * u
    T = lti.closed_loop(msd.transfer_function(), PID(kp, ki).transfer_function())
    _, y_ref = sig.step((T.num, T.den), T=t)
    assert np.max(np.abs(y - y_ref)) < 5e-3
    assert T.static_gain() == pytest.approx(1.0)      # integral action: no offset


# ---------------------------------------------------------------------------------------------
# limits and anti-windup
# ---------------------------------------------------------------------------------------------

def _saturated_run(anti_windup, u_max=2.0):
    """PI on a mass-spring-damper, step 1.5 needing u = 1.5 with |u| <= u_max."""
    msd = lti.MassSpringDamper(1.0, 1.0, 1.0)
    dt = 0.01
    Ad, Bd = msd.state_space().discretize(dt)
    pid = PID(2.0, 1.5, 0.0, u_min=-u_max, u_max=u_max, anti_windup=anti_windup)
    x = np.zeros(2)
    ys, us = [], []
    for _ in range(4000):
        u = pid.update(1.5, x[0], dt)
        x = Ad @ x + Bd[:, 0] * u
        ys.append(x[0])
        us.append(u)
    return np.array(ys), np.array(us)


def test_anti_windup_reduces_overshoot_after_saturation():
    res = {aw: _saturated_run(aw) for aw in ('none', 'clamp', 'back_calculation')}
    over = {aw: (ys.max() - 1.5) / 1.5 for aw, (ys, _) in res.items()}
    for aw, (ys, us) in res.items():
        assert np.all(np.abs(us) <= 2.0)                       # limits always hold
        assert np.any(us == 2.0)                               # and were reached
        assert abs(ys[-1] - 1.5) < 1e-3                        # all settle eventually
    assert over['clamp'] < 0.5 * over['none']
    assert over['back_calculation'] < 0.75 * over['none']


def test_back_calculation_gain_default_and_explicit():
    pid = PID(2.0, 1.0, 0.5, anti_windup='back_calculation')
    tau_i, tau_d = 2.0, 0.25
    assert pid.k_aw == pytest.approx(1 / math.sqrt(tau_i * tau_d))
    assert PID(2.0, 1.0, anti_windup='back_calculation').k_aw == pytest.approx(1 / tau_i)
    assert PID(1.0, anti_windup='back_calculation', k_aw=7.0).k_aw == 7.0


# ---------------------------------------------------------------------------------------------
# bumpless gain change, reset, arrays
# ---------------------------------------------------------------------------------------------

def test_bumpless_gain_change():
    dt, sp = 0.01, 1.0
    pid = PID(2.0, 1.0, 0.3)
    for k in range(50):                       # drive it, then hold the measurement
        pid.update(sp, 0.5 * math.sin(0.1 * k), dt)
    y = 0.2
    for _ in range(3):
        u_before = pid.update(sp, y, dt)
    hard = copy.deepcopy(pid)
    pid.set_gains(kp=6.0, ki=2.0, kd=0.1)
    hard.set_gains(kp=6.0, ki=2.0, kd=0.1, bumpless=False)
    u_after = pid.update(sp, y, dt)
    e = sp - y
    assert u_after - u_before == pytest.approx(2.0 * e * dt, abs=1e-12)   # only Ki_new e dt
    assert hard.update(sp, y, dt) - u_before == pytest.approx((6.0 - 2.0) * e + 2.0 * e * dt)
    # while the measurement moves (ramp): the switch adds only O(dt) against unchanged gains
    a, b = PID(2.0, 1.0, 0.3), PID(2.0, 1.0, 0.3)
    for k in range(20):
        a.update(sp, 0.01 * k, dt)
        b.update(sp, 0.01 * k, dt)
    a.set_gains(kp=4.0, kd=0.6)
    jump = a.update(sp, 0.2, dt) - b.update(sp, 0.2, dt)
    assert abs(jump) < 2.0 * 0.01 + 1e-12     # |dKp| * |de| with dd = 0 on the ramp
    # Ki alone moves nothing: the integral is stored in output units
    c = PID(2.0, 1.0)
    for _ in range(10):
        u0 = c.update(1.0, 0.0, dt)
    c.set_gains(ki=10.0)
    assert c.update(1.0, 0.0, dt) - u0 == pytest.approx(10.0 * dt)


def test_reset_and_shape_checks():
    pid = PID(1.0, 2.0, 0.1, tau_f=0.01)
    seq = [(1.0, 0.1 * k) for k in range(20)]
    first = [pid.update(s, m, 0.01) for s, m in seq]
    pid.reset()
    again = [pid.update(s, m, 0.01) for s, m in seq]
    assert first == again
    joints = PID(np.ones(7))
    with pytest.raises(DimensionError, match=r'\(7,\)'):
        joints.update(np.zeros(5), np.zeros(5), 0.01)
    joints.update(np.zeros(7), np.zeros(7), 0.01)
    with pytest.raises(DimensionError):
        joints.update(np.zeros(3), np.zeros(3), 0.01)


def test_seven_joints_elementwise_equal_seven_scalar_pids():
    rng = np.random.default_rng(7)
    kp, ki, kd = rng.uniform(1, 5, 7), rng.uniform(0, 2, 7), rng.uniform(0, 0.5, 7)
    tf = rng.uniform(0, 0.05, 7)
    lim = rng.uniform(0.5, 2.0, 7)
    for aw in ('clamp', 'back_calculation', 'none'):
        vec = PID(kp, ki, kd, tau_f=tf, u_min=-lim, u_max=lim, anti_windup=aw)
        scal = [PID(kp[j], ki[j], kd[j], tau_f=tf[j], u_min=-lim[j], u_max=lim[j],
                    anti_windup=aw) for j in range(7)]
        for k in range(200):
            sp, ym = rng.standard_normal(7), rng.standard_normal(7)
            u = vec.update(sp, ym, 0.005)
            assert u.shape == (7,)
            ref = [scal[j].update(sp[j], ym[j], 0.005) for j in range(7)]
            assert np.allclose(u, ref, rtol=1e-13, atol=1e-13)
    # scalar gains with array inputs work too
    assert PID(2.0).update(np.ones(3), np.zeros(3), 0.1).tolist() == [2.0, 2.0, 2.0]


def test_bad_arguments_are_rejected():
    pid = PID(1.0)
    for dt in (0.0, -0.01, math.nan, math.inf, 'x'):
        with pytest.raises(InputError, match='dt'):
            pid.update(1.0, 0.0, dt)
    with pytest.raises(InputError, match='measurement'):
        pid.update(1.0, math.nan, 0.01)
    with pytest.raises(InputError, match='anti_windup'):
        PID(1.0, anti_windup='conditional')
    with pytest.raises(InputError, match='u_min must be <= u_max'):
        PID(1.0, u_min=1.0, u_max=-1.0)
    with pytest.raises(InputError, match='tau_f'):
        PID(1.0, tau_f=-0.1)
    with pytest.raises(DimensionError):
        PID(np.ones((2, 2)))
    with pytest.raises(DimensionError):
        PID(np.ones(3), ki=np.ones(4))
    with pytest.raises(InputError, match='kp must be finite'):
        PID(math.nan)


# ---------------------------------------------------------------------------------------------
# Ziegler-Nichols reaction curve (2.4.2)
# ---------------------------------------------------------------------------------------------

def test_zn_third_order_lag_matches_tangent_construction():
    K, tau = 2.0, 1.5
    G = lti.TransferFunction([K], np.poly([-1 / tau] * 3) * tau ** 3)  # K / (tau s + 1)^3
    t = np.linspace(0, 40 * tau, 8001)
    _, y = sig.step((G.num, G.den), T=t)
    res = ziegler_nichols_reaction_curve(t, y, u_step=1.0)
    # closed form: y = K (1 - e^-x (1 + x + x^2/2)), x = t/tau; inflection at x = 2
    slope = K * 2 * math.exp(-2) / tau
    y_i = K * (1 - 5 * math.exp(-2))
    L_ref = 2 * tau - y_i / slope
    T_ref = K / slope
    assert res.K == pytest.approx(K, rel=1e-4)
    assert res.t_inflection == pytest.approx(2 * tau, rel=5e-3)
    assert res.L == pytest.approx(L_ref, rel=5e-3)        # 0.806 tau
    assert res.T == pytest.approx(T_ref, rel=5e-3)        # 3.69 tau
    a = K * L_ref / T_ref
    g = res.gains
    assert g['P']['kp'] == pytest.approx(1 / a, rel=1e-2) and g['P']['ki'] == 0.0
    assert g['PI']['kp'] == pytest.approx(0.9 / a, rel=1e-2)
    assert g['PI']['tau_i'] == pytest.approx(L_ref / 0.3, rel=1e-2)
    assert g['PID']['kp'] == pytest.approx(1.2 / a, rel=1e-2)
    assert g['PID']['ki'] == pytest.approx(1.2 / a / (2 * L_ref), rel=1e-2)
    assert g['PID']['kd'] == pytest.approx(1.2 / a * 0.5 * L_ref, rel=1e-2)
    # the tuned PID stabilises the plant it was tuned on
    C = PID(**{k: g['PID'][k] for k in ('kp', 'ki', 'kd')}).transfer_function()
    assert np.all(lti.closed_loop(G, C).poles().real < 0)
    # scaled step and offset start: same K, L, T
    res2 = ziegler_nichols_reaction_curve(t + 3.0, 5.0 + 0.5 * y, u_step=0.5)
    assert (res2.K, res2.L, res2.T) == pytest.approx((res.K, res.L, res.T), rel=1e-9)


def test_zn_fopdt_recovers_delay_and_time_constant():
    K, L, T = 1.5, 0.7, 2.0
    t = np.linspace(0, 30, 30001)
    y = np.where(t > L, K * (1 - np.exp(-(t - L) / T)), 0.0)
    res = ziegler_nichols_reaction_curve(t, y)
    assert res.K == pytest.approx(K, rel=1e-6)
    assert res.L == pytest.approx(L, rel=1e-2) and res.T == pytest.approx(T, rel=1e-2)
    # the table: Kp = 1.2 T/(K L), tau_I = 2 L, tau_D = 0.5 L
    pid = res.gains['PID']
    assert pid['kp'] == pytest.approx(1.2 * T / (K * L), rel=2e-2)
    assert pid['tau_i'] == pytest.approx(2 * L, rel=1e-2)
    assert pid['tau_d'] == pytest.approx(0.5 * L, rel=1e-2)
    assert zn_gains(K, L, T)['PI']['ki'] == pytest.approx(0.9 * T / (K * L) / (L / 0.3))


@pytest.mark.parametrize('name, make, reason', [
    ('first order', lambda t: 1 - np.exp(-t), 'steepest slope is at the start'),
    ('oscillating', None, 'not monotone'),
    ('not settled', lambda t: t / t[-1], 'not settled'),
    ('flat', lambda t: np.zeros_like(t), 'no net change'),
])
def test_zn_refuses_responses_that_are_not_s_shaped(name, make, reason):
    t = np.linspace(0, 20, 4001)
    if make is None:
        msd = lti.MassSpringDamper(1.0, 0.6, 4.0)
        y = msd.state_space().response(t, np.ones(t.size)).y[:, 0]
    else:
        y = make(t)
    with pytest.raises(InputError, match=reason):
        ziegler_nichols_reaction_curve(t, y)


def test_zn_bad_arguments():
    t = np.linspace(0, 10, 100)
    with pytest.raises(InputError, match='u_step'):
        ziegler_nichols_reaction_curve(t, 1 - np.exp(-t), u_step=0.0)
    with pytest.raises(DimensionError):
        ziegler_nichols_reaction_curve(t, t[:-1])
    with pytest.raises(InputError, match='strictly increasing'):
        ziegler_nichols_reaction_curve(t[::-1], t)
