"""The robot description ``robolab view`` serves, and the meshes it names.

Foxglove's 3D panel reads a URDF from a topic (``/robot_description``, std_msgs/String, as
robot_state_publisher publishes it) and fetches each mesh it names from the server it is
connected to when the name is a ``package://`` URI. pybullet_data's URDFs name their meshes
relative to the URDF file (``meshes/link_0.obj``), which a client cannot resolve, so
:func:`robot_description` rewrites them to ``package://PKG/meshes/link_0.obj`` with PKG the
URDF's directory name, and :class:`MeshAssets` answers those URIs with the files' bytes --
only files inside that directory.
"""

import os
import xml.etree.ElementTree as ET
from urllib.parse import unquote, urlparse

from robolab_ros.errors import InputError


def _relative(filename):
    return '://' not in filename and not os.path.isabs(filename)


def robot_description(urdf_path):
    """``(text, package)``: the URDF at ``urdf_path`` with relative mesh file names made
    ``package://PACKAGE/...`` URIs, PACKAGE the name of the URDF's directory.

    Examples
    --------
    >>> from robolab_ros.robots import iiwa_urdf_path
    >>> text, package = robot_description(iiwa_urdf_path())
    >>> package, 'filename="package://kuka_iiwa/meshes/link_0.obj"' in text
    ('kuka_iiwa', True)
    """
    try:
        tree = ET.parse(urdf_path)
    except (ET.ParseError, OSError) as exc:
        raise InputError(f'robot description {urdf_path!r} is not a readable URDF: {exc}') \
            from None
    package = os.path.basename(os.path.dirname(os.path.abspath(urdf_path)))
    for mesh in tree.getroot().iter('mesh'):
        name = mesh.get('filename', '')
        if name and _relative(name):
            mesh.set('filename', f'package://{package}/{name.replace(os.sep, "/")}')
    return ET.tostring(tree.getroot(), encoding='unicode'), package


class MeshAssets:
    """foxglove-sdk's asset handler: ``package://PACKAGE/path`` -> that file's bytes, for
    files inside ``root`` (the URDF's directory) only; anything else -> None (not found).

    Examples
    --------
    >>> from robolab_ros.robots import iiwa_urdf_path
    >>> assets = MeshAssets(os.path.dirname(iiwa_urdf_path()), 'kuka_iiwa')
    >>> assets('package://kuka_iiwa/meshes/link_0.obj')[:1] in (b'#', b'v', b'm', b'o')
    True
    >>> assets('package://kuka_iiwa/../../../etc/passwd') is None
    True
    """

    def __init__(self, root, package):
        self.root = os.path.realpath(root)
        self.package = package

    def __call__(self, uri):
        parsed = urlparse(uri)
        if parsed.scheme != 'package' or parsed.netloc != self.package:
            return None
        path = os.path.realpath(os.path.join(self.root, unquote(parsed.path).lstrip('/')))
        if os.path.commonpath([path, self.root]) != self.root or not os.path.isfile(path):
            return None
        with open(path, 'rb') as f:
            return f.read()
