"""Vehicle models (L9 9.5-9.7, L10 10.1-10.3): Ackermann, bicycles, handling, error model.

Handling tests use a typical mid-size passenger car (``PASSENGER_CAR``: 1500 kg,
Iz 2500 kg m^2, lf 1.2 m, lr 1.4 m, C_alpha_f 80 kN/rad, C_alpha_r 100 kN/rad per axle),
its oversteering mirror (CoG and stiffnesses swapped: lf 1.4 m, lr 1.2 m, C_alpha_f 100 kN/rad,
C_alpha_r 80 kN/rad) and a neutral variant (C_alpha_r chosen so lr / C_alpha_f = lf / C_alpha_r).
"""

import dataclasses
import math
import os

import numpy as np
import pytest
from scipy import optimize, signal
from scipy.integrate import solve_ivp

from robolab_ros.control.lti import StateSpace, bode
from robolab_ros.errors import InputError
from robolab_ros.vehicle.bicycle import (
    PASSENGER_CAR, RACECAR, RACECAR_K_US, KinematicBicycle, VehicleParams, ackermann_angles,
    ackermann_residual, ackermann_small_angle, ackermann_wheel_angles, characteristic_speed,
    classify_steering, critical_speed, dynamic_bicycle, dynamic_bicycle_matrices, error_model,
    error_model_lpv, fit_understeer_gradient, kinematic_bicycle_rhs, kinematic_sideslip,
    kinematic_turn_radius, linear_tyre_forces, slip_angles, steady_state_axle_forces,
    steady_state_sideslip, steady_state_steer, steer_from_yaw_rate, understeer_gradient,
    vehicle_road_model, yaw_mode, yaw_rate_from_steer, yaw_rate_gain)
from robolab_ros.vehicle.wheels import (
    WheelConfiguration, inverse_kinematics, steer_angles_for_motion, wheel_at, wheel_heading)

CAR = PASSENGER_CAR
OVER = dataclasses.replace(CAR, lf=1.4, lr=1.2, c_alpha_f=100e3, c_alpha_r=80e3,
                           name='oversteer car')
NEUTRAL = dataclasses.replace(CAR, c_alpha_r=CAR.c_alpha_f * CAR.lf / CAR.lr, name='neutral')


def dc_gain(p, u):
    """DC gains (a_y, r, beta per rad of delta) of the state-space model: -C A^-1 B + D."""
    s = dynamic_bicycle(p, u)
    return (-s.C @ np.linalg.solve(s.A, s.B) + s.D)[:, 0]


def yaw_siso(p, u):
    s = dynamic_bicycle(p, u)
    return StateSpace(s.A, s.B, s.C[1:2], s.D[1:2])


# ---------------------------------------------------------------------------------------------
# Ackermann (9.25)-(9.27)
# ---------------------------------------------------------------------------------------------

def test_ackermann_exact_satisfies_9_27_and_small_angle_9_26():
    L, B = 2.6, 1.55
    for R in (3.0, 8.0, 30.0, 200.0):
        di, do = ackermann_angles(L, B, R)
        assert di > do > 0
        assert ackermann_residual(do, di, L, B) == pytest.approx(0.0, abs=1e-12)
        si, so = ackermann_small_angle(L, B, R)
        # (9.26) is the small-angle form: error O(delta^3)
        assert abs(si - di) < 0.5 * si ** 3 and abs(so - do) < 0.5 * so ** 3
    # equal steering (no Ackermann) violates (9.27)
    assert abs(ackermann_residual(0.3, 0.3, L, B)) == pytest.approx(B / L)


def test_ackermann_angles_match_wheel_constraint_geometry():
    # a car's four wheels from L9 9.2: the front angles that satisfy the sliding constraints
    # for a rotation about a centre on the rear-axle line are the Ackermann angles
    L, B, r = 2.6, 1.55, 0.3
    car = WheelConfiguration([wheel_at(0, B / 2, 0, r), wheel_at(0, -B / 2, 0, r),
                              wheel_at(L, B / 2, 0, r, 'steered', steer_group=0),
                              wheel_at(L, -B / 2, 0, r, 'steered', steer_group=0)])
    for R in (4.0, 12.0, -6.0):
        v = 5.0
        xi_R = [v, 0.0, v / R]
        beta = steer_angles_for_motion(car, xi_R)
        left = wheel_heading(car.wheels[2], beta[0])
        right = wheel_heading(car.wheels[3], beta[1])
        assert inverse_kinematics(car, xi_R, beta_s=beta).feasible
        if R > 0:
            di, do = ackermann_angles(L, B, R)
            assert (left, right) == pytest.approx((di, do), abs=1e-12)
        else:
            di, do = ackermann_angles(L, B, -R)
            assert (left, right) == pytest.approx((-do, -di), abs=1e-12)
        # the bicycle's central angle reproduces both through the linkage
        delta = math.atan(L / R)
        assert ackermann_wheel_angles(delta, L, B) == pytest.approx((left, right), abs=1e-12)
    assert ackermann_wheel_angles(0.0, L, B) == (0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# kinematic bicycle (9.28)-(9.38)
# ---------------------------------------------------------------------------------------------

def test_kinematic_bicycle_drives_the_predicted_circle():
    lf, lr, V, delta = 1.2, 1.4, 5.0, 0.2
    kb = KinematicBicycle(lf, lr)
    pts = []
    for _ in range(2000):
        pts.append(kb.update(V, delta, 0.005)[:2])
    pts = np.array(pts)
    # fit a circle (algebraic least squares) to the CoG track
    A = np.column_stack([2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))])
    cx, cy, c = np.linalg.lstsq(A, (pts ** 2).sum(1), rcond=None)[0]
    radius = math.sqrt(c + cx ** 2 + cy ** 2)
    beta = kinematic_sideslip(delta, lf, lr)
    assert radius == pytest.approx(lr / math.sin(beta), rel=1e-6)                  # (9.29)
    assert radius == pytest.approx((lf + lr) / (math.tan(delta) * math.cos(beta)), rel=1e-6)
    assert kinematic_turn_radius(delta, lf, lr) == pytest.approx(radius, rel=1e-6)
    # yaw rate psi_dot = V / R (9.33, corrected), not the printed tan(beta) form
    psi_dot = kinematic_bicycle_rhs([0, 0, 0], V, delta, lf, lr)[2]
    assert psi_dot == pytest.approx(V / radius, rel=1e-6)
    printed = V * math.cos(beta) / (lf + lr) * math.tan(beta)
    assert abs(printed - V / radius) > 0.1 * V / radius


def test_kinematic_bicycle_agrees_with_wheel_constraints():
    # bicycle with P at the CoG: a fixed rear wheel at (-lr, 0) and a steered front wheel at
    # (lf, 0); the motion (9.35)-(9.38) satisfies both sliding constraints with beta_s = delta
    lf, lr, V = 1.2, 1.4, 7.0
    bike = WheelConfiguration([wheel_at(-lr, 0, 0, 0.3), wheel_at(lf, 0, 0, 0.3, 'steered')])
    for delta in (-0.4, 0.1, 0.35):
        beta = kinematic_sideslip(delta, lf, lr)
        psi_dot = kinematic_bicycle_rhs([0, 0, 0], V, delta, lf, lr)[2]
        xi_R = [V * math.cos(beta), V * math.sin(beta), psi_dot]
        bs = steer_angles_for_motion(bike, xi_R)
        assert wheel_heading(bike.wheels[1], bs[0]) == pytest.approx(delta, abs=1e-12)
        assert inverse_kinematics(bike, xi_R, beta_s=bs).feasible


def test_yaw_rate_steer_conversion_roundtrip():
    L = 0.325
    for d in (-0.4, 0.0, 0.25):
        w = yaw_rate_from_steer(d, 2.0, L)
        assert steer_from_yaw_rate(w, 2.0, L) == pytest.approx(d, abs=1e-14)
    assert steer_from_yaw_rate(1.0, 0.0, L) == 0.0


# ---------------------------------------------------------------------------------------------
# tyres and steady-state cornering (9.39)-(9.60)
# ---------------------------------------------------------------------------------------------

def test_slip_angles_small_and_exact():
    af, ar = slip_angles(0.1, 0.05, 20.0, 0.02, 1.2, 1.4)
    assert af == pytest.approx(0.02 - (0.1 + 0.06) / 20.0)
    assert ar == pytest.approx(-(0.1 - 0.07) / 20.0)
    afe, are = slip_angles(0.1, 0.05, 20.0, 0.02, 1.2, 1.4, small_angle=False)
    assert afe == pytest.approx(af, abs=1e-6) and are == pytest.approx(ar, abs=1e-6)


@pytest.mark.parametrize('p', [CAR, OVER, NEUTRAL])
def test_steady_state_of_the_dynamic_model_is_9_53_and_9_58(p):
    # independent: the DC gain of the state-space model (9.80)-(9.81) against the
    # closed forms (9.53), (9.58) (both errata: g in the denominator, Iz in (9.81))
    for u in (5.0, 15.0, 25.0):
        if u >= critical_speed(p):
            continue
        ay_g, r_g, beta_g = dc_gain(p, u)
        assert r_g == pytest.approx(yaw_rate_gain(p, u), rel=1e-10)
        assert ay_g == pytest.approx(u * yaw_rate_gain(p, u), rel=1e-10)
        R = 150.0
        delta = steady_state_steer(p, R, u)
        assert r_g * delta == pytest.approx(u / R, rel=1e-10)          # r = u / R (9.46)
        assert beta_g * delta == pytest.approx(steady_state_sideslip(p, R, u), rel=1e-9)
        # tyre forces at that steady state equal the force/moment balance (9.51)-(9.52)
        v, r = beta_g * delta * u, u / R
        fy = linear_tyre_forces(*slip_angles(v, r, u, delta, p.lf, p.lr), p.c_alpha_f,
                                p.c_alpha_r)
        assert fy == pytest.approx(steady_state_axle_forces(p, R, u), rel=1e-9)


def test_understeer_gradient_and_classification():
    assert classify_steering(CAR) == 'understeer' and CAR.K_us > 0
    assert classify_steering(OVER) == 'oversteer'            # (9.6.1) third case, corrected
    assert classify_steering(NEUTRAL) == 'neutral'
    # K_us from steady-state circle runs of the linear model (the test of 9.6)
    speeds = np.array([5.0, 10.0, 15.0, 20.0])
    R = 100.0
    delta = np.array([steady_state_steer(CAR, R, u) for u in speeds])
    r_ss = delta * np.array([dc_gain(CAR, u)[1] for u in speeds])
    fit = fit_understeer_gradient(delta, speeds / r_ss, speeds, CAR.L)
    assert fit.K_us == pytest.approx(understeer_gradient(CAR), rel=1e-9)
    assert fit.residual_rms < 1e-12


def test_characteristic_speed_doubles_the_steer_and_maximises_the_yaw_gain():
    vc = characteristic_speed(CAR)
    R = 80.0
    assert steady_state_steer(CAR, R, vc) == pytest.approx(2 * CAR.L / R, rel=1e-12)
    best = optimize.minimize_scalar(lambda u: -yaw_rate_gain(CAR, u), bounds=(1, 100),
                                    method='bounded', options={'xatol': 1e-6})
    assert best.x == pytest.approx(vc, rel=1e-4)
    assert math.isnan(characteristic_speed(OVER))
    assert critical_speed(CAR) == math.inf


def test_critical_speed_needs_zero_steer_and_gain_shapes():
    vc = critical_speed(OVER)
    assert steady_state_steer(OVER, 100.0, vc) == pytest.approx(0.0, abs=1e-12)
    speeds = np.linspace(2, 0.95 * vc, 40)
    g_over = [yaw_rate_gain(OVER, u) for u in speeds]
    g_neutral = [yaw_rate_gain(NEUTRAL, u) for u in speeds]
    assert np.all(np.diff(g_over) > 0)                                  # increases
    np.testing.assert_allclose(g_neutral, speeds / NEUTRAL.L, rtol=1e-9)  # linear in u
    g_under = [yaw_rate_gain(CAR, u) for u in np.linspace(2, 80, 80)]
    k = int(np.argmax(g_under))
    assert 0 < k < 79                                        # rises to a maximum, then drops


def test_racecar_preset():
    # independent reference: pybullet_data's racecar.urdf through pinocchio (free-floating
    # base, every link's mass and inertia): total mass, CoG, wheel positions, and the yaw
    # inertia about the CoG from the centroidal composite inertia (ccrba). The plant loads
    # the URDF with URDF_USE_INERTIA_FROM_FILE, so these are the plant's values.
    import pinocchio as pin

    from robolab_ros.robots import pybullet_data_path
    path = os.path.join(pybullet_data_path(), 'racecar', 'racecar.urdf')
    model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    wheel = {model.names[j]: data.oMi[j].translation for j in range(2, model.njoints)}
    rear_x = wheel['left_rear_wheel_joint'][0]
    assert wheel['right_rear_wheel_joint'][0] == rear_x
    com = pin.centerOfMass(model, data, q)
    pin.ccrba(model, data, q, np.zeros(model.nv))
    assert RACECAR.m == pytest.approx(pin.computeTotalMass(model), rel=2e-3)
    assert RACECAR.L == pytest.approx(wheel['left_front_wheel_joint'][0] - rear_x, abs=1e-12)
    assert RACECAR.lr == pytest.approx(com[0] - rear_x, abs=1e-3)
    assert RACECAR.track == pytest.approx(
        wheel['left_front_wheel_joint'][1] - wheel['right_front_wheel_joint'][1], abs=1e-12)
    assert RACECAR.Iz == pytest.approx(data.Ig.inertia[2, 2], rel=0.01)
    # the tyre stiffnesses give the K_us identified on the PyBullet racecar (9.54), written
    # out here; test_identify_kus.py checks that value against the plant's circle runs
    p = RACECAR
    assert p.m * p.g / p.L * (p.lr / p.c_alpha_f - p.lf / p.c_alpha_r) == \
        pytest.approx(RACECAR_K_US, rel=1e-12)
    assert classify_steering(RACECAR) == 'understeer'
    assert 'estimate' in RACECAR.name


# ---------------------------------------------------------------------------------------------
# dynamic bicycle (9.80)-(9.81), (10.1)-(10.2)
# ---------------------------------------------------------------------------------------------

def test_dynamic_bicycle_matches_newton_euler_simulation():
    # independent: integrate m (v_dot + u r) = F_yf + F_yr, Iz r_dot = lf F_yf - lr F_yr with
    # the linear tyres of (9.76)-(9.79) and compare with the state-space model
    p, u = CAR, 18.0
    delta = lambda t: 0.02 * math.sin(2.0 * t)  # noqa: E731

    def rhs(t, x):
        v, r = x
        af, ar = slip_angles(v, r, u, delta(t), p.lf, p.lr)
        fyf, fyr = linear_tyre_forces(af, ar, p.c_alpha_f, p.c_alpha_r)
        return [(fyf + fyr) / p.m - u * r, (p.lf * fyf - p.lr * fyr) / p.Iz]

    A, B = dynamic_bicycle_matrices(p, u)
    t = np.linspace(0, 3, 301)
    ref = solve_ivp(rhs, (0, 3), [0.1, -0.05], t_eval=t, rtol=1e-10, atol=1e-12).y
    lin = solve_ivp(lambda t, x: A @ x + B[:, 0] * delta(t), (0, 3), [0.1, -0.05], t_eval=t,
                    rtol=1e-10, atol=1e-12).y
    np.testing.assert_allclose(lin, ref, atol=1e-8)
    # the notes' printed (9.81) r-coefficient /(m u) gives a different model
    printed = -(p.lf ** 2 * p.c_alpha_f + p.lr ** 2 * p.c_alpha_r) / (p.m * u)
    assert abs(printed - A[1, 1]) > 0.5 * abs(A[1, 1])


def test_outputs_ay_r_beta():
    p, u = CAR, 20.0
    s = dynamic_bicycle(p, u)
    x, d = np.array([0.3, 0.1]), 0.01
    xdot = s.A @ x + s.B[:, 0] * d
    np.testing.assert_allclose(s.C @ x + s.D[:, 0] * d, [xdot[0] + u * x[1], x[1], x[0] / u],
                               atol=1e-12)


def test_understeer_eigenvalues_complex_pair_with_falling_damping():
    speeds = np.linspace(10, 60, 26)
    modes = [yaw_mode(CAR, u) for u in speeds]
    for u, m in zip(speeds, modes):
        lam = dynamic_bicycle(CAR, u).eigenvalues()
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(m.eigenvalues))
        assert m.oscillatory and m.stable
        # damping of the pair computed from the eigenvalues themselves
        assert -lam[0].real / abs(lam[0]) == pytest.approx(m.damping, rel=1e-9)
    zeta = [m.damping for m in modes]
    assert np.all(np.diff(zeta) < 0)
    assert zeta[0] < 1 and zeta[-1] < 0.6
    # neutral steer: real, stable eigenvalues at every speed (over-damped)
    for u in (5.0, 30.0, 60.0):
        m = yaw_mode(NEUTRAL, u)
        assert m.stable and not m.oscillatory


def test_oversteer_positive_eigenvalue_appears_at_critical_speed():
    def max_real(u):
        return float(np.max(dynamic_bicycle(OVER, u).eigenvalues().real))

    speeds = np.linspace(2, 60, 117)
    unstable = [u for u in speeds if max_real(u) > 0]
    for u in speeds:
        m = yaw_mode(OVER, u)
        assert not m.oscillatory            # oversteer: real eigenvalues (10.1)
    u_cross = optimize.brentq(max_real, unstable[0] - 0.5, unstable[0])
    assert u_cross == pytest.approx(critical_speed(OVER), rel=0.01)
    assert max_real(0.99 * critical_speed(OVER)) < 0 < max_real(1.01 * critical_speed(OVER))
    assert dynamic_bicycle(OVER, 1.1 * critical_speed(OVER)).stability() != \
        dynamic_bicycle(OVER, 0.9 * critical_speed(OVER)).stability()


def test_yaw_rate_bode_resonance():
    p, u = CAR, 35.0
    w = np.logspace(-1, 2, 600)
    bd = bode(yaw_siso(p, u), w)
    mag = np.asarray(bd.mag).ravel()
    # independent frequency response: C (jw I - A)^-1 B + D solved directly (bode goes
    # through the transfer-function polynomials)
    s = dynamic_bicycle(p, u)
    h = np.array([(s.C[1] @ np.linalg.solve(1j * wk * np.eye(2) - s.A, s.B[:, 0])) for wk in w])
    np.testing.assert_allclose(mag, np.abs(h), rtol=1e-8)
    g0 = yaw_rate_gain(p, u)
    assert mag[0] == pytest.approx(g0, rel=2e-3)            # low frequency: (9.58)
    k = int(np.argmax(mag))
    m = yaw_mode(p, u)
    assert mag[k] > 1.05 * g0                                # overshoot near the yaw mode
    assert 0.5 * m.natural_frequency < w[k] < 2 * m.natural_frequency
    assert mag[-1] < 0.2 * g0                                # strongly attenuated above it
    # at low speed the yaw mode is well damped: no resonance
    bd5 = bode(yaw_siso(p, 8.0), w)
    assert np.max(np.asarray(bd5.mag).ravel()) <= yaw_rate_gain(p, 8.0) * 1.001


def test_step_steer_understeer_settles_and_oversteer_diverges():
    t = np.linspace(0, 6, 1201)
    delta = 0.01
    u = 25.0
    s = yaw_siso(CAR, u)
    res = s.response(t, u=np.full((t.size, 1), delta))
    r = np.asarray(res.y).reshape(t.size, -1)[:, 0]
    _, r_ref, _ = signal.lsim(signal.StateSpace(s.A, s.B, s.C, s.D), np.full(t.size, delta), t)
    np.testing.assert_allclose(r, r_ref, atol=1e-9)
    assert r[-1] == pytest.approx(yaw_rate_gain(CAR, u) * delta, rel=1e-4)   # (9.58)
    # oversteer above V_crit: the response runs away, growing like e^(lambda t) with the
    # positive real eigenvalue, instead of settling to (9.58) (which is negative there)
    uo = 1.2 * critical_speed(OVER)
    so = yaw_siso(OVER, uo)
    lam = float(np.max(so.eigenvalues().real))
    assert lam > 0 and yaw_rate_gain(OVER, uo) < 0
    ro = np.asarray(so.response(t, u=np.full((t.size, 1), delta)).y).reshape(t.size, -1)[:, 0]
    assert np.all(np.diff(ro[200:]) > 0)
    r_eq = yaw_rate_gain(OVER, uo) * delta        # the unstable equilibrium, r - r_eq ~ e^lt
    growth = math.log((ro[-1] - r_eq) / (ro[-201] - r_eq)) / (t[-1] - t[-201])
    assert growth == pytest.approx(lam, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# vehicle-road error model (10.3)-(10.10)
# ---------------------------------------------------------------------------------------------

def test_error_models_have_two_poles_at_origin_and_the_vehicle_poles():
    for u in (5.0, 20.0, 40.0):
        veh = np.sort_complex(dynamic_bicycle(CAR, u).eigenvalues())
        for model in (vehicle_road_model(CAR, u), error_model(CAR, u)):
            lam = np.sort_complex(model.eigenvalues())
            near0 = lam[np.abs(lam) < 1e-9]
            assert near0.size == 2
            np.testing.assert_allclose(np.sort_complex(lam[np.abs(lam) >= 1e-9]), veh,
                                       rtol=1e-9)


def test_error_model_is_lpv_in_u():
    # A(u) = A0 + A1 / u: u A(u) is affine in u, checked at a third speed from two others
    def uA(u):
        return u * error_model(CAR, u).A

    u1, u2, u3 = 5.0, 15.0, 32.0
    slope = (uA(u2) - uA(u1)) / (u2 - u1)
    np.testing.assert_allclose(uA(u3), uA(u1) + slope * (u3 - u1), atol=1e-8)
    lpv = error_model_lpv(CAR)
    A, B1, B2 = lpv.matrices(12.0)
    np.testing.assert_allclose(error_model(CAR, 12.0).B, np.hstack([B1, B2]))
    # B1 does not depend on u
    np.testing.assert_allclose(error_model(CAR, 3.0).B[:, 0], error_model(CAR, 30.0).B[:, 0])


def test_error_model_equals_vehicle_road_model_trajectories():
    # the rates form x = (y_e, y_e_dot, psi_e, psi_e_dot) is the vehicle-road model
    # (v, r, y_e, psi_e) under y_e_dot = v + u psi_e, psi_e_dot = r - u kappa
    p, u, kappa = CAR, 15.0, 1.0 / 120.0
    t = np.linspace(0, 4, 801)
    delta = 0.01 * np.sin(1.5 * t) + 0.02
    x0_vr = np.array([0.2, 0.05, 0.3, -0.02])
    vr = vehicle_road_model(p, u).response(t, u=np.column_stack([delta, np.full(t.size, kappa)]),
                                           x0=x0_vr)
    v, r, ye, pe = x0_vr
    x0_em = np.array([ye, v + u * pe, pe, r - u * kappa])
    em = error_model(p, u).response(t, u=np.column_stack([delta, np.full(t.size, u * kappa)]),
                                    x0=x0_em)
    y_vr = np.asarray(vr.y).reshape(t.size, -1)
    y_em = np.asarray(em.y).reshape(t.size, -1)
    np.testing.assert_allclose(y_em[:, 0], y_vr[:, 0], atol=1e-8)     # y_e
    np.testing.assert_allclose(y_em[:, 2], y_vr[:, 1], atol=1e-9)     # psi_e


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------

def test_bad_inputs():
    with pytest.raises(InputError, match='m must be > 0'):
        VehicleParams(m=-1, Iz=1, lf=1, lr=1, c_alpha_f=1, c_alpha_r=1)
    with pytest.raises(InputError, match='Iz'):
        VehicleParams(m=1, Iz=float('nan'), lf=1, lr=1, c_alpha_f=1, c_alpha_r=1)
    with pytest.raises(InputError, match='R'):
        ackermann_angles(2.6, 1.5, 0.5)
    with pytest.raises(InputError, match='u'):
        dynamic_bicycle(CAR, 0.0)
    with pytest.raises(InputError, match='R'):
        steady_state_steer(CAR, 0.0, 10.0)
    with pytest.raises(InputError, match='shapes'):
        fit_understeer_gradient([0.1, 0.2], [10.0], [5.0, 6.0], 2.6)
    with pytest.raises(InputError, match='delta'):
        ackermann_wheel_angles(2.0, 2.6, 1.5)
