"""Pick a ROS domain id no other process on this machine is using (file locks in /tmp).

The demo and the tests run each graph on its own domain, so graphs never see each other.
"""

import fcntl
import os

_held = {}
DOMAIN_RANGE = range(20, 200)


def reserve_domain_id():
    """Return a free ROS domain id; it stays reserved until this process exits."""
    for d in DOMAIN_RANGE:
        if d in _held:
            continue
        fd = os.open(f'/tmp/robolab_ros_domain_{d}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held[d] = fd
        return d
    raise RuntimeError(f'no free ROS domain id in {DOMAIN_RANGE}')
