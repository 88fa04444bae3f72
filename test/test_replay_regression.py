"""Controller regression by replay: the recorded plant outputs of a sample bag, played into
the joint controller alone (no plant), must make it publish the commands recorded in the bag.

This is how a user checks a controller change against a recorded run (README, "Bags"):

    robolab run joint_controller --ros-args --params-file PARAMS -p use_sim_time:=true &
    robolab bag play bags/manipulator --topics /clock /joint_states \\
        /joint_trajectory_controller/joint_trajectory

Commands carry no stamp; a command answers the joint state just before it, so each command
is tagged with the stamp of the latest /joint_states message that its listener received
before it -- in the bag by the recorder's arrival order (the order of the MCAP file), in the
replay by the probe's (one executor, callbacks in arrival order). Receive *times* would not
do: a listener busy with 1 kHz of /clock lags the graph clock by up to 0.3 s here. Each
replayed command is matched with the closest recorded command tagged within ``WINDOW`` s of
its tag (a few ticks of tagging jitter). The controller is deterministic given the joint
states it sees; the runs differ only where its depth-1 /joint_states subscription (as in the
graph) skipped different states on a busy machine, which lengthens one tick of its
reference model: for k skipped 2 ms ticks an error of the order of jerk * (k dt)^2, with the
10 rad/s^3 jerk limit 4e-5 rad for one and 1e-3 rad for five. ``TOLERANCE`` allows five;
a controller with a slower reference model (the second test) misses by 7e-3 rad or more.
"""

import os
import subprocess
import sys

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.launch.harness import Monitor, graph_env
from robolab_ros.launch.graph import config_dir, load_config, params_file_text, \
    resolve_parameters
from robolab_ros.launch.manipulator import GRAPH
from support import reserve_domain_id, start, stop, wait_for

BAG = os.path.join(os.path.dirname(__file__), '..', 'bags', 'manipulator')
COMMANDS = '/forward_position_controller/commands'
REPLAYED = ['/clock', '/joint_states', '/joint_trajectory_controller/joint_trajectory']
WINDOW = 0.01          # s of joint-state stamps: +-5 ticks of tagging jitter
TOLERANCE = 1e-3       # rad, see the module docstring
HANDOVER = 0.8         # s after the trajectory's start before comparing (recorded_commands)


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def recorded_commands():
    """(tag, command) of the bag's commands, in the recorder's arrival order (MCAP file
    order, decoded by mcap + mcap-ros2-support)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    tag, rows, starts = None, [], []
    for name in sorted(p for p in os.listdir(BAG) if p.endswith('.mcap')):
        with open(os.path.join(BAG, name), 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(
                    topics=['/joint_states', COMMANDS, REPLAYED[2]], log_time_order=False):
                if channel.topic == '/joint_states':
                    tag = stamp(msg)
                elif channel.topic == REPLAYED[2]:
                    starts.append(stamp(msg))
                elif tag is not None:
                    rows.append((tag, np.array(msg.data)))
    t, c = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    # From HANDOVER s after the recorded trajectory's start: tracking it, then the hold at
    # the goal. Before that, both runs hold a start-up pose reached differently (the recorded
    # controller started before the bag did, the replayed one on the bag's first state), and
    # the hand-over itself depends on when the trajectory message reached the controller
    # relative to the joint states: in a replay that is its bag time, when a recorder busy
    # with 1 kHz of /clock got round to it, not when the generator sent it. The reference
    # model (omega_n 10 rad/s, zeta 1) has forgotten a hand-over offset to 1 % after 0.66 s
    # (CI saw 3e-3 rad 0.36 s in).
    keep = t >= min(starts) + HANDOVER
    return t[keep], c[keep]


def replay(tmp_path, sets=(), patch=None):
    """Play the bag's plant outputs into a lone joint_controller (its code changed by the
    Python statement ``patch`` first, if given); return its commands as (tag, command)
    arrays."""
    config = load_config(os.path.join(config_dir(), 'manipulator.yaml'))
    params = resolve_parameters(GRAPH, config, list(sets))
    path = tmp_path / 'params.yaml'
    path.write_text(params_file_text({'joint_controller': params['joint_controller']}, True))
    d = reserve_domain_id()
    probe = Monitor(d)
    tag, got = [None], []
    probe.node.create_subscription(JointState, '/joint_states',
                                   lambda m: tag.__setitem__(0, stamp(m)), 1000)
    probe.node.create_subscription(
        Float64MultiArray, COMMANDS,
        lambda m: tag[0] is not None and got.append((tag[0], np.array(m.data))), 1000)
    run = ['-m', 'robolab_ros.nodes.joint_controller'] if patch is None else \
        ['-c', f'{patch}; import sys; from robolab_ros.nodes.joint_controller import main; '
               'sys.exit(main())', 'joint_controller']
    ctrl = start(['python', *run, '--ros-args', '-r', '__node:=joint_controller',
                  '--params-file', str(path)], graph_env(d))
    player = None
    try:
        assert wait_for(lambda: probe.node.count_subscribers('/joint_states') > 0, 60)
        player = start(['python', '-m', 'robolab_ros.bag', 'play', BAG, '--topics', *REPLAYED],
                       graph_env(d))
        player.wait(180)
        assert player.returncode == 0, stop(player)[1]
        wait_for(lambda: False, 0.5)  # the last commands in flight
    finally:
        code, out = stop(ctrl)
        if player is not None:
            stop(player)
        probe.close()
    assert got, out
    return np.array([g[0] for g in got]), np.array([g[1] for g in got])


def compare(t_rec, c_rec, t_new, c_new):
    """For each replayed command inside the recorded span, the smallest deviation (max over
    joints) from a recorded command tagged within WINDOW of its tag."""
    inside = np.nonzero((t_new >= t_rec[0]) & (t_new <= t_rec[-1]))[0]
    lo = np.searchsorted(t_rec, t_new[inside] - WINDOW)
    hi = np.searchsorted(t_rec, t_new[inside] + WINDOW, side='right')
    dev = np.array([np.min(np.max(np.abs(c_rec[a:b] - c_new[k]), axis=1)) if b > a else np.inf
                    for k, a, b in zip(inside, lo, hi)])
    moving = np.max(np.abs(np.diff(c_rec, axis=0)), axis=1).max()
    return dev, moving


@pytest.fixture(scope='module')
def recorded():
    assert os.path.isdir(BAG), 'bags/manipulator is made by `make sample-bags`'
    t, c = recorded_commands()
    assert len(t) > 500 and np.ptp(c, axis=0).max() > 0.1, 'the sample bag holds a motion'
    return t, c


def test_replayed_joint_controller_reproduces_the_recorded_commands(recorded, tmp_path):
    t_rec, c_rec = recorded
    t_new, c_new = replay(tmp_path)
    dev, moving = compare(t_rec, c_rec, t_new, c_new)
    worst = int(np.argmax(dev))
    print(f'replay: {len(dev)} commands compared, deviation median {np.median(dev):.2e} rad, '
          f'max {dev.max():.2e} (#{worst}, tag {t_new[worst]:.3f} s); tolerance '
          f'{TOLERANCE:.0e} rad; largest recorded step {moving:.2e} rad')
    assert len(dev) > 0.5 * len(t_rec)
    assert np.ptp(c_rec, axis=0).max() > 100 * TOLERANCE, 'the comparison covers a motion'
    assert dev.max() < TOLERANCE


def test_a_changed_controller_is_caught(recorded, tmp_path):
    if os.environ.get('ROBOLAB_REPLAY_ISOLATED') != '1':
        # Run in a fresh interpreter. After any earlier test of the same pytest process has
        # used rclpy in-process (rclpy.init of a context of its own is enough), this
        # comparison reads ~0.47 mrad instead of 18 mrad, in every run: the patched
        # controller's commands match the recorded ones as if unpatched. The cause is not
        # found yet (2026-12-17); alone, or first, it catches the change every time.
        run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-s', '-p',
                              'no:cacheprovider',
                              f'{os.path.abspath(__file__)}::test_a_changed_controller_is_caught'],
                             env=dict(os.environ, ROBOLAB_REPLAY_ISOLATED='1'),
                             capture_output=True, text=True, timeout=600)
        print(run.stdout[-2000:])
        assert run.returncode == 0, run.stdout[-5000:] + run.stderr[-3000:]
        return
    t_rec, c_rec = recorded
    # A changed controller: one whose reference model drops the trajectory's acceleration
    # feedforward (a plausible regression), run in place of the real code. Under the
    # trajectory's 2 rad/s^2 it lags by qdd / omega_n^2 = 20 mrad. (A parameter change is no
    # test here: with the feedforward and the recorded states the position loop's command
    # hardly depends on the gains -- kp 0.1 -> 5 moved it by 4e-6 rad, a 10x slower reference
    # model by 0.7-3 mrad, the hand-over offset, with the load.)
    patch = ('from robolab_ros.control import joint_control as jc; '
             'advance = jc.ReferenceModel._advance; '
             'jc.ReferenceModel._advance = lambda self, q, qd, qdd, dt: '
             'advance(self, q, qd, 0.0 * qdd, dt)')
    t_new, c_new = replay(tmp_path, patch=patch)
    dev, _ = compare(t_rec, c_rec, t_new, c_new)
    print(f'changed controller: deviation max {dev.max():.2e} rad vs tolerance {TOLERANCE:.0e}')
    assert dev.max() > 5 * TOLERANCE
