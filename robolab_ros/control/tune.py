"""``robolab tune zn``: Ziegler-Nichols gains of one joint from an open-loop step (2.4.2).

The notes' recipe: "examine the open-loop behaviour under a step input, and the output is
required to be roughly S-shaped"; the reaction curve K e^{-Ls}/(Ts + 1) and the table of
:mod:`robolab_ros.control.tuning` give the P, PI and PID gains of (2.28)/(2.29).

The step is taken on the plant the position-interface PID of the joint controller closes its
loop around: the commanded joint angle q_c of a position-controlled motor (3.3) -> the
measured angle q. Two sources:

- ``--sim``: the PyBullet arm in this process (:class:`sim_nodes.manipulator_plant.
  ManipulatorSim`, no DDS), held at its initial pose for ``settle`` s, then the command of
  one joint stepped by ``step`` rad while the others hold; sampled at the controller's rate.
  The default motor is the finite servo (``motor_loop: finite``) with damping ratio 1: the
  ideal PyBullet motor saturates at its effort limit and overshoots, a servo with zeta < 1
  rings, and neither is S-shaped. ``delay`` (default one 2 ms tick) is the latency the
  closed loop adds (sample and hold, the answer over DDS), part of the L the gains must
  respect;
- ``--bag``: a recorded open-loop step: ``/joint_states`` and the joint's command on
  ``/forward_position_controller/commands`` (one step of the command; the times are the
  bag's, sim time when recorded with the graph).

The result is printed (K, L, T, the fit's RMS residual against the FOPDT model, the P/PI/PID
table) and, with ``--params-out FILE``, written as a ROS params YAML of the joint
controller: kp, ki, kd of every joint (the tuned joint from the table, the others at the
given or default values) and tau_f = tau_D / 10 for the tuned joint (the usual derivative
filter, N = 10).

No rclpy here; the simulator is imported only by :func:`sim_step` (it is the plant layer).
"""

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from robolab_ros.control.tuning import ziegler_nichols_reaction_curve
from robolab_ros.errors import InputError

LAWS = ('P', 'PI', 'PID')
DERIVATIVE_FILTER_N = 10.0       # tau_f = tau_D / N
# the joint controller's defaults (config/manipulator.yaml): position interface
DEFAULT_GAINS = {'kp': 0.1, 'ki': 1.0, 'kd': 0.0, 'tau_f': 0.0}


@dataclass(frozen=True)
class StepRecord:
    """An open-loop step: times t (s, t[0] = the step), output y (rad), step size (rad)."""

    t: np.ndarray
    y: np.ndarray
    u_step: float
    joint: str
    source: str


def sim_step(joint, step=0.2, duration=2.0, settle=0.5, rate=500.0, delay=0.002,
             motor_loop='finite', servo_damping_ratio=1.0, overrides=None):
    """Step the position command of ``joint`` (rad) on the in-process PyBullet arm.

    Parameters
    ----------
    joint : str
        Joint name (one of the plant's ``joints``).
    step : float
        Size of the command step, rad (!= 0).
    duration, settle : float
        Seconds recorded after the step, and held before it.
    rate : float
        Sampling rate of the record, Hz (the controller's, 500).
    delay : float
        s between the step instant (t = 0) and the command reaching the motors.
    motor_loop, servo_damping_ratio : plant parameters (sim_nodes/parameters.py).
    overrides : dict, optional
        Further plant parameters.

    Returns
    -------
    StepRecord
    """
    from types import SimpleNamespace

    from sim_nodes.manipulator_plant import ManipulatorSim
    from sim_nodes.parameters import MANIPULATOR_PLANT

    if not (math.isfinite(step) and step != 0):
        raise InputError(f'step must be a finite, non-zero angle in rad; got {step}')
    values = {k: v.default for k, v in MANIPULATOR_PLANT.items()}
    # the plant's envelope refuses a position jump beyond max_position_step: an open-loop
    # step test asks for exactly such a jump, on purpose
    values.update(command_interface='position', motor_loop=motor_loop,
                  servo_damping_ratio=servo_damping_ratio,
                  max_position_step=max(values['max_position_step'], 2.0 * abs(step)))
    values.update(overrides or {})
    if joint not in values['joints']:
        raise InputError(f'joint {joint!r} is not a joint of the arm; expected one of '
                         f'{values["joints"]}')
    dt = values['time_step']
    every = max(1, int(round(1.0 / (rate * dt))))
    delay_steps = int(round(delay / dt))
    sim = ManipulatorSim(SimpleNamespace(**values), warn=lambda line: None)
    try:
        j = sim.joints.index(joint)
        hold = np.array(values['initial_positions'], dtype=float)
        for _ in range(int(round(settle / dt))):
            sim.set_command(hold)
            sim.step()
        stepped = hold.copy()
        stepped[j] += step
        n = int(round(duration / dt))
        t, y = [0.0], [sim.read_state()[0][j]]
        for k in range(1, n + 1):
            sim.set_command(stepped if k > delay_steps else hold)
            sim.step()
            if k % every == 0:
                t.append(k * dt)
                y.append(sim.read_state()[0][j])
    finally:
        sim.close()
    return StepRecord(np.array(t), np.array(y), float(step), joint,
                      f'sim ({motor_loop} motor, zeta {servo_damping_ratio:g}, '
                      f'delay {delay * 1e3:g} ms)')


def bag_step(path, joint, command_topic='/forward_position_controller/commands'):
    """The open-loop step of ``joint`` recorded in bag ``path``: its position in
    ``/joint_states`` and its command in ``command_topic`` (bag times, s).

    The command must hold one value, step once to another and hold that; the step instant
    is the first command past half the change.
    """
    from robolab_ros.report.series import MissingData, load_bag
    from robolab_ros.ros.topics import JOINT_STATES

    bag = load_bag(path, decode=(JOINT_STATES, command_topic))
    bag.require(JOINT_STATES, command_topic, why='the open-loop step needs both')
    states = bag.msgs(JOINT_STATES)
    names = list(states[0][1].name)
    if joint not in names:
        raise MissingData(f'joint {joint!r} is not in {JOINT_STATES}; it has {names}')
    j = names.index(joint)
    ts = np.array([t for t, _ in states])
    ys = np.array([m.position[names.index(joint)] for _, m in states])
    cmds = bag.msgs(command_topic)
    tc = np.array([t for t, _ in cmds])
    c = np.array([m.data[j] for _, m in cmds])
    c0, c1 = float(c[0]), float(c[-1])
    u_step = c1 - c0
    if abs(u_step) <= 1e-9:
        raise InputError(f'{command_topic}: the command of {joint} does not change '
                         f'({c0:.6g} rad from the first to the last message); no step')
    off = np.minimum(np.abs(c - c0), np.abs(c - c1))
    if off.max() > 1e-3 * abs(u_step):
        raise InputError(f'{command_topic}: the command of {joint} is not one step from '
                         f'{c0:.6g} to {c1:.6g} rad (a value {off.max():.3g} rad off both); '
                         'record an open-loop step')
    t_cmd = float(tc[np.argmax(np.abs(c - c0) > 0.5 * abs(u_step))])
    if not (ts < t_cmd).any() or not (ts >= t_cmd).any():
        raise InputError(f'{JOINT_STATES}: no states on both sides of the step at '
                         f'{t_cmd:.3f} s (bag time)')
    # the step instant on the states' grid: the first state at or after the new command
    after = ts >= t_cmd
    t_step = float(ts[after][0])
    t = ts[after] - t_step
    y = ys[after]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return StepRecord(t[keep], y[keep], u_step, joint, f'bag {path}')


def fit(record):
    """The reaction-curve fit (2.4.2) of a :class:`StepRecord` -> ZNResult."""
    return ziegler_nichols_reaction_curve(record.t, record.y, record.u_step)


def report(record, result):
    """The printed result: the identification, the residual and the gains table."""
    r = result
    lines = [f'Ziegler-Nichols reaction curve (2.4.2), joint {record.joint}, {record.source}',
             f'step {record.u_step:+.4g} rad, {record.t.size} samples over '
             f'{record.t[-1]:.3f} s',
             f'K = {r.K:.4g} (rad/rad)   L = {r.L:.4g} s   T = {r.T:.4g} s   '
             f'L/T = {r.L / r.T:.3g}',
             f'fit residual (RMS of y - K e^(-Ls)/(Ts+1) step) = {r.residual:.3g} rad '
             f'({r.residual / abs(r.y_ss - r.y0):.1%} of the change)',
             '',
             '| law | kp | ki (1/s) | kd (s) | tau_I (s) | tau_D (s) |',
             '|-----|----|----------|--------|-----------|-----------|']
    for law in LAWS:
        g = r.gains[law]
        lines.append(f'| {law} | {g["kp"]:.4g} | {g["ki"]:.4g} | {g["kd"]:.4g} | '
                     f'{g["tau_i"]:.4g} | {g["tau_d"]:.4g} |')
    return '\n'.join(lines)


def controller_params(result, joint, joints, law='PID', base=None):
    """ROS params of the joint controller (position interface) with ``joint`` tuned.

    Parameters
    ----------
    result : ZNResult
    joint : str
    joints : list of str
        The controller's joints, in order.
    law : {'P', 'PI', 'PID'}
    base : dict, optional
        kp, ki, kd, tau_f lists (one per joint) for the other joints; default the
        controller's defaults.

    Returns
    -------
    dict
        ``{'joint_controller': {'ros__parameters': {...}}}``.
    """
    if law not in LAWS:
        raise InputError(f'law {law!r}; expected one of {LAWS}')
    if joint not in joints:
        raise InputError(f'joint {joint!r} is not among the joints {list(joints)}')
    n = len(joints)
    out = {}
    for key, default in DEFAULT_GAINS.items():
        vals = list((base or {}).get(key, [default] * n))
        if len(vals) != n:
            raise InputError(f'base {key} has {len(vals)} values; expected {n}')
        out[key] = [float(v) for v in vals]
    g = result.gains[law]
    j = list(joints).index(joint)
    out['kp'][j], out['ki'][j], out['kd'][j] = g['kp'], g['ki'], g['kd']
    out['tau_f'][j] = g['tau_d'] / DERIVATIVE_FILTER_N
    out['joints'] = list(joints)
    out['command_interface'] = 'position'
    return {'joint_controller': {'ros__parameters': out}}


def write_params(path, params):
    """Write ``params`` as a ROS params YAML file."""
    import yaml

    with open(path, 'w') as f:
        f.write('# robolab tune zn: Ziegler-Nichols gains (2.4.2) of the joint controller\n')
        yaml.safe_dump(params, f, default_flow_style=None, sort_keys=False)


# -- the command line -------------------------------------------------------------------------

def build_parser(prog='robolab tune'):
    parser = argparse.ArgumentParser(prog=prog, description='PID tuning from a plant step.')
    sub = parser.add_subparsers(dest='method', required=True)
    zn = sub.add_parser('zn', help='Ziegler-Nichols reaction curve of one joint (2.4.2)')
    src = zn.add_mutually_exclusive_group(required=True)
    src.add_argument('--sim', action='store_true', help='step the PyBullet arm in-process')
    src.add_argument('--bag', help='a rosbag2 directory holding a recorded open-loop step')
    zn.add_argument('--joint', required=True, help='joint name, e.g. lbr_iiwa_joint_4')
    zn.add_argument('--step', type=float, default=0.2, help='sim: command step, rad')
    zn.add_argument('--duration', type=float, default=2.0, help='sim: s after the step')
    zn.add_argument('--delay', type=float, default=0.002,
                    help='sim: loop latency before the step acts, s (one 2 ms tick)')
    zn.add_argument('--motor-loop', choices=('finite', 'ideal'), default='finite',
                    help='sim: the joint motors (finite: the servo of (3.3))')
    zn.add_argument('--servo-damping-ratio', type=float, default=1.0,
                    help='sim: zeta of the finite servo (< 1 rings: not S-shaped)')
    zn.add_argument('--command-topic', default='/forward_position_controller/commands',
                    help='bag: the command topic')
    zn.add_argument('--law', choices=LAWS, default='PID', help='the row written by '
                    '--params-out')
    zn.add_argument('--params-out', help='write the joint controller parameters (YAML)')
    return parser


def main(argv=None, prog='robolab tune', out=None):
    """Entry point of ``robolab tune``; exit code 0, 1 (the step is not S-shaped or the bag
    lacks it; one line says why) or 2 (bad arguments)."""
    args = build_parser(prog).parse_args(argv)
    out = sys.stdout if out is None else out
    from robolab_ros.bag.errors import BagError
    try:
        if args.sim:
            from sim_nodes.parameters import MANIPULATOR_PLANT
            joints = list(MANIPULATOR_PLANT['joints'].default)
            record = sim_step(args.joint, args.step, args.duration, delay=args.delay,
                              motor_loop=args.motor_loop,
                              servo_damping_ratio=args.servo_damping_ratio)
        else:
            record = bag_step(args.bag, args.joint, args.command_topic)
            joints = None
        result = fit(record)
    except (InputError, BagError) as exc:
        print(f'{prog} zn: {exc}', file=sys.stderr)
        return 1
    print(report(record, result), file=out)
    if args.params_out:
        if joints is None:
            from robolab_ros.robots import IIWA_JOINTS
            joints = list(IIWA_JOINTS)
        params = controller_params(result, args.joint, joints, args.law)
        write_params(args.params_out, params)
        p = params['joint_controller']['ros__parameters']
        sets = ' '.join(f"--set 'joint_controller.{k}={p[k]}'" for k in DEFAULT_GAINS)
        print(f'wrote {args.params_out} ({args.law} gains of {args.joint}): '
              f'robolab run joint_controller --ros-args --params-file {args.params_out}, or '
              f'robolab launch manipulator {sets}', file=out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
