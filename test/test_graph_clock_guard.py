"""A /clock message that is not a time (negative sec, nanosec >= 1e9) is dropped by every node
of ours on sim time instead of raising inside rclpy's TimeSource callback, which ended the
node (the fuzz of issue 19: the plant, the vehicle nodes and the diff-drive plant died on
``sec = -2**31``). The guard is installed by importing robolab_ros.ros.runtime, as every
node does."""

import os
import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

import robolab_ros.ros.runtime as runtime
from robolab_ros.launch.harness import reserve_domain_id


@pytest.fixture
def context():
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=reserve_domain_id())
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_a_clock_that_is_not_a_time_is_dropped_and_the_node_runs_on(context):
    node = rclpy.create_node('clock_guard_node', context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    src = rclpy.create_node('clock_guard_source', context=context)
    pub = src.create_publisher(Clock, '/clock', 10)
    ex = runtime.make_executor(context)
    ex.add_node(node)

    def send(sec, nanosec, until):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            pub.publish(msg)
            ex.spin_once(timeout_sec=0.02)       # raises here without the guard
            if until():
                return True
        return False

    assert send(5, 0, lambda: node.get_clock().now().nanoseconds == 5_000_000_000)
    t_end = time.monotonic() + 0.5
    send(-2**31, 0, lambda: time.monotonic() > t_end)
    send(7, 2_000_000_000, lambda: time.monotonic() > t_end + 0.3)
    assert node.get_clock().now().nanoseconds == 5_000_000_000   # where it was
    assert send(6, 500, lambda: node.get_clock().now().nanoseconds == 6_000_000_500)
    node.destroy_node()
    src.destroy_node()
