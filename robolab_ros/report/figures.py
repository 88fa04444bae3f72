"""The report's figures: each draws one series of :mod:`robolab_ros.report.series`.

Data lines carry a ``gid`` (``'odom_path'``, ``'plan_path'``, ``'q/<joint>'``, ...) so tests can
compare what is drawn with what the bag holds. matplotlib is imported only when drawing
(:func:`robolab_ros.plotting.figure.new_figure`).
"""

import math

import numpy as np

from robolab_ros.plotting.figure import new_figure


def _grid(n, ncols=2):
    return int(math.ceil(n / ncols)), min(n, ncols)


def _axes_list(axes):
    return list(np.atleast_1d(axes).ravel())


def joints_figure(jt, t0=0.0):
    """Per joint: measured q and reference (left axis) and the error (its own axes)."""
    n = len(jt.names)
    fig, axes = new_figure(n, 2, size=(11.0, 1.8 * n + 0.8), sharex=True, squeeze=False,
                           layout=None)
    fig.subplots_adjust(left=0.08, right=0.98, top=1 - 0.35 / fig.get_figheight(),
                        bottom=0.5 / fig.get_figheight(), wspace=0.2, hspace=0.12)
    t = jt.t - t0
    for j, name in enumerate(jt.names):
        a, e = axes[j, 0], axes[j, 1]
        a.plot(t, jt.q_ref[:, j], color='C1', lw=1.0, ls='--', label='reference',
               gid=f'q_ref/{name}')
        a.plot(t, jt.q[:, j], color='C0', lw=1.0, label='measured', gid=f'q/{name}')
        a.set_ylabel(f'{name.replace("lbr_iiwa_", "")}\n(rad)', fontsize=8)
        e.plot(t, 1e3 * jt.error[:, j], color='C3', lw=0.8, gid=f'error/{name}')
        e.set_ylabel('error (mrad)', fontsize=8)
        for ax in (a, e):
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc='best')
    axes[0, 0].set_title('joint positions: measured vs reference', fontsize=9)
    axes[0, 1].set_title('reference − measured', fontsize=9)
    axes[-1, 0].set_xlabel('t (s)')
    axes[-1, 1].set_xlabel('t (s)')
    return fig


def endpoint_figure(et, t0=0.0):
    fig, axes = new_figure(2, 2, size=(11.0, 7.0), squeeze=False)
    (xy, xz), (pe, oe) = axes
    for ax, (i, k, lab) in ((xy, (0, 1, 'y')), (xz, (0, 2, 'z'))):
        ax.plot(et.p_ref[:, i], et.p_ref[:, k], color='C1', ls='--', label='reference',
                gid=f'ref_path_x{lab}')
        ax.plot(et.p[:, i], et.p[:, k], color='C0', label='measured', gid=f'path_x{lab}')
        ax.set_xlabel(f'x (m, {et.frame})')
        ax.set_ylabel(f'{lab} (m)')
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    t = et.t - t0
    pe.plot(t, 1e3 * et.position_error, color='C3', gid='position_error')
    pe.set_ylabel('|p_ref − p| (mm)')
    oe.plot(t, np.degrees(et.orientation_error), color='C3', gid='orientation_error')
    oe.set_ylabel('orientation error (deg)')
    for ax in (pe, oe):
        ax.set_xlabel('t (s)')
        ax.grid(True, alpha=0.3)
    xy.set_title(f'endpoint path (reference: {et.source})', fontsize=9)
    return fig


def force_figure(ft, t0=0.0):
    fig, ax = new_figure(size=(9.0, 4.0))
    t = ft.t - t0
    for i, lab in enumerate('xyz'):
        ax.plot(t, ft.force[:, i], color=f'C{i}', lw=1.0, label=f'F{lab}', gid=f'force_{lab}')
        if ft.reference is not None:
            ax.plot(t, ft.reference[:, i], color=f'C{i}', lw=1.0, ls='--',
                    label=f'F{lab} reference', gid=f'force_ref_{lab}')
    ax.set_title(f'force: {ft.source} ({ft.frame})' + (f'\n{ft.note}' if ft.note else ''),
                 fontsize=9)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('N')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


def commands_figure(ce, t0=0.0):
    rows = (ce.commands is not None) + (ce.efforts is not None)
    fig, axes = new_figure(rows, 1, size=(9.0, 3.2 * rows), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    names = ce.names or tuple(f'joint {j + 1}' for j in range(
        ce.commands.shape[1] if ce.commands is not None else 0))
    if ce.commands is not None:
        ax = axes.pop(0)
        for j in range(ce.commands.shape[1]):
            ax.plot(ce.t_cmd - t0, ce.commands[:, j], lw=0.9,
                    label=names[j] if j < len(names) else str(j), gid=f'command/{j}')
        ax.set_title(f'commands: {ce.command_topic} (bag time)', fontsize=9)
        ax.legend(fontsize=6, ncol=4)
        ax.grid(True, alpha=0.3)
    if ce.efforts is not None:
        ax = axes.pop(0)
        for j in range(ce.efforts.shape[1]):
            ax.plot(ce.t_eff - t0, ce.efforts[:, j], lw=0.9, label=names[j],
                    gid=f'effort/{j}')
        ax.set_title('efforts (torque applied, /joint_states)', fontsize=9)
        ax.set_ylabel('N·m')
        ax.legend(fontsize=6, ncol=4)
        ax.grid(True, alpha=0.3)
    fig.axes[-1].set_xlabel('t (s)')
    return fig


def vehicle_path_figure(vp):
    fig, ax = new_figure(size=(10.0, 5.0))
    if vp.route is not None:
        ax.plot(vp.route[:, 0], vp.route[:, 1], 'o', color='0.5', ms=4, label='/route',
                gid='route_path')
    if vp.plan is not None:
        ax.plot(vp.plan[:, 0], vp.plan[:, 1], color='C1', ls='--', lw=1.2, label='/plan',
                gid='plan_path')
    ax.plot(vp.xy[:, 0], vp.xy[:, 1], color='C0', lw=1.2, label='/odom (base_link)',
            gid='odom_path')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel(f'x (m, {vp.frame})')
    ax.set_ylabel('y (m)')
    ax.set_title('path driven', fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def lateral_figure(ld):
    """y_e and psi_e against arc length; steering and speed against time."""
    fig, axes = new_figure(2, 2, size=(11.0, 6.5), squeeze=False)
    (ye, pe), (de, sp) = axes
    s = ld['s']
    ye.plot(s, 1e3 * ld['y_e'], color='C3', gid='y_e')
    ye.set_ylabel('y_e (mm, CoG, left +)')
    pe.plot(s, np.degrees(ld['psi_e']), color='C3', gid='psi_e')
    pe.set_ylabel('ψ_e (deg)')
    for ax in (ye, pe):
        ax.set_xlabel('arc length s along /plan (m)')
    t = ld['t']
    de.plot(t, np.degrees(ld['delta']), color='C0', gid='delta')
    de.set_ylabel('δ commanded (deg)')
    if 'speed_cmd' in ld.columns:
        sp.plot(t, ld['speed_cmd'], color='C1', ls='--', label='commanded', gid='speed_cmd')
    if 'u' in ld.columns:
        sp.plot(t, ld['u'], color='C0', label='measured', gid='speed_u')
    sp.set_ylabel('speed (m/s)')
    sp.legend(fontsize=7)
    for ax in (de, sp):
        ax.set_xlabel('t (s)')
    for ax in (ye, pe, de, sp):
        ax.grid(True, alpha=0.3)
    ye.set_title('lateral controller diagnostics', fontsize=9)
    return fig


def mode_figure(cm, t0=0.0):
    fig, ax = new_figure(size=(9.0, 2.5))
    ax.step(cm.t - t0, cm.index, where='post', color='C0', gid='mode')
    ax.set_yticks(range(len(cm.names)), cm.names)
    ax.set_ylim(-0.5, len(cm.names) - 0.5)
    ax.set_xlabel('t (s, bag time)')
    ax.set_title('lateral controller mode', fontsize=9)
    ax.grid(True, alpha=0.3)
    return fig


def rates_figure(timing, t0=0.0):
    fig, ax = new_figure(size=(10.0, 4.5))
    for i, (topic, tt) in enumerate(timing.items()):
        ax.plot(tt.bin_t - t0, tt.rate, drawstyle='steps-mid', lw=1.0,
                color=f'C{i % 10}', ls='-' if i < 10 else '--',
                label=f'{topic} ({tt.mean_rate:.4g} Hz)', gid=f'rate/{topic}')
    ax.set_yscale('log')
    ax.set_xlabel('bag time (s)')
    ax.set_ylabel('messages per s')
    ax.set_title('topic rates (1 s bins of arrival time)', fontsize=9)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=6, loc='center left', bbox_to_anchor=(1.0, 0.5))
    return fig


def intervals_figure(timing):
    n = len(timing)
    rows, cols = _grid(n, 3)
    fig, axes = new_figure(rows, cols, size=(11.0, 2.3 * rows + 0.5), squeeze=False,
                           layout=None)
    fig.subplots_adjust(left=0.05, right=0.98, top=1 - 0.5 / fig.get_figheight(),
                        bottom=0.5 / fig.get_figheight(), wspace=0.25, hspace=0.6)
    flat = _axes_list(axes)
    for ax, (topic, tt) in zip(flat, timing.items()):
        dt_ms = 1e3 * tt.dt
        lo, hi = float(np.min(dt_ms)), float(np.max(dt_ms))
        if hi - lo <= 1e-9 * max(1.0, hi):          # a perfectly regular topic: one bin
            lo, hi = lo - 0.5, hi + 0.5
        counts, edges = np.histogram(dt_ms, bins=50, range=(lo, hi))
        ax.stairs(counts, edges, fill=True, color='C0', gid=f'interval/{topic}')
        ax.set_title(f'{topic}\nmedian {np.median(dt_ms):.3g} ms, max {np.max(dt_ms):.3g} ms',
                     fontsize=7)
        ax.set_yscale('log')
        ax.tick_params(labelsize=6)
    for ax in flat[n:]:
        ax.set_visible(False)
    for ax in flat[(rows - 1) * cols:]:
        ax.set_xlabel('inter-arrival (ms)', fontsize=7)
    return fig


def diagnostics_figure(nodes, t0=0.0):
    """Answered fraction, tick compute times and rates per node, from /diagnostics."""
    fig, (af, tk, rt) = new_figure(3, 1, size=(10.0, 8.0), sharex=True)
    for i, (name, nd) in enumerate(sorted(nodes.items())):
        c = f'C{i % 10}'
        t = nd.t - t0
        for key, v in nd.values.items():
            if key == 'answered fraction':
                af.plot(t, v, 'o-', ms=3, color=c, label=name, gid=f'answered/{name}')
            elif key.endswith('(us)') and ('tick' in key or 'latency' in key):
                ls = '--' if 'p99' in key else '-'
                tk.plot(t, v, ls=ls, color=c, label=f'{name}: {key}', gid=f'{key}/{name}')
            elif key.endswith('rate (Hz)'):
                rt.plot(t, v, color=c, lw=0.9, label=f'{name}: {key}', gid=f'{key}/{name}')
    af.set_ylabel('answered fraction')
    af.set_title('controllers answering the plant (fraction of states with a fresh command)',
                 fontsize=9)
    tk.set_ylabel('µs')
    tk.set_yscale('log')
    tk.set_title('tick compute time p50 (solid) / p99 (dashed)', fontsize=9)
    rt.set_ylabel('Hz')
    rt.set_xlabel('t (s)')
    for ax in (af, tk, rt):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc='center left', bbox_to_anchor=(1.0, 0.5))
    return fig
