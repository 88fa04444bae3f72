"""Security, stated and measured: no DDS Security in this build, and ``robolab view`` listens
on this host only and is read-only unless told otherwise.

- A node created with ``ROS_SECURITY_ENABLE=true`` (strategy Enforce, a keystore directory)
  in a plain rclpy process of this test fails with Fast DDS's own sentence; ``robolab
  doctor``'s security line says so and what to do instead.
- ``robolab view --port 0`` (default host) on an isolated domain: its listening sockets, read
  from /proc/net/tcp*, are all on 127.0.0.1; a TCP connection to the machine's non-loopback
  address at that port is refused, while one to a ``--host 0.0.0.0`` view is accepted (so
  the refusal is the bind, not the network); a Foxglove client sees no capability but
  ``assets``, and its attempts to publish, set parameters or call a service get the server's
  refusal, with no publisher of the topic appearing in the ROS graph.
"""

import contextlib
import fcntl
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

import pytest
from websockets.sync.client import connect

from robolab_ros.launch.harness import Monitor, graph_env
from robolab_ros.ros.introspection import doctor
from support import reserve_domain_id, start, stop, wait_for

pytestmark = pytest.mark.graph

SUBPROTOCOL = 'foxglove.sdk.v1'
MISSING = "This Fast DDS version doesn't have the security libraries"
SIOCGIFADDR = 0x8915

NODE_WITH_SECURITY = '''
import rclpy
rclpy.init()
try:
    rclpy.create_node('security_probe')
    print('created')
except Exception as exc:
    print('error:', exc)
'''


def _non_loopback_ipv4():
    """An IPv4 address of one of this machine's interfaces that is not loopback, or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _, name in socket.if_nameindex():
            try:
                req = struct.pack('256s', name.encode()[:15])
                addr = socket.inet_ntoa(fcntl.ioctl(s.fileno(), SIOCGIFADDR, req)[20:24])
            except OSError:
                continue
            if not addr.startswith('127.'):
                return addr
    return None


def _listening(pid):
    """(address, port) of every listening TCP socket of process ``pid`` (/proc)."""
    inodes = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        with contextlib.suppress(OSError):
            link = os.readlink(f'/proc/{pid}/fd/{fd}')
            if link.startswith('socket:['):
                inodes.add(link[8:-1])
    found = []
    for table in ('tcp', 'tcp6'):
        with open(f'/proc/net/{table}') as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                if fields[9] in inodes and fields[3] == '0A':          # TCP_LISTEN
                    addr, port = fields[1].split(':')
                    raw = bytes.fromhex(addr)
                    if len(raw) == 4:
                        ip = socket.inet_ntop(socket.AF_INET, raw[::-1])
                    else:
                        ip = socket.inet_ntop(socket.AF_INET6, b''.join(
                            raw[i:i + 4][::-1] for i in range(0, 16, 4)))
                    found.append((ip, int(port, 16)))
    return found


def test_dds_security_is_missing_and_doctor_says_what_to_do_instead():
    domain = reserve_domain_id()
    with tempfile.TemporaryDirectory() as keystore:
        os.mkdir(os.path.join(keystore, 'enclaves'))
        env = graph_env(domain, ROS_SECURITY_ENABLE='true', ROS_SECURITY_STRATEGY='Enforce',
                        ROS_SECURITY_KEYSTORE=keystore)
        r = subprocess.run([sys.executable, '-c', NODE_WITH_SECURITY], env=env,
                           capture_output=True, text=True, timeout=60)
    assert MISSING in r.stdout, r.stdout + r.stderr
    level, text = doctor.check_security(graph_env(domain))
    assert level == doctor.WARN
    assert text.startswith('DDS security: not available in this build'), text
    assert f'"{MISSING}"' in text
    for instead in ('private network', 'VPN', 'ROS_DOMAIN_ID',
                    'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'):
        assert instead in text, instead


@contextlib.contextmanager
def _view(env, *extra):
    """A ``robolab view --port 0`` process: yields (process, port, its output lines)."""
    proc = start(['python', '-m', 'robolab_ros.cli', 'view', '--port', '0', *extra], env)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        port = wait_for(lambda: next((int(x.rsplit(':', 1)[1].split()[0]) for x in lines
                                      if 'server on ws://' in x), None), 60)
        assert port, ''.join(lines)
        yield proc, port, lines
    finally:
        code, _ = stop(proc)
        assert code == 0, ''.join(lines)


def _refused(host, port):
    try:
        socket.create_connection((host, port), timeout=5).close()
    except ConnectionRefusedError:
        return True
    return False


def test_view_listens_on_this_host_only_and_is_read_only():
    other = _non_loopback_ipv4()
    if other is None:
        pytest.skip('this machine has no non-loopback IPv4 address to try')
    domain = reserve_domain_id()
    env = graph_env(domain)
    monitor = Monitor(domain, name='security_test_monitor')
    try:
        with _view(env) as (proc, port, lines):
            assert {ip for ip, p in _listening(proc.pid) if p == port} == {'127.0.0.1'}
            assert _refused(other, port)
            assert not any('warning' in line for line in lines), lines
            with connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL]) as ws:
                info = json.loads(ws.recv(timeout=30))
                assert info['op'] == 'serverInfo'
                assert info['capabilities'] == ['assets'], info
                ws.send(json.dumps({'op': 'advertise', 'channels': [{
                    'id': 1, 'topic': '/goal_joints', 'encoding': 'cdr',
                    'schemaName': 'sensor_msgs/msg/JointState'}]}))
                ws.send(bytes([1]) + struct.pack('<I', 1) + b'\x00' * 16)  # a message on it
                ws.send(json.dumps({'op': 'setParameters', 'id': 'p',
                                    'parameters': [{'name': 'kp', 'value': 1.0}]}))
                ws.send(bytes([2]) + struct.pack('<III', 1, 1, 3) + b'cdr')  # a service call
                kinds = ('clientPublish', 'parameters', 'services')
                refusals = []
                deadline = time.monotonic() + 30
                while (not all(any(k in m for m in refusals) for k in kinds)
                       and time.monotonic() < deadline):
                    m = ws.recv(timeout=30)
                    if isinstance(m, str) and json.loads(m)['op'] in ('status',
                                                                    'serviceCallFailure'):
                        refusals.append(json.loads(m)['message'])
            for kind in kinds:
                assert any(kind in m for m in refusals), (kind, refusals)
            time.sleep(1.0)               # a publisher, had one been made, would be seen
            assert monitor.node.count_publishers('/goal_joints') == 0
        # the control: told to listen everywhere, the same address connects, with a warning
        with _view(env, '--host', '0.0.0.0') as (proc, port, lines):
            assert not _refused(other, port)
            assert wait_for(lambda: any('warning: listening on 0.0.0.0' in line
                                        for line in lines), 10), lines
    finally:
        monitor.close()
