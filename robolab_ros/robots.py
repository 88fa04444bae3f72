"""Where the robot description files live, and the default robots' names.

pybullet_data (shipped with the pybullet package) holds the iiwa, racecar and husky URDFs;
it is a plain data directory, located here without importing pybullet.
"""

import importlib.util
import os

from robolab_ros.errors import InputError

IIWA_JOINTS = tuple(f'lbr_iiwa_joint_{i}' for i in range(1, 8))
IIWA_BASE_FRAME = 'lbr_iiwa_link_0'
IIWA_TIP_FRAME = 'lbr_iiwa_link_7'
# the pose the demo, the tests and config/manipulator.yaml start from (rad, IIWA_JOINTS order)
IIWA_READY = (0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0)
# the ready pose with the flange pointing straight down (joint 6 turned to 1.2416 rad)
IIWA_TOOL_DOWN = (0.0, 0.6, 0.0, -1.3, 0.0, 1.2416, 0.0)
# |q_i| limits (rad, IIWA_JOINTS order), from the URDF's <limit> tags
IIWA_JOINT_LIMITS = (2.96705972839, 2.09439510239, 2.96705972839, 2.09439510239, 2.96705972839,
                     2.09439510239, 3.05432619099)
PLANAR_2DOF_JOINTS = ('joint_1', 'joint_2')

_HERE = os.path.dirname(os.path.abspath(__file__))


def pybullet_data_path():
    """Directory of the ``pybullet_data`` package (URDFs of iiwa, racecar, husky, plane)."""
    spec = importlib.util.find_spec('pybullet_data')
    if spec is None or not spec.submodule_search_locations:
        raise InputError('pybullet_data is not installed; install the pinned requirements')
    return list(spec.submodule_search_locations)[0]


def iiwa_urdf_path():
    """pybullet_data's ``kuka_iiwa/model.urdf``: the default 7-DoF manipulator."""
    return os.path.join(pybullet_data_path(), 'kuka_iiwa', 'model.urdf')


def planar_2dof_urdf_path():
    """The notes' planar 2-DoF point-mass arm (L4, L6), shipped with this package."""
    return os.path.join(_HERE, 'manipulator', 'urdf', 'planar_2dof.urdf')


def resolve_urdf(name_or_path):
    """Map ``'iiwa'`` / ``'planar_2dof'`` or a file path to an existing URDF path."""
    named = {'iiwa': iiwa_urdf_path, 'planar_2dof': planar_2dof_urdf_path}
    path = named[name_or_path]() if name_or_path in named else name_or_path
    if not os.path.isfile(path):
        raise InputError(f'robot_description {name_or_path!r}: no such URDF file {path!r}; '
                         f'use one of {sorted(named)} or a path')
    return path
