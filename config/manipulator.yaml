# Parameters of the manipulator graph (a ROS 2 parameters file). Every parameter a node
# declares is listed in its PARAMETERS table; `robolab launch manipulator --set NODE.PARAM=V`
# overrides one. `/**` sets a parameter on every node that declares it (ROS 2 file syntax):
# plant and controllers share one command_interface (`--set /**.command_interface=effort`).
/**:
  ros__parameters:
    command_interface: position

manipulator_plant:
  ros__parameters:
    robot_description: iiwa
    joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
             lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    initial_positions: [0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0]
    time_step: 0.001
    publish_rate: 500.0
    real_time_factor: 1.0
    command_timeout: 0.5

joint_controller:
  ros__parameters:
    robot_description: iiwa
    joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
             lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    max_velocity: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
