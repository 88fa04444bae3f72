"""Default topic names of the interface contract (shared/INTERFACES.md), in one place."""

CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
JOINT_STATES = '/joint_states'
GOAL_JOINTS = '/goal_joints'
GOAL_POSE = '/goal_pose'
# via points (issue 14; INTERFACES.md names no topic for them): several joint waypoints, or
# several poses, passed without stopping
GOAL_JOINT_PATH = '/goal_joint_path'
GOAL_POSE_PATH = '/goal_pose_path'

# forward_command_controller topics, by command interface
COMMAND_TOPICS = {
    'position': '/forward_position_controller/commands',
    'velocity': '/forward_velocity_controller/commands',
    'effort': '/forward_effort_controller/commands',
}

# wrist force/torque sensor (plant -> endpoint controller); a push on the endpoint (sim only)
FORCE_TORQUE = '/force_torque_sensor_broadcaster/wrench'
EXTERNAL_WRENCH = '/external_wrench'

# endpoint controller
ENDPOINT_POSE = '/endpoint_controller/pose'
ENDPOINT_REFERENCE = '/endpoint_controller/reference'
ENDPOINT_WRENCH = '/endpoint_controller/wrench'
WRENCH_REFERENCE = '/endpoint_controller/wrench_reference'

# vehicle graph (INTERFACES.md "Vehicle")
ODOM = '/odom'
VEHICLE_JOINT_STATES = '/vehicle/joint_states'
BICYCLE_REFERENCE = '/bicycle_steering_controller/reference'
DIFF_DRIVE_CMD_VEL = '/diff_drive_controller/cmd_vel'
GROUND_TRUTH_ODOM = '/ground_truth/odom'
ROUTE = '/route'
PLAN = '/plan'
LEAD_VEHICLE = '/lead_vehicle'
LANE_VISIBLE = '/lane_visible'
LATERAL_DIAGNOSTICS = '/vehicle_lateral_controller/diagnostics'
LATERAL_MODE = '/vehicle_lateral_controller/mode'

# trajectories: generator -> controllers, planner -> generator (README)
JOINT_TRAJECTORY = '/joint_trajectory_controller/joint_trajectory'
ENDPOINT_TRAJECTORY = '/endpoint_controller/trajectory'
PLANNER_JOINT_PATH = '/manipulator_planner/joint_path'
PLANNER_CARTESIAN_PATH = '/manipulator_planner/cartesian_path'
PLANNER_JOINT_VIA_PATH = '/manipulator_planner/joint_via_path'
