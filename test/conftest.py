"""Shared fixtures and markers of the suite.

- ``iiwa`` / ``arm2``: the robot models most core tests use (pinocchio, built once).
- ``graph`` marker: every test of a module that starts real processes (DDS participants,
  PyBullet plants, the launcher, bag tools) is marked ``graph``; ``make test-fast`` runs the
  others (``-m 'not graph'``), ``make test`` runs everything.
"""

import pytest

# modules whose tests start real processes over DDS
GRAPH_MODULES = ('test_graph_endpoint', 'test_graph_manipulator', 'test_graph_trajectory',
                 'test_graph_vehicle', 'test_launcher', 'test_launcher_signals',
                 'test_replay_regression', 'test_bag', 'test_discovery',
                 'test_cli_introspection')


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.stem in GRAPH_MODULES or item.path.stem.startswith('test_graph_'):
            item.add_marker(pytest.mark.graph)


@pytest.fixture(scope='session')
def iiwa():
    """The 7-DoF iiwa of pybullet_data, endpoint at lbr_iiwa_link_7, joints in URDF order."""
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, iiwa_urdf_path
    return RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME, joint_names=IIWA_JOINTS)


@pytest.fixture(scope='session')
def arm2():
    """The notes' planar 2-DoF arm (L4, L6), endpoint at 'tip'."""
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import planar_2dof_urdf_path
    return RobotModel.from_urdf(planar_2dof_urdf_path(), 'tip')
