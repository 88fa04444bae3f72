"""The two processes of ``robolab doctor``'s discovery check.

``python -m robolab_ros.ros.introspection.doctor_probe pub TOPIC LIFETIME`` publishes a
std_msgs/String on TOPIC every 10 ms for at most LIFETIME s; ``... sub TOPIC TIMEOUT``
prints one JSON line: seconds from creating its participant to the publisher matched and to
the first message, or ``null`` when nothing came within TIMEOUT s. Both get the DDS profile
the project's processes get (``dds.py``), on the environment's domain and discovery range.

``... security`` tries to create one node with DDS Security (SROS2) switched on, as the
environment gives it (``doctor.check_security`` sets ``ROS_SECURITY_ENABLE=true``,
``ROS_SECURITY_STRATEGY=Enforce`` and an empty keystore), and prints one JSON line:
``{"created": bool, "error": str}`` -- the node was created, or the error rcl raised.
"""

import json
import sys
import time

from robolab_ros.dds import apply_profile


def security():
    """Create one node under the environment's ROS_SECURITY_* settings; print the outcome."""
    import rclpy

    result = {'created': False, 'error': ''}
    try:
        rclpy.init()
        node = rclpy.create_node('_robolab_doctor_security', enable_rosout=False,
                                 start_parameter_services=False)
        result['created'] = True
        node.destroy_node()
    except Exception as exc:  # noqa: BLE001 - the error is the finding
        result['error'] = str(exc)
    finally:
        rclpy.try_shutdown()
    print(json.dumps(result), flush=True)
    return 0


def main(argv):
    if argv[:1] == ['security']:
        return security()
    role, topic, limit = argv[0], argv[1], float(argv[2])
    apply_profile()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    t0 = time.monotonic()
    rclpy.init()
    node = rclpy.create_node(f'_robolab_doctor_{role}', enable_rosout=False,
                             start_parameter_services=False)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    result = {'matched_s': None, 'first_message_s': None}
    try:
        if role == 'pub':
            pub = node.create_publisher(String, topic, 10)
            node.create_timer(0.01, lambda: pub.publish(String(data='robolab doctor')))
            while time.monotonic() - t0 < limit:
                executor.spin_once(timeout_sec=0.05)
            return 0

        def got(_msg):
            if result['first_message_s'] is None:
                result['first_message_s'] = round(time.monotonic() - t0, 3)
        sub = node.create_subscription(String, topic, got, 10)
        while result['first_message_s'] is None and time.monotonic() - t0 < limit:
            executor.spin_once(timeout_sec=0.01)
            if result['matched_s'] is None and sub.get_publisher_count() > 0:
                result['matched_s'] = round(time.monotonic() - t0, 3)
        print(json.dumps(result), flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
