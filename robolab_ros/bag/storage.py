"""rosbag2 directories on disk: a splitting writer over rosbags' writer, and a checked reader.

rosbags writes one storage file per bag and no splitting, so :class:`BagWriter` runs one
``rosbags.rosbag2.Writer`` per file (``BAG/BAG_0.mcap``, ``BAG/BAG_1.mcap``, … as Jazzy names
them) and writes the bag's ``metadata.yaml`` itself, in the version-9 form Jazzy's rosbag2
writes: ``offered_qos_profiles`` as a YAML list of profiles with policy names
(``reliable``, ``transient_local``, …), ``type_description_hash``, per-file entries and
``ros_distro``. The metadata is rewritten after every finished file.

The open file is flushed every ``flush_period_s`` (0.5 s by default; :mod:`.flushing`): a
recorder killed with SIGKILL, or stopped by a full disk, leaves its finished files, a
metadata.yaml of them, and the open file (``BAG/BAG_N/BAG_N.mcap``) holding every message up
to its last flush; ``robolab bag reindex BAG`` (:mod:`robolab_ros.bag.reindex`) makes the
whole of it readable.
"""

import os
import shutil
import sqlite3
import time
from dataclasses import dataclass, field
from pathlib import Path

from robolab_ros.bag.errors import BagError

METADATA_VERSION = 9  # what Jazzy's rosbag2 (0.26) writes
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
MCAP_RECORD_OVERHEAD = 31 + 16  # a message record's header + its message-index entry
FILE_OVERHEAD = 1500  # header, footer, indexes, statistics and metadata of one file
MIN_SPLIT_SIZE = 86016  # rosbag2's minimum --max-bag-size (sqlite3 plugin), used for both
NO_MESSAGES_START = 2**63 - 1  # starting time rosbags/rosbag2 write for an empty bag
STORAGE_ERRORS = (OSError, sqlite3.Error)  # a full disk, an I/O error (SQLite says its own)
FLUSH_PERIOD_S = 0.5  # the open file reaches the disk at least this often (steady clock)
RESERVE_NAME = '.reserve'  # disk space held for the index of a file cut short by a full disk
RESERVE_BASE = 32768  # + the topics' definitions and ~130 B per chunk written (MCAP summary)
RESERVE_PER_CHUNK = 160


def check_storage(storage):
    """Return ``storage`` if it is a storage id the bag tools write, else raise BagError."""
    if storage not in STORAGE_SUFFIX:
        raise BagError(f'unknown storage {storage!r}; expected one of '
                       f'{", ".join(sorted(STORAGE_SUFFIX))}')
    return storage


@dataclass
class TopicRecord:
    """One recorded topic: name, type, definition, the publishers' QoS and its count."""

    name: str
    msgtype: str
    msgdef: str
    rihs01: str
    offered_qos: list
    message_count: int = 0


@dataclass
class FileRecord:
    """One storage file of a bag (the ``files:`` entries of metadata.yaml)."""

    path: str
    start_ns: int = NO_MESSAGES_START
    end_ns: int = 0
    message_count: int = 0
    size_estimate: int = 0

    @property
    def duration_ns(self):
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0


@dataclass
class _Segment:
    writer: object
    directory: Path
    record: FileRecord
    connections: list = field(default_factory=list)


class BagWriter:
    """A rosbag2 bag written message by message, split into files by size or duration.

    Parameters
    ----------
    path : str or Path
        Bag directory; must not exist yet (nothing is ever overwritten).
    storage : {'mcap', 'sqlite3'}
    max_bag_size : int
        Start a new file once the current one holds about this many bytes (an estimate from
        the message definitions and the serialized messages written: rosbags keeps up to 1 MB
        of a file in memory until it closes the chunk, so the size on disk lags); 0 = never,
        else at least :data:`MIN_SPLIT_SIZE`.
    max_bag_duration_ns : int
        Start a new file once a message is this many ns (bag time) after the file's first
        message; 0 = never.
    ros_distro : str
        Written as ``ros_distro``; default ``jazzy``, the distro whose format this is.
    flush_period_s : float
        Seconds (steady clock) between two flushes of the open file to the disk, checked at
        every write; a caller whose messages may pause calls :meth:`flush` on a timer too. What
        is flushed survives a SIGKILL.

    A failed write (disk full, I/O error) raises one :class:`BagError` naming the file and the
    cause and sets :attr:`failure`; the writer then writes nothing more, and :meth:`close`
    leaves the open file as it is on disk, for ``robolab bag reindex``.
    """

    def __init__(self, path, storage='mcap', max_bag_size=0, max_bag_duration_ns=0,
                 ros_distro=None, flush_period_s=FLUSH_PERIOD_S):
        self.path = Path(path)
        self.storage = check_storage(storage)
        if max_bag_size < 0 or max_bag_duration_ns < 0:
            raise BagError(f'max bag size ({max_bag_size} B) and duration '
                           f'({max_bag_duration_ns} ns) must be >= 0')
        if 0 < max_bag_size < MIN_SPLIT_SIZE:
            raise BagError(f'max bag size {max_bag_size} B is below the minimum '
                           f'{MIN_SPLIT_SIZE} B (every file repeats the message definitions '
                           'and the QoS of all topics)')
        if not flush_period_s > 0:
            raise BagError(f'flush period must be > 0 s; got {flush_period_s}')
        if self.path.exists():
            raise BagError(f'{self.path} exists already; not overwriting it')
        self.flush_period_s = float(flush_period_s)
        self.failure = None
        self._next_flush = 0.0
        self._reserve = None
        self._reserved = 0
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(max_bag_duration_ns)
        self.ros_distro = ros_distro or 'jazzy'
        self.topics = []
        self.files = []
        self._ids = {}
        self._segment = None

    # -- writing ------------------------------------------------------------------------------
    def open(self):
        """Create the bag directory and its first file."""
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f'{self.path} exists already; not overwriting it') from None
        except STORAGE_ERRORS as exc:
            raise BagError(f'cannot create bag directory {self.path}: {exc.strerror}') from None
        try:
            self._start_segment()
            self._reserve = open(self.path / RESERVE_NAME, 'wb')  # noqa: SIM115 - kept open
            self._grow_reserve()
        except STORAGE_ERRORS as exc:
            raise BagError(f'cannot create the first file of bag {self.path}: '
                           f'{exc.strerror or exc}') from None
        return self

    def add_topic(self, name, msgtype, msgdef, rihs01, offered_qos=()):
        """Register a topic; returns its id for :meth:`write`."""
        self._check_usable()
        if name in self._ids:
            raise BagError(f'topic {name} is already in bag {self.path}')
        topic = TopicRecord(name, msgtype, msgdef, rihs01, list(offered_qos))
        try:
            conn = self._add_connection(self._segment.writer, topic)
        except STORAGE_ERRORS as exc:
            self._fail(exc)
        self._ids[name] = len(self.topics)
        self.topics.append(topic)
        self._segment.connections.append(conn)
        self._segment.record.size_estimate += _definition_size(self.topics[-1])
        return self._ids[name]

    def write(self, topic_id, timestamp_ns, data):
        """Append one serialized (CDR) message with bag time ``timestamp_ns``."""
        seg = self._segment
        if seg is None or self.failure is not None:
            self._check_usable()
        rec = seg.record
        try:
            if rec.message_count and self._full(rec, timestamp_ns):
                self._finish_segment()
                self._write_metadata()
                self._start_segment()
                seg = self._segment
                rec = seg.record
            seg.writer.write(seg.connections[topic_id], timestamp_ns, data)
        except STORAGE_ERRORS as exc:
            self._fail(exc)
        rec.message_count += 1
        rec.start_ns = min(rec.start_ns, timestamp_ns)
        rec.end_ns = max(rec.end_ns, timestamp_ns)
        rec.size_estimate += len(data) + MCAP_RECORD_OVERHEAD
        self.topics[topic_id].message_count += 1
        if time.monotonic() >= self._next_flush:
            self.flush()

    def flush(self):
        """Write what the open file holds in memory to the disk (it then survives a SIGKILL)."""
        self._check_usable()
        self._next_flush = time.monotonic() + self.flush_period_s
        try:
            self._segment.writer.storage.flush()
            self._grow_reserve()
        except STORAGE_ERRORS as exc:
            self._fail(exc)

    def _grow_reserve(self):
        """Hold disk space for what ``bag reindex`` writes when a full disk stops the
        recording: the summary of the open file (its definitions, one chunk index per flush)
        and metadata.yaml. Released when the writer closes or fails."""
        if self._reserve is None:
            return
        storage = self._segment.writer.storage
        need = (RESERVE_BASE + sum(2 * _definition_size(t) for t in self.topics)
                + RESERVE_PER_CHUNK * (len(getattr(storage, 'chunks', ())) + 1))
        if need > self._reserved:
            need += need // 4  # grow in steps, not at every flush
            os.posix_fallocate(self._reserve.fileno(), 0, need)
            self._reserved = need

    def _release_reserve(self):
        reserve, self._reserve = self._reserve, None
        if reserve is not None:
            reserve.close()
            (self.path / RESERVE_NAME).unlink(missing_ok=True)

    def close(self):
        """Finish the current file and write metadata.yaml; returns the file records.

        Closing a closed (or never opened) writer does nothing; after a :attr:`failure` the
        open file is left as it is (see :meth:`abort`).
        """
        if self.failure is not None:
            self.abort()
        if self._segment is not None:
            self._release_reserve()  # its space is for the summary and metadata written now
            try:
                self._finish_segment()
                self._write_metadata()
            except STORAGE_ERRORS as exc:
                self._fail(exc)
        return list(self.files)

    def abort(self):
        """Give up on the current file: it stays on disk as last flushed (the bag keeps its
        finished files and their metadata; ``robolab bag reindex`` recovers the rest)."""
        seg, self._segment = self._segment, None
        self._release_reserve()
        if seg is not None:
            try:
                seg.writer.abort()
            except Exception:  # noqa: BLE001, S110 - the file is closed either way
                pass

    @property
    def open_file(self):
        """Path of the file being written (None when closed)."""
        seg = self._segment
        return seg.directory / seg.record.path if seg is not None else None

    def _check_usable(self):
        if self.failure is not None:
            raise BagError(self.failure)
        if self._segment is None:
            raise BagError(f'bag {self.path} is not open')

    def _fail(self, exc):
        """Record a storage error as the writer's failure and raise it as one BagError."""
        where = self.open_file or self.path / 'metadata.yaml'
        what = (f'{exc.strerror} (errno {exc.errno})' if getattr(exc, 'strerror', None)
                else f'{type(exc).__name__}: {exc}')
        self.failure = (f'{what} while writing {where}; '
                        f'recording stopped. The bag keeps what reached the disk: '
                        f'`robolab bag reindex {self.path}` makes it readable')
        self.abort()
        raise BagError(self.failure) from None

    @property
    def message_count(self):
        return sum(t.message_count for t in self.topics)

    def _full(self, rec, timestamp_ns):
        if self.max_bag_size and rec.size_estimate >= self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns
                    and timestamp_ns - rec.start_ns >= self.max_bag_duration_ns)

    def _start_segment(self):
        from rosbags.rosbag2 import StoragePlugin

        from robolab_ros.bag.flushing import FlushingWriter

        name = f'{self.path.name}_{len(self.files)}'
        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        writer = FlushingWriter(self.path / name, version=METADATA_VERSION,
                                storage_plugin=plugin)
        writer.open()
        self._next_flush = time.monotonic() + self.flush_period_s
        seg = _Segment(writer, self.path / name, FileRecord(name + STORAGE_SUFFIX[self.storage]))
        seg.connections = [self._add_connection(writer, t) for t in self.topics]
        seg.record.size_estimate = FILE_OVERHEAD + sum(_definition_size(t) for t in self.topics)
        self._segment = seg

    @staticmethod
    def _add_connection(writer, topic):
        return writer.add_connection(topic.name, topic.msgtype, msgdef=topic.msgdef,
                                     rihs01=topic.rihs01, serialization_format='cdr',
                                     offered_qos_profiles=topic.offered_qos)

    def _finish_segment(self):
        seg = self._segment
        seg.writer.close()
        self._segment = None
        target = self.path / seg.record.path
        (seg.directory / seg.record.path).replace(target)
        (seg.directory / 'metadata.yaml').unlink(missing_ok=True)
        shutil.rmtree(seg.directory, ignore_errors=True)
        self.files.append(seg.record)

    # -- metadata -----------------------------------------------------------------------------
    def metadata(self):
        """The metadata.yaml content (a dict); called when no file is open."""
        return bag_metadata(self.storage, self.topics, self.files, self.ros_distro)

    def _write_metadata(self):
        write_metadata(self.path, self.metadata())


def bag_metadata(storage, topics, files, ros_distro='jazzy'):
    """The metadata.yaml dict (version 9, as Jazzy writes it) of these topics and files.

    ``topics`` are :class:`TopicRecord` (counts over the whole bag), ``files`` are
    :class:`FileRecord` in order.
    """
    from rosbags.rosbag2.metadata import dump_qos_v9

    counted = [f for f in files if f.message_count]
    start = min((f.start_ns for f in counted), default=NO_MESSAGES_START)
    end = max((f.end_ns for f in counted), default=0)
    total = sum(f.message_count for f in files)
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': storage,
        'duration': {'nanoseconds': max(0, end - start) if total else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': dump_qos_v9(t.offered_qos),
                                'type_description_hash': t.rihs01},
             'message_count': t.message_count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path for f in files],
        'files': [{'path': f.path,
                   'starting_time': {'nanoseconds_since_epoch': f.start_ns},
                   'duration': {'nanoseconds': f.duration_ns},
                   'message_count': f.message_count} for f in files],
        'custom_data': None,
        'ros_distro': ros_distro,
    }}


def write_metadata(path, metadata):
    """Write ``metadata`` to ``path``/metadata.yaml atomically (libyaml: ruamel takes ~50 ms
    for a split bag's)."""
    import yaml

    dumper = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
    text = yaml.dump(metadata, Dumper=dumper, sort_keys=False, default_flow_style=False,
                     width=4096)
    tmp = Path(path) / 'metadata.yaml.tmp'
    tmp.write_text(text, 'utf8')
    tmp.replace(Path(path) / 'metadata.yaml')


def _definition_size(topic):
    """Bytes a topic adds to every file (measured on rosbags' MCAP files).

    Its schema and channel are written twice (data and summary), and its QoS profiles
    (~450 B of YAML each) three times: in the channel twice and in the file's metadata record.
    """
    return (2 * (len(topic.msgdef) + len(topic.name) + len(topic.msgtype))
            + 1400 * max(1, len(topic.offered_qos)))


# -- reading ----------------------------------------------------------------------------------
def read_metadata(path):
    """The ``rosbag2_bagfile_information`` dict of bag directory ``path`` (checked)."""
    from ruamel.yaml import YAML

    path = Path(path)
    if not path.exists():
        raise BagError(f'bag {path} does not exist')
    if not path.is_dir():
        raise BagError(f'bag {path} is not a rosbag2 directory')
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        files = sorted(p.name for p in path.rglob('*') if p.suffix in ('.mcap', '.db3'))
        hint = (f' (storage files {", ".join(files)} without metadata: an unfinished '
                f'recording; `robolab bag reindex {path}` rebuilds it)' if files else '')
        raise BagError(f'bag {path} has no metadata.yaml{hint}')
    try:
        info = YAML(typ='safe').load(meta.read_text('utf8'))['rosbag2_bagfile_information']
        storage = info['storage_identifier']
        info['relative_file_paths'], info['topics_with_message_count']  # noqa: B018
    except Exception as exc:  # noqa: BLE001 - any defect of the file is one error
        raise BagError(f'bag {path}: corrupt metadata.yaml ({type(exc).__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else exc!r})') from None
    if storage not in STORAGE_SUFFIX:
        raise BagError(f'bag {path}: unknown storage {storage!r}; the bag tools read '
                       f'{", ".join(sorted(STORAGE_SUFFIX))}')
    return info


def open_reader(path):
    """An opened ``rosbags.rosbag2.Reader`` of ``path``, or one :class:`BagError`."""
    from rosbags.rosbag2 import Reader

    read_metadata(path)
    try:
        reader = Reader(Path(path))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds
        raise BagError(f'bag {path} cannot be read ({type(exc).__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else exc!r})') from None
    return reader
