"""robolab_ros.trajectories."""
