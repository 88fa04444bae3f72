"""``robolab topic / node / param / doctor`` over real DDS, against the shapes ros2cli prints.

One real publisher process, ``robolab run manipulator_plant`` (PyBullet iiwa: /joint_states
at 500 Hz, /clock, parameters over the rcl_interfaces services), on a reserved domain under
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; every command runs as its own ``robolab``
process, as a user types it. The expected shapes are ros2cli's (Jazzy ``ros2topic``,
``ros2node``, ``ros2param`` verbs, rclpy's ``TopicEndpointInfo``).
"""

import os
import re
import subprocess
import sys
import time

import pytest
import yaml

from support import reserve_domain_id, start, stop

IIWA_JOINTS = [f'lbr_iiwa_joint_{i}' for i in range(1, 8)]
HZ_BLOCK = re.compile(r'average rate: (\d+\.\d{3})\n'
                      r'\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: (\d+)')


def _env(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    return env


@pytest.fixture(scope='module')
def graph():
    """(env, run): the running plant's environment and ``run(*args) -> CompletedProcess``."""
    env = _env(reserve_domain_id())

    def run(*args, timeout=60, extra_env=None):
        return subprocess.run([sys.executable, '-m', 'robolab_ros.cli', *args],
                              env=dict(env, **(extra_env or {})), capture_output=True,
                              text=True, timeout=timeout)
    plant = start(['python', '-m', 'robolab_ros.cli', 'run', 'manipulator_plant'], env)
    try:
        first = run('topic', 'echo', '/joint_states', '--once', '--spin-time', '30',
                    '--timeout', '60', timeout=90)
        assert first.returncode == 0 and 'position:' in first.stdout, first.stderr
        yield env, run
    finally:
        code, out = stop(plant)
        assert code == 0, out[-2000:]


def _one_error_line(result, *fragments):
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('robolab: error: '), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def test_echo_once_prints_the_message_as_yaml_then_a_separator(graph):
    _, run = graph
    r = run('topic', 'echo', '/joint_states', '--once')
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith('\n---\n') and r.stdout.count('---\n') == 1
    msg = yaml.safe_load(r.stdout.split('---\n')[0])
    assert list(msg) == ['header', 'name', 'position', 'velocity', 'effort']  # .msg order
    assert list(msg['header']) == ['stamp', 'frame_id']
    assert list(msg['header']['stamp']) == ['sec', 'nanosec']
    assert msg['name'] == IIWA_JOINTS
    assert len(msg['position']) == len(msg['velocity']) == len(msg['effort']) == 7
    # block style, as ros2 topic echo: one list item per line
    assert '\nname:\n- lbr_iiwa_joint_1\n- lbr_iiwa_joint_2\n' in r.stdout


def test_echo_field_and_csv(graph):
    _, run = graph
    stamp = run('topic', 'echo', '/joint_states', '--once', '--field', 'header.stamp')
    assert stamp.returncode == 0, stamp.stderr
    assert list(yaml.safe_load(stamp.stdout.split('---\n')[0])) == ['sec', 'nanosec']
    # a plain (non-message) field prints as Python prints it, then ---, as ros2 does
    names = run('topic', 'echo', '/joint_states', '--once', '--field', 'name')
    assert names.stdout == f'{IIWA_JOINTS!r}\n---\n', names.stdout
    csv = run('topic', 'echo', '/joint_states', '--once', '--csv')
    lines = csv.stdout.strip().splitlines()
    assert len(lines) == 1, csv.stdout
    values = lines[0].split(',')
    # sec, nanosec, frame_id, 7 names, 7 x (position, velocity, effort)
    assert len(values) == 3 + 7 + 21 and values[2] == '' and values[3:10] == IIWA_JOINTS
    [float(v) for v in values[10:]]
    bad = run('topic', 'echo', '/joint_states', '--field', 'header.stmp')
    _one_error_line(bad, "'stmp'", 'stamp, frame_id')


def test_hz_prints_ros2_rate_statistics(graph):
    _, run = graph
    r = run('topic', 'hz', '/joint_states', '--window', '100', '--duration', '4')
    assert r.returncode == 0, r.stderr
    blocks = HZ_BLOCK.findall(r.stdout)
    assert blocks, r.stdout
    assert r.stdout.count('average rate:') == len(blocks)  # nothing else printed
    for rate, window in blocks:
        assert int(window) <= 100
        assert 50.0 < float(rate) < 2000.0  # the plant publishes at 500 Hz of sim time


def test_topic_list_and_info(graph):
    _, run = graph
    plain = run('topic', 'list')
    assert plain.returncode == 0, plain.stderr
    topics = plain.stdout.split()
    assert {'/joint_states', '/clock', '/diagnostics', '/parameter_events',
            '/rosout'} <= set(topics)
    assert topics == sorted(topics) and not any('/_' in t for t in topics)
    typed = run('topic', 'list', '-t').stdout.splitlines()
    assert '/joint_states [sensor_msgs/msg/JointState]' in typed
    assert '/clock [rosgraph_msgs/msg/Clock]' in typed
    info = run('topic', 'info', '/joint_states')
    assert info.stdout.splitlines() == ['Type: sensor_msgs/msg/JointState',
                                        'Publisher count: 1', 'Subscription count: 0']
    verbose = run('topic', 'info', '/joint_states', '-v').stdout
    assert verbose.startswith('Type: sensor_msgs/msg/JointState\n\nPublisher count: 1\n\n'
                              'Node name: manipulator_plant\nNode namespace: /\n'
                              'Topic type: sensor_msgs/msg/JointState\n'
                              'Topic type hash: RIHS01_'), verbose
    for line in ('Endpoint type: PUBLISHER', 'QoS profile:', '  Reliability: RELIABLE',
                 '  Durability: VOLATILE', '  Liveliness: AUTOMATIC'):
        assert f'\n{line}\n' in verbose, line
    assert verbose.rstrip().endswith('Subscription count: 0')
    # /clock is best effort (INTERFACES.md)
    assert '  Reliability: BEST_EFFORT' in run('topic', 'info', '/clock', '-v').stdout


def test_pub_once_reaches_a_subscriber_and_rate_is_measured(graph):
    env, run = graph
    echo = start(['python', '-m', 'robolab_ros.cli', 'topic', 'echo', '/robolab_test/chatter',
                  'std_msgs/msg/String', '--timeout', '40'], env)
    try:
        r = run('topic', 'pub', '/robolab_test/chatter', 'std_msgs/msg/String',
                '{data: hello}', '--once', timeout=60)
        assert r.returncode == 0, r.stderr
        assert r.stdout.splitlines()[:3] == [
            'Waiting for at least 1 matching subscription(s)...', 'publisher: beginning loop',
            "publishing #1: std_msgs.msg.String(data='hello')"], r.stdout
    finally:
        _, echoed = stop(echo)
    assert 'data: hello\n---\n' in echoed, echoed
    pub = start(['python', '-m', 'robolab_ros.cli', 'topic', 'pub', '/robolab_test/rate',
                 'std_msgs/msg/Float64', '{data: 1.5}', '--rate', '20', '-p', '0'], env)
    try:
        hz = run('topic', 'hz', '/robolab_test/rate', '--duration', '4', '--spin-time', '10')
    finally:
        stop(pub)
    rates = [float(rate) for rate, _ in HZ_BLOCK.findall(hz.stdout)]
    assert rates and all(10.0 < rate < 30.0 for rate in rates), hz.stdout


def test_errors_are_one_line_with_exit_code_2(graph):
    _, run = graph
    # an unknown topic lists the known ones
    _one_error_line(run('topic', 'echo', '/no_such_topic', '--spin-time', '0.5'),
                    "'/no_such_topic'", '/joint_states', '/clock')
    # bad YAML names the field (and the fields there are)
    _one_error_line(run('topic', 'pub', '/robolab_test/x', 'std_msgs/msg/String',
                        '{dta: hi}', '--once'), "'dta'", 'its fields: data')
    _one_error_line(run('topic', 'pub', '/robolab_test/x', 'std_msgs/msg/String',
                        '{data: [hi', '--once'), 'not valid YAML')
    # type mismatches say both types: a field's, a topic's
    _one_error_line(run('topic', 'pub', '/robolab_test/x', 'std_msgs/msg/Float64',
                        '{data: [1.0]}', '--once'), "'data'", 'float64', 'list')
    _one_error_line(run('topic', 'pub', '/joint_states', 'std_msgs/msg/String', '{data: x}',
                        '--once'), 'sensor_msgs/msg/JointState', 'std_msgs/msg/String')
    _one_error_line(run('param', 'get', 'no_such_node', 'x'), "'/no_such_node'",
                    '/manipulator_plant')


def test_node_list_and_info(graph):
    _, run = graph
    nodes = run('node', 'list')
    assert nodes.stdout.splitlines() == ['/manipulator_plant'], nodes.stdout  # CLI hidden
    info = run('node', 'info', '/manipulator_plant').stdout.splitlines()
    assert info[0] == '/manipulator_plant'
    headers = [line for line in info if line.startswith('  ') and not line.startswith('    ')]
    assert headers == ['  Subscribers:', '  Publishers:', '  Service Servers:',
                       '  Service Clients:', '  Action Servers:', '  Action Clients:']
    subs = info[info.index('  Subscribers:') + 1:info.index('  Publishers:')]
    pubs = info[info.index('  Publishers:') + 1:info.index('  Service Servers:')]
    assert '    /forward_position_controller/commands: std_msgs/msg/Float64MultiArray' in subs
    assert '    /joint_states: sensor_msgs/msg/JointState' in pubs
    assert '    /manipulator_plant/set_parameters: rcl_interfaces/srv/SetParameters' in info


def test_param_list_get_set_dump_load(graph, tmp_path):
    _, run = graph
    listed = run('param', 'list', 'manipulator_plant').stdout.splitlines()
    assert '  command_timeout' in listed and listed == sorted(listed)
    typed = run('param', 'list', 'manipulator_plant', '--param-type').stdout
    assert '  command_timeout (type: double)\n' in typed
    assert run('param', 'get', '/manipulator_plant', 'command_timeout').stdout == \
        'Double value is: 0.5\n'
    assert run('param', 'get', 'manipulator_plant', 'command_interface').stdout == \
        'String value is: position\n'
    # a structural parameter is read at start only: the node's reason is printed
    rejected = run('param', 'set', 'manipulator_plant', 'command_interface', 'effort')
    assert rejected.returncode == 2
    assert rejected.stderr.startswith('Setting parameter failed: ') and \
        'read at start only' in rejected.stderr, rejected.stderr
    # command_timeout is live: set, refused when invalid (the old value kept), set back
    changed = run('param', 'set', 'manipulator_plant', 'command_timeout', '0.3')
    assert changed.returncode == 0 and changed.stdout == 'Set parameter successful\n', \
        changed.stderr
    invalid = run('param', 'set', 'manipulator_plant', 'command_timeout', '-1.0')
    assert invalid.returncode == 2 and "'command_timeout' = -1.0 is invalid; allowed: a " \
        'finite number > 0' in invalid.stderr, invalid.stderr
    wrong_type = run('param', 'set', 'manipulator_plant', 'command_timeout', 'abc')
    assert wrong_type.returncode == 2 and 'DOUBLE' in wrong_type.stderr and \
        'STRING' in wrong_type.stderr, wrong_type.stderr
    assert run('param', 'get', 'manipulator_plant', 'command_timeout').stdout == \
        'Double value is: 0.3\n'
    assert run('param', 'set', 'manipulator_plant', 'command_timeout', '0.5').returncode == 0
    # dump: a ROS 2 parameters file that robolab launch --config accepts
    path = tmp_path / 'plant.yaml'
    dumped = run('param', 'dump', 'manipulator_plant', '--output', str(path))
    assert dumped.returncode == 0, dumped.stderr
    doc = yaml.safe_load(path.read_text())
    params = doc['manipulator_plant']['ros__parameters']
    assert list(doc) == ['manipulator_plant'] and params['command_timeout'] == 0.5
    assert params['joints'] == IIWA_JOINTS and 'use_sim_time' not in params
    from robolab_ros.launch.graph import load_config, resolve_parameters
    from robolab_ros.launch.manipulator import GRAPH
    resolved = resolve_parameters(GRAPH, load_config(str(path)))
    assert resolved['manipulator_plant']['command_timeout'] == 0.5
    assert yaml.safe_load(run('param', 'dump', 'manipulator_plant').stdout) == doc
    # load: one line per parameter, the node's reason for each rejection
    path.write_text('manipulator_plant:\n  ros__parameters:\n    command_timeout: 0.4\n'
                    '    hold_kp: 50.0\n')
    loaded = run('param', 'load', 'manipulator_plant', str(path))
    assert loaded.returncode == 2
    assert loaded.stdout.splitlines() == ['Set parameter command_timeout successful']
    assert loaded.stderr.splitlines() == [
        "Set parameter hold_kp failed: parameter 'hold_kp' is read at start only (a "
        'structural parameter: restart the node to change it)']


def test_doctor_reports_every_check_and_the_discovery_time(graph):
    _, run = graph
    t0 = time.monotonic()
    r = run('doctor', timeout=120)
    lines = r.stdout.strip().splitlines()
    assert lines and all(re.match(r'(OK   |WARN |FAIL ) \S', line) for line in lines), r.stdout
    for what in ('python', 'import rclpy', 'ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                 '/dev/shm', 'Fast DDS profile', 'import pybullet', 'DDS discovery'):
        assert any(what in line for line in lines), what
    discovery = [line for line in lines if 'DDS discovery between two processes' in line][0]
    m = re.search(r'first message (\d+\.\d+) s', discovery)
    assert m and float(m.group(1)) < time.monotonic() - t0, discovery
    assert r.returncode == (1 if any(line.startswith('FAIL') for line in lines) else 0)
    assert not discovery.startswith('FAIL'), discovery
    bad = run('doctor', extra_env={'ROS_DOMAIN_ID': '999'})
    assert bad.returncode == 1
    assert any(line.startswith('FAIL  ROS_DOMAIN_ID=999') for line in bad.stdout.splitlines())
