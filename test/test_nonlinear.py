"""Nonlinear models x_dot = f(x, u), y = g(x, u) (2.1)-(2.2) and their linearisation (2.3)-(2.6).

References: the pendulum's and the Lorenz system's Jacobians and equilibria in closed form,
scipy.differentiate.jacobian (adaptive finite differences), scipy's solve_ivp for the
response of the nonlinear model.
"""

import math

import numpy as np
import pytest
from scipy.differentiate import jacobian as scipy_jacobian
from scipy.integrate import solve_ivp

from robolab_ros.control.nonlinear import find_equilibrium, jacobian, linearize
from robolab_ros.errors import DimensionError, InputError

M, L, B, G = 0.8, 0.6, 0.3, 9.81       # kg, m, N m s/rad, m/s^2
ML2 = M * L * L


def pendulum(x, u):
    """theta_ddot = -(g/l) sin(theta) - b/(m l^2) theta_dot + tau/(m l^2); x = (theta, rate)."""
    return np.array([x[1], -G / L * math.sin(x[0]) - B / ML2 * x[1] + u[0] / ML2])


def pendulum_AB(theta):
    """Closed form about the equilibrium at theta (held by tau = m g l sin(theta))."""
    return (np.array([[0.0, 1.0], [-G / L * math.cos(theta), -B / ML2]]),
            np.array([[0.0], [1.0 / ML2]]))


SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0


def lorenz(x, u):
    """The Lorenz system with an additive input on the first state."""
    return np.array([SIGMA * (x[1] - x[0]) + u[0], x[0] * (RHO - x[2]) - x[1],
                     x[0] * x[1] - BETA * x[2]])


def test_pendulum_linearisation_is_the_closed_form():
    for theta in (0.0, math.pi, 0.4, -1.1, 2.5):
        tau = M * G * L * math.sin(theta)
        lin = linearize(pendulum, [theta, 0.0], [tau])
        A, Bm = pendulum_AB(theta)
        np.testing.assert_allclose(lin.system.A, A, rtol=0, atol=1e-10)
        np.testing.assert_allclose(lin.system.B, Bm, rtol=0, atol=1e-10)
        np.testing.assert_allclose(lin.system.C, np.eye(2))
        assert lin.error < 1e-5 and np.all(np.abs(lin.f0) < 1e-12)   # a conservative bound
        # stable below the horizontal, unstable above (the eigenvalues of (2.11)-(2.12))
        expected = 'asymptotically stable' if math.cos(theta) > 0 else 'unstable'
        assert lin.system.stability() == expected
        lam = np.sort_complex(lin.system.eigenvalues())
        disc = complex((B / ML2) ** 2 - 4 * G / L * math.cos(theta))
        ref = np.sort_complex(np.array([(-B / ML2 + s * disc ** 0.5) / 2 for s in (1, -1)]))
        np.testing.assert_allclose(lam, ref, atol=1e-8)


def test_pendulum_equilibria_for_a_torque_and_the_torque_for_an_angle():
    theta_star = 0.7
    tau_star = M * G * L * math.sin(theta_star)
    eq = find_equilibrium(pendulum, [0.3, 0.5], [tau_star])
    assert eq.success and eq.residual < 1e-12
    np.testing.assert_allclose(eq.x, [theta_star, 0.0], atol=1e-10)
    assert eq.u.tolist() == [tau_star]
    # fix the angle, free the torque (and the rate): which torque holds 0.7 rad?
    eq = find_equilibrium(pendulum, [theta_star, 0.2], [0.0], free_x=[1], free_u=[0])
    assert eq.success and eq.x[0] == theta_star
    assert eq.u[0] == pytest.approx(tau_star, rel=1e-10) and abs(eq.x[1]) < 1e-12
    # beyond m g l no angle holds the torque: reported, not hidden
    eq = find_equilibrium(pendulum, [0.5, 0.0], [1.5 * M * G * L])
    assert not eq.success and eq.residual > 1.0


def test_lorenz_equilibria_and_jacobians_closed_form():
    c = math.sqrt(BETA * (RHO - 1))
    for guess, ref in (([7.0, 9.0, 20.0], [c, c, RHO - 1]), ([-7.0, -9.0, 20.0],
                                                              [-c, -c, RHO - 1]),
                       ([0.5, -0.3, 0.2], [0.0, 0.0, 0.0])):
        eq = find_equilibrium(lorenz, guess, [0.0])
        assert eq.success
        np.testing.assert_allclose(eq.x, ref, atol=1e-9)
        x, y, z = eq.x
        A = np.array([[-SIGMA, SIGMA, 0.0], [RHO - z, -1.0, -x], [y, x, -BETA]])
        lin = linearize(lorenz, eq.x, [0.0])
        np.testing.assert_allclose(lin.system.A, A, atol=1e-9)
        np.testing.assert_allclose(lin.system.B, [[1.0], [0.0], [0.0]], atol=1e-10)
        # the three equilibria are all unstable at the classical parameters
        assert lin.system.stability() == 'unstable'


def test_jacobian_against_scipy_differentiate_and_its_error_estimate():
    rng = np.random.default_rng(14)
    W1, W2 = rng.standard_normal((6, 4)), rng.standard_normal((3, 6))

    def fun(z):
        return W2 @ np.tanh(W1 @ z) + np.sin(z[:3]) * z[3] ** 2

    for _ in range(5):
        z0 = rng.uniform(-1.5, 1.5, 4)
        J, err = jacobian(fun, z0)
        ref = scipy_jacobian(lambda z: np.apply_along_axis(fun, 0, z), z0).df
        np.testing.assert_allclose(J, ref, rtol=0, atol=1e-9)
        assert np.all(np.abs(J - ref) <= err + 1e-12)     # the estimate bounds the error


def test_output_jacobians_and_the_affine_model_off_equilibrium():
    def g(x, u):
        return [x[0] ** 2 + 3 * u[0], math.sin(x[1]) * u[0]]

    x0, u0 = np.array([0.4, 0.0]), np.array([0.0])
    lin = linearize(pendulum, [0.4, 0.0], [M * G * L * math.sin(0.4)], g=g)
    np.testing.assert_allclose(lin.system.C, [[0.8, 0.0], [0.0, M * G * L * math.sin(0.4)]],
                               atol=1e-9)
    np.testing.assert_allclose(lin.system.D, [[3.0], [0.0]], atol=1e-9)
    assert lin.y0 == pytest.approx(g(lin.x0, lin.u0))
    with pytest.raises(InputError, match='not an equilibrium'):
        linearize(pendulum, x0, u0)
    lin = linearize(pendulum, x0, u0, require_equilibrium=False)
    np.testing.assert_allclose(lin.f0, pendulum(x0, u0))


def test_linear_model_predicts_small_motions_of_the_nonlinear_one():
    # about theta* = 0.7 a 0.01 rad push: the LTI response (2.7) against solve_ivp of f
    theta, tau = 0.7, M * G * L * math.sin(0.7)
    lin = linearize(pendulum, [theta, 0.0], [tau])
    t = np.linspace(0, 5, 501)
    dx0 = np.array([0.01, 0.0])
    ref = solve_ivp(lambda _, x: pendulum(x, [tau]), (0, 5), lin.x0 + dx0, t_eval=t,
                    rtol=1e-11, atol=1e-13).y.T - lin.x0
    pred = lin.system.response(t, x0=dx0).x
    assert np.max(np.abs(pred - ref)) < 2e-4 * 1.0          # second order: ~(0.01)^2
    assert np.max(np.abs(pred - ref)) < 0.02 * np.max(np.abs(ref))


def test_bad_models_and_arguments_are_named():
    with pytest.raises(DimensionError, match=r'f\(x, u\) returned shape \(3,\); expected \(2,\)'):
        linearize(lambda x, u: [0.0, 0.0, 0.0], [0.0, 0.0], [0.0])
    with pytest.raises(InputError, match=r'f\(x, u\) must be finite'):
        linearize(lambda x, u: [math.nan, 0.0], [0.0, 0.0], [0.0])
    with pytest.raises(InputError, match='x0 must be finite'):
        linearize(pendulum, [math.inf, 0.0], [0.0])
    with pytest.raises(InputError, match='free_x must hold indices in'):
        find_equilibrium(pendulum, [0.0, 0.0], [0.0], free_x=[2])
    with pytest.raises(InputError, match='at least one free component'):
        find_equilibrium(pendulum, [0.0, 0.0], [0.0], free_x=[])
    with pytest.raises(InputError, match='step must be'):
        jacobian(np.sin, [0.0], step=0.0)
