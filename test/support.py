"""Helpers for graph tests: isolated DDS domains and process handling.

Every graph test runs on its own ``ROS_DOMAIN_ID`` (reserved by a file lock, so parallel
test processes never share one) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
(:func:`robolab_ros.launch.harness.graph_env`); launcher runs and monitors are the
harness's ``Launched`` and ``Monitor``. Processes
are started in their own process group and stopped by that group, never by name.
"""

import os
import time

from robolab_ros.launch.domains import DOMAIN_RANGE, reserve_domain_id  # noqa: F401
from robolab_ros.launch.harness import start_process as start  # noqa: F401
from robolab_ros.launch.harness import stop_process as stop  # noqa: F401


def group_alive(pgid):
    """True while any process of process group ``pgid`` is alive."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def wait_for(pred, timeout, interval=0.05):
    """Poll ``pred()`` until truthy or ``timeout`` seconds pass; return its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = pred()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)
