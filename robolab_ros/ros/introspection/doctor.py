"""``robolab doctor``: check the set-up a graph needs and say what to fix.

One line per check, ``OK``, ``WARN`` or ``FAIL``, then what was found and, unless OK, what to
do. The exit code is 1 when any check FAILs, else 0. Checks: the Python version (the rclpy
wheels are CPython 3.12 only), ``import rclpy``, ``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE`` (and the older ``ROS_LOCALHOST_ONLY``), the RMW, shared
memory (``/dev/shm``, Fast DDS's same-host transport), the Fast DDS profile
(``config/fastdds_discovery.xml`` through ``dds.py``), ``import pybullet``, DDS Security (a
process tries to create a node with SROS2 switched on: the Fast DDS of the PyPI wheels is
built without the security libraries, so it cannot, and the line says what to do instead),
and DDS discovery between two processes it starts on the environment's domain: a publisher,
then a subscriber that reports how long it took from its participant's creation to the
first message.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

from robolab_ros import dds
from robolab_ros.launch.harness import stop_process

OK, WARN, FAIL = 'OK', 'WARN', 'FAIL'
SLOW_DISCOVERY_S = 1.0  # above this a first message is late (the profile gives ~0.1-0.5 s)
SHM_MIN_FREE = 64 * 2 ** 20
# what rmw_fastrtps says when a node is created with ROS_SECURITY_ENABLE=true and Fast DDS was
# built without -DSECURITY=ON (measured with the PyPI wheels, ros-jazzy-rmw-fastrtps-cpp)
NO_SECURITY_LIBRARIES = "This Fast DDS version doesn't have the security libraries"
SECURITY_INSTEAD = 'keep the graph on a private network or a VPN, give it a ROS_DOMAIN_ID of ' \
    'its own, and on one host set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (it stops discovery ' \
    'from other hosts, not a host that names this one in ROS_STATIC_PEERS: a firewall ' \
    'dropping UDP from other hosts does)'
SECURITY_ENV = ('ROS_SECURITY_ENABLE', 'ROS_SECURITY_STRATEGY', 'ROS_SECURITY_KEYSTORE',
                'ROS_SECURITY_ENCLAVE_OVERRIDE')


def check_python():
    v = sys.version_info
    text = f'python {v.major}.{v.minor}.{v.micro} ({sys.executable})'
    if (v.major, v.minor) == (3, 12):
        return OK, text
    return FAIL, f'{text}: the ROS 2 Jazzy rclpy wheels exist for CPython 3.12 only; ' \
        'create the venv with a 3.12 (make setup finds one on PATH or in pyenv)'


def check_rclpy():
    try:
        import rclpy  # noqa: F401
        from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure is the finding
        return FAIL, f'import rclpy failed ({type(exc).__name__}: {exc}); install the pins: ' \
            'make setup (pip install -r requirements.txt)'
    return OK, f'import rclpy ({os.path.dirname(rclpy.__file__)})'


def check_domain(env):
    raw = env.get('ROS_DOMAIN_ID')
    if raw is None or raw == '':
        return OK, 'ROS_DOMAIN_ID unset (domain 0): every ROS 2 program on this network ' \
            'with the default domain sees this graph'
    try:
        d = int(raw)
    except ValueError:
        return FAIL, f'ROS_DOMAIN_ID={raw!r} is not an integer; set 0..101 ' \
            '(e.g. export ROS_DOMAIN_ID=42)'
    if not 0 <= d <= 232:
        return FAIL, f'ROS_DOMAIN_ID={d} is out of range; rmw accepts 0..232, use 0..101'
    if d > 101:
        return WARN, f'ROS_DOMAIN_ID={d}: above 101 the DDS ports can collide with Linux ' \
            'ephemeral ports; prefer 0..101'
    return OK, f'ROS_DOMAIN_ID={d}'


def check_discovery_range(env):
    notes = []
    level = OK
    if env.get('ROS_LOCALHOST_ONLY'):
        level = WARN
        notes.append('ROS_LOCALHOST_ONLY is deprecated since Iron; unset it and use '
                     'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
    raw = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')
    value = raw.upper() or 'SUBNET'
    if value not in ('SUBNET', 'LOCALHOST', 'OFF', 'SYSTEM_DEFAULT'):
        return FAIL, f'ROS_AUTOMATIC_DISCOVERY_RANGE={raw!r} is not valid; use LOCALHOST ' \
            '(this host only), SUBNET (default) or OFF'
    if value == 'OFF':
        level = WARN
        notes.append('OFF: nodes find only ROS_STATIC_PEERS; unset it or use LOCALHOST')
    text = f'ROS_AUTOMATIC_DISCOVERY_RANGE={raw or "unset (SUBNET)"}'
    peers = env.get('ROS_STATIC_PEERS')
    if peers:
        text += f', ROS_STATIC_PEERS={peers}'
    return level, '; '.join([text] + notes)


def check_rmw(env):
    rmw = env.get('RMW_IMPLEMENTATION', '')
    if rmw in ('', 'rmw_fastrtps_cpp'):
        return OK, f'RMW_IMPLEMENTATION={rmw or "unset (rmw_fastrtps_cpp)"}'
    return WARN, f'RMW_IMPLEMENTATION={rmw}: only rmw_fastrtps_cpp is installed here and the ' \
        'DDS profile is Fast DDS\'s; unset it'


def check_shm(path='/dev/shm'):
    if not os.path.isdir(path):
        return WARN, f'{path} missing: Fast DDS falls back from shared memory to UDP ' \
            '(slower on one host); mount a tmpfs there'
    if not os.access(path, os.W_OK):
        return WARN, f'{path} is not writable: Fast DDS falls back to UDP; make it ' \
            'writable (chmod 1777)'
    free = shutil.disk_usage(path).free
    text = f'{path} writable, {free / 2 ** 20:.0f} MiB free'
    if free < SHM_MIN_FREE:
        return WARN, f'{text}: Fast DDS segments need a few MiB per participant; free ' \
            f'space there (stale fastrtps_* files of dead processes can be removed) or ' \
            f'enlarge it (docker run --shm-size=256m)'
    return OK, text


def check_profile(env):
    user = dds.user_profile(env)
    ours = dds.profile_path()
    path = user or ours
    if path is None:
        return WARN, f'no Fast DDS profile: {dds.PROFILE_NAME} is neither in config/ nor ' \
            'installed; new participants may wait up to 3 s for discovery; reinstall the ' \
            'package (pip install -e .)'
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        return FAIL, f'Fast DDS profile {path} cannot be read ({exc}); Fast DDS will ' \
            f'refuse it: fix or unset {dds.LEGACY_PROFILE_ENV}'
    if user:
        return WARN, f'your own Fast DDS profile {user} ({dds.LEGACY_PROFILE_ENV} / ' \
            f'{dds.PROFILE_ENV}) replaces the project\'s {ours}: discovery may be slower; ' \
            'unset them to use the project\'s'
    period = root.find('.//{*}leaseAnnouncement/{*}nanosec')
    extra = f', announcements every {int(period.text) / 1e6:.0f} ms' if period is not None \
        else ''
    return OK, f'Fast DDS profile {path} (robolab launch/run/bag apply it{extra})'


def check_pybullet():
    """In a child process: pybullet prints its build time on import."""
    cmd = [sys.executable, '-c', 'import pybullet, pybullet_data; print(pybullet.__file__)']
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return FAIL, 'import pybullet hung for 60 s; reinstall it (make setup)'
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ['?'])[-1]
        return FAIL, f'import pybullet failed ({last}); the simulated plants need it: ' \
            'make setup (pybullet builds from source, ~4 min)'
    return OK, f'import pybullet ({r.stdout.strip().splitlines()[-1]})'


def probe_security(env, timeout=60.0):
    """``(created, error)`` of one node created in a child process under ``env``'s
    ROS_SECURITY_* settings (``doctor_probe security``); ``(False, why)`` if the probe
    itself failed."""
    cmd = [sys.executable, '-m', 'robolab_ros.ros.introspection.doctor_probe', 'security']
    try:
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f'the security probe hung for {timeout:g} s'
    lines = r.stdout.strip().splitlines()
    try:
        result = json.loads(lines[-1])
    except (IndexError, ValueError):
        return False, f'the security probe failed: {r.stderr.strip()[-300:]}'
    return bool(result['created']), str(result['error'])


def _first_line(error):
    """The rmw's own sentence of an rcl error ('error creating node: X, at file:line')."""
    line = error.strip().splitlines()[0] if error.strip() else ''
    return line.removeprefix('error creating node: ').split(', at /')[0]


def check_security(env, timeout=60.0):
    """Can a node be created with DDS Security (SROS2) on? Then: what the environment's own
    ROS_SECURITY_* settings do to every node of a graph."""
    with tempfile.TemporaryDirectory(prefix='robolab_doctor_keystore_') as keystore:
        os.mkdir(os.path.join(keystore, 'enclaves'))
        probe_env = {k: v for k, v in env.items() if k not in SECURITY_ENV}
        probe_env.update(ROS_SECURITY_ENABLE='true', ROS_SECURITY_STRATEGY='Enforce',
                         ROS_SECURITY_KEYSTORE=keystore,
                         ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        created, error = probe_security(probe_env, timeout)
    missing = NO_SECURITY_LIBRARIES in error
    if missing:
        level = WARN
        text = f'DDS security: not available in this build (Fast DDS: "{_first_line(error)}"); ' \
            'SROS2 (ROS_SECURITY_*) cannot authenticate or encrypt, so whoever reaches this ' \
            'domain can read and publish every topic and set parameters; instead ' \
            f'{SECURITY_INSTEAD}'
    elif created or error:
        level = OK
        text = 'DDS security: this build has the security libraries (a node with an empty ' \
            f'keystore: {_first_line(error) or "created"}); SROS2 keystores can be used'
    else:
        return WARN, 'DDS security: unknown (the probe created no node and gave no error)'
    if env.get('ROS_SECURITY_ENABLE', '').lower() != 'true':
        return level, text
    # the user switched it on: what does that do to a node? measured with their settings
    created, error = probe_security(dict(env), timeout)
    if not created:
        if 'error not set' in error and not env.get('ROS_SECURITY_KEYSTORE'):
            error = 'strategy Enforce and no ROS_SECURITY_KEYSTORE'
        return FAIL, f'ROS_SECURITY_ENABLE=true: no node can start ({_first_line(error)}); ' \
            f'unset ROS_SECURITY_ENABLE' + (f'. {text}' if missing else '')
    if missing:
        return WARN, 'ROS_SECURITY_ENABLE=true has no effect (strategy ' \
            f'{env.get("ROS_SECURITY_STRATEGY") or "Permissive"}, no keystore found): nodes ' \
            f'run without security. {text}'
    return level, text


def check_discovery(env, timeout=10.0):
    """A publisher process, then a subscriber process; the time to its first message."""
    topic = f'/_robolab_doctor_{os.getpid()}'
    child_env = dds.apply_profile(dict(env))
    probe = [sys.executable, '-m', 'robolab_ros.ros.introspection.doctor_probe']
    publisher = subprocess.Popen(probe + ['pub', topic, str(timeout + 10)], env=child_env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 start_new_session=True)
    try:
        time.sleep(0.5)  # the publisher's interpreter and participant start first
        if publisher.poll() is not None:
            return FAIL, 'the discovery publisher process died: ' \
                f'{publisher.stderr.read().strip()[-300:]}'
        try:
            r = subprocess.run(probe + ['sub', topic, str(timeout)], env=child_env,
                               capture_output=True, text=True, timeout=timeout + 30)
        except subprocess.TimeoutExpired:
            return FAIL, 'the discovery subscriber process hung'
        lines = r.stdout.strip().splitlines()
        if r.returncode != 0 or not lines:
            return FAIL, f'the discovery subscriber failed: {r.stderr.strip()[-300:]}'
        result = json.loads(lines[-1])
    finally:
        stop_process(publisher, 3.0)
    where = f'domain {env.get("ROS_DOMAIN_ID") or 0}, ' \
        f'range {env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SUBNET"}'
    first = result['first_message_s']
    if first is None:
        return FAIL, f'DDS discovery between two processes ({where}): no message in ' \
            f'{timeout:g} s; check that the two processes share ROS_DOMAIN_ID and ' \
            'ROS_AUTOMATIC_DISCOVERY_RANGE, that a firewall lets UDP 7400-7700 through ' \
            '(or try ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)'
    text = f'DDS discovery between two processes ({where}): first message {first:.3f} s ' \
        f'after the subscriber\'s participant started (matched at {result["matched_s"]} s)'
    if first > SLOW_DISCOVERY_S:
        return WARN, f'{text}: slow; is the DDS profile applied (see above) and the ' \
            'machine loaded?'
    return OK, text


def run_checks(env=None, timeout=10.0):
    """[(level, text)] of every check, in order."""
    env = dict(os.environ) if env is None else env
    results = [check_python(), check_rclpy(), check_domain(env), check_discovery_range(env),
               check_rmw(env), check_shm(), check_profile(env), check_pybullet()]
    if results[1][0] == FAIL:
        results.append((FAIL, 'DDS security: not tried (import rclpy failed)'))
    else:
        results.append(check_security(env))
    if results[1][0] == FAIL or FAIL in (results[2][0], results[3][0], results[-1][0]):
        results.append((FAIL, 'DDS discovery between two processes: not tried (fix the '
                              'failures above first)'))
    else:
        results.append(check_discovery(env, timeout))
    return results


def main(timeout=10.0, out=sys.stdout):
    results = run_checks(timeout=timeout)
    for level, text in results:
        print(f'{level:<5} {text}', file=out, flush=True)
    return 1 if any(level == FAIL for level, _ in results) else 0
