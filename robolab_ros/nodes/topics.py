"""Default topic names of the interface contract (shared/INTERFACES.md), in one place."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# The planner -> generator paths (our own topics) are sent once per goal, and "has a
# subscriber" is no proof that the generator listens (a bag recorder counts too), so they
# are latched: reliable, transient local, depth 1 -- a generator that matches late still
# gets the latest path. (The trajectory topics stay volatile, as INTERFACES.md has them: a
# transient-local subscriber would be incompatible with a volatile publisher.)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

CLOCK = '/clock'
JOINT_STATES = '/joint_states'
GOAL_JOINTS = '/goal_joints'
GOAL_POSE = '/goal_pose'

# forward_command_controller topics, by command interface
COMMAND_TOPICS = {
    'position': '/forward_position_controller/commands',
    'velocity': '/forward_velocity_controller/commands',
    'effort': '/forward_effort_controller/commands',
}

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

# trajectories (issue 5): generator -> controllers, planner -> generator (README)
JOINT_TRAJECTORY = '/joint_trajectory_controller/joint_trajectory'
ENDPOINT_TRAJECTORY = '/endpoint_controller/trajectory'
PLANNER_JOINT_PATH = '/manipulator_planner/joint_path'
PLANNER_CARTESIAN_PATH = '/manipulator_planner/cartesian_path'
