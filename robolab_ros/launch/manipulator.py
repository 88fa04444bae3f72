"""The manipulator graph: PyBullet iiwa plant, planner, trajectory generator, joint controller.

Copy this file to make your own graph: list the nodes, mark the plant, and run it
(``python my_graph.py --duration 5``) or through ``robolab launch manipulator``.
Parameters come from ``config/manipulator.yaml`` (or ``--config``) and ``--set``.
"""

import sys

from robolab_ros.launch.graph import Graph, GraphNode
from robolab_ros.launch.launcher import launch_main

GRAPH = Graph('manipulator', nodes=(
    GraphNode('manipulator_plant', plant=True),
    GraphNode('manipulator_planner'),
    GraphNode('trajectory_generator'),
    GraphNode('joint_controller'),
    GraphNode('endpoint_controller'),
))


def main(argv=None):
    return launch_main(GRAPH, argv)


if __name__ == '__main__':
    sys.exit(main())
