"""What ``robolab view`` shows, apart from ROS: the arm's link transforms, the robot
description it serves to Foxglove, and the Foxglove layouts of the graphs.

No rclpy here (the ROS side is :mod:`robolab_ros.ros.view`); foxglove-sdk's message types
and pinocchio (through :class:`robolab_ros.manipulator.model.RobotModel`) are all it needs.
"""
