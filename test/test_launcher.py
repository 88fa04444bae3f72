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
])
def test_cli_errors_exit_nonzero_with_one_line(args, fragments):
    r = _cli(*args)
    assert r.returncode == 2, r
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
