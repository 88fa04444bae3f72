"""robolab_ros: the robotics-control course (L1-L10) as a ROS 2 Jazzy Python package.

The core (everything outside ``nodes/``, ``launch/``, ``bag/`` and ``cli.py``) is pure
numpy / scipy / pinocchio and never imports rclpy or pybullet.
"""

__version__ = '0.1.0'
