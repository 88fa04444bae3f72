"""``robolab``: the one command-line entry point, like ``ros2``.

    robolab launch GRAPH [options]   start a graph (see ``robolab launch GRAPH --help``)
    robolab run NODE [--ros-args …]  run one node
    robolab bag record|play|info|reindex …   rosbag2 tools
    robolab report BAG [-o DIR]      an HTML page of plots of a recorded run
    robolab plot KIND …              control-design plots (step, bode, nyquist, ...)
    robolab topic|node|param …       the ros2cli verbs (``robolab topic echo /joint_states``)
    robolab doctor                   check the set-up and say what to fix
    robolab view [GRAPH] [TOPIC …]   a live Foxglove WebSocket bridge (port 8765)
    robolab tune zn --sim|--bag BAG --joint NAME   Ziegler-Nichols gains from a joint step
    robolab check-driver GRAPH       check what serves the plant's topics against the contract

Argument errors, unknown graphs, nodes or parameters exit with code 2 and one line naming
the bad value and listing the valid ones.
"""

import importlib
import os
import sys

from robolab_ros.dds import apply_profile, clean_shared_memory
from robolab_ros.launch import GRAPHS
from robolab_ros.nodes.registry import NODES, PLANNED_NODES

USAGE = ('usage: robolab {launch GRAPH|run NODE|bag record|play|info|reindex|topic|node|param|'
         'doctor} ...\n'
         f'  graphs: {", ".join(GRAPHS)}\n'
         f'  nodes: {", ".join(NODES)}')
USAGE += ('\n  plots: robolab report BAG [-o DIR], '
          'robolab plot step|bode|nyquist|pzmap|profile|yaw-rate ...')
USAGE += '\n  live view: robolab view [GRAPH] [TOPIC ...] [--port 8765]'
USAGE += '\n  tuning: robolab tune zn --sim|--bag BAG --joint NAME [--params-out FILE]'
USAGE += '\n  drivers: robolab check-driver GRAPH [--allow-motion] [--json]'


def _error(msg):
    print(f'robolab: error: {msg}', file=sys.stderr)
    return 2


def launch(argv):
    if not argv or argv[0].startswith('-'):
        return _error(f'launch needs a GRAPH; valid graphs: {", ".join(GRAPHS)}')
    graph, rest = argv[0], argv[1:]
    if graph not in GRAPHS:
        return _error(f'unknown graph {graph!r}; valid graphs: {", ".join(GRAPHS)}')
    return importlib.import_module(f'robolab_ros.launch.{graph}').main(rest)


def run(argv):
    if not argv or argv[0].startswith('-'):
        return _error(f'run needs a NODE; valid nodes: {", ".join(NODES)}')
    name, rest = argv[0], argv[1:]
    if name not in NODES:
        extra = ' (not implemented yet)' if name in PLANNED_NODES else ''
        return _error(f'unknown node {name!r}{extra}; valid nodes: {", ".join(NODES)}')
    module, func = NODES[name].split(':')
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # before numpy loads (DESIGN.md)
    apply_profile()  # the fast-discovery Fast DDS profile, before the node's participant
    sys.argv = [name] + rest
    return getattr(importlib.import_module(module), func)()


def bag(argv):
    try:
        cli = importlib.import_module('robolab_ros.bag.cli')
    except ImportError:
        return _error('bag tools are not installed in this build')
    return cli.main(argv)


def report(argv):
    return importlib.import_module('robolab_ros.report.cli').main(argv)


def plot(argv):
    return importlib.import_module('robolab_ros.plotting.cli').main(argv)


def view(argv):
    return importlib.import_module('robolab_ros.ros.view').main(argv)


def check_driver(argv):
    return importlib.import_module('robolab_ros.ros.check_driver').main(argv)


def tune(argv):
    return importlib.import_module('robolab_ros.control.tune').main(argv)


def _introspection(name):
    def command(argv):
        return getattr(importlib.import_module('robolab_ros.ros.introspection.cli'),
                       f'{name}_main')(argv)
    return command


COMMANDS = {'launch': launch, 'run': run, 'bag': bag}
COMMANDS.update({name: _introspection(name) for name in ('topic', 'node', 'param', 'doctor')})


def doctor(argv):
    if not {'-h', '--help'} & set(argv):  # zombie Fast DDS files of killed processes (dds.py)
        removed = clean_shared_memory()
        print(f'OK    /dev/shm: removed {len(removed)} zombie Fast DDS files', flush=True)
    return _introspection('doctor')(argv)


COMMANDS['doctor'] = doctor
COMMANDS.update(report=report, plot=plot, view=view, tune=tune)
COMMANDS['check-driver'] = check_driver


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ('-h', '--help'):
        print(USAGE)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd not in COMMANDS:
        return _error(f'unknown command {cmd!r}; valid commands: {", ".join(COMMANDS)}')
    code = COMMANDS[cmd](rest)
    return code if isinstance(code, int) else 0


if __name__ == '__main__':
    sys.exit(main())
