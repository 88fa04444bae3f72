"""Every runnable node: name -> 'module:function'. setup.py reads this file for its
console_scripts, ``robolab run`` and the launcher use it to start nodes.

Plain data, no imports: setup.py loads it without importing the package.
"""

NODES = {
    'manipulator_plant': 'sim_nodes.manipulator_plant:main',
    'joint_controller': 'robolab_ros.nodes.joint_controller:main',
}

# Where each node's PARAMETERS table lives when not in its own module (plants keep theirs
# apart so the launcher can read them without importing pybullet).
PARAMETER_TABLES = {
    'manipulator_plant': 'sim_nodes.parameters:MANIPULATOR_PLANT',
}

# Nodes named by INTERFACES.md whose issues have not landed yet.
PLANNED_NODES = (
    'vehicle_plant', 'diff_drive_plant', 'manipulator_planner', 'vehicle_planner',
    'trajectory_generator', 'endpoint_controller', 'vehicle_lateral_controller',
)
