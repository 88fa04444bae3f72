"""Every runnable node: name -> 'module:function'. setup.py reads this file for its
console_scripts, ``robolab run`` and the launcher use it to start nodes.

Plain data, no imports: setup.py loads it without importing the package.
"""

NODES = {
    'manipulator_plant': 'sim_nodes.manipulator_plant:main',
    'joint_controller': 'robolab_ros.nodes.joint_controller:main',
    'endpoint_controller': 'robolab_ros.nodes.endpoint_controller:main',
    'manipulator_planner': 'robolab_ros.nodes.manipulator_planner:main',
    'trajectory_generator': 'robolab_ros.nodes.trajectory_generator:main',
    'vehicle_plant': 'sim_nodes.vehicle_plant:main',
    'diff_drive_plant': 'sim_nodes.diff_drive_plant:main',
    'vehicle_planner': 'robolab_ros.nodes.vehicle_planner:main',
    'vehicle_lateral_controller': 'robolab_ros.nodes.vehicle_lateral_controller:main',
}

# Where each node's PARAMETERS table lives when not in its own module (plants keep theirs
# apart so the launcher can read them without importing pybullet).
PARAMETER_TABLES = {
    'manipulator_plant': 'sim_nodes.parameters:MANIPULATOR_PLANT',
    'vehicle_plant': 'sim_nodes.parameters:VEHICLE_PLANT',
    'diff_drive_plant': 'sim_nodes.parameters:DIFF_DRIVE_PLANT',
}

# The mock of a plant (``--plant mock``): same node name and parameters, no physics.
MOCKS = {
    'manipulator_plant': 'sim_nodes.mock_plant:main',
    # the same module: the node name the launcher gives it (-r __node:=vehicle_plant) picks
    # the car
    'vehicle_plant': 'sim_nodes.mock_plant:main',
}

# Nodes named by INTERFACES.md whose issues have not landed yet.
PLANNED_NODES = (
)
