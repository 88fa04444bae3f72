"""What a graph is, and how its parameters are resolved: pure logic, tested directly.

A graph entry script (``robolab_ros/launch/manipulator.py``, …) builds a :class:`Graph` that
lists its nodes; :func:`resolve_parameters` merges ``config/GRAPH.yaml`` with ``--set``
overrides, checks every node and parameter name against the nodes' ``PARAMETERS`` tables,
and coerces values to the declared types.
"""

import importlib
import os
import sys
from dataclasses import dataclass, field
from typing import Callable, Optional

import yaml

from robolab_ros.errors import InputError
from robolab_ros.ros.params import ParameterError, validate
from robolab_ros.nodes.registry import MOCKS, NODES, PARAMETER_TABLES


class LaunchError(InputError):
    """A launch request is invalid (unknown graph, node, parameter, bad value or file)."""


@dataclass(frozen=True)
class GraphNode:
    """One node of a graph: its registry name, whether it is a plant (sim stand-in), and
    whether it follows ``/clock`` when the graph runs on sim time. ``clock=False`` is for a
    node that takes every time from the stamps of the messages it acts on (INTERFACES.md
    "/clock") and times nothing on the ROS clock: it gets ``use_sim_time: false`` and so no
    /clock subscription (in rclpy each /clock message is a Python callback, ~3 % of a core
    per node at 100 Hz here)."""

    name: str
    plant: bool = False
    clock: bool = True


@dataclass(frozen=True)
class Graph:
    """A named list of nodes, started as separate processes by the launcher.

    ``ready(params) -> [node names]``, optional: the nodes that subscribe to the plant's state
    topic with these resolved parameters; the launcher hands the list (those it starts, plus
    the recorder with ``--record``) to the plant's ``ready_subscribers``, and the plant holds
    sim time at 0 until they all do (INTERFACES.md, "Start of a graph").

    ``topics`` is the graph's topic table, ``{topic: 'pkg/msg/Type'}`` or ``{topic:
    ('pkg/msg/Type', 'best_effort')}``: under ``--record`` the recorder subscribes to these at
    once, before their publishers exist, so the bag holds them from their first message.
    """

    name: str
    nodes: tuple = field(default_factory=tuple)
    ready: Optional[Callable] = field(default=None, compare=False)
    topics: dict = field(default_factory=dict, compare=False)

    def node_names(self):
        return [n.name for n in self.nodes]

    def selected(self, plant='sim'):
        """The nodes to start: ``plant='none'`` leaves the plant nodes out (``'mock'`` keeps
        them: :func:`node_module` then names the mock of each)."""
        return [n for n in self.nodes if plant != 'none' or not n.plant]


def node_module(name, mock=False):
    """Module path of node ``name`` (from the registry); with ``mock`` the module of its
    mock (``--plant mock``), a LaunchError for a plant that has none."""
    if mock and name in MOCKS:
        return MOCKS[name].split(':')[0]
    if mock and name in PARAMETER_TABLES:          # a plant without a mock
        raise LaunchError(f'--plant mock: {name} has no mock yet; mocks exist for '
                          f'{sorted(MOCKS)}')
    return NODES[name].split(':')[0]


def parameter_table(name):
    """The ``PARAMETERS`` table of node ``name`` (imports its module, or the table's)."""
    module, attr = PARAMETER_TABLES.get(name, f'{node_module(name)}:PARAMETERS').split(':')
    return getattr(importlib.import_module(module), attr)


def config_dir():
    """``config/`` of a source checkout, else ``<prefix>/share/robolab_ros/config``."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', '..', 'config'),
                  os.path.join(sys.prefix, 'share', 'robolab_ros', 'config')]
    for c in candidates:
        if os.path.isdir(c):
            return os.path.normpath(c)
    raise LaunchError(f'no config directory found; looked in {candidates}')


def _read_parameters_file(path):
    """The YAML mapping of a parameters file; LaunchError for a missing or malformed one."""
    if not os.path.isfile(path):
        raise LaunchError(f'config file {path!r} does not exist')
    try:
        with open(path) as f:
            data = yaml.safe_load(f) or {}
    except yaml.YAMLError as exc:
        raise LaunchError(f'config file {path!r} is not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise LaunchError(f'config file {path!r}: top level must map node names to '
                          f'ros__parameters; got {type(data).__name__}')
    return data


def load_config(path):
    """Read a ROS 2 parameters file: ``{node: {ros__parameters: {...}}}`` -> {node: {...}}.

    The launcher's own section (:data:`LAUNCHER_SECTION`) is not a node of the graph and is
    left out: :func:`load_launch_settings` reads it."""
    data = _read_parameters_file(path)
    out = {}
    for node, body in data.items():
        if node == LAUNCHER_SECTION:
            continue
        # as rcl's parser: every value of a node sits under ros__parameters (a section
        # without it would otherwise set nothing and say nothing)
        if not isinstance(body, dict) or set(body) - {'ros__parameters'} or \
                not isinstance(body.get('ros__parameters', {}), dict):
            keys = sorted(body) if isinstance(body, dict) else type(body).__name__
            raise LaunchError(f'config file {path!r}: node {node!r} must hold a '
                              f'ros__parameters mapping and nothing else; got {keys}')
        out[node] = dict(body.get('ros__parameters') or {})
    return out


def parse_set(item):
    """Parse ``NODE.PARAM=VALUE`` (VALUE in YAML: ``1``, ``0.5``, ``true``, ``[1, 2]``)."""
    if '=' not in item or '.' not in item.split('=', 1)[0]:
        raise LaunchError(f'--set {item!r}: expected NODE.PARAM=VALUE')
    key, raw = item.split('=', 1)
    node, param = key.split('.', 1)
    if not node or not param:
        raise LaunchError(f'--set {item!r}: expected NODE.PARAM=VALUE')
    try:
        value = yaml.safe_load(raw) if raw != '' else ''
    except yaml.YAMLError:
        value = raw
    return node, param, value


ALL_NODES = '/**'


def resolve_parameters(graph, config, sets=(), tables=None):
    """Merge ``config`` ({node: {param: value}}) and ``sets`` [(node, param, value)].

    Every node name must belong to ``graph`` and every parameter to the node's table;
    values are coerced and checked. The node name ``/**`` (as in ROS 2 parameter files)
    sets a parameter on every node of the graph that declares it, e.g. one
    ``command_interface`` for plant and controllers; in a file it applies before the
    per-node sections. Returns {node: {param: value}} for all graph nodes.
    """
    names = graph.node_names()
    tables = tables if tables is not None else {n: parameter_table(n) for n in names}
    merged = {n: {} for n in names}
    ordered = sorted(config.items(), key=lambda item: item[0] != ALL_NODES)
    entries = [(n, p, v, 'config') for n, params in ordered for p, v in params.items()]
    entries += [(n, p, v, '--set') for n, p, v in sets]
    for node, param, value, source in entries:
        if param == 'use_sim_time':
            raise LaunchError(f'{source}: use_sim_time is set by the launcher '
                              f'(--use-sim-time), not per node')
        if node == ALL_NODES:
            targets = [n for n in names if param in tables[n]]
            if not targets:
                raise LaunchError(f'{source}: unknown parameter {param!r} for {ALL_NODES}: no '
                                  f'node of graph {graph.name!r} declares it')
        elif node not in merged:
            raise LaunchError(f'{source}: unknown node {node!r} in graph {graph.name!r}; '
                              f'valid nodes: {", ".join(names)}, {ALL_NODES}')
        elif param not in tables[node]:
            raise LaunchError(f'{source}: unknown parameter {param!r} of node {node!r}; '
                              f'valid parameters: {", ".join(sorted(tables[node]))}')
        else:
            targets = [node]
        for target in targets:
            try:
                merged[target][param] = validate(param, tables[target][param], value)
            except ParameterError as exc:
                raise LaunchError(f'{source}: node {target!r}: {exc}') from None
    return merged


def params_file_text(resolved, use_sim_time, without_clock=()):
    """The ROS 2 parameters file handed to the node processes; the nodes named in
    ``without_clock`` get ``use_sim_time: false`` (see :class:`GraphNode`)."""
    doc = {node: {'ros__parameters': dict(params, use_sim_time=bool(use_sim_time)
                                          and node not in without_clock)}
           for node, params in resolved.items()}
    return yaml.safe_dump(doc, sort_keys=False)


# -- the launcher's own settings: respawn ----------------------------------------------------

# The section of a parameters file that holds the launcher's settings: the name of the
# launcher's own ROS node, so the file stays a valid ROS 2 parameters file (rcl reads the
# nested keys as parameters ``joint_controller.respawn`` ... of a node no graph has) and no
# key can collide with a node's parameters.
LAUNCHER_SECTION = 'robolab_launcher'
RESPAWN_DELAY_S = 1.0        # s of wall time from the exit to the restart (ros2 launch: 0)
RESPAWN_MAX = 5              # restarts in a row, each after a run shorter than RESPAWN_STABLE_S
RESPAWN_STABLE_S = 60.0      # s: a run this long resets the count and the delay (a node
# that fails at start can take 10-20 s to import and fail on a loaded 2-core machine)
RESPAWN_DELAY_MAX_S = 30.0   # s: the doubled delay never grows past this
_NODE_KEYS = ('respawn', 'respawn_delay')


@dataclass(frozen=True)
class RespawnPolicy:
    """Which nodes come back after an unexpected exit, and when.

    ``delays`` maps each respawned node to its base delay (s of wall time). A node whose run
    lasted less than ``stable_s`` doubles its delay at each restart in a row (1, 2, 4, 8, 16 s
    from 1 s; at most ``RESPAWN_DELAY_MAX_S``) and after ``max_in_a_row`` such restarts it is
    left dead, so a node that dies at once does not loop forever; a run of ``stable_s`` or
    more starts the count again.
    """

    delays: dict = field(default_factory=dict)
    max_in_a_row: int = RESPAWN_MAX
    stable_s: float = RESPAWN_STABLE_S

    def respawns(self, node):
        return node in self.delays

    def next_delay(self, node, streak):
        """Delay before the restart that follows ``streak`` short runs in a row, or None
        when the node is not respawned or has used up its restarts."""
        if node not in self.delays or streak >= self.max_in_a_row:
            return None
        return min(self.delays[node] * 2 ** streak, max(RESPAWN_DELAY_MAX_S,
                                                         self.delays[node]))


def load_launch_settings(path):
    """The launcher's section of a parameters file (``robolab_launcher: ros__parameters:``),
    ``{}`` when it has none."""
    data = _read_parameters_file(path)
    body = data.get(LAUNCHER_SECTION)
    if body is None:
        return {}
    if not isinstance(body, dict) or set(body) - {'ros__parameters'} or \
            not isinstance(body.get('ros__parameters', {}), dict):
        # rcl refuses the file too ("Cannot have a value before ros__parameters")
        raise LaunchError(f'config file {path!r}: {LAUNCHER_SECTION} must hold a '
                          f'ros__parameters mapping and nothing else; got {body!r}')
    return dict(body.get('ros__parameters') or {})


def _delay(source, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not 0.0 <= float(value) < float('inf'):
        raise LaunchError(f'{source} {value!r}: expected a number of seconds >= 0')
    return float(value)


def respawn_policy(graph, settings, cli_nodes=None, cli_delay=None, started=None):
    """The :class:`RespawnPolicy` of a launch.

    ``settings`` is the launcher's config section: ``respawn_max: N`` and, per node of
    ``graph``, ``NODE: {respawn: true, respawn_delay: S}``. ``cli_nodes`` (``--respawn``) adds
    nodes; ``cli_delay`` (``--respawn-delay``) replaces every respawned node's delay.
    ``started`` are the nodes this launch starts (``--only``/``--without``): a config entry
    for another node is kept for the host that starts it, a ``--respawn`` of one is an error.
    A plant is never respawned (see README "Kill and come back").
    """
    names = graph.node_names()
    plants = {n.name for n in graph.nodes if n.plant}
    started = set(names if started is None else started)
    src = f'config {LAUNCHER_SECTION}'
    delays = {}
    max_in_a_row = RESPAWN_MAX
    for key, value in settings.items():
        if key == 'respawn_max':
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise LaunchError(f'{src}: respawn_max {value!r}: expected an int >= 0')
            max_in_a_row = value
            continue
        if key not in names:
            raise LaunchError(f'{src}: unknown key {key!r}; expected respawn_max or a node of '
                              f'graph {graph.name!r}: {", ".join(names)}')
        if not isinstance(value, dict) or set(value) - set(_NODE_KEYS):
            raise LaunchError(f'{src}: {key}: expected a mapping of {", ".join(_NODE_KEYS)}; '
                              f'got {value!r}')
        on = value.get('respawn', False)
        if not isinstance(on, bool):
            raise LaunchError(f'{src}: {key}.respawn {on!r}: expected true or false')
        delay = _delay(f'{src}: {key}.respawn_delay', value.get('respawn_delay',
                                                                 RESPAWN_DELAY_S))
        if on:
            _check_not_plant(src, key, plants)
            if key in started:
                delays[key] = delay
    for node in cli_nodes or []:
        if node not in names:
            raise LaunchError(f'--respawn {node!r}: not a node of graph {graph.name!r}; its '
                              f'nodes are {", ".join(names)}')
        _check_not_plant('--respawn', node, plants)
        if node not in started:
            raise LaunchError(f'--respawn {node!r}: this launch does not start it '
                              f'(--only/--without); respawn it on the host that does')
        delays.setdefault(node, RESPAWN_DELAY_S)
    if cli_delay is not None:
        delay = _delay('--respawn-delay', cli_delay)
        delays = {n: delay for n in delays}
    return RespawnPolicy(delays=delays, max_in_a_row=max_in_a_row)


def _check_not_plant(source, node, plants):
    if node in plants:
        raise LaunchError(
            f'{source}: {node!r} is a plant and is not respawned: a new plant starts '
            f'simulated time again at 0 with the robot at its initial pose, which the other '
            f'nodes take for stale input; restart the graph instead')
