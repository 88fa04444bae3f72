"""Helpers for graph tests: isolated DDS domains and process handling.

Every graph test runs on its own ``ROS_DOMAIN_ID`` (reserved by a file lock, so parallel
test processes never share one) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. Processes
are started in their own process group and stopped by that group, never by name.
"""

import os
import signal
import subprocess
import sys
import time

from robolab_ros.launch.domains import DOMAIN_RANGE, reserve_domain_id  # noqa: F401


def ros_env(domain_id, **extra):
    """The environment for a node process of an isolated test graph."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               OPENBLAS_NUM_THREADS='1', PYTHONUNBUFFERED='1')
    env.update({k: str(v) for k, v in extra.items()})
    return env


def start(args, env, **kw):
    """Start ``args`` (a list; ``python`` means this interpreter) in a new process group."""
    if args[0] == 'python':
        args = [sys.executable] + list(args[1:])
    return subprocess.Popen(args, env=env, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, **kw)


def stop(proc, timeout=5.0):
    """Stop a process group started by :func:`start`: SIGINT, then SIGTERM, then SIGKILL.

    Returns (returncode, output)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            continue
    out = proc.stdout.read() if proc.stdout else ''
    return proc.returncode, out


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
