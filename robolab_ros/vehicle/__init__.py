"""robolab_ros.vehicle."""
