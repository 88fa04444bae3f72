"""Pieces every PyBullet plant shares: a client-bound pybullet, and the plant's spin."""

import pybullet

from robolab_ros.ros.runtime import make_executor, running


class Bound:
    """pybullet functions bound to one physics client (``Bound(client).stepSimulation()``)."""

    def __init__(self, client):
        self.client = client

    def __getattr__(self, name):
        fn = getattr(pybullet, name)
        return lambda *a, **kw: fn(*a, physicsClientId=self.client, **kw)


def spin_plant(node, executor_type=None):
    """``run_node``'s spin for a plant: its own stepping loop ``node.loop(executor)``, with
    the project's executor or ``executor_type(context=...)``."""
    executor = make_executor(node.context) if executor_type is None else \
        executor_type(context=node.context)
    executor.add_node(node)
    try:
        node.loop(executor)
    except Exception:
        if running(node.context):
            raise
        # a wait interrupted by shutdown (Ctrl-C / SIGTERM) is not an error
