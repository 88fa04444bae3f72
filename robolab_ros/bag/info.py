"""``bag info``: what a bag holds, like ``ros2 bag info`` (no rclpy needed).

The numbers come from metadata.yaml, as ``ros2 bag info`` reads them; the storage files are
checked too (every MCAP chunk's length and checksum, SQLite's quick check:
:func:`robolab_ros.bag.reindex.check_storage_files`), so a missing, cut, damaged or unfinished
file is one error rather than listed as fine.
"""

import time
from dataclasses import dataclass
from pathlib import Path

from robolab_ros.bag.reindex import check_storage_files, storage_files
from robolab_ros.bag.storage import NO_MESSAGES_START, open_reader, read_metadata


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: name, type, message count, serialization and offered QoS."""

    name: str
    msgtype: str
    message_count: int
    serialization_format: str
    offered_qos: tuple


@dataclass(frozen=True)
class BagInfo:
    """Summary of a bag; times in ns (bag time), size in bytes."""

    path: str
    version: int
    storage: str
    ros_distro: str
    files: tuple
    size_bytes: int
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple
    unlisted: tuple = ()  # storage files metadata.yaml does not list (a killed recording's)

    @property
    def end_ns(self):
        return self.start_ns + self.duration_ns


def bag_info(path):
    """The :class:`BagInfo` of bag directory ``path`` (raises BagError for a bad bag)."""
    meta = read_metadata(path)
    check_storage_files(path, meta)
    reader = open_reader(path)
    try:
        qos = {c.topic: tuple(c.ext.offered_qos_profiles) for c in reader.connections}
    finally:
        reader.close()
    files = tuple(meta['relative_file_paths'])
    size = sum((Path(path) / f).stat().st_size for f in files)
    topics = tuple(
        TopicSummary(t['topic_metadata']['name'], t['topic_metadata']['type'],
                     int(t['message_count']), t['topic_metadata']['serialization_format'],
                     qos.get(t['topic_metadata']['name'], ()))
        for t in meta['topics_with_message_count'])
    count = int(meta['message_count'])
    listed = {Path(f).name for f in files}
    found, nested = storage_files(Path(path))
    unlisted = tuple(str(p.relative_to(path)) for p in found + nested if p.name not in listed
                     or p.parent != Path(path))
    return BagInfo(str(path), int(meta['version']), meta['storage_identifier'],
                   str(meta.get('ros_distro') or ''), files, size,
                   int(meta['starting_time']['nanoseconds_since_epoch']) if count else 0,
                   int(meta['duration']['nanoseconds']) if count else 0, count, topics,
                   unlisted)


def _stamp(ns):
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f'{time.strftime("%b %d %Y %H:%M:%S", time.localtime(sec))}.{nsec:09d} ' \
           f'({sec}.{nsec:09d})'


def _size(n):
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024.0
    return f'{n} B'


def format_info(info):
    """Text of ``info`` laid out like ``ros2 bag info``."""
    width = 19
    lines = [f'{"Files:":{width}}{info.files[0] if info.files else ""}']
    lines += [' ' * width + f for f in info.files[1:]]
    lines += [f'{"Bag size:":{width}}{_size(info.size_bytes)}',
              f'{"Storage id:":{width}}{info.storage}',
              f'{"ROS Distro:":{width}}{info.ros_distro}',
              f'{"Duration:":{width}}{info.duration_ns / 1e9:.9f}s']
    if info.message_count and info.start_ns != NO_MESSAGES_START:
        lines += [f'{"Start:":{width}}{_stamp(info.start_ns)}',
                  f'{"End:":{width}}{_stamp(info.end_ns)}']
    lines.append(f'{"Messages:":{width}}{info.message_count}')
    name_w = max((len(t.name) for t in info.topics), default=0)
    type_w = max((len(t.msgtype) for t in info.topics), default=0)
    for i, t in enumerate(info.topics):
        head = 'Topic information:' if i == 0 else ''
        lines.append(f'{head:{width}}Topic: {t.name:{name_w}} | Type: {t.msgtype:{type_w}} | '
                     f'Count: {t.message_count} | Serialization Format: '
                     f'{t.serialization_format}')
    if not info.topics:
        lines.append(f'{"Topic information:":{width}}')
    for i, name in enumerate(info.unlisted):
        head = 'Not listed:' if i == 0 else ''
        lines.append(f'{head:{width}}{name} (not in metadata.yaml: a recording that did not '
                     f'close? `robolab bag reindex {info.path}` adds it)')
    return '\n'.join(lines)
