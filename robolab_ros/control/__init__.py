"""robolab_ros.control."""
