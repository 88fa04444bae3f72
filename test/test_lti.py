"""LTI toolkit (L2, L3.2) against closed forms and scipy.signal."""

import math

import numpy as np
import pytest
import scipy.signal as sig
from scipy.linalg import expm
from scipy.optimize import brentq

from robolab_ros.control import lti
from robolab_ros.control.pid import PID
from robolab_ros.errors import DimensionError, InputError

RNG = np.random.default_rng(20240601)


def random_system(n, m, p, rng=RNG):
    return (rng.standard_normal((n, n)), rng.standard_normal((n, m)),
            rng.standard_normal((p, n)), rng.standard_normal((p, m)))


# ---------------------------------------------------------------------------------------------
# StateSpace validation and stability classes (2.3)-(2.12)
# ---------------------------------------------------------------------------------------------

def test_dimension_errors_name_matrix_and_shapes():
    with pytest.raises(DimensionError, match=r'B has 3 rows; expected 4 \(rows of A\)'):
        lti.StateSpace(np.eye(4), np.ones((3, 1)))
    with pytest.raises(DimensionError, match=r'C has 3 columns; expected 2'):
        lti.StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 3)))
    with pytest.raises(DimensionError, match=r'D has 2 columns; expected 1'):
        lti.StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.ones((1, 2)))
    with pytest.raises(DimensionError, match=r'D has 2 rows; expected 1'):
        lti.StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.ones((2, 1)))
    with pytest.raises(DimensionError, match='square'):
        lti.StateSpace(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(InputError, match='finite'):
        lti.StateSpace([[np.nan]], [[1.0]])


def test_state_space_defaults_and_immutability():
    s = lti.StateSpace(np.diag([-1.0, -2.0]), [1.0, 1.0])
    assert (s.n_states, s.n_inputs, s.n_outputs) == (2, 1, 2)
    assert np.array_equal(s.C, np.eye(2)) and np.array_equal(s.D, np.zeros((2, 1)))
    with pytest.raises(AttributeError):
        s.A = np.eye(2)
    with pytest.raises(ValueError):
        s.A[0, 0] = 5.0


def _similar(A, rng=RNG):
    T = rng.standard_normal(A.shape) + 3 * np.eye(A.shape[0])
    return T @ A @ np.linalg.inv(T)


def rot(w):
    return np.array([[0.0, w], [-w, 0.0]])


@pytest.mark.parametrize('A, expected', [
    (np.diag([-1.0, -2.0]), 'asymptotically stable'),
    (np.array([[-1.0, 1.0], [0.0, -1.0]]), 'asymptotically stable'),      # Jordan, LHP
    (np.array([[0.0, 1.0], [0.0, 0.0]]), 'unstable'),                     # double integrator
    (np.zeros((2, 2)), 'simply stable'),                                  # A = 0: 0 semisimple
    (rot(2.0), 'simply stable'),
    (np.diag([-1.0, 0.0]), 'simply stable'),
    (np.diag([1.0, -1.0]), 'unstable'),
    (np.block([[rot(2.0), np.zeros((2, 2))], [np.zeros((2, 2)), rot(2.0)]]), 'simply stable'),
    (np.block([[rot(2.0), np.eye(2)], [np.zeros((2, 2)), rot(2.0)]]), 'unstable'),  # Jordan on jw
    (np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]), 'unstable'),
    (np.block([[np.zeros((2, 2)), np.zeros((2, 1))], [np.zeros((1, 2)), -np.ones((1, 1))]]),
     'simply stable'),
])
def test_stability_classes(A, expected):
    B = np.ones((A.shape[0], 1))
    assert lti.StateSpace(A, B).stability() == expected
    # the class is a property of the eigen-structure: invariant under similarity transforms
    assert lti.StateSpace(_similar(A), B).stability() == expected


def test_stability_class_matches_free_movement_growth():
    # simply stable: bounded free movement; Jordan on the axis: grows like t
    t = np.array([0.0, 10.0, 100.0, 1000.0])
    for A, expected in ((rot(1.0), 'simply stable'),
                        (np.array([[0.0, 1.0], [0.0, 0.0]]), 'unstable')):
        s = lti.StateSpace(A, np.zeros((2, 1)))
        norms = [np.linalg.norm(expm(A * tk), 2) for tk in t]
        grows = norms[-1] > 100 * norms[0]
        assert (s.stability() == 'unstable') == grows == (expected == 'unstable')


def test_eigenvalues_are_roots_of_characteristic_polynomial():
    # independent references: (1) a matrix built from chosen roots -- the companion matrix of
    # prod (s - lambda_i), and a real similarity transform of the real block form -- has
    # exactly those eigenvalues; (2) for a random A each eigenvalue makes lambda I - A
    # singular, det(lambda I - A) = 0 (2.11)-(2.12): its smallest singular value vanishes
    roots = np.array([-3.0, -0.5 + 2.0j, -0.5 - 2.0j, 0.25, 1.5j, -1.5j])
    companion = np.zeros((6, 6))
    companion[0] = -np.poly(roots).real[1:]
    companion[1:, :-1] = np.eye(5)
    blocks = np.zeros((6, 6))
    blocks[0, 0], blocks[3, 3] = -3.0, 0.25
    blocks[1:3, 1:3] = [[-0.5, 2.0], [-2.0, -0.5]]
    blocks[4:6, 4:6] = [[0.0, 1.5], [-1.5, 0.0]]
    T = RNG.standard_normal((6, 6)) + 3 * np.eye(6)
    for A in (companion, T @ blocks @ np.linalg.inv(T)):
        lam = np.sort_complex(lti.StateSpace(A, np.ones(6)).eigenvalues())
        np.testing.assert_allclose(lam, np.sort_complex(roots), atol=1e-9)
    A, B, _, _ = random_system(5, 1, 1)
    lam = lti.StateSpace(A, B).eigenvalues()
    assert lam.size == 5
    scale = np.linalg.norm(A, 2)
    for z in lam:
        sv = np.linalg.svd(z * np.eye(5) - A, compute_uv=False)
        assert sv[-1] < 1e-12 * scale and sv[-2] > 1e-3 * scale   # singular, rank 4


# ---------------------------------------------------------------------------------------------
# response (2.7)-(2.8), ZOH
# ---------------------------------------------------------------------------------------------

def test_discretize_matches_scipy_cont2discrete():
    for n, m in ((1, 1), (3, 2), (5, 1)):
        A, B, C, D = random_system(n, m, 1)
        for dt in (0.01, 0.2, 0.7):
            Ad, Bd = lti.StateSpace(A, B, C, D).discretize(dt)
            ref = sig.cont2discrete((A, B, C, D), dt, method='zoh')
            assert np.allclose(Ad, ref[0], rtol=1e-10, atol=1e-12)
            assert np.allclose(Bd, ref[1], rtol=1e-10, atol=1e-12)
    with pytest.raises(InputError, match='dt'):
        lti.StateSpace(A, B).discretize(0.0)


def test_msd_free_and_forced_response_match_closed_form():
    msd = lti.MassSpringDamper(m=2.0, c=1.2, k=8.0)
    wn, xi = msd.omega_n, msd.xi
    wd = wn * math.sqrt(1 - xi ** 2)
    t = np.linspace(0.0, 10.0, 501)
    x0 = np.array([0.3, 0.0])
    r = msd.state_space().response(t, u=np.full(t.size, 5.0), x0=x0)
    env = np.exp(-xi * wn * t)
    shape = env * (np.cos(wd * t) + xi / math.sqrt(1 - xi ** 2) * np.sin(wd * t))
    assert np.allclose(r.x_free[:, 0], 0.3 * shape, atol=1e-12)
    assert np.allclose(r.x_forced[:, 0], 5.0 / msd.k * (1 - shape), atol=1e-12)
    assert np.allclose(r.x, r.x_free + r.x_forced)
    assert np.allclose(r.y[:, 0], r.x[:, 0])


def test_response_zoh_matches_scipy_lsim_and_nonuniform_grid():
    A, B, C, D = random_system(3, 2, 2)
    A = A - 3 * np.eye(3)
    t = np.linspace(0, 4, 201)
    u = RNG.standard_normal((t.size, 2))
    x0 = RNG.standard_normal(3)
    r = lti.StateSpace(A, B, C, D).response(t, u, x0)
    _, y_ref, x_ref = sig.lsim((A, B, C, D), u, t, X0=x0, interp=False)
    assert np.allclose(r.x, x_ref, atol=1e-9)
    assert np.allclose(r.y, y_ref, atol=1e-9)
    # a step on a non-uniform grid is exact at every sample
    tn = np.sort(np.concatenate([[0.0], RNG.uniform(0, 4, 40)]))
    rn = lti.StateSpace(A, B, C, D).response(tn, np.ones((tn.size, 2)))
    xs = np.array([np.linalg.solve(A, (expm(A * tk) - np.eye(3)) @ B @ np.ones(2)) for tk in tn])
    assert np.allclose(rn.x, xs, atol=1e-9)


def test_response_bad_inputs():
    s = lti.MassSpringDamper(1, 1, 1).state_space()
    with pytest.raises(InputError, match='strictly increasing'):
        s.response([0.0, 1.0, 1.0])
    with pytest.raises(DimensionError, match='u has shape'):
        s.response([0.0, 1.0, 2.0], np.ones((2, 1)))
    with pytest.raises(DimensionError, match='x0 has 3 values; expected 2'):
        s.response([0.0, 1.0], x0=[1, 2, 3])
    with pytest.raises(InputError, match='finite'):
        s.response([0.0, 1.0], u=[0.0, np.inf])


# ---------------------------------------------------------------------------------------------
# transfer functions (2.15)-(2.19), frequency response (2.2.3)
# ---------------------------------------------------------------------------------------------

def _pad(p, size):
    p = np.atleast_1d(np.asarray(p, dtype=float))
    return np.concatenate([np.zeros(size - p.size), p])


def test_transfer_function_matches_scipy_ss2tf():
    for n, m, p in ((1, 1, 1), (2, 1, 1), (4, 2, 3), (6, 3, 2)):
        A, B, C, D = random_system(n, m, p)
        s = lti.StateSpace(A, B, C, D)
        for i_out in range(p):
            for i_in in range(m):
                G = s.transfer_function(i_out, i_in)
                num_ref, den_ref = sig.ss2tf(A, B, C, D, input=i_in)
                num_ref = num_ref[i_out]
                assert np.allclose(_pad(G.den, n + 1), den_ref, rtol=1e-8, atol=1e-9)
                assert np.allclose(_pad(G.num, n + 1), num_ref, rtol=1e-8, atol=1e-8)
    with pytest.raises(InputError, match='i_in'):
        s.transfer_function(0, 5)


def test_frequency_response_matches_scipy_freqresp():
    w = np.logspace(-2, 2, 60)
    A, B, C, D = random_system(4, 1, 1)
    s = lti.StateSpace(A, B, C, D)
    _, H = sig.freqresp((A, B, C, D), w)
    assert np.allclose(s.frequency_response(w), H, rtol=1e-9, atol=1e-12)
    assert np.allclose(s.transfer_function().frequency_response(w), H, rtol=1e-7, atol=1e-9)
    A, B, C, D = random_system(4, 2, 3)
    G = lti.StateSpace(A, B, C, D).frequency_response(w)
    assert G.shape == (3, 2, w.size)
    for i in range(3):
        for j in range(2):
            _, H = sig.freqresp((A, B[:, [j]], C[[i]], D[[i]][:, [j]]), w)
            assert np.allclose(G[i, j], H, rtol=1e-9, atol=1e-12)


def test_transfer_function_poles_zeros_static_gain():
    G = lti.TransferFunction([1.0, 2.0], [1.0, 3.0, 2.0])      # (s+2)/((s+1)(s+2))
    assert np.allclose(np.sort(G.poles().real), [-2.0, -1.0])
    assert np.allclose(G.zeros(), [-2.0])
    assert G.static_gain() == 1.0 and G.static_gain_finite
    integ = lti.TransferFunction([2.0], [1.0, 1.0, 0.0])       # 2/(s(s+1))
    assert integ.static_gain() == math.inf and not integ.static_gain_finite
    assert lti.TransferFunction([-2.0], [1.0, 0.0]).static_gain() == -math.inf
    assert lti.TransferFunction([1.0, 0.0], [1.0, 1.0]).static_gain() == 0.0  # s/(s+1)
    zero = lti.TransferFunction([0.0], [1.0, 0.0])
    assert zero.static_gain() == 0.0 and zero.static_gain_finite
    cancel = lti.TransferFunction([3.0, 0.0], [1.0, 1.0, 0.0])  # 3s/(s(s+1)) -> 3
    assert cancel.static_gain() == 3.0 and cancel.static_gain_finite
    assert lti.TransferFunction([0.0, 0.0, 1.0], [0.0, 1.0, 1.0]).den.tolist() == [1.0, 1.0]
    s = 0.3 + 1.7j
    assert np.isclose(G.evaluate(s), (s + 2) / (s * s + 3 * s + 2))
    with pytest.raises(InputError, match='den is the zero polynomial'):
        lti.TransferFunction([1.0], [0.0, 0.0])
    with pytest.raises(DimensionError):
        lti.TransferFunction([[1.0]], [1.0])


# ---------------------------------------------------------------------------------------------
# mass-spring-damper (2.20)-(2.25)
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize('c, case', [(0.0, 'undamped'), (1.0, 'underdamped'),
                                     (4.0, 'critically damped'), (10.0, 'overdamped')])
def test_msd_parameters_and_cases(c, case):
    msd = lti.MassSpringDamper(m=1.0, c=c, k=4.0)
    assert msd.omega_n == 2.0 and msd.c_c == 4.0 and msd.xi == c / 4.0
    assert msd.case == case
    ss, tf = msd.state_space(), msd.transfer_function()
    assert np.allclose(np.sort_complex(ss.eigenvalues()), np.sort_complex(msd.poles()))
    assert np.allclose(np.sort_complex(tf.poles()), np.sort_complex(np.roots([1.0, c, 4.0])))
    G = ss.transfer_function()
    w = np.array([0.1, 1.0, 3.0])
    assert np.allclose(G.frequency_response(w), 1.0 / (-(w ** 2) + 1j * c * w + 4.0))
    assert tf.static_gain() == pytest.approx(0.25)
    if case == 'underdamped':
        assert np.all(np.abs(msd.poles().imag) > 0)
    if case == 'undamped':
        assert np.allclose(msd.poles().real, 0.0) and ss.stability() == 'simply stable'
    if case in ('critically damped', 'overdamped'):
        assert np.allclose(msd.poles().imag, 0.0)


def test_msd_rejects_bad_parameters():
    for kw in (dict(m=0.0, c=1.0, k=1.0), dict(m=1.0, c=-1.0, k=1.0),
               dict(m=1.0, c=1.0, k=-2.0), dict(m=1.0, c=math.nan, k=1.0)):
        with pytest.raises(InputError):
            lti.MassSpringDamper(**kw)
    with pytest.raises(InputError, match=r'k must be finite and > 0 N/m'):
        lti.MassSpringDamper(1.0, 1.0, 0.0)


# ---------------------------------------------------------------------------------------------
# step metrics (2.3.2)
# ---------------------------------------------------------------------------------------------

def msd_step_closed_form(msd, t):
    wn, xi = msd.omega_n, msd.xi
    wd = wn * math.sqrt(1 - xi ** 2)
    env = np.exp(-xi * wn * t)
    return (1 - env * (np.cos(wd * t) + xi / math.sqrt(1 - xi ** 2) * np.sin(wd * t))) / msd.k


@pytest.mark.parametrize('xi', [0.05, 0.1, 0.25, 0.4, 0.6, 0.8, 0.95])
def test_second_order_overshoot_and_peak_time_closed_forms(xi):
    msd = lti.MassSpringDamper(m=1.5, c=xi * 2 * math.sqrt(1.5 * 6.0), k=6.0)
    wd = msd.omega_n * math.sqrt(1 - xi ** 2)
    tp = math.pi / wd
    mp = 100 * math.exp(-math.pi * xi / math.sqrt(1 - xi ** 2))
    t = np.linspace(0.0, 12 / (xi * msd.omega_n), 4000)
    y_ss = msd.state_space().response(t, np.ones(t.size)).y[:, 0]
    for y in (msd_step_closed_form(msd, t), y_ss):
        sm = lti.step_metrics(t, y, final_value=1 / msd.k, reference=1 / msd.k)
        assert sm.settled and sm.reason == ''
        assert sm.overshoot_percent == pytest.approx(mp, rel=0.005)
        assert sm.peak_time == pytest.approx(tp, rel=0.005)
        assert sm.peak == pytest.approx((1 + mp / 100) / msd.k, rel=0.005)
        assert sm.steady_state_error == pytest.approx(0.0, abs=1e-15)


def _naive_metrics(t, y, yss, band=0.02):
    """Sample-based metrics, independent of lti.step_metrics."""
    i10 = np.argmax(y >= 0.1 * yss)
    i90 = np.argmax(y >= 0.9 * yss)
    outside = np.nonzero(np.abs(y - yss) > band * abs(yss))[0]
    return t[i90] - t[i10], t[outside[-1] + 1]


@pytest.mark.parametrize('m, c, k', [(1.0, 0.6, 4.0), (2.0, 3.0, 5.0), (1.0, 4.0, 4.0),
                                     (1.0, 9.0, 4.0), (0.5, 0.2, 20.0)])
@pytest.mark.parametrize('band', [0.02, 0.05])
def test_rise_and_settling_time_match_scipy_step_to_the_sample(m, c, k, band):
    msd = lti.MassSpringDamper(m, c, k)
    ss = msd.state_space()
    t = np.linspace(0.0, 30.0, 6001)
    dt = t[1] - t[0]
    _, y = sig.step((ss.A, ss.B, ss.C, ss.D), T=t)
    rise_ref, settle_ref = _naive_metrics(t, y, 1 / k, band)
    for yy in (y, ss.response(t, np.ones(t.size)).y[:, 0]):
        sm = lti.step_metrics(t, yy, final_value=1 / k, settling_band=band)
        assert abs(sm.rise_time - rise_ref) <= dt + 1e-12
        assert abs(sm.settling_time - settle_ref) <= dt + 1e-12
    # also when the final value is read from the settled record
    sm = lti.step_metrics(t, y, settling_band=band)
    # (the last sample is off by the residual oscillation: within the band, and the settling
    # time moves by at most about one damped period)
    assert sm.settled and abs(sm.steady_state - 1 / k) <= band / k
    period = 2 * math.pi / msd.omega_d if msd.xi < 1 else 0.0
    assert abs(sm.settling_time - settle_ref) <= period + 0.01 * settle_ref


def test_critically_damped_rise_time_closed_form():
    wn = 3.0
    t = np.linspace(0, 10, 20001)
    y = 1 - np.exp(-wn * t) * (1 + wn * t)

    def f(x, lv):
        return 1 - math.exp(-x) * (1 + x) - lv

    ref = (brentq(f, 1e-9, 50, args=(0.9,)) - brentq(f, 1e-9, 50, args=(0.1,))) / wn
    sm = lti.step_metrics(t, y, final_value=1.0)
    assert sm.rise_time == pytest.approx(ref, rel=1e-4)
    assert sm.overshoot_percent == 0.0


def test_step_metrics_return_the_10_and_90_percent_times():
    # first order y = 1 - exp(-t / tau): t10 = tau ln(10/9), t90 = tau ln 10 (closed forms);
    # an underdamped mass-spring-damper: the first roots of its closed-form step response
    tau = 0.4
    t = np.linspace(0, 5, 50001)
    sm = lti.step_metrics(t, 1 - np.exp(-t / tau), final_value=1.0)
    assert sm.t10 == pytest.approx(tau * math.log(10 / 9), abs=1e-8)
    assert sm.t90 == pytest.approx(tau * math.log(10), abs=1e-7)
    assert sm.rise_time == pytest.approx(sm.t90 - sm.t10, abs=1e-15)
    down = lti.step_metrics(t + 2.0, 3.0 - 2.0 * (1 - np.exp(-t / tau)), final_value=1.0)
    assert down.t10 == pytest.approx(sm.t10, abs=1e-12)          # times from t[0]
    assert down.t90 == pytest.approx(sm.t90, abs=1e-12)
    wn, xi = 2.0, 0.3
    wd, phi = wn * math.sqrt(1 - xi ** 2), math.acos(xi)

    def y(x):
        return 1 - np.exp(-xi * wn * x) * np.sin(wd * x + phi) / math.sqrt(1 - xi ** 2)

    t = np.linspace(0, 20, 200001)
    yy = y(t)
    sm = lti.step_metrics(t, yy, final_value=1.0)
    t_peak = math.pi / wd
    t90 = brentq(lambda x: y(x) - 0.9, 1e-9, t_peak)
    assert sm.t10 == pytest.approx(brentq(lambda x: y(x) - 0.1, 1e-9, t_peak), abs=1e-8)
    assert sm.t90 == pytest.approx(t90, abs=1e-8)
    # a record that never reaches 90 %: no t90 and no rise time, but t10
    k = int(np.searchsorted(t, 0.9 * t90))
    cut = lti.step_metrics(t[:k], yy[:k], final_value=1.0)
    assert cut.t10 is not None and cut.t90 is None and cut.rise_time is None


def test_step_metrics_refuses_to_invent_a_settling_time():
    t = np.linspace(0, 20, 2001)
    undamped = lti.MassSpringDamper(1.0, 0.0, 4.0)
    y = undamped.state_space().response(t, np.ones(t.size)).y[:, 0]
    for fv in (None, 0.25):
        sm = lti.step_metrics(t, y, final_value=fv)
        assert not sm.settled and sm.settling_time is None and sm.reason
    unstable = lti.StateSpace([[0.0, 1.0], [-4.0, 0.3]], [0.0, 1.0], [[1.0, 0.0]])
    sm = lti.step_metrics(t, unstable.response(t, np.ones(t.size)).y[:, 0])
    assert not sm.settled and sm.settling_time is None and sm.steady_state is None
    assert 'no evidence that it settles' in sm.reason
    # a lightly damped record cut short: it passes through the band but has not settled
    slow = lti.MassSpringDamper(1.0, 0.1, 4.0)
    ts = np.linspace(0, 8, 801)
    sm = lti.step_metrics(ts, slow.state_space().response(ts, np.ones(ts.size)).y[:, 0],
                          final_value=0.25)
    assert not sm.settled and sm.settling_time is None
    assert sm.overshoot_percent > 50 and sm.rise_time is not None


def test_step_metrics_downward_step_and_bad_inputs():
    t = np.linspace(0, 10, 1001)
    y = 2.0 - 1.0 * (1 - np.exp(-t))             # from 2 down towards 1
    sm = lti.step_metrics(t, y, final_value=1.0, reference=1.0)
    assert sm.rise_time == pytest.approx(math.log(9), rel=1e-3)
    assert sm.settling_time == pytest.approx(math.log(50), abs=0.01)
    with pytest.raises(DimensionError):
        lti.step_metrics(t, y[:-1])
    with pytest.raises(InputError, match='settling_band'):
        lti.step_metrics(t, y, settling_band=1.5)
    with pytest.raises(InputError, match='finite'):
        lti.step_metrics(t, np.full(t.size, np.nan))
    flat = lti.step_metrics(t, np.ones(t.size))
    assert not flat.settled and 'no net change' in flat.reason


# ---------------------------------------------------------------------------------------------
# closed loop (2.26)-(2.27) and the PID claims of 2.4.2
# ---------------------------------------------------------------------------------------------

def test_closed_loop_poles_match_augmented_state_space():
    m, c, k, kp, ki, kd = 1.3, 0.7, 5.0, 12.0, 4.0, 2.5
    P = lti.MassSpringDamper(m, c, k).transfer_function()
    C = PID(kp, ki, kd).transfer_function()
    T = lti.closed_loop(P, C)
    # independent: states (x, x_dot, z = int e), r = 0, e = -x, u = -kp x - kd x_dot + ki z
    A_cl = np.array([[0.0, 1.0, 0.0],
                     [-(k + kp) / m, -(c + kd) / m, ki / m],
                     [-1.0, 0.0, 0.0]])
    assert np.allclose(np.sort_complex(T.poles()), np.sort_complex(np.linalg.eigvals(A_cl)))
    S = lti.sensitivity(P, C)
    s = np.array([0.5 + 2j, -0.3 + 0.1j, 3j])
    assert np.allclose(S.evaluate(s) + T.evaluate(s), 1.0)
    L = lti.series(P, C).evaluate(s)
    assert np.allclose(T.evaluate(s), L / (1 + L))
    Pd = lti.disturbance_response(P, C)
    assert np.allclose(Pd.evaluate(s), P.evaluate(s) / (1 + L))
    assert T.static_gain() == pytest.approx(1.0)        # integral action: no offset
    # accepts state space plants and plain gains
    T2 = lti.closed_loop(lti.MassSpringDamper(m, c, k).state_space(), 3.0)
    assert np.allclose(T2.evaluate(s), 3 * P.evaluate(s) / (1 + 3 * P.evaluate(s)))
    with pytest.raises(InputError):
        lti.closed_loop(P, 'gain')


def _cl_poles(msd, kp, ki, kd):
    return lti.closed_loop(msd.transfer_function(), PID(kp, ki, kd).transfer_function()).poles()


def _pair(poles):
    pair = poles[np.abs(poles.imag) > 1e-9]
    assert pair.size == 2
    p = pair[pair.imag > 0][0]
    return p, -p.real / abs(p), abs(p)


def _random_msd(rng):
    return lti.MassSpringDamper(rng.uniform(0.5, 3), rng.uniform(0.0, 1.0), rng.uniform(1, 10))


def test_raising_kp_lowers_damping_and_raises_frequency():
    rng = np.random.default_rng(1)
    for _ in range(200):
        msd = _random_msd(rng)
        kd = rng.uniform(0, 1)
        kp1 = rng.uniform(0, 20)
        kp2 = kp1 + rng.uniform(0.1, 20)
        p1, xi1, wn1 = _pair(_cl_poles(msd, kp1, 0.0, kd))
        p2, xi2, wn2 = _pair(_cl_poles(msd, kp2, 0.0, kd))
        assert xi2 < xi1 and wn2 > wn1 and p2.imag > p1.imag     # poles move up


def test_raising_kd_raises_damping_and_moves_poles_left():
    rng = np.random.default_rng(2)
    for _ in range(200):
        msd = _random_msd(rng)
        kp = rng.uniform(5, 30)
        kd_max = 2 * math.sqrt(msd.m * (msd.k + kp)) - msd.c     # still underdamped below
        kd1 = rng.uniform(0, 0.5 * kd_max)
        kd2 = rng.uniform(kd1 + 1e-3, 0.99 * kd_max)
        p1, xi1, _ = _pair(_cl_poles(msd, kp, 0.0, kd1))
        p2, xi2, _ = _pair(_cl_poles(msd, kp, 0.0, kd2))
        assert xi2 > xi1 and p2.real < p1.real


def test_adding_ki_adds_a_slower_pole_and_shifts_poles_right():
    rng = np.random.default_rng(3)
    for _ in range(200):
        msd = _random_msd(rng)
        kp, kd = rng.uniform(5, 30), rng.uniform(0, 1)
        pd = _cl_poles(msd, kp, 0.0, kd)
        p_pd, _, _ = _pair(pd)
        ki = rng.uniform(0.01, 0.2) * (msd.k + kp) * (-p_pd.real)
        pid = _cl_poles(msd, kp, ki, kd)
        assert pd.size == 2 and pid.size == 3
        p_pid, _, _ = _pair(pid)
        real = pid[np.abs(pid.imag) <= 1e-9].real[0]
        assert p_pid.real > p_pd.real                      # shifted right
        assert p_pd.real < real < 0 and abs(real) < abs(p_pid.real)   # the third, slower pole
        # Routh: beyond ki = (c + kd)(k + kp)/m the loop is unstable
        ki_crit = (msd.c + kd) * (msd.k + kp) / msd.m
        assert np.any(_cl_poles(msd, kp, 1.2 * ki_crit, kd).real > 0)
        assert np.all(_cl_poles(msd, kp, 0.8 * ki_crit, kd).real < 0)


# ---------------------------------------------------------------------------------------------
# Bode, margins, Nyquist (3.1)-(3.2)
# ---------------------------------------------------------------------------------------------

def test_margins_do_not_fall_into_the_wrapped_phase_trap():
    L = lti.TransferFunction([100.0], np.poly([-1.0] * 8))       # 100 / (s + 1)^8
    mg = lti.margins(L)
    cl_roots = np.roots(np.polyadd(np.poly([-1.0] * 8), [100.0]))
    assert np.any(cl_roots.real > 0) and not mg.closed_loop_stable
    w_gc = math.sqrt(100 ** 0.25 - 1)
    w_pc = math.tan(math.pi / 8)
    assert mg.w_gain_crossover == pytest.approx(w_gc, rel=1e-9)
    assert mg.phase_margin_rad == pytest.approx(math.pi - 8 * math.atan(w_gc), rel=1e-9)
    assert mg.phase_margin_rad < 0
    wrapped = math.pi + np.angle(L.frequency_response([w_gc])[0])
    assert wrapped > 1.0                     # what a wrapped phase would (wrongly) suggest
    assert mg.w_phase_crossover == pytest.approx(w_pc, rel=1e-9)
    assert mg.gain_margin == pytest.approx(1 / (100 * math.cos(math.pi / 8) ** 8), rel=1e-9)
    assert mg.gain_margin_db < 0


def test_margins_third_order_loop_closed_forms():
    den = np.poly([0.0, -1.0, -2.0])                                # 1 / (s (s+1) (s+2))
    mg = lti.margins(lti.TransferFunction([1.0], den))
    assert mg.closed_loop_stable
    assert mg.w_phase_crossover == pytest.approx(math.sqrt(2), rel=1e-9)
    assert mg.gain_margin == pytest.approx(6.0, rel=1e-9)           # Routh: K_crit = 6
    w_gc = brentq(lambda w: w * w * (w * w + 1) * (w * w + 4) - 1, 0.01, 10)
    assert mg.w_gain_crossover == pytest.approx(w_gc, rel=1e-9)
    pm = math.pi - math.pi / 2 - math.atan(w_gc) - math.atan(w_gc / 2)
    assert mg.phase_margin_rad == pytest.approx(pm, rel=1e-9)
    for K, stable in ((5.9, True), (6.1, False)):
        mk = lti.margins(lti.TransferFunction([K], den))
        assert mk.closed_loop_stable is stable and (mk.gain_margin > 1) is stable
    first = lti.margins(lti.TransferFunction([0.5], [1.0, 1.0]))     # never crosses
    assert first.gain_margin == math.inf and math.isnan(first.w_phase_crossover)
    assert first.phase_margin_rad == math.inf and math.isnan(first.w_gain_crossover)


def test_bode_phase_is_unwrapped_even_on_a_coarse_grid():
    L = lti.TransferFunction([100.0], np.poly([-1.0] * 8))
    w = np.logspace(-1, 2, 6)                                       # far too coarse for unwrap
    b = lti.bode(L, w)
    assert np.allclose(b.phase_rad_unwrapped, -8 * np.arctan(w), atol=1e-12)
    assert not np.allclose(np.unwrap(np.angle(L.frequency_response(w))), -8 * np.arctan(w))
    _, H = sig.freqresp((L.num, L.den), w)
    assert np.allclose(b.mag, np.abs(H), rtol=1e-10)
    assert np.allclose(b.mag_db, 20 * np.log10(np.abs(H)), rtol=1e-10)
    # the same through a state space; an unstable pole and a RHP zero on a fine grid
    msd = lti.MassSpringDamper(1.0, 0.5, 4.0)
    wf = np.logspace(-2, 2, 2000)
    bs = lti.bode(msd.state_space(), wf)
    assert np.allclose(bs.phase_rad_unwrapped, np.unwrap(np.angle(msd.transfer_function()
                                                                  .frequency_response(wf))))
    nmp = lti.TransferFunction([-1.0, 2.0], np.poly([-1.0, 3.0]))
    bn = lti.bode(nmp, wf)
    ref = np.unwrap(np.angle(nmp.frequency_response(wf)))
    k = np.round((bn.phase_rad_unwrapped[0] - ref[0]) / (2 * np.pi))
    assert np.allclose(bn.phase_rad_unwrapped, ref + 2 * np.pi * k, atol=1e-9)


def test_nyquist_points():
    L = lti.TransferFunction([2.0, 1.0], [1.0, 3.0, 2.0, 0.5])
    w = np.linspace(0.01, 10, 50)
    _, H = sig.freqresp((L.num, L.den), w)
    assert np.allclose(lti.nyquist(L, w), H)
