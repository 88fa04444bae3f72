"""robolab_ros.manipulator."""
