"""robolab_ros.dds.clean_shared_memory: only zombie Fast DDS files go (what ``fastdds shm
clean`` removes), never a segment or port whose lock file a live process holds.

A fake /dev/shm in a temporary directory: a zombie segment and port (lock files nobody
holds, as a process killed with SIGKILL leaves them) next to a live segment and ports (lock
files held with flock, as their owner holds them while it runs: a lock held through another
open file conflicts within one process too) and files the clean leaves alone.
"""

import fcntl
import os
import time

from robolab_ros import dds

ZOMBIE_SEGMENT = 'fastrtps_0123456789abcdef'
LIVE_SEGMENT = 'fastrtps_fedcba9876543210'
NEW_SEGMENT = 'fastrtps_00112233445566ff'  # lock not yet taken by a process starting: kept
ZOMBIE_PORT = 'fastrtps_port12411'
LIVE_PORT = 'fastrtps_port12413'
LIVE_EL_PORT = 'fastrtps_port12417'  # _el held, a stale _sl free: the port is live
UNLOCKED_PORT = 'fastrtps_port12415'  # no lock file at all: kept
OTHERS = ('sem.fastrtps_port12415_mutex', 'lttng-ust-wait-6', 'fastrtps_not_a_segment_el')


def _touch(d, name, age_s=60.0):
    path = d / name
    path.write_bytes(b'\0' * 16)
    t = time.time() - age_s
    os.utime(path, (t, t))
    return path


def _held(path):
    fd = os.open(path, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd


def test_only_zombies_go(tmp_path):
    for name in (ZOMBIE_SEGMENT, f'{ZOMBIE_SEGMENT}_el', LIVE_SEGMENT, f'{LIVE_SEGMENT}_el',
                 UNLOCKED_PORT, *OTHERS):
        _touch(tmp_path, name)
    _touch(tmp_path, f'{NEW_SEGMENT}_el', age_s=0.0)
    for port in (ZOMBIE_PORT, LIVE_PORT, LIVE_EL_PORT):
        for name in (port, f'{port}_el', f'sem.{port}_mutex'):
            _touch(tmp_path, name)
    _touch(tmp_path, f'{LIVE_EL_PORT}_sl')
    held = [_held(tmp_path / f'{name}_el') for name in (LIVE_SEGMENT, LIVE_PORT, LIVE_EL_PORT)]
    try:
        removed = dds.clean_shared_memory(tmp_path)
        again = dds.clean_shared_memory(tmp_path)
    finally:
        for fd in held:
            os.close(fd)
    zombie = {ZOMBIE_SEGMENT, f'{ZOMBIE_SEGMENT}_el', ZOMBIE_PORT, f'{ZOMBIE_PORT}_el',
              f'sem.{ZOMBIE_PORT}_mutex'}
    assert sorted(os.path.basename(p) for p in removed) == sorted(zombie)
    assert all(os.path.dirname(p) == str(tmp_path) for p in removed)
    assert again == []  # nothing left to remove while the owners live
    live = {f'{LIVE_EL_PORT}_sl', f'{NEW_SEGMENT}_el', UNLOCKED_PORT, *OTHERS}
    for name in (LIVE_SEGMENT, LIVE_PORT, LIVE_EL_PORT):
        live |= {name, f'{name}_el'}
    live |= {f'sem.{LIVE_PORT}_mutex', f'sem.{LIVE_EL_PORT}_mutex'}
    assert set(os.listdir(tmp_path)) == live


def test_lock_without_segment_and_missing_dir(tmp_path):
    _touch(tmp_path, f'{ZOMBIE_PORT}_el')  # the port segment already gone: the lock goes
    assert [os.path.basename(p) for p in dds.clean_shared_memory(tmp_path)] == \
        [f'{ZOMBIE_PORT}_el']
    assert dds.clean_shared_memory(tmp_path / 'absent') == []
