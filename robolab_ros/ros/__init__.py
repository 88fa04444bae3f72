"""Everything that touches ROS messages but is not a node: topic names, QoS profiles,
diagnostics. The executables themselves live in :mod:`robolab_ros.nodes`."""
