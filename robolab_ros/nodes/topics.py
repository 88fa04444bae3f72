"""Default topic names of the interface contract (shared/INTERFACES.md), in one place."""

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
