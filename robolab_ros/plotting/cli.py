"""``robolab plot step|bode|nyquist|pzmap|profile|yaw-rate``: control-design plots to PNG.

``main(argv) -> int``; a bad argument is one line on stderr naming it, exit code 2. Each
command prints the path it wrote and the numbers it marked.
"""

import argparse
import math
import sys

from robolab_ros.argparsing import OneLineParser, parse
from robolab_ros.errors import InputError


def parse_poly(text):
    """Coefficients (highest power first) from ``'1 4 6 4 1'`` or ``'1,4,6,4,1'``."""
    parts = str(text).replace(',', ' ').split()
    if not parts:
        raise argparse.ArgumentTypeError(f'{text!r} holds no coefficients')
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a list of numbers (e.g. "1 4 6 4 1")') from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f'{text!r} has a non-finite coefficient')
    return values


def _positive(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f'{text!r} must be a positive number')
    return v


def build_parser(prog='robolab plot'):
    from robolab_ros.plotting.trajectories import PROFILES
    from robolab_ros.plotting.vehicle import PRESETS

    parser = OneLineParser(prog=prog, description='Control-design plots (PNG).')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=OneLineParser)
    for name, what in (('step', 'unit-step response with rise, overshoot and settling'),
                       ('bode', 'Bode diagram of the open loop with gain and phase margins'),
                       ('nyquist', 'Nyquist diagram of the open loop with -1'),
                       ('pzmap', 'pole-zero map')):
        p = sub.add_parser(name, help=what)
        p.add_argument('--num', type=parse_poly, required=True, metavar='"b0 b1 ..."',
                       help='numerator coefficients, highest power first')
        p.add_argument('--den', type=parse_poly, required=True, metavar='"a0 a1 ..."',
                       help='denominator coefficients, highest power first')
        p.add_argument('--feedback', action='store_true',
                       help='use the unity-feedback closed loop L/(1+L) of num/den')
        p.add_argument('-o', '--output', default=f'{name}.png', metavar='FILE')
        if name == 'step':
            p.add_argument('--t-end', type=_positive, default=None, metavar='S',
                           help='record length (default 8 time constants of the slowest '
                                'pole)')
    p = sub.add_parser('profile', help='trajectory profile with its limits')
    p.add_argument('--kind', choices=PROFILES, default='scurve')
    p.add_argument('--q0', type=float, default=0.0, help='start (rad)')
    p.add_argument('--q1', type=float, default=1.0, help='end (rad)')
    p.add_argument('--v-max', type=_positive, default=1.0, help='rad/s')
    p.add_argument('--a-max', type=_positive, default=2.0, help='rad/s^2')
    p.add_argument('--j-max', type=_positive, default=10.0, help='rad/s^3')
    p.add_argument('-o', '--output', default='profile.png', metavar='FILE')
    p = sub.add_parser('yaw-rate', help='yaw-rate gain against speed, V_char / V_crit')
    p.add_argument('--vehicle', choices=tuple(PRESETS), default='passenger_car')
    for f, unit in (('m', 'kg'), ('Iz', 'kg m^2'), ('lf', 'm'), ('lr', 'm'),
                    ('c_alpha_f', 'N/rad'), ('c_alpha_r', 'N/rad')):
        p.add_argument(f'--{f.replace("_", "-").lower()}', dest=f, type=_positive,
                       default=None, help=f'override the preset ({unit})')
    p.add_argument('--u-max', type=_positive, default=None, help='m/s')
    p.add_argument('-o', '--output', default='yaw_rate.png', metavar='FILE')
    return parser


def _system(args):
    from robolab_ros.control import lti

    G = lti.TransferFunction(args.num, args.den)
    return lti.closed_loop(G, 1.0) if args.feedback else G


def _step(args):
    from robolab_ros.plotting import control

    d = control.step_data(_system(args), t_end=args.t_end)
    m = d.metrics

    def f(x, u):
        return 'none' if x is None else f'{x:.4g} {u}'
    return control.plot_step(d), (f'rise time {f(m.rise_time, "s")}, overshoot '
                                  f'{f(m.overshoot_percent, "%")}, settling time '
                                  f'{f(m.settling_time, "s")}' + (f' ({m.reason})'
                                                                   if m.reason else ''))


def _bode(args):
    from robolab_ros.plotting import control

    d = control.bode_data(_system(args))
    m = d.margins
    return control.plot_bode(d), (
        f'gain margin {m.gain_margin:.4g} ({m.gain_margin_db:.4g} dB) at '
        f'{m.w_phase_crossover:.4g} rad/s, phase margin {d.phase_margin_deg:.4g} deg at '
        f'{m.w_gain_crossover:.4g} rad/s, closed loop '
        f'{"stable" if m.closed_loop_stable else "unstable"}')


def _nyquist(args):
    from robolab_ros.plotting import control

    d = control.nyquist_data(_system(args))
    return control.plot_nyquist(d), ('closed loop '
                                     f'{"stable" if d.margins.closed_loop_stable else "unstable"}')


def _pzmap(args):
    from robolab_ros.plotting import control

    d = control.pole_zero_data(_system(args))

    def roots(r):
        return ', '.join(f'{complex(round(x.real, 6), round(x.imag, 6))}' for x in r) or 'none'
    return control.plot_pole_zero(d), f'poles {roots(d.poles)}; zeros {roots(d.zeros)}'


def _profile(args):
    from robolab_ros.plotting import trajectories

    d = trajectories.profile_data(args.kind, args.q0, args.q1, args.v_max, args.a_max,
                                  args.j_max)
    return trajectories.plot_profile(d), f'{args.kind}: duration {d.profile.duration:.4g} s'


def _yaw_rate(args):
    from robolab_ros.plotting import vehicle

    p = vehicle.vehicle_params(args.vehicle, m=args.m, Iz=args.Iz, lf=args.lf, lr=args.lr,
                               c_alpha_f=args.c_alpha_f, c_alpha_r=args.c_alpha_r)
    d = vehicle.yaw_rate_gain_data(p, u_max=args.u_max)
    return vehicle.plot_yaw_rate_gain(d), (f'K_us {d.K_us:.4g} rad ({d.steering}), V_char '
                                           f'{d.v_char:.4g} m/s, V_crit {d.v_crit:.4g} m/s')


_COMMANDS = {'step': _step, 'bode': _bode, 'nyquist': _nyquist, 'pzmap': _pzmap,
             'profile': _profile, 'yaw-rate': _yaw_rate}


def main(argv=None, prog='robolab plot'):
    """Run ``plot CMD`` with ``argv``; return the exit code (0, or 2 for a bad argument)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args, code = parse(build_parser(prog), argv)
    if args is None:
        return code
    from robolab_ros.plotting.figure import save_png

    try:
        fig, summary = _COMMANDS[args.command](args)
        path = save_png(fig, args.output)
    except InputError as exc:
        print(f'{prog} {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'{prog} {args.command}: error: cannot write {args.output}: {exc.strerror}',
              file=sys.stderr)
        return 1
    print(f'wrote {path}: {summary}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
