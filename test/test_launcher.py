"""Launcher parsing and validation (no processes), and the CLI's argument errors."""

import subprocess
import sys

import pytest
import yaml

from robolab_ros.launch.graph import (Graph, GraphNode, LaunchError, load_config,
                                      params_file_text, parse_set, resolve_parameters)
from robolab_ros.launch.manipulator import GRAPH as MANIPULATOR
from robolab_ros.ros.params import Param, ParameterError, coerce, one_of, positive, validate

TABLES = {
    'plant': {'rate': Param(500.0, 'Hz', positive), 'mode': Param('a', 'm', one_of('a', 'b')),
              'joints': Param(['j1', 'j2'], 'names'), 'gains': Param([1.0, 2.0], 'g'),
              'steps': Param(3, 'n'), 'on': Param(True, 'flag')},
    'ctrl': {'kp': Param(1.0, 'gain', positive)},
}
GRAPH = Graph('g', nodes=(GraphNode('plant', plant=True), GraphNode('ctrl')))


def test_parse_set_yaml_values():
    assert parse_set('plant.rate=250') == ('plant', 'rate', 250)
    assert parse_set('plant.gains=[1, 2.5]') == ('plant', 'gains', [1, 2.5])
    assert parse_set('plant.on=false') == ('plant', 'on', False)
    assert parse_set('plant.mode=b') == ('plant', 'mode', 'b')
    assert parse_set('a.b=x=y') == ('a', 'b', 'x=y')


@pytest.mark.parametrize('bad', ['plant', 'plant=1', '.rate=1', 'plant.=1'])
def test_parse_set_rejects_malformed(bad):
    with pytest.raises(LaunchError, match='NODE.PARAM=VALUE'):
        parse_set(bad)


def test_resolve_merges_config_then_sets_and_coerces_types():
    cfg = {'plant': {'rate': 100, 'gains': [1, 2]}, 'ctrl': {'kp': 3}}
    out = resolve_parameters(GRAPH, cfg, [('plant', 'rate', 250)], tables=TABLES)
    assert out == {'plant': {'rate': 250.0, 'gains': [1.0, 2.0]}, 'ctrl': {'kp': 3.0}}
    assert isinstance(out['plant']['rate'], float)


def test_unknown_node_names_it_and_lists_valid_ones():
    with pytest.raises(LaunchError) as e:
        resolve_parameters(GRAPH, {}, [('nosuchnode', 'x', 1)], tables=TABLES)
    msg = str(e.value)
    assert "'nosuchnode'" in msg and 'plant, ctrl' in msg


def test_unknown_parameter_names_it_and_lists_valid_ones():
    with pytest.raises(LaunchError) as e:
        resolve_parameters(GRAPH, {'ctrl': {'kq': 1.0}}, [], tables=TABLES)
    assert "'kq'" in str(e.value) and 'kp' in str(e.value) and 'config' in str(e.value)


@pytest.mark.parametrize('param,value,fragment', [
    ('rate', -1.0, '> 0'), ('rate', 'fast', 'expected float'), ('mode', 'c', "'a', 'b'"),
    ('steps', 2.5, 'expected int'), ('on', 1, 'expected bool'),
    ('gains', ['x'], 'list of float')])
def test_bad_values_rejected_with_reason(param, value, fragment):
    with pytest.raises(LaunchError) as e:
        resolve_parameters(GRAPH, {}, [('plant', param, value)], tables=TABLES)
    assert fragment in str(e.value) and repr(param) in str(e.value)


def test_all_nodes_wildcard_sets_every_node_that_declares_it():
    tables = {'plant': {'mode': Param('a', '', one_of('a', 'b')), 'rate': Param(1.0, '')},
              'ctrl': {'mode': Param('a', '', one_of('a', 'b'))}}
    cfg = {'plant': {'mode': 'a'}, '/**': {'mode': 'b'}}
    out = resolve_parameters(GRAPH, cfg, [], tables=tables)
    assert out == {'plant': {'mode': 'a'}, 'ctrl': {'mode': 'b'}}, 'node sections win in files'
    out = resolve_parameters(GRAPH, cfg, [('/**', 'mode', 'b')], tables=tables)
    assert out == {'plant': {'mode': 'b'}, 'ctrl': {'mode': 'b'}}, 'a later --set wins'
    with pytest.raises(LaunchError, match="'nosuch' for /"):
        resolve_parameters(GRAPH, {}, [('/**', 'nosuch', 1)], tables=tables)
    with pytest.raises(LaunchError, match="node 'plant'.*'c'"):
        resolve_parameters(GRAPH, {}, [('/**', 'mode', 'c')], tables=tables)


def test_use_sim_time_is_owned_by_launcher():
    with pytest.raises(LaunchError, match='use_sim_time'):
        resolve_parameters(GRAPH, {'ctrl': {'use_sim_time': True}}, [], tables=TABLES)


def test_params_file_is_ros2_format():
    text = params_file_text({'ctrl': {'kp': 2.0}}, use_sim_time=True)
    assert yaml.safe_load(text) == {'ctrl': {'ros__parameters': {'kp': 2.0,
                                                                 'use_sim_time': True}}}


def test_load_config_errors(tmp_path):
    with pytest.raises(LaunchError, match='does not exist'):
        load_config(str(tmp_path / 'missing.yaml'))
    bad = tmp_path / 'bad.yaml'
    bad.write_text('a: [1, 2\n')
    with pytest.raises(LaunchError, match='not valid YAML'):
        load_config(str(bad))
    flat = tmp_path / 'flat.yaml'
    flat.write_text('node: 3\n')
    with pytest.raises(LaunchError, match='ros__parameters'):
        load_config(str(flat))
    # a section whose values miss the ros__parameters level set nothing before: now it is
    # refused naming the node and what it holds, as rcl's parser refuses it
    missing = tmp_path / 'missing_level.yaml'
    missing.write_text('joint_controller:\n  kp: [3.0]\n')
    with pytest.raises(LaunchError, match=r"node 'joint_controller' must hold a "
                       r"ros__parameters mapping and nothing else; got \['kp'\]"):
        load_config(str(missing))
    beside = tmp_path / 'beside.yaml'
    beside.write_text('joint_controller:\n  ros__parameters: {}\n  kp: [3.0]\n')
    with pytest.raises(LaunchError, match=r"got \['kp', 'ros__parameters'\]"):
        load_config(str(beside))


def test_plant_none_leaves_plant_out():
    assert [n.name for n in GRAPH.selected('none')] == ['ctrl']
    assert [n.name for n in GRAPH.selected('sim')] == ['plant', 'ctrl']


def test_coerce_and_validate_direct():
    assert coerce('x', Param(1.0, ''), 2) == 2.0
    with pytest.raises(ParameterError, match="'x'"):
        validate('x', Param(1.0, '', positive), 0.0)


def test_shipped_manipulator_config_resolves():
    from robolab_ros.launch.graph import config_dir
    import os
    cfg = load_config(os.path.join(config_dir(), 'manipulator.yaml'))
    out = resolve_parameters(MANIPULATOR, cfg, [])
    assert {'manipulator_plant', 'joint_controller'} <= set(out)
    assert out['manipulator_plant']['command_interface'] == \
        out['joint_controller']['command_interface']
    out = resolve_parameters(MANIPULATOR, cfg, [('/**', 'command_interface', 'effort')])
    assert out['manipulator_plant']['command_interface'] == 'effort'
    assert out['joint_controller']['command_interface'] == 'effort'


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'robolab_ros.cli', *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('args,fragments', [
    (['launch', 'nosuchgraph'], ["'nosuchgraph'", 'manipulator']),
    (['launch'], ['GRAPH', 'manipulator']),
    (['run', 'nosuchnode'], ["'nosuchnode'", 'manipulator_plant', 'joint_controller']),
    (['frobnicate'], ["'frobnicate'", 'launch, run, bag']),
    (['launch', 'manipulator', '--set', 'nosuchnode.x=1'], ["'nosuchnode'", 'joint_controller']),
    (['launch', 'manipulator', '--set', 'joint_controller.nosuch=1'], ["'nosuch'", 'kp']),
    (['launch', 'manipulator', '--set', 'manipulator_plant.time_step=-1'],
     ["'time_step'", '> 0']),
    (['launch', 'manipulator', '--duration', '0'], ['--duration']),
    (['launch', 'manipulator', '--respawn', 'manipulator_plant'],
     ['--respawn', "'manipulator_plant' is a plant"]),
])
def test_cli_errors_exit_nonzero_with_one_line(args, fragments):
    r = _cli(*args)
    assert r.returncode == 2, r
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])


# -- respawn settings (README "Kill and come back") -----------------------------------------

def test_respawn_policy_from_config_and_command_line():
    from robolab_ros.launch.graph import RESPAWN_DELAY_S, respawn_policy
    settings = {'respawn_max': 2, 'ctrl': {'respawn': True, 'respawn_delay': 0.5}}
    pol = respawn_policy(GRAPH, settings)
    assert pol.delays == {'ctrl': 0.5} and pol.max_in_a_row == 2
    # restarts in a row after short runs: the delay doubles, then the node is left dead
    assert [pol.next_delay('ctrl', k) for k in range(3)] == [0.5, 1.0, None]
    assert pol.next_delay('plant', 0) is None
    assert respawn_policy(GRAPH, {}).delays == {}, 'off unless asked for'
    assert respawn_policy(GRAPH, {}, ['ctrl']).delays == {'ctrl': RESPAWN_DELAY_S}
    assert respawn_policy(GRAPH, settings, cli_delay=3).delays == {'ctrl': 3.0}, \
        '--respawn-delay wins over the config'
    off = {'ctrl': {'respawn': False}}
    assert respawn_policy(GRAPH, off, ['ctrl']).delays == {'ctrl': RESPAWN_DELAY_S}
    assert respawn_policy(GRAPH, settings, started=['plant']).delays == {}, \
        'a node this launch does not start (--only/--without) is not respawned here'


def test_respawn_delay_is_capped():
    from robolab_ros.launch.graph import RESPAWN_DELAY_MAX_S, RespawnPolicy
    pol = RespawnPolicy(delays={'ctrl': 1.0}, max_in_a_row=10)
    assert [pol.next_delay('ctrl', k) for k in range(7)] == \
        [1.0, 2.0, 4.0, 8.0, 16.0, RESPAWN_DELAY_MAX_S, RESPAWN_DELAY_MAX_S]


@pytest.mark.parametrize('settings,cli,delay,fragments', [
    ({'plant': {'respawn': True}}, None, None, ["'plant' is a plant", 'restart the graph']),
    ({}, ['plant'], None, ['--respawn', "'plant' is a plant"]),
    ({}, ['nosuch'], None, ["'nosuch'", 'plant, ctrl']),
    ({}, ['ctrl'], -1.0, ['--respawn-delay', '>= 0']),
    ({}, ['ctrl'], float('nan'), ['--respawn-delay', 'nan']),
    ({'nosuch': {'respawn': True}}, None, None, ["'nosuch'", 'respawn_max', 'plant, ctrl']),
    ({'ctrl': {'respawn': 'yes'}}, None, None, ['ctrl.respawn', "'yes'"]),
    ({'ctrl': {'respawn': True, 'respawn_delay': 'x'}}, None, None, ['respawn_delay', "'x'"]),
    ({'ctrl': {'respawn': True, 'delay': 1}}, None, None, ['ctrl', 'respawn_delay']),
    ({'ctrl': True}, None, None, ['ctrl', 'mapping']),
    ({'respawn_max': -1}, None, None, ['respawn_max', '-1']),
    ({'respawn_max': 2.5}, None, None, ['respawn_max', '2.5']),
])
def test_bad_respawn_settings_name_the_field(settings, cli, delay, fragments):
    from robolab_ros.launch.graph import respawn_policy
    with pytest.raises(LaunchError) as e:
        respawn_policy(GRAPH, settings, cli, delay)
    for f in fragments:
        assert f in str(e.value), (f, str(e.value))


def test_respawn_on_a_node_this_launch_does_not_start_is_an_error():
    from robolab_ros.launch.graph import respawn_policy
    with pytest.raises(LaunchError, match="'ctrl'.*does not start"):
        respawn_policy(GRAPH, {}, ['ctrl'], started=['plant'])


def test_launcher_section_is_a_ros2_parameters_section_not_a_node(tmp_path):
    from robolab_ros.launch.graph import LAUNCHER_SECTION, config_dir, load_launch_settings
    import os
    path = os.path.join(config_dir(), 'manipulator.yaml')
    assert LAUNCHER_SECTION not in load_config(path), 'not a node of the graph'
    settings = load_launch_settings(path)
    assert settings['respawn_max'] == 5
    assert settings['joint_controller'] == {'respawn': False, 'respawn_delay': 1.0}
    flat = tmp_path / 'flat.yaml'
    flat.write_text(f'{LAUNCHER_SECTION}:\n  respawn_max: 5\n')
    with pytest.raises(LaunchError, match='ros__parameters'):
        load_launch_settings(str(flat))
    plain = tmp_path / 'plain.yaml'
    plain.write_text('ctrl:\n  ros__parameters:\n    kp: 1.0\n')
    assert load_launch_settings(str(plain)) == {}


def test_exit_meaning_says_what_the_code_means():
    from robolab_ros.launch.launcher import exit_meaning
    assert 'SIGKILL' in exit_meaning(-9) and 'OOM' in exit_meaning(-9)
    assert 'SIGSEGV' in exit_meaning(-11)
    assert 'parameters' in exit_meaning(2)
    assert 'by itself' in exit_meaning(0)
    assert '7' in exit_meaning(7)
    assert '99' in exit_meaning(-99)
