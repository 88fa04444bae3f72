"""robolab_ros.nodes."""
