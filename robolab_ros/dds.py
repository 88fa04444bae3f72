"""The DDS set-up every process of a graph gets: the project's Fast DDS participant profile.

``robolab launch`` (every node and the recorder), ``robolab run`` and ``robolab bag`` point
the profiles-file variables at ``config/fastdds_discovery.xml`` unless the user has set their
own profiles file: then theirs wins.

Two names: Fast DDS 2.14, the one Jazzy's rmw_fastrtps (and the PyPI wheels) use, reads only
``FASTRTPS_DEFAULT_PROFILES_FILE``; ``FASTDDS_DEFAULT_PROFILES_FILE`` is the Fast DDS 3 name
(ROS 2 Kilted on), which 2.14 ignores. Both are set to the project's profile. A user's file
under either name is used under both, so a ``FASTDDS_DEFAULT_PROFILES_FILE`` set for Fast DDS 3
is not silently ignored here.

With the project's profile, ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4?sockets_size=1048576`` too
(unless already set): Fast DDS's own transports become UDP only, with 1 MiB socket buffers
(2 MiB as Linux counts them; ``net.core.rmem_max`` caps it), instead of shared memory + UDP
with the system's 208 KiB. Fast DDS uses its own transports only where rmw_fastrtps leaves them
alone: under ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (and SYSTEM_DEFAULT); under LOCALHOST
rmw_fastrtps sets shared memory + UDP itself and the variable changes nothing. Measured
(bench/bench_discovery.py, README "DDS set-up"), both for a new subscriber's first message
from a running publisher under SUBNET:

- no shared memory: the first send to another process's shared-memory port runs Fast DDS's
  port health check (SharedMemGlobal::Port::healthy_check), which sleeps a whole
  ``port_wait_timeout_ms`` (``healthy_check_timeout_ms / 3``, 333 ms by default, fixed by
  whichever process created the port's segment in /dev/shm) whenever a waiting listener of
  the port has not woken since the last check. The new participant does that from its
  discovery thread, holding the lock all its sends take: nothing of it went out for 333 ms
  (captured on the wire; strace shows the sleep) and its first message came after 0.45-0.6 s
  instead of 0.13-0.3 s, in 5-10 % of the trials. UDP has no such check. Same-host data
  then goes over UDP loopback: for a 500 Hz JointState 0-0.3 % of a core more in the
  publisher, 0-0.8 % in the subscriber (two runs); idle participants cost the same.
- larger socket buffers: a new participant is sent the endpoint data of every running
  participant at once, one datagram per endpoint. With six others on the domain that burst
  overflowed the default receive buffer of its discovery socket (the kernel's UDP
  RcvbufErrors rose by hundreds a run), and what was lost waited for Fast DDS's fixed 1 s
  endpoint-discovery heartbeat: first message after 1.13 s in 3-10 % of the trials.

An XML ``<builtinTransports>`` in the profile would do the same under SUBNET, but Fast DDS 2.14
turns it into user transports, which rmw_fastrtps keeps under LOCALHOST next to its own: two
UDP transports there, and idle CPU per participant went from 0.60 to 1.07 % of a core. So the
variable, which only Fast DDS's own transport set-up reads.

Under LOCALHOST the shared-memory check stays (rmw_fastrtps's transports), and so does its
stall: a new subscriber's first message after 0.45-0.6 s in 5-25 % of the trials. It does not
come from the zombie files killed processes leave in /dev/shm (a lock file nobody holds; a
SIGKILLed graph leaves ~10 files per participant): a run with them under the very port numbers the
next graph takes was no slower than one after :func:`clean_shared_memory` (bench
``measure_zombies``), and Fast DDS resets a zombie port itself on opening it (its lock is
free). strace of slow trials: the 333 ms sleep followed the opening of a port whose lock a
live participant of the graph held (8 sleeps in 30 trials, crowd 6: idle nodes' ports 7
times, the publisher's once). Fast DDS's watchdog marks every waiting listener "verified"
once a second (``last_verified_counter = counter``); the listener marks itself alive again
only when a wait begins or ends, on a message or on its 333 ms timeout. A new process
opening the port in between finds a listener not alive since the last check and sleeps
333 ms. :func:`clean_shared_memory` is for the memory zombies hold (about 540 KiB of /dev/shm
per participant segment, 52 KiB per port): ``robolab doctor`` runs it.

No rclpy here: Fast DDS reads the variables when the first participant of a process is created
(rclpy's first node), so :func:`apply_profile` must run before that, and setting them in a
child's environment is enough for a subprocess.
"""

import fcntl
import os
import re
import sys
import time

PROFILE_ENV = 'FASTDDS_DEFAULT_PROFILES_FILE'  # Fast DDS 3
LEGACY_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x: what Jazzy reads
PROFILE_ENV_VARS = (LEGACY_PROFILE_ENV, PROFILE_ENV)
PROFILE_NAME = 'fastdds_discovery.xml'
TRANSPORTS_ENV = 'FASTDDS_BUILTIN_TRANSPORTS'  # read by Fast DDS 2.14 and 3
TRANSPORTS = 'UDPv4?sockets_size=1048576'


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
    """Point ``env`` (default ``os.environ``) at the project's profile unless the user set one;
    with the project's profile (given here or already set), also :data:`TRANSPORTS` unless
    ``FASTDDS_BUILTIN_TRANSPORTS`` is set (a user's own profile file decides its transports).

    Returns ``env`` (changed in place), so ``apply_profile(dict(os.environ))`` builds a
    child's environment.
    """
    env = os.environ if env is None else env
    ours = profile_path()
    path = user_profile(env) or ours
    if path is not None:
        set_profile(env, path)
        if ours and os.path.realpath(path) == os.path.realpath(ours):
            env.setdefault(TRANSPORTS_ENV, TRANSPORTS)
    return env


SHM_DIR = '/dev/shm'
# Fast DDS's shared-memory files, named by its "domain" (fastrtps in 2.x, fastdds in 3): a
# participant's data segment <d>_<16 hex> with its lock <d>_<16 hex>_el, held while the
# participant lives; a port <d>_portN with its named mutex sem.<d>_portN_mutex and the locks
# of its listeners, <d>_portN_el (one, ReadExclusive) or <d>_portN_sl (shared, ReadShared).
_LOCK = re.compile(r'^((fastrtps|fastdds)_(port\d{1,5}|[0-9a-z]{16}))_(el|sl)$')
# A lock file younger than this is left alone: Fast DDS creates one (open O_CREAT) and then
# locks it (flock), two calls; between them it is unlocked, and removing it then would break
# the process that is starting.
MIN_ZOMBIE_AGE_S = 2.0


def _lock_if_free(path, min_age_s=0.0):
    """An fd holding an exclusive flock on ``path`` when no process holds a lock on it (the
    owner of a Fast DDS lock file holds it until it exits; the kernel drops it when the owner
    dies, SIGKILL included) and it is at least ``min_age_s`` old, else None: locked, new,
    vanished or unreadable."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        young = time.time() - os.fstat(fd).st_mtime < min_age_s
        if not young:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
    except OSError:
        pass
    os.close(fd)
    return None


def _remove(path, removed):
    try:
        os.remove(path)
    except OSError:
        return
    removed.append(path)


def clean_shared_memory(shm_dir=SHM_DIR, min_age_s=MIN_ZOMBIE_AGE_S):
    """Remove the zombie Fast DDS files of ``shm_dir`` (default /dev/shm), as ``fastdds shm
    clean`` does (Fast-DDS tools/fastdds/shm/clean.py), and nothing else.

    A segment or port is a zombie when it has a lock file (``_el``/``_sl``) and no process
    holds any of its lock files: whoever had it open was killed, or exited without closing
    it. Then its lock files, the segment (the lock's name without the suffix) and, for a port,
    its named mutex ``sem.<port>_mutex`` go. Left alone: anything a process holds a lock of
    (a port with a live listener under either lock is live, unlike in the official tool,
    which looks at each lock file alone), files without a lock file, other files, and lock
    files younger than ``min_age_s`` (:data:`MIN_ZOMBIE_AGE_S`). The locks are held while
    the files go, so a Fast DDS process starting meanwhile cannot take the port or segment
    over half removed. Files that vanish, are locked or cannot be removed are skipped;
    nothing raises.

    Returns the paths removed (a list, possibly empty).
    """
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return []
    locks = {}
    for name in names:
        m = _LOCK.match(name)
        if m:
            locks.setdefault(m.group(1), []).append(name)
    removed = []
    for base, names in sorted(locks.items()):
        fds = []
        try:
            for name in sorted(names):
                fd = _lock_if_free(os.path.join(shm_dir, name), min_age_s)
                if fd is None:
                    break
                fds.append(fd)
            else:
                _remove(os.path.join(shm_dir, base), removed)
                if '_port' in base:
                    _remove(os.path.join(shm_dir, f'sem.{base}_mutex'), removed)
                for name in sorted(names):
                    _remove(os.path.join(shm_dir, name), removed)
        finally:
            for fd in fds:
                os.close(fd)
    return removed
