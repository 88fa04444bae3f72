"""Wheel constraints, degrees of freedom and kinematics of wheeled robots (L9 9.1-9.4)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.vehicle.wheels import (
    DiffDriveOdometry, Wheel, WheelConfiguration, diff_drive_configuration, diff_drive_forward,
    diff_drive_inverse, forward_kinematics, integrate_unicycle, inverse_kinematics,
    maneuverability, rolling_row, rotation_robot_inertial, sliding_row, steer_angles_for_motion,
    wheel_at, wheel_heading)

RNG = np.random.default_rng(7)


def contact_velocity(xi_dot_R, px, py):
    """Velocity (m/s) of the chassis point (px, py) in the robot frame: v + omega x p."""
    return np.array([xi_dot_R[0] - xi_dot_R[2] * py, xi_dot_R[1] + xi_dot_R[2] * px])


# ---------------------------------------------------------------------------------------------
# constraint rows
# ---------------------------------------------------------------------------------------------

def test_rotation_matrix_is_orthonormal_and_maps_inertial_to_robot():
    R = rotation_robot_inertial(0.7)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    # moving along the robot's X_R (heading 0.7) in the inertial frame is pure x_dot_R
    np.testing.assert_allclose(R @ [math.cos(0.7), math.sin(0.7), 0.0], [1, 0, 0], atol=1e-15)


def test_rows_match_the_notes_diff_drive_rows():
    # (9.15)-(9.17) with l = 0.3
    l = 0.3
    A = Wheel('fixed', math.pi / 2, 0.0, l, 0.1)
    B = Wheel('fixed', -math.pi / 2, math.pi, l, 0.1)
    np.testing.assert_allclose(rolling_row(A)[0], [1, 0, -l], atol=1e-15)
    np.testing.assert_allclose(rolling_row(B)[0], [1, 0, l], atol=1e-15)
    np.testing.assert_allclose(sliding_row(A), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(sliding_row(B), [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize('kind', ['fixed', 'steered', 'swedish'])
def test_rows_equal_contact_point_velocity_projections(kind):
    # independent geometry: a wheel at p with rolling direction e (angle h) sees the contact
    # velocity v_c = v + omega x p; rolling row . xi = v_c . e(h + gamma), sliding row . xi =
    # v_c . n(h + gamma), n the left normal
    for _ in range(20):
        px, py = RNG.uniform(-1, 1, 2)
        h = RNG.uniform(-math.pi, math.pi)
        g = RNG.uniform(-1.0, 1.0) if kind == 'swedish' else 0.0
        w = wheel_at(px, py, h, 0.1, kind=kind, gamma=g)
        assert math.isclose(wheel_heading(w), h, abs_tol=1e-12) or \
            math.isclose(abs(wheel_heading(w) - h), 2 * math.pi, abs_tol=1e-12)
        xi = RNG.normal(size=3)
        vc = contact_velocity(xi, px, py)
        e = np.array([math.cos(h + g), math.sin(h + g)])
        n = np.array([-math.sin(h + g), math.cos(h + g)])
        row, c = rolling_row(w)
        assert row @ xi == pytest.approx(vc @ e, abs=1e-12)
        assert c == pytest.approx(0.1 * math.cos(g))
        assert sliding_row(w) @ xi == pytest.approx(vc @ n, abs=1e-12)


def test_sliding_row_is_right_normal_with_notes_sign():
    # (9.7): for a wheel at the origin rolling along X_R the sliding row is [0, 1, 0] * ... :
    # wheel_at(0, 0, 0): alpha = 0, beta = pi/2 -> row (cos(pi/2), sin(pi/2), 0) = (0, 1, 0)
    w = wheel_at(0.0, 0.0, 0.0, 0.1)
    np.testing.assert_allclose(sliding_row(w), [0, 1, 0], atol=1e-15)


def test_castor_row_carries_the_offset():
    # independent geometry: the castor's contact point C lies d from its steering axis A
    # (l, alpha from P) along the wheel's rolling direction e; it moves with the chassis,
    # v + omega x C, and swivels about A at beta_dot, beta_dot z x (d e). Its velocity along
    # the axle n (the sliding direction) is the castor's sliding constraint:
    # n . v_C = row . xi_dot_R + d beta_dot
    for _ in range(20):
        alpha, beta = RNG.uniform(-math.pi, math.pi, 2)
        l, d = RNG.uniform(0.05, 0.6), RNG.uniform(0.005, 0.1)
        w = Wheel('castor', alpha, beta, l, 0.05, d=d)
        e = np.array([math.sin(alpha + beta), -math.cos(alpha + beta)])
        n = np.array([math.cos(alpha + beta), math.sin(alpha + beta)])
        c = l * np.array([math.cos(alpha), math.sin(alpha)]) + d * e
        xi, beta_dot = RNG.normal(size=3), RNG.normal()
        v_c = contact_velocity(xi, *c) + beta_dot * d * np.array([-e[1], e[0]])
        assert sliding_row(w) @ xi + d * beta_dot == pytest.approx(v_c @ n, abs=1e-12)
        # a standard wheel is the castor without the offset
        std = sliding_row(Wheel('fixed', alpha, beta, l, 0.05))
        assert std @ xi == pytest.approx(contact_velocity(xi, *(c - d * e)) @ n, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# differential drive derived from the general constraints (9.15)-(9.19, corrected)
# ---------------------------------------------------------------------------------------------

def test_diff_drive_from_general_constraints_equals_textbook():
    r, l = 0.08, 0.27
    cfg = diff_drive_configuration(r, l)
    A, B = cfg.constraint_system()
    np.testing.assert_allclose(A, [[1, 0, -l], [1, 0, l], [0, 1, 0], [0, 1, 0]], atol=1e-15)
    for _ in range(25):
        pa, pb, th = RNG.uniform(-10, 10), RNG.uniform(-10, 10), RNG.uniform(-4, 4)
        res = forward_kinematics(cfg, [pa, pb], theta=th)
        assert res.residual < 1e-12 and res.determined
        # textbook unicycle: v = r (phi_A + phi_B) / 2, omega = r (phi_B - phi_A) / (2 l)
        v, om = r * (pa + pb) / 2, r * (pb - pa) / (2 * l)
        np.testing.assert_allclose(res.xi_dot_I, [v * math.cos(th), v * math.sin(th), om],
                                   atol=1e-12)
        np.testing.assert_allclose(diff_drive_forward(pa, pb, r, l, th), res.xi_dot_I,
                                   atol=1e-12)
        # corrected (9.19): R^T [J1; C1]^-1 [J2 phi; 0] with one sliding row (square system)
        M = np.array([[1, 0, -l], [1, 0, l], [0, 1, 0]])
        ref = rotation_robot_inertial(th).T @ np.linalg.solve(M, [r * pa, r * pb, 0.0])
        np.testing.assert_allclose(res.xi_dot_I, ref, atol=1e-12)


def test_printed_9_19_without_inverse_is_wrong():
    r, l = 0.1, 0.25
    pa, pb = 1.0, 3.0
    M = np.array([[1, 0, -l], [1, 0, l], [0, 1, 0]])
    printed = M @ [r * pa, r * pb, 0.0]            # the notes' (9.19) as printed, theta = 0
    correct = diff_drive_forward(pa, pb, r, l)
    assert np.linalg.norm(printed - correct) > 0.1


def test_diff_drive_inverse_and_infeasible_lateral_motion():
    r, l = 0.1, 0.25
    cfg = diff_drive_configuration(r, l, castor=(-0.3, 0.04))
    th = 0.4
    v, om = 0.7, -0.9
    xi_I = rotation_robot_inertial(th).T @ [v, 0.0, om]
    inv = inverse_kinematics(cfg, xi_I, theta=th)
    assert inv.feasible
    np.testing.assert_allclose(inv.phi_dot, diff_drive_inverse(v, om, r, l), atol=1e-12)
    # asking for sideways motion violates both sliding rows: residual = sqrt(2) |y_dot_R|
    xi_I = rotation_robot_inertial(th).T @ [v, 0.2, om]
    inv = inverse_kinematics(cfg, xi_I, theta=th)
    assert not inv.feasible
    assert inv.residual == pytest.approx(math.sqrt(2) * 0.2, rel=1e-12)


def test_odometry_closes_a_circle_and_matches_ode():
    r, l = 0.1, 0.25
    pa, pb = 4.0, 6.0                       # rad/s: v = 0.5 m/s, omega = 0.8 rad/s
    odo = DiffDriveOdometry(r, l, pose0=(1.0, -2.0, 0.3))
    v, om = r * (pa + pb) / 2, r * (pb - pa) / (2 * l)
    period = 2 * math.pi / om
    dt = period / 400
    odo.update(0.0, 0.0, 0.0)
    for k in range(1, 401):
        pose = odo.update(pa * k * dt, pb * k * dt, dt)
    np.testing.assert_allclose(pose[:2], [1.0, -2.0], atol=1e-9)
    assert odo.v == pytest.approx(v) and odo.omega == pytest.approx(om)
    # exact arc integration vs an ODE solver on a half circle with a mid-run turn-rate change
    sol = solve_ivp(lambda t, s: [v * math.cos(s[2]), v * math.sin(s[2]), om], (0, 1.3),
                    [0.0, 0.0, 0.2], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(integrate_unicycle((0.0, 0.0, 0.2), v, om, 1.3), sol.y[:, -1],
                               atol=1e-8)
    np.testing.assert_allclose(integrate_unicycle((0.0, 0.0, 0.2), v, 0.0, 2.0),
                               [2 * v * math.cos(0.2), 2 * v * math.sin(0.2), 0.2], atol=1e-14)


# ---------------------------------------------------------------------------------------------
# degrees of mobility, steerability, maneuverability (9.21)-(9.23)
# ---------------------------------------------------------------------------------------------

def dof(cfg, beta_s=None):
    m = maneuverability(cfg, beta_s)
    return m.delta_m, m.delta_s, m.delta_M


def test_dof_diff_drive():
    assert dof(diff_drive_configuration(0.1, 0.25, castor=(-0.3, 0.03))) == (2, 0, 2)


def test_dof_omnidirectional_swedish():
    wheels = [wheel_at(0.2 * math.cos(a), 0.2 * math.sin(a), a + math.pi / 2, 0.04,
                       kind='swedish', gamma=0.0) for a in (0.0, 2.1, 4.2)]
    assert dof(WheelConfiguration(wheels)) == (3, 0, 3)


def test_dof_bicycle_and_car():
    L, B, r = 2.6, 1.5, 0.3
    bike = WheelConfiguration([wheel_at(0, 0, 0, r, 'fixed'),
                               wheel_at(L, 0, 0, r, 'steered')])
    assert dof(bike, [wheel_at(L, 0, 0.3, r).beta]) == (1, 1, 2)
    # car: two fixed rear wheels on one axle, two front wheels coupled by an Ackermann linkage,
    # evaluated at steering angles whose axes meet the rear-axle line in one point
    R = 8.0
    di, do = math.atan(L / (R - B / 2)), math.atan(L / (R + B / 2))
    car = WheelConfiguration([wheel_at(0, B / 2, 0, r), wheel_at(0, -B / 2, 0, r),
                              wheel_at(L, B / 2, 0, r, 'steered', steer_group=0),
                              wheel_at(L, -B / 2, 0, r, 'steered', steer_group=0)])
    betas = [wheel_at(L, B / 2, di, r).beta, wheel_at(L, -B / 2, do, r).beta]
    assert dof(car, betas) == (1, 1, 2)
    # with parallel (non-Ackermann) front wheels the axes do not meet: the car cannot move
    betas = [wheel_at(L, B / 2, 0.3, r).beta, wheel_at(L, -B / 2, 0.3, r).beta]
    assert maneuverability(car, betas).delta_m == 0


def test_dof_tricycle():
    # two fixed rear wheels, one steered front wheel (Siegwart's tricycle: 1, 1, 2)
    L, B, r = 0.5, 0.4, 0.05
    cfg = WheelConfiguration([wheel_at(0, B / 2, 0, r), wheel_at(0, -B / 2, 0, r),
                              wheel_at(L, 0, 0, r, 'steered')])
    assert dof(cfg, [wheel_at(L, 0, 0.4, r).beta]) == (1, 1, 2)


def test_dof_two_steered_wheels():
    # two steered standard wheels front and back plus a passive castor: (1, 2, 3)
    r = 0.05
    cfg = WheelConfiguration([wheel_at(0.3, 0, 0, r, 'steered'),
                              wheel_at(-0.3, 0, 0, r, 'steered'),
                              wheel_at(0, 0.25, 0, r, 'castor', d=0.03)])
    betas = [wheel_at(0.3, 0, 0.4, r).beta, wheel_at(-0.3, 0, -0.2, r).beta]
    assert dof(cfg, betas) == (1, 2, 3)


def test_dof_omni_steer():
    # one steered standard wheel plus two Swedish wheels: (2, 1, 3)
    r = 0.05
    cfg = WheelConfiguration([wheel_at(0.3, 0, 0, r, 'steered'),
                              wheel_at(-0.2, 0.2, 1.0, r, 'swedish'),
                              wheel_at(-0.2, -0.2, -1.0, r, 'swedish')])
    assert dof(cfg, [0.7]) == (2, 1, 3)


# ---------------------------------------------------------------------------------------------
# forward / inverse kinematics of general configurations
# ---------------------------------------------------------------------------------------------

def test_bicycle_kinematics_from_constraints():
    L, r = 2.5, 0.3
    bike = WheelConfiguration([wheel_at(0, 0, 0, r, 'fixed'),
                               wheel_at(L, 0, 0, r, 'steered')])
    delta = 0.25
    v = 3.0
    # steering for a turn about a centre on the rear-axle line: delta = atan(L / R)
    R = L / math.tan(delta)
    beta = steer_angles_for_motion(bike, [v, 0.0, v / R])
    assert wheel_heading(bike.wheels[1], beta[0]) == pytest.approx(delta, abs=1e-12)
    inv = inverse_kinematics(bike, [v, 0.0, v / R], beta_s=beta)
    assert inv.feasible
    # rear wheel rolls at v / r, the front wheel at the front axle's speed v / cos(delta)
    np.testing.assert_allclose(inv.phi_dot, [v / r, v / math.cos(delta) / r], rtol=1e-12)
    fwd = forward_kinematics(bike, inv.phi_dot, beta_s=beta)
    assert fwd.residual < 1e-12
    # yaw rate of the rear-axle-referenced kinematic bicycle: v tan(delta) / L
    np.testing.assert_allclose(fwd.xi_dot_R, [v, 0.0, v * math.tan(delta) / L], atol=1e-12)
    # inconsistent wheel speeds (front wheel spinning too fast): least-squares compromise
    bad = forward_kinematics(bike, inv.phi_dot * [1.0, 1.1], beta_s=beta)
    assert bad.residual > 0.1


def test_omnidirectional_robot_any_motion_roundtrip():
    wheels = [wheel_at(0.2 * math.cos(a), 0.2 * math.sin(a), a + math.pi / 2, 0.04,
                       kind='swedish') for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
    cfg = WheelConfiguration(wheels)
    for _ in range(10):
        xi_I, th = RNG.normal(size=3), RNG.uniform(-3, 3)
        inv = inverse_kinematics(cfg, xi_I, theta=th)
        assert inv.feasible                    # no sliding constraints: every motion is ok
        fwd = forward_kinematics(cfg, inv.phi_dot, theta=th)
        assert fwd.residual < 1e-12
        np.testing.assert_allclose(fwd.xi_dot_I, xi_I, atol=1e-12)


def test_mecanum_overdetermined_forward_kinematics():
    # four mecanum wheels (gamma = +-45 deg), an over-determined rolling system
    a, b, r = 0.25, 0.2, 0.05
    g = math.pi / 4
    wheels = [wheel_at(x, y, 0, r, 'swedish', gamma=gam) for x, y, gam in
              ((a, b, -g), (a, -b, g), (-a, b, g), (-a, -b, -g))]
    cfg = WheelConfiguration(wheels)
    xi = np.array([0.3, -0.4, 0.5])
    inv = inverse_kinematics(cfg, xi)
    # textbook mecanum: r phi_i = vx -+ vy -+ (a + b) omega (scaled by cos(gamma) rows)
    vx, vy, om = xi
    expected = np.array([vx - vy - (a + b) * om, vx + vy + (a + b) * om,
                         vx + vy - (a + b) * om, vx - vy + (a + b) * om]) / r
    np.testing.assert_allclose(inv.phi_dot, expected, atol=1e-12)
    fwd = forward_kinematics(cfg, inv.phi_dot)
    assert fwd.residual < 1e-12 and fwd.rank == 3
    np.testing.assert_allclose(fwd.xi_dot_R, xi, atol=1e-12)
    # a set of wheel speeds no rigid motion produces: reported, not hidden
    bad = forward_kinematics(cfg, [1.0, 0.0, 0.0, 0.0])
    assert bad.residual > 1e-3


def test_underdetermined_configuration_is_flagged():
    cfg = WheelConfiguration([wheel_at(0, 0, 0, 0.1, 'fixed'),
                              wheel_at(0.3, 0.2, 0, 0.1, 'castor', d=0.02)])
    res = forward_kinematics(cfg, [2.0])
    assert not res.determined and res.rank == 2


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------

def test_bad_inputs():
    with pytest.raises(InputError, match='kind'):
        Wheel('caterpillar', 0, 0, 0.1, 0.1)
    with pytest.raises(InputError, match='r'):
        Wheel('fixed', 0, 0, 0.1, 0.0)
    with pytest.raises(InputError, match='d'):
        Wheel('castor', 0, 0, 0.1, 0.1)
    with pytest.raises(InputError, match='finite'):
        Wheel('fixed', float('nan'), 0, 0.1, 0.1)
    cfg = diff_drive_configuration(0.1, 0.25)
    with pytest.raises(DimensionError, match=r'phi_dot has shape \(3,\); expected \(2,\)'):
        forward_kinematics(cfg, [1.0, 2.0, 3.0])
    with pytest.raises(DimensionError, match='xi_dot_I'):
        inverse_kinematics(cfg, [1.0, 2.0])
    with pytest.raises(InputError, match='theta'):
        forward_kinematics(cfg, [1.0, 2.0], theta=float('inf'))
    bike = WheelConfiguration([wheel_at(0, 0, 0, 0.3), wheel_at(2.5, 0, 0, 0.3, 'steered')])
    with pytest.raises(DimensionError, match='beta_s'):
        forward_kinematics(bike, [1.0, 1.0], beta_s=[0.1, 0.2])
    with pytest.raises(InputError):
        WheelConfiguration([])
