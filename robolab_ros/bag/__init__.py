"""robolab_ros.bag."""
