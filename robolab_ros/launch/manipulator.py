"""The manipulator graph: PyBullet iiwa plant, planner, trajectory generator, joint controller.

Copy this file to make your own graph: list the nodes, mark the plant, and run it
(``python my_graph.py --duration 5``) or through ``robolab launch manipulator``.
Parameters come from ``config/manipulator.yaml`` (or ``--config``) and ``--set``.
"""

import sys

from robolab_ros.launch.graph import Graph, GraphNode
from robolab_ros.launch.launcher import launch_main


def ready(params):
    """The nodes that subscribe to /joint_states from the start: the controller that
    commands the plant (the planner and the trajectory generator subscribe only while a goal
    needs the state; in joint mode the endpoint controller only while its pose has a
    subscriber)."""
    joint = params.get('joint_controller', {}).get('mode', 'joint') == 'joint'
    return ['joint_controller' if joint else 'endpoint_controller']


# what `--record` subscribes to before the nodes start (INTERFACES.md "Manipulator")
TOPICS = {
    '/clock': ('rosgraph_msgs/msg/Clock', 'best_effort'),
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/forward_velocity_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/forward_effort_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/force_torque_sensor_broadcaster/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/joint_trajectory_controller/joint_trajectory': 'trajectory_msgs/msg/JointTrajectory',
    '/endpoint_controller/trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/endpoint_controller/pose': 'geometry_msgs/msg/PoseStamped',
    '/goal_pose': 'geometry_msgs/msg/PoseStamped',
    '/goal_joints': 'sensor_msgs/msg/JointState',
    '/goal_joint_path': 'trajectory_msgs/msg/JointTrajectory',
    '/goal_pose_path': 'nav_msgs/msg/Path',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}

GRAPH = Graph('manipulator', ready=ready, topics=TOPICS, nodes=(
    GraphNode('manipulator_plant', plant=True),
    # these take their time from the stamps of /joint_states and the goals: no /clock
    GraphNode('manipulator_planner', clock=False),
    GraphNode('trajectory_generator', clock=False),
    GraphNode('joint_controller', clock=False),
    GraphNode('endpoint_controller', clock=False),
))


def main(argv=None):
    return launch_main(GRAPH, argv)


if __name__ == '__main__':
    sys.exit(main())
