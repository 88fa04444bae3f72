"""``robolab topic | node | param | doctor``: the ros2cli verbs (ros2cli is not installable
from PyPI) and a set-up check. ROS glue: these modules import rclpy (lazily), so they stay out
of the core packages."""
