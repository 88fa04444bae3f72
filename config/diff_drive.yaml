# Parameters of the diff_drive graph (a ROS 2 parameters file): the PyBullet husky.
diff_drive_plant:
  ros__parameters:
    robot_description: husky
    wheel_radius: 0.17775
    wheel_separation: 0.5708
    lateral_friction_ratio: 0.1
    initial_pose: [0.0, 0.0, 0.0]
    time_step: 0.002
    odom_rate: 100.0
    real_time_factor: 1.0
    command_timeout: 0.5
    max_speed: 1.0         # m/s, linear.x beyond it is clipped (the husky's top speed)
    max_yaw_rate: 2.0      # rad/s, angular.z beyond it is clipped
