"""Control-design plots (L2.3, L3.1-3.2): step response, Bode, Nyquist, pole-zero map.

The numbers come from :mod:`robolab_ros.control.lti`: the step response is
:meth:`StateSpace.response` (exact, zero-order hold), its metrics :func:`lti.step_metrics`
(2.3.2); the Bode phase is :func:`lti.unwrapped_phase` and the margins :func:`lti.margins`
(3.2), so a marked phase margin is the one the core reports, never a wrapped-phase reading.

Example
-------
>>> d = bode_data(lti.TransferFunction([100.0], [1.0, 4.0, 6.0, 4.0, 1.0]))
>>> round(d.margins.gain_margin, 4), d.margins.closed_loop_stable      # 100 / (s+1)^4
(0.04, False)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.control import lti
from robolab_ros.errors import InputError
from robolab_ros.plotting.figure import new_figure

__all__ = ['StepData', 'BodeData', 'NyquistData', 'PoleZeroData', 'companion_state_space',
           'step_data', 'bode_data', 'nyquist_data', 'pole_zero_data', 'frequency_grid',
           'plot_step', 'plot_bode', 'plot_nyquist', 'plot_pole_zero']


# ---------------------------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------------------------

def companion_state_space(G):
    """The controllable canonical realisation of a proper G(s) = N(s)/D(s) (2.17)-(2.19).

    With D monic, D(s) = s^n + a1 s^(n-1) + ... + an and N(s) = b0 s^n + ... + bn:
    A has first row [-a1 ... -an] and ones on the subdiagonal, B = e1,
    C = [b1 - b0 a1, ..., bn - b0 an], D = b0, so C (sI - A)^-1 B + D = G.

    Examples
    --------
    >>> ss = companion_state_space(lti.TransferFunction([2.0], [1.0, 3.0, 2.0]))
    >>> ss.A.tolist(), ss.C.tolist()
    ([[-3.0, -2.0], [1.0, 0.0]], [[0.0, 2.0]])
    """
    G = lti._as_tf('G', G)
    if not G.proper:
        raise InputError(f'G is improper (numerator degree {G.num.size - 1} > denominator '
                         f'degree {G.den.size - 1}); its step response holds impulses')
    n = G.den.size - 1
    a = G.den / G.den[0]
    b = np.concatenate([np.zeros(n + 1 - G.num.size), G.num]) / G.den[0]
    if n == 0:
        return lti.StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[b[0]]])
    A = np.zeros((n, n))
    A[0] = -a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (b[1:] - b[0] * a[1:]).reshape(1, n)
    return lti.StateSpace(A, B, C, [[b[0]]])


@dataclass(frozen=True)
class StepData:
    """A unit-step response and its metrics (2.3.2).

    Attributes
    ----------
    t, y : ndarray (N,)
        Time (s) and output.
    metrics : lti.StepMetrics
        From :func:`lti.step_metrics` with the static gain as final value (when it exists).
    t10 : float or None
        Where y first reaches 10 % of the change (s); rise time ends at t10 + rise_time.
    band : float
        Settling band as a fraction (0.02).
    """

    t: np.ndarray
    y: np.ndarray
    metrics: lti.StepMetrics
    t10: float
    band: float


def _default_t_end(poles):
    """A record long enough to settle: 8 time constants of the slowest stable pole."""
    poles = np.asarray(poles, dtype=complex)
    if poles.size == 0:
        return 1.0
    mags = np.abs(poles)
    stable = poles[poles.real < 0]
    if stable.size == poles.size:
        return float(8.0 / np.min(-stable.real))
    return float(10.0 / max(np.max(mags), 1e-3))   # unstable or marginal: show the growth


def step_data(sys, t_end=None, n=2001, band=0.02):
    """Unit-step response of a SISO system and its step metrics (2.3.2).

    Parameters
    ----------
    sys : lti.TransferFunction or SISO lti.StateSpace
    t_end : float, optional
        Record length (s); default 8 time constants of the slowest pole.
    n : int
        Samples.
    band : float
        Settling band (fraction of the change).
    """
    if isinstance(sys, lti.StateSpace):
        ss, G = sys, lti._as_tf('sys', sys)
    else:
        G = lti._as_tf('sys', sys)
        ss = companion_state_space(G)
    if t_end is None:
        t_end = _default_t_end(G.poles())
    if not (math.isfinite(t_end) and t_end > 0):
        raise InputError(f't_end must be a positive number of seconds; got {t_end}')
    t = np.linspace(0.0, float(t_end), int(n))
    y = ss.response(t, np.ones(t.size)).y[:, 0]
    final = G.static_gain() if G.static_gain_finite and np.all(G.poles().real < 0) else None
    m = lti.step_metrics(t, y, final_value=final, settling_band=band)
    t10 = None
    if m.steady_state is not None and m.steady_state != y[0]:
        z = (y - y[0]) / (m.steady_state - y[0])
        i = int(np.argmax(z >= 0.1)) if np.any(z >= 0.1) else None
        if i is not None:
            t10 = float(t[0]) if i == 0 else float(
                t[i - 1] + (0.1 - z[i - 1]) / (z[i] - z[i - 1]) * (t[i] - t[i - 1]))
    return StepData(t=t, y=y, metrics=m, t10=t10, band=band)


def frequency_grid(L, n=2000):
    """Log-spaced rad/s grid two decades around the roots and crossovers of L."""
    L = lti._as_tf('L', L)
    m = lti.margins(L)
    marks = [abs(r) for r in np.concatenate([L.poles(), L.zeros()]) if abs(r) > 1e-9]
    marks += [w for w in (m.w_gain_crossover, m.w_phase_crossover) if math.isfinite(w)]
    lo, hi = (min(marks), max(marks)) if marks else (1.0, 1.0)
    return np.logspace(math.log10(lo) - 2, math.log10(hi) + 2, int(n))


@dataclass(frozen=True)
class BodeData:
    """Bode magnitude (dB) and unwrapped phase (deg) with the margins of L (3.2).

    ``phase_at_gc_deg`` is the unwrapped phase at the gain crossover, evaluated there (not
    read off the grid); the phase margin is 180 + it, in degrees.
    """

    w: np.ndarray
    mag_db: np.ndarray
    phase_deg: np.ndarray
    margins: lti.Margins
    phase_at_gc_deg: float
    mag_db_at_pc: float

    @property
    def phase_margin_deg(self):
        return math.degrees(self.margins.phase_margin_rad)


def bode_data(L, w=None):
    """Bode data of the open loop L with :func:`lti.margins` (3.1)-(3.2)."""
    L = lti._as_tf('L', L)
    w = frequency_grid(L) if w is None else w
    b = lti.bode(L, w)
    m = lti.margins(L)
    ph_gc = (math.degrees(float(lti.unwrapped_phase(L, [m.w_gain_crossover])[0]))
             if math.isfinite(m.w_gain_crossover) else math.nan)
    mag_pc = (float(lti.bode(L, [m.w_phase_crossover]).mag_db[0])
              if math.isfinite(m.w_phase_crossover) else math.nan)
    return BodeData(w=b.w, mag_db=b.mag_db, phase_deg=np.degrees(b.phase_rad_unwrapped),
                    margins=m, phase_at_gc_deg=ph_gc, mag_db_at_pc=mag_pc)


@dataclass(frozen=True)
class NyquistData:
    """L(jw) for w > 0 (its mirror image is the w < 0 half) and the closed-loop verdict."""

    w: np.ndarray
    L: np.ndarray
    margins: lti.Margins


def nyquist_data(L, w=None):
    L = lti._as_tf('L', L)
    w = frequency_grid(L) if w is None else w
    return NyquistData(w=np.asarray(w, float), L=lti.nyquist(L, w), margins=lti.margins(L))


@dataclass(frozen=True)
class PoleZeroData:
    poles: np.ndarray
    zeros: np.ndarray


def pole_zero_data(sys):
    G = lti._as_tf('sys', sys)
    return PoleZeroData(poles=G.poles(), zeros=G.zeros())


# ---------------------------------------------------------------------------------------------
# drawing
# ---------------------------------------------------------------------------------------------

def _fmt(x, unit):
    return 'none' if x is None else f'{x:.4g} {unit}'


def plot_step(d, title='Step response'):
    """Step response with rise time (10-90 %), peak / overshoot and settling time marked."""
    fig, ax = new_figure()
    m = d.metrics
    ax.plot(d.t, d.y, color='C0', label='y(t)', gid='response')
    if m.steady_state is not None:
        yss, y0 = m.steady_state, float(d.y[0])
        ax.axhline(yss, color='0.4', lw=0.8, ls='--', label=f'steady state {yss:.4g}',
                   gid='steady_state')
        half = d.band * abs(yss - y0)
        ax.axhspan(yss - half, yss + half, color='C2', alpha=0.12,
                   label=f'±{d.band:.0%} band', gid='settling_band')
        if m.rise_time is not None and d.t10 is not None:
            t90 = d.t10 + m.rise_time
            ax.plot([d.t10, t90], [y0 + 0.1 * (yss - y0), y0 + 0.9 * (yss - y0)], 'o-',
                    color='C1', label=f'rise time {m.rise_time:.4g} s', gid='rise_time')
        if m.peak_time is not None and m.overshoot_percent:
            ax.plot([m.peak_time], [m.peak], 'v', color='C3', ms=8,
                    label=f'overshoot {m.overshoot_percent:.3g} % at {m.peak_time:.4g} s',
                    gid='peak')
        if m.settling_time is not None:
            ax.axvline(m.settling_time, color='C2', lw=1.2,
                       label=f'settling time {m.settling_time:.4g} s', gid='settling_time')
    if m.reason:
        ax.set_title(f'{title}\n{m.reason}', fontsize=9)
    else:
        ax.set_title(title)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('y')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc='best')
    return fig


def plot_bode(d, title='Bode diagram'):
    """|L| in dB and the unwrapped phase in degrees, with the gain and phase margins."""
    fig, (ax_m, ax_p) = new_figure(2, 1, size=(7.0, 6.0), sharex=True)
    m = d.margins
    ax_m.semilogx(d.w, d.mag_db, color='C0', gid='magnitude')
    ax_m.axhline(0.0, color='0.4', lw=0.8, ls='--')
    ax_p.semilogx(d.w, d.phase_deg, color='C0', gid='phase')
    if math.isfinite(m.w_phase_crossover):
        ax_m.plot([m.w_phase_crossover] * 2, [d.mag_db_at_pc, 0.0], color='C3', lw=2,
                  label=f'GM {m.gain_margin_db:.3g} dB at {m.w_phase_crossover:.3g} rad/s',
                  gid='gain_margin')
    if math.isfinite(m.w_gain_crossover):
        pm = d.phase_margin_deg
        ax_p.plot([m.w_gain_crossover] * 2, [d.phase_at_gc_deg - pm, d.phase_at_gc_deg],
                  color='C1', lw=2,
                  label=f'PM {pm:.3g}° at {m.w_gain_crossover:.3g} rad/s', gid='phase_margin')
        ax_p.axhline(d.phase_at_gc_deg - pm, color='0.4', lw=0.8, ls='--', gid='minus_180')
    verdict = 'closed loop stable' if m.closed_loop_stable else 'closed loop UNSTABLE'
    ax_m.set_title(f'{title} ({verdict}; phase unwrapped)')
    ax_m.set_ylabel('|L| (dB)')
    ax_p.set_ylabel('arg L (deg)')
    ax_p.set_xlabel('ω (rad/s)')
    for ax in (ax_m, ax_p):
        ax.grid(True, which='both', alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc='best')
    return fig


def plot_nyquist(d, title='Nyquist diagram'):
    """L(jw) for w > 0 (solid) and w < 0 (dashed) with the critical point -1."""
    fig, ax = new_figure(size=(6.0, 6.0))
    ax.plot(d.L.real, d.L.imag, color='C0', label='ω > 0', gid='nyquist')
    ax.plot(d.L.real, -d.L.imag, color='C0', ls='--', lw=0.8, label='ω < 0', gid='mirror')
    ax.plot([-1.0], [0.0], 'r+', ms=14, mew=2, label='−1', gid='minus_one')
    m = d.margins
    verdict = 'closed loop stable' if m.closed_loop_stable else 'closed loop UNSTABLE'
    ax.set_title(f'{title} ({verdict})')
    ax.set_xlabel('Re L(jω)')
    ax.set_ylabel('Im L(jω)')
    ax.axhline(0, color='0.6', lw=0.6)
    ax.axvline(0, color='0.6', lw=0.6)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_pole_zero(d, title='Pole-zero map'):
    fig, ax = new_figure(size=(6.0, 5.0))
    ax.plot(d.poles.real, d.poles.imag, 'x', color='C3', ms=10, mew=2, label='poles',
            gid='poles')
    if d.zeros.size:
        ax.plot(d.zeros.real, d.zeros.imag, 'o', mfc='none', color='C0', ms=10, mew=2,
                label='zeros', gid='zeros')
    ax.axhline(0, color='0.6', lw=0.6)
    ax.axvline(0, color='0.6', lw=0.6)
    ax.set_xlabel('Re s (1/s)')
    ax.set_ylabel('Im s (rad/s)')
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig
