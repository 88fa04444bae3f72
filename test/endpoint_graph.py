"""The endpoint-control part of the manipulator graph (plant + endpoint_controller), run by
the project's launcher, for test/test_graph_endpoint.py.

``python test/endpoint_graph.py --config FILE --domain-id N --set ...`` accepts every
``robolab launch`` option. :func:`write_config` writes the shipped config/manipulator.yaml
reduced to these two nodes (the launcher rejects sections of nodes a graph lacks).
"""

import os
import sys

import yaml

from robolab_ros.launch.graph import Graph, GraphNode, config_dir
from robolab_ros.launch.launcher import launch_main

GRAPH = Graph('manipulator', ready=lambda params: ['endpoint_controller'], nodes=(
    GraphNode('manipulator_plant', plant=True),
    GraphNode('endpoint_controller'),
))


def write_config(path):
    with open(os.path.join(config_dir(), 'manipulator.yaml')) as f:
        doc = yaml.safe_load(f)
    keep = {k: v for k, v in doc.items() if k in ('/**', *GRAPH.node_names())}
    with open(path, 'w') as f:
        yaml.safe_dump(keep, f)
    return path


if __name__ == '__main__':
    sys.exit(launch_main(GRAPH, sys.argv[1:]))
