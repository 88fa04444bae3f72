"""The DDS set-up every process of a graph gets: the project's Fast DDS participant profile.

``robolab launch`` (every node and the recorder), ``robolab run`` and ``robolab bag`` point
the profiles-file variables at ``config/fastdds_discovery.xml`` unless the user has set their
own profiles file: then theirs wins.

Two names: Fast DDS 2.14, the one Jazzy's rmw_fastrtps (and the PyPI wheels) use, reads only
``FASTRTPS_DEFAULT_PROFILES_FILE``; ``FASTDDS_DEFAULT_PROFILES_FILE`` is the Fast DDS 3 name
(ROS 2 Kilted on), which 2.14 ignores. Both are set to the project's profile. A user's file
under either name is used under both, so a ``FASTDDS_DEFAULT_PROFILES_FILE`` set for Fast DDS 3
is not silently ignored here.

No rclpy here: Fast DDS reads the variable when the first participant of a process is created
(rclpy's first node), so :func:`apply_profile` must run before that, and setting it in a
child's environment is enough for a subprocess.
"""

import os
import sys

PROFILE_ENV = 'FASTDDS_DEFAULT_PROFILES_FILE'  # Fast DDS 3
LEGACY_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x: what Jazzy reads
PROFILE_ENV_VARS = (LEGACY_PROFILE_ENV, PROFILE_ENV)
PROFILE_NAME = 'fastdds_discovery.xml'


def profile_path():
    """Path of the project's profile: ``config/`` of a source checkout, else the install's
    ``<prefix>/share/robolab_ros/config``; None when neither has it."""
    here = os.path.dirname(os.path.abspath(__file__))
    for d in (os.path.join(here, '..', 'config'),
              os.path.join(sys.prefix, 'share', 'robolab_ros', 'config')):
        path = os.path.normpath(os.path.join(d, PROFILE_NAME))
        if os.path.isfile(path):
            return path
    return None


def user_profile(env=None):
    """The profiles file the user chose (``FASTDDS_`` or ``FASTRTPS_DEFAULT_PROFILES_FILE``),
    or None."""
    env = os.environ if env is None else env
    for name in PROFILE_ENV_VARS:
        if env.get(name):
            return env[name]
    return None


def set_profile(env, path):
    """Make ``path`` the profiles file of ``env`` under both variable names."""
    for name in PROFILE_ENV_VARS:
        env[name] = str(path)
    return env


def apply_profile(env=None):
    """Point ``env`` (default ``os.environ``) at the project's profile unless the user set one.

    Returns ``env`` (changed in place), so ``apply_profile(dict(os.environ))`` builds a
    child's environment.
    """
    env = os.environ if env is None else env
    path = user_profile(env) or profile_path()
    if path is not None:
        set_profile(env, path)
    return env
