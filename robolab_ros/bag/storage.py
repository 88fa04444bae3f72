"""rosbag2 directories on disk: a splitting writer over rosbags' writer, and a checked reader.

rosbags writes one storage file per bag and no splitting, so :class:`BagWriter` runs one
``rosbags.rosbag2.Writer`` per file (``BAG/BAG_0.mcap``, ``BAG/BAG_1.mcap``, … as Jazzy names
them) and writes the bag's ``metadata.yaml`` itself, in the version-9 form Jazzy's rosbag2
writes: ``offered_qos_profiles`` as a YAML list of profiles with policy names
(``reliable``, ``transient_local``, …), ``type_description_hash``, per-file entries and
``ros_distro``. The metadata is rewritten after every finished file, so a recorder killed
with SIGKILL still leaves a readable bag of its finished files.
"""

import shutil
from dataclasses import dataclass, field
from pathlib import Path

from robolab_ros.bag.errors import BagError

METADATA_VERSION = 9  # what Jazzy's rosbag2 (0.26) writes
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
MCAP_RECORD_OVERHEAD = 31 + 16  # a message record's header + its message-index entry
FILE_OVERHEAD = 1500  # header, footer, indexes, statistics and metadata of one file
MIN_SPLIT_SIZE = 86016  # rosbag2's minimum --max-bag-size (sqlite3 plugin), used for both
NO_MESSAGES_START = 2**63 - 1  # starting time rosbags/rosbag2 write for an empty bag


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
    """

    def __init__(self, path, storage='mcap', max_bag_size=0, max_bag_duration_ns=0,
                 ros_distro=None):
        self.path = Path(path)
        self.storage = check_storage(storage)
        if max_bag_size < 0 or max_bag_duration_ns < 0:
            raise BagError(f'max bag size ({max_bag_size} B) and duration '
                           f'({max_bag_duration_ns} ns) must be >= 0')
        if 0 < max_bag_size < MIN_SPLIT_SIZE:
            raise BagError(f'max bag size {max_bag_size} B is below the minimum '
                           f'{MIN_SPLIT_SIZE} B (every file repeats the message definitions '
                           'and the QoS of all topics)')
        if self.path.exists():
            raise BagError(f'{self.path} exists already; not overwriting it')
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
        except OSError as exc:
            raise BagError(f'cannot create bag directory {self.path}: {exc.strerror}') from None
        self._start_segment()
        return self

    def add_topic(self, name, msgtype, msgdef, rihs01, offered_qos=()):
        """Register a topic; returns its id for :meth:`write`."""
        if name in self._ids:
            raise BagError(f'topic {name} is already in bag {self.path}')
        self._ids[name] = len(self.topics)
        self.topics.append(TopicRecord(name, msgtype, msgdef, rihs01, list(offered_qos)))
        self._segment.connections.append(self._add_connection(self._segment.writer,
                                                              self.topics[-1]))
        self._segment.record.size_estimate += _definition_size(self.topics[-1])
        return self._ids[name]

    def write(self, topic_id, timestamp_ns, data):
        """Append one serialized (CDR) message with bag time ``timestamp_ns``."""
        rec = self._segment.record
        if rec.message_count and self._full(rec, timestamp_ns):
            self._finish_segment()
            self._write_metadata()
            self._start_segment()
            rec = self._segment.record
        self._segment.writer.write(self._segment.connections[topic_id], timestamp_ns, data)
        rec.message_count += 1
        rec.start_ns = min(rec.start_ns, timestamp_ns)
        rec.end_ns = max(rec.end_ns, timestamp_ns)
        rec.size_estimate += len(data) + MCAP_RECORD_OVERHEAD
        self.topics[topic_id].message_count += 1

    def close(self):
        """Finish the current file and write metadata.yaml; returns the file records.

        Closing a closed (or never opened) writer does nothing.
        """
        if self._segment is not None:
            self._finish_segment()
            self._write_metadata()
        return list(self.files)

    def abort(self):
        """Give up on the current file (the bag keeps its finished files and metadata)."""
        seg, self._segment = self._segment, None
        if seg is not None:
            seg.writer.abort()

    @property
    def message_count(self):
        return sum(t.message_count for t in self.topics)

    def _full(self, rec, timestamp_ns):
        if self.max_bag_size and rec.size_estimate >= self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns
                    and timestamp_ns - rec.start_ns >= self.max_bag_duration_ns)

    def _start_segment(self):
        from rosbags.rosbag2 import StoragePlugin, Writer

        name = f'{self.path.name}_{len(self.files)}'
        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        writer = Writer(self.path / name, version=METADATA_VERSION, storage_plugin=plugin)
        writer.open()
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
        seg, self._segment = self._segment, None
        seg.writer.close()
        target = self.path / seg.record.path
        (seg.directory / seg.record.path).replace(target)
        (seg.directory / 'metadata.yaml').unlink(missing_ok=True)
        shutil.rmtree(seg.directory, ignore_errors=True)
        self.files.append(seg.record)

    # -- metadata -----------------------------------------------------------------------------
    def metadata(self):
        """The metadata.yaml content (a dict); called when no file is open."""
        from rosbags.rosbag2.metadata import dump_qos_v9

        counted = [f for f in self.files if f.message_count]
        start = min((f.start_ns for f in counted), default=NO_MESSAGES_START)
        end = max((f.end_ns for f in counted), default=0)
        total = sum(f.message_count for f in self.files)
        return {'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': self.storage,
            'duration': {'nanoseconds': max(0, end - start) if total else 0},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': dump_qos_v9(t.offered_qos),
                                    'type_description_hash': t.rihs01},
                 'message_count': t.message_count}
                for t in self.topics],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path for f in self.files],
            'files': [{'path': f.path,
                       'starting_time': {'nanoseconds_since_epoch': f.start_ns},
                       'duration': {'nanoseconds': f.duration_ns},
                       'message_count': f.message_count} for f in self.files],
            'custom_data': None,
            'ros_distro': self.ros_distro,
        }}

    def _write_metadata(self):
        """Write metadata.yaml atomically (libyaml: ruamel takes ~50 ms for a split bag's)."""
        import yaml

        dumper = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
        text = yaml.dump(self.metadata(), Dumper=dumper, sort_keys=False,
                         default_flow_style=False, width=4096)
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(text, 'utf8')
        tmp.replace(self.path / 'metadata.yaml')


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
                'recording)' if files else '')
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
