"""The vehicle graph: PyBullet racecar plant + path planner + lateral controller (L9, L10).

``vehicle_planner`` publishes ``/plan`` (a preset scenario from ``config/vehicle.yaml`` or the
spline through a ``/route``), ``vehicle_lateral_controller`` steers the racecar along it and
stops at its end, ``vehicle_plant`` (the only sim stand-in: ``--plant none`` leaves it out)
drives the car and simulates a lead vehicle. Copy this file to make your own graph; run it
with ``python vehicle.py --duration 10`` or ``robolab launch vehicle``.
"""

import sys

from robolab_ros.launch.graph import Graph, GraphNode
from robolab_ros.launch.launcher import launch_main

GRAPH = Graph('vehicle', nodes=(
    GraphNode('vehicle_plant', plant=True),
    GraphNode('vehicle_planner'),
    GraphNode('vehicle_lateral_controller'),
))


def main(argv=None):
    return launch_main(GRAPH, argv)


if __name__ == '__main__':
    sys.exit(main())
