"""Bags: record, replay and inspect rosbag2 bags (MCAP default, sqlite3) on rclpy + rosbags.

There is no rosbag2 on PyPI, so the bag tools are built from rclpy (raw subscriptions and
publishers) and ``rosbags`` (rosbag2 reading and writing), and write bags a full ROS 2 Jazzy
install accepts (metadata version 9, Jazzy's QoS format, Jazzy's file naming).

- :mod:`~robolab_ros.bag.recorder` -- ``record``: raw subscriptions, ``--all`` discovery,
  QoS adapted to the publishers, SIGINT/SIGTERM close the bag cleanly; its rclpy node is
  :class:`~robolab_ros.bag.recorder_node.RecorderNode`.
- :mod:`~robolab_ros.bag.player` -- ``play``: recorded timing scaled by ``--rate``, recorded
  QoS (transient local stays latched), ``/clock``, remapping, waits for subscribers.
- :mod:`~robolab_ros.bag.info` -- ``info``: like ``ros2 bag info``.
- :mod:`~robolab_ros.bag.storage` -- the splitting writer and a checked reader; the open
  file is flushed every 0.5 s (:mod:`~robolab_ros.bag.flushing`), so a killed recorder loses
  at most that.
- :mod:`~robolab_ros.bag.reindex` -- ``reindex``: metadata.yaml and an unfinished MCAP file's
  index rebuilt from the storage files (as ``ros2 bag reindex``), and the check of the storage
  files ``info`` and ``play`` run first (a cut or damaged file is one error).
- :mod:`~robolab_ros.bag.qos`, :mod:`~robolab_ros.bag.catalog` -- QoS rules, message types.
- :mod:`~robolab_ros.bag.cli` -- ``main(argv) -> int`` behind ``robolab bag …`` and
  ``python -m robolab_ros.bag …``.

Only the recorder and player import rclpy, and only when they run.
"""

from robolab_ros.bag.errors import BagError

__all__ = ['BagError']
