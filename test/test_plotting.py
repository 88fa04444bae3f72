"""Control-design plots: what a figure draws equals scipy, closed forms and the core.

Each figure is read back through the gids of its artists (robolab_ros.plotting), so a marked
phase margin, settling time or V_char is checked as drawn, not only as computed.
"""

import math

import numpy as np
import pytest
import scipy.signal as sig
from scipy.optimize import brentq

from robolab_ros.control import lti
from robolab_ros.plotting import control, trajectories, vehicle
from robolab_ros.plotting.cli import main as plot_main
from robolab_ros.plotting.figure import find_artist
from robolab_ros.vehicle import bicycle

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def xy(fig, gid):
    (artist,) = find_artist(fig, gid)
    return np.asarray(artist.get_xdata(), float), np.asarray(artist.get_ydata(), float)


def test_companion_realisation_has_the_transfer_function():
    G = lti.TransferFunction([2.0, -1.0, 3.0], [2.0, 3.0, 5.0, 7.0])
    ss = control.companion_state_space(G)
    w = np.logspace(-2, 2, 50)
    _, H = sig.freqresp((G.num, G.den), w)
    assert np.allclose(ss.frequency_response(w).reshape(-1), H, rtol=1e-12, atol=1e-14)
    with pytest.raises(lti.InputError, match='improper'):
        control.companion_state_space(lti.TransferFunction([1.0, 0.0, 0.0], [1.0, 1.0]))


def test_step_marks_equal_scipy_step_metrics_and_closed_form():
    # 4 / (s^2 + 0.8 s + 4): omega_n 2 rad/s, zeta 0.2
    G = lti.TransferFunction([4.0], [1.0, 0.8, 4.0])
    d = control.step_data(G, t_end=20.0, n=4001)
    t_ref, y_ref = sig.step((G.num, G.den), T=d.t)
    assert np.allclose(d.y, y_ref, atol=1e-9)
    ref = lti.step_metrics(t_ref, y_ref, final_value=1.0)
    fig = control.plot_step(d)
    x_rise, y_rise = xy(fig, 'rise_time')
    assert x_rise[1] - x_rise[0] == pytest.approx(ref.rise_time, abs=1e-9)
    assert y_rise.tolist() == pytest.approx([0.1, 0.9])
    x_ts, _ = xy(fig, 'settling_time')
    assert x_ts[0] == pytest.approx(ref.settling_time, abs=1e-9)
    x_pk, y_pk = xy(fig, 'peak')
    assert x_pk[0] == pytest.approx(ref.peak_time, abs=1e-9)
    assert y_pk[0] == pytest.approx(ref.peak, abs=1e-9)
    # closed forms of the underdamped second-order system (2.3.2)
    zeta, wn = 0.2, 2.0
    assert 100 * (y_pk[0] - 1) == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), abs=1e-4)
    assert x_pk[0] == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta ** 2)), abs=1e-4)
    (band,) = find_artist(fig, 'settling_band')
    assert (band.get_y(), band.get_y() + band.get_height()) == pytest.approx((0.98, 1.02))


def test_step_of_an_unstable_loop_marks_nothing_and_says_why():
    d = control.step_data(lti.closed_loop(lti.TransferFunction([100.0], np.poly([-1.0] * 4)),
                                          1.0))
    fig = control.plot_step(d)
    assert d.metrics.settling_time is None and d.metrics.reason
    assert not find_artist(fig, 'settling_time') and not find_artist(fig, 'rise_time')
    assert d.metrics.reason.split(';')[0] in fig.axes[0].get_title()


def _scipy_margins(num, den):
    """Phase and gain margins from scipy.signal.freqresp on a dense grid + root finding."""
    def L(w):
        return sig.freqresp((num, den), [w])[1][0]
    w = np.logspace(-3, 3, 200001)
    _, H = sig.freqresp((num, den), w)
    phase = np.unwrap(np.angle(H))            # continuous from w = 1e-3, where it is ~0
    i = int(np.flatnonzero(np.abs(H) < 1)[0])
    w_gc = brentq(lambda x: abs(L(x)) - 1, w[i - 1], w[i])
    pm = math.pi + np.interp(w_gc, w, phase)
    j = int(np.flatnonzero(phase < -math.pi)[0])
    w_pc = brentq(lambda x: np.interp(x, w, phase) + math.pi, w[j - 1], w[j])
    return w_gc, pm, w_pc, 1 / abs(L(w_pc))


@pytest.mark.parametrize('K, n', [(4.0, 3), (100.0, 4)])
def test_bode_marks_the_margins_of_margins_and_scipy(K, n):
    num, den = [K], np.poly([-1.0] * n)
    L = lti.TransferFunction(num, den)
    d = control.bode_data(L)
    m = lti.margins(L)
    fig = control.plot_bode(d)
    x_pm, y_pm = xy(fig, 'phase_margin')
    x_gm, y_gm = xy(fig, 'gain_margin')
    w_gc, pm, w_pc, gm = _scipy_margins(num, den)
    # drawn at the crossovers, with the lengths of the margins
    assert x_pm[0] == pytest.approx(m.w_gain_crossover, rel=1e-12)
    assert x_pm[0] == pytest.approx(w_gc, rel=1e-9)
    assert y_pm[1] - y_pm[0] == pytest.approx(math.degrees(m.phase_margin_rad), abs=1e-9)
    assert y_pm[1] - y_pm[0] == pytest.approx(math.degrees(pm), abs=1e-3)
    assert y_pm[0] == pytest.approx(-180.0, abs=1e-9)          # from the -180 deg line
    assert x_gm[0] == pytest.approx(w_pc, rel=1e-6)
    assert y_gm[1] - y_gm[0] == pytest.approx(20 * math.log10(gm), abs=1e-6)
    # closed forms of K / (s + 1)^n
    w_c = math.sqrt(K ** (2 / n) - 1)
    assert x_pm[0] == pytest.approx(w_c, rel=1e-12)
    assert y_pm[1] - y_pm[0] == pytest.approx(180 - n * math.degrees(math.atan(w_c)), abs=1e-9)
    assert m.closed_loop_stable == (n == 3)
    # the drawn phase is the unwrapped one: continuous, down to -n * 90 deg
    _, phase = xy(fig, 'phase')
    assert np.max(np.abs(np.diff(phase))) < 5 and phase[-1] < -n * 90 + 1


def test_nyquist_draws_L_jw_and_the_critical_point():
    L = lti.TransferFunction([4.0], np.poly([-1.0] * 3))
    d = control.nyquist_data(L, w=np.logspace(-2, 2, 500))
    fig = control.plot_nyquist(d)
    x, y = xy(fig, 'nyquist')
    _, H = sig.freqresp((L.num, L.den), d.w)
    assert np.allclose(x + 1j * y, H, rtol=1e-12)
    assert xy(fig, 'minus_one')[0].tolist() == [-1.0] and xy(fig, 'minus_one')[1].tolist() == [0]
    _, ym = xy(fig, 'mirror')
    assert np.array_equal(ym, -y)


def test_pole_zero_map_draws_the_roots():
    num, den = [1.0, 3.0], [1.0, 2.0, 5.0, 0.0]
    fig = control.plot_pole_zero(control.pole_zero_data(lti.TransferFunction(num, den)))
    px, py = xy(fig, 'poles')
    zx, zy = xy(fig, 'zeros')
    z, p, _ = sig.tf2zpk(num, den)
    assert np.allclose(np.sort_complex(px + 1j * py), np.sort_complex(p), atol=1e-12)
    assert np.allclose(np.sort_complex(zx + 1j * zy), np.sort_complex(z), atol=1e-12)


def test_profile_plot_draws_the_profile_and_its_limits():
    d = trajectories.profile_data('scurve', 0.0, 1.0, v_max=1.0, a_max=2.0, j_max=10.0)
    fig = trajectories.plot_profile(d)
    t, v = xy(fig, 'velocity')
    _, j = xy(fig, 'jerk')
    assert np.allclose(v, d.profile.sample(t)[1]) and np.allclose(j, d.profile.jerk(t))
    assert trajectories.limit_lines(fig, 'velocity') == [-1.0, 1.0]
    assert trajectories.limit_lines(fig, 'acceleration') == [-2.0, 2.0]
    assert trajectories.limit_lines(fig, 'jerk') == [-10.0, 10.0]
    assert not find_artist(fig, 'position_limit')
    _, a = xy(fig, 'acceleration')
    # the drawn curves stay inside the drawn limits and touch them (minimum time)
    assert np.max(np.abs(v)) <= 1 + 1e-9 and np.max(np.abs(a)) == pytest.approx(2.0, rel=1e-6)
    assert np.max(np.abs(j)) == pytest.approx(10.0)
    _, q = xy(fig, 'position')
    assert q[0] == 0.0 and q[-1] == pytest.approx(1.0)
    tz = trajectories.plot_profile(trajectories.profile_data('trapezoidal', 0.0, 1.0, 1.0, 2.0))
    assert trajectories.limit_lines(tz, 'velocity') == [-1.0, 1.0]


def test_yaw_rate_gain_marks_v_char_and_v_crit_of_the_closed_forms():
    p = bicycle.PASSENGER_CAR
    K_us = p.m * p.g / p.L * (p.lr / p.c_alpha_f - p.lf / p.c_alpha_r)       # (9.54)
    d = vehicle.yaw_rate_gain_data(p, n=20001)
    fig = vehicle.plot_yaw_rate_gain(d)
    x_char, _ = xy(fig, 'v_char')
    assert x_char[0] == pytest.approx(math.sqrt(p.g * p.L / K_us), rel=1e-12)
    u, G = xy(fig, 'gain')
    assert np.allclose(G, u / (p.L + K_us * u ** 2 / p.g))                   # (9.58)
    # the gain peaks at V_char with V_char / (2 L)
    assert u[np.argmax(G)] == pytest.approx(x_char[0], abs=u[1] - u[0])
    assert np.max(G) == pytest.approx(x_char[0] / (2 * p.L), rel=1e-6)
    assert not find_artist(fig, 'v_crit')
    over = vehicle.vehicle_params('passenger_car', c_alpha_f=100e3, c_alpha_r=80e3)
    K_o = over.m * over.g / over.L * (over.lr / over.c_alpha_f - over.lf / over.c_alpha_r)
    fo = vehicle.plot_yaw_rate_gain(vehicle.yaw_rate_gain_data(over))
    assert xy(fo, 'v_crit')[0][0] == pytest.approx(math.sqrt(over.g * over.L / -K_o))
    assert not find_artist(fo, 'v_char')


@pytest.mark.parametrize('argv', [
    ['bode', '--num', '100', '--den', '1 4 6 4 1'],
    ['step', '--num', '4', '--den', '1 0.8 4'],
    ['nyquist', '--num', '4', '--den', '1,3,3,1'],
    ['pzmap', '--num', '1 3', '--den', '1 2 5 0'],
    ['profile', '--kind', 'quintic'],
    ['yaw-rate', '--vehicle', 'racecar'],
])
def test_cli_writes_a_png(argv, tmp_path, capsys):
    out = tmp_path / 'sub' / 'plot.png'
    assert plot_main(argv + ['-o', str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 5000
    assert capsys.readouterr().out.startswith(f'wrote {out}: ')


def test_cli_bode_prints_the_margins(tmp_path, capsys):
    assert plot_main(['bode', '--num', '100', '--den', '1 4 6 4 1',
                      '-o', str(tmp_path / 'b.png')]) == 0
    out = capsys.readouterr().out
    pm = math.degrees(lti.margins(lti.TransferFunction([100.0], np.poly([-1.0] * 4)))
                      .phase_margin_rad)
    assert f'phase margin {pm:.4g} deg at 3 rad/s' in out and 'closed loop unstable' in out


@pytest.mark.parametrize('argv, needle', [
    (['bode', '--num', '100', '--den', '1 x 2'], "'1 x 2' is not a list of numbers"),
    (['step', '--num', '1 0 0', '--den', '1 1'], 'improper'),
    (['profile', '--v-max', '-1'], "'-1' must be a positive number"),
    (['bode', '--num', '1'], '--den'),
])
def test_cli_bad_arguments_are_one_line(argv, needle, tmp_path, capsys):
    assert plot_main(argv + ['-o', str(tmp_path / 'x.png')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and needle in err
    assert not (tmp_path / 'x.png').exists()
