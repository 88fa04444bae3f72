"""The diff-drive graph: the PyBullet husky behind ``/diff_drive_controller/cmd_vel``.

Only the plant: drive it from any node (or ``ros2 topic pub``) with TwistStamped commands and
compare ``/odom`` (wheel encoders, (9.19)) with ``/ground_truth/odom``. Parameters from
``config/diff_drive.yaml``.
"""

import sys

from robolab_ros.launch.graph import Graph, GraphNode
from robolab_ros.launch.launcher import launch_main

GRAPH = Graph('diff_drive', nodes=(
    GraphNode('diff_drive_plant', plant=True),
))


def main(argv=None):
    return launch_main(GRAPH, argv)


if __name__ == '__main__':
    sys.exit(main())
