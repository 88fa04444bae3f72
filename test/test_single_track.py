"""The nonlinear single-track model (9.61)-(9.79) with saturating tyres.

References: the linear dynamic bicycle (9.80)-(9.81) (itself checked against a Newton-Euler
integration in test_bicycle), the friction limit mu F_z, the closed-form steady state of a
front-saturated (understeering) car, a_y = mu g cos(delta), scipy's solve_ivp.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robolab_ros.errors import InputError
from robolab_ros.vehicle.bicycle import (PASSENGER_CAR, RACECAR, dynamic_bicycle,
                                         dynamic_bicycle_matrices, yaw_rate_gain)
from robolab_ros.vehicle.single_track import SingleTrack
from robolab_ros.vehicle.tyre import LinearTyre, static_axle_loads

MU = 0.9


def simulate(car, delta, T=4.0, n=401):
    """(t, x (n, 2), a_y (n,)) of the nonlinear model under delta(t), from rest in y."""
    t = np.linspace(0, T, n)
    x = solve_ivp(lambda tt, xx: car.f(xx, [delta(tt)]), (0, T), [0.0, 0.0], t_eval=t,
                  rtol=1e-10, atol=1e-12).y.T
    a_y = np.array([car.outputs(xx, [delta(tt)])[0] for xx, tt in zip(x, t)])
    return t, x, a_y


def simulate_linear(p, u, delta, T=4.0, n=401):
    s = dynamic_bicycle(p, u)
    t = np.linspace(0, T, n)
    x = solve_ivp(lambda tt, xx: s.A @ xx + s.B[:, 0] * delta(tt), (0, T), [0.0, 0.0],
                  t_eval=t, rtol=1e-10, atol=1e-12).y.T
    a_y = x @ s.C[0] + s.D[0, 0] * np.array([delta(tt) for tt in t])
    return t, x, a_y


def test_linear_tyres_and_small_angles_are_the_linear_bicycle():
    rng = np.random.default_rng(9)
    for p in (PASSENGER_CAR, RACECAR):
        for u in (2.0, 20.0):
            car = SingleTrack.with_linear_tyres(p, u)
            A, B = dynamic_bicycle_matrices(p, u)
            for _ in range(10):
                x, delta = rng.normal(size=2) * (0.5, 0.2), rng.normal() * 0.1
                np.testing.assert_allclose(car.f(x, [delta]), A @ x + B[:, 0] * delta,
                                           rtol=1e-12, atol=1e-12)
            lin = car.linearize()
            ref = dynamic_bicycle(p, u)
            for name in 'ABCD':
                np.testing.assert_allclose(getattr(lin.system, name), getattr(ref, name),
                                           rtol=1e-9, atol=1e-9)


def test_saturating_model_linearised_about_straight_running_is_the_linear_bicycle():
    # exact kinematics and brush tyres: the Jacobians at zero slip are those of (9.80)-(9.81)
    for p in (PASSENGER_CAR, RACECAR):
        for u in (3.0, 20.0):
            lin = SingleTrack.with_brush_tyres(p, u, MU).linearize()
            ref = dynamic_bicycle(p, u)
            for name in 'ABCD':
                M = getattr(ref, name)
                np.testing.assert_allclose(getattr(lin.system, name), M, rtol=0,
                                           atol=1e-5 * np.abs(M).max())


def test_small_steering_response_equals_the_linear_model_and_large_is_bounded():
    # measured: 0.002 rad at 20 m/s (a_y 0.02 g): yaw rate within 0.23 % of the linear model;
    # 0.01 rad (0.1 g): 1.2 %; 0.1 rad: the linear model reaches 0.99 g, the tyres 0.77 g;
    # 0.2 rad: 1.99 g against 0.90 g (mu g = 0.9 g)
    p, u = PASSENGER_CAR, 20.0
    car = SingleTrack.with_brush_tyres(p, u, MU)
    fzf, fzr = static_axle_loads(p)
    for amp, worst in ((0.002, 0.003), (0.01, 0.013)):
        def delta(t):
            return amp * math.sin(2 * t)
        _, x, _ = simulate(car, delta)
        _, xl, _ = simulate_linear(p, u, delta)
        assert np.max(np.abs(x[:, 1] - xl[:, 1])) < worst * np.max(np.abs(xl[:, 1]))
    for amp in (0.2,):
        def delta(t):
            return amp * math.sin(2 * t)
        t, x, a_y = simulate(car, delta)
        _, _, a_lin = simulate_linear(p, u, delta)
        assert np.max(np.abs(a_lin)) > 0.95 * MU * p.g              # the linear model does not
        assert np.max(np.abs(a_y)) <= MU * p.g * (1 + 1e-9)         # a_y <= mu g
        for xx, tt in zip(x, t):
            fyf, fyr = car.tyre_forces(xx, delta(tt))
            assert abs(fyf) <= MU * fzf * (1 + 1e-12) and abs(fyr) <= MU * fzr * (1 + 1e-12)


def test_steady_state_small_steer_is_the_linear_gain_and_saturated_is_mu_g_cos_delta():
    p, u = PASSENGER_CAR, 20.0
    car = SingleTrack.with_brush_tyres(p, u, MU)
    G = yaw_rate_gain(p, u)                                          # (9.58)
    for delta, rel in ((1e-5, 2e-5), (1e-3, 2e-3)):
        ss = car.steady_state(delta)
        assert ss.success
        assert ss.x[1] == pytest.approx(G * delta, rel=rel)
    # far beyond the limit the understeering car's front axle slides: F_yf = mu F_zf, and the
    # moment balance lf F_yf cos(delta) = lr F_yr gives a_y = mu g cos(delta) (closed form)
    for delta in (0.2, 0.35):
        ss = car.steady_state(delta)
        assert ss.success and np.all(np.abs(car.f(ss.x, [delta])) < 1e-9)
        alpha_f, alpha_r = car.slip_angles(ss.x, delta)
        assert alpha_f > car.front.saturation_angle and abs(alpha_r) < car.rear.saturation_angle
        a_y = car.outputs(ss.x, [delta])[0]
        assert a_y == pytest.approx(MU * p.g * math.cos(delta), rel=1e-9)
        assert a_y == pytest.approx(u * ss.x[1], rel=1e-9)           # steady: a_y = u r
    # the linearisation about a steady turn is stable (an understeering car)
    ss = car.steady_state(0.02)
    assert car.linearize(ss.x, 0.02).system.stability() == 'asymptotically stable'


def test_bad_inputs_are_named():
    with pytest.raises(InputError, match=r'SingleTrack.u \(m/s\) must be > 0; got 0.0'):
        SingleTrack.with_brush_tyres(PASSENGER_CAR, 0.0, MU)
    with pytest.raises(InputError, match='SingleTrack.front must be a tyre'):
        SingleTrack(PASSENGER_CAR, 10.0, 'tyre', LinearTyre(1e5))
    car = SingleTrack.with_linear_tyres(PASSENGER_CAR, 10.0)
    with pytest.raises(InputError, match='delta alone; got 2 values'):
        car.f([0.0, 0.0], [0.1, 0.2])
    with pytest.raises(InputError, match='x .* must be finite'):
        car.f([math.nan, 0.0], [0.1])
