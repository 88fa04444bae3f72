"""``bag reindex``: rebuild a bag's metadata.yaml (and an unfinished MCAP file's index) from
its storage files, as ``ros2 bag reindex`` does; and the check of the storage files that
``bag info`` and ``bag play`` run first.

A recorder killed with SIGKILL (or stopped by a full disk) leaves its finished files, a
metadata.yaml of those (or none), and the open file in its own directory
(``BAG/BAG_N/BAG_N.mcap``, written by :mod:`robolab_ros.bag.flushing`): whole chunks up to
its last flush, perhaps part of a chunk, and no summary or footer. :func:`reindex`

1. moves such a file up into the bag directory (``BAG/BAG_N.mcap``);
2. scans every MCAP file record by record (:func:`scan_mcap`): every chunk's length, its
   CRC-32 and each record inside it. A file without a valid footer (unfinished) is cut at
   the end of its last whole chunk and gets the data end, summary (schemas, channels, chunk
   indexes, statistics, summary offsets) and footer a closed file has, written in place; a
   finished file is left as it is. A finished file with a defect is an error (nothing is
   changed): reindex repairs what a crash leaves, not what was damaged afterwards;
3. opens every sqlite3 file read-write, so SQLite rolls a killed file back to its last commit,
   and checks it (``PRAGMA quick_check``);
4. writes metadata.yaml of all the files (topics, types, offered QoS, type hashes, counts,
   times) in the form :class:`robolab_ros.bag.storage.BagWriter` writes.

:func:`check_storage_files` is the same scan without changing anything: a damaged or unfinished
file is one :class:`BagError` naming the file, the byte offset and what is wrong there.
"""

import mmap
import os
import re
import shutil
import sqlite3
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from robolab_ros.bag.errors import BagError
from robolab_ros.bag.storage import (NO_MESSAGES_START, RESERVE_NAME, STORAGE_SUFFIX, FileRecord,
                                     TopicRecord, bag_metadata, write_metadata)

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, \
    0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 0x07, 0x08, 0x09, 0x0A
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0B, 0x0C, \
    0x0D, 0x0E, 0x0F
FOOTER_SIZE = 1 + 8 + 20 + len(MAGIC)  # opcode, length, summary start/offset start/crc, magic


class _Bad(Exception):
    """A record that does not parse (the message says how)."""


@dataclass
class ChunkScan:
    """One whole chunk of an MCAP file and the message index it needs."""

    offset: int
    length: int  # of the chunk record, opcode and length field included
    start_ns: int
    end_ns: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    index: dict  # channel id -> [(log time ns, offset in the uncompressed chunk)]
    index_offsets: dict = field(default_factory=dict)  # channel id -> offset of its record
    index_end: int = 0  # end of its message index records on disk (0: not all there)


@dataclass
class McapScan:
    """What :func:`scan_mcap` found in one MCAP file."""

    path: Path
    size: int
    schemas: dict = field(default_factory=dict)  # id -> (name, encoding, data)
    channels: dict = field(default_factory=dict)  # id -> (schema id, topic, encoding, meta)
    chunks: list = field(default_factory=list)
    good_end: int = 0  # end of the last whole record of the data section
    data_end: int = 0  # offset of the data end record (0: none)
    finished: bool = False  # a data end record, then a valid footer
    defect: str = ''  # what ended the scan before the data end record
    defect_offset: int = 0

    @property
    def counts(self):
        """{channel id: message count} over the whole chunks."""
        out = {}
        for chunk in self.chunks:
            for cid, entries in chunk.index.items():
                out[cid] = out.get(cid, 0) + len(entries)
        return out

    @property
    def message_count(self):
        return sum(self.counts.values())

    @property
    def start_ns(self):
        return min((c.start_ns for c in self.chunks if c.index), default=NO_MESSAGES_START)

    @property
    def end_ns(self):
        return max((c.end_ns for c in self.chunks if c.index), default=0)


def _u16(buf, pos):
    return struct.unpack_from('<H', buf, pos)[0]


def _u32(buf, pos):
    return struct.unpack_from('<I', buf, pos)[0]


def _u64(buf, pos):
    return struct.unpack_from('<Q', buf, pos)[0]


def _string(buf, pos, end):
    n = _u32(buf, pos)
    if pos + 4 + n > end:
        raise _Bad('a string runs past its record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf8'), pos + 4 + n


def _parse_schema(body):
    end = len(body)
    sid = _u16(body, 0)
    name, pos = _string(body, 2, end)
    encoding, pos = _string(body, pos, end)
    data, _ = _string(body, pos, end)
    return sid, (name, encoding, data)


def _parse_channel(body):
    end = len(body)
    cid, sid = _u16(body, 0), _u16(body, 2)
    topic, pos = _string(body, 4, end)
    encoding, pos = _string(body, pos, end)
    n = _u32(body, pos)
    if pos + 4 + n > end:
        raise _Bad('channel metadata runs past its record')
    return cid, (sid, topic, encoding, bytes(body[pos + 4:pos + 4 + n]))


def _definition(op, body, scan):
    """Keep a schema or channel record in ``scan``; False for any other record."""
    if op == OP_SCHEMA:
        sid, schema = _parse_schema(body)
        scan.schemas[sid] = schema
    elif op == OP_CHANNEL:
        cid, channel = _parse_channel(body)
        scan.channels[cid] = channel
    else:
        return False
    return True


def _records(buf, start, end):
    """(opcode, body start, body end) of the records in ``buf[start:end]``."""
    pos = start
    while pos < end:
        if pos + 9 > end:
            raise _Bad(f'a record header at byte {pos} runs past the end')
        op, length = buf[pos], _u64(buf, pos + 1)
        if pos + 9 + length > end:
            raise _Bad(f'record 0x{op:02x} at byte {pos} ({length} B) runs past the end')
        yield op, pos + 9, pos + 9 + length
        pos += 9 + length


def _parse_chunk(body, offset, length, scan):
    if len(body) < 40:
        raise _Bad(f'chunk record of {len(body)} B is too short')
    start_ns, end_ns, usize, crc = struct.unpack_from('<QQQI', body, 0)
    compression, pos = _string(body, 28, len(body))
    csize = _u64(body, pos)
    pos += 8
    if pos + csize > len(body):
        raise _Bad('chunk data runs past its record')
    data = body[pos:pos + csize]
    if compression:
        from rosbags.rosbag2.storage_mcap import DECOMPRESSORS

        if compression not in DECOMPRESSORS:
            raise _Bad(f'unknown chunk compression {compression!r}')
        try:
            data = DECOMPRESSORS[compression](bytes(data), usize)
        except Exception as exc:  # noqa: BLE001 - any decoder error is a bad chunk
            raise _Bad(f'chunk does not decompress ({type(exc).__name__})') from None
    if len(data) != usize:
        raise _Bad(f'chunk holds {len(data)} B, its header says {usize}')
    if crc and zlib.crc32(data) != crc:
        raise _Bad('chunk checksum (CRC-32) mismatch')
    chunk = ChunkScan(offset, length, start_ns, end_ns, compression, csize, usize, {})
    for op, a, b in _records(data, 0, usize):
        rec = data[a:b]
        if _definition(op, rec, scan):
            continue
        if op == OP_MESSAGE:
            if len(rec) < 22:
                raise _Bad(f'message record of {len(rec)} B is too short')
            cid, log_time = _u16(rec, 0), _u64(rec, 6)
            if cid not in scan.channels:
                raise _Bad(f'message on unknown channel {cid}')
            if not start_ns <= log_time <= end_ns:
                raise _Bad(f'message time {log_time} outside the chunk\'s {start_ns}..{end_ns}')
            chunk.index.setdefault(cid, []).append((log_time, a - 9))
        else:
            raise _Bad(f'unexpected record 0x{op:02x} inside a chunk')
    return chunk


def _parse_message_index(body, chunk):
    cid = _u16(body, 0)
    n = _u32(body, 2)
    if 6 + n != len(body) or n % 16:
        raise _Bad('message index of the wrong length')
    entries = list(struct.iter_unpack('<QQ', body[6:]))
    if chunk.index and entries != chunk.index.get(cid):
        raise _Bad(f'message index of channel {cid} does not match its chunk')
    return cid


def scan_mcap(path):
    """Scan MCAP file ``path`` record by record (a :class:`McapScan`).

    The data section: every record's length, every chunk's checksum and the records inside
    it, every message index against its chunk. The scan stops at the data end record, or at
    the first record that is cut short or does not parse (``defect``, ``defect_offset``);
    ``good_end`` is then where the whole records end. A file with a footer has its summary
    checked against the data too (:func:`_check_summary`).
    """
    path = Path(path)
    scan = McapScan(path, path.stat().st_size)
    if scan.size < len(MAGIC) + 9:
        scan.defect = f'{scan.size} B: too short for an MCAP file'
        return scan
    with open(path, 'rb') as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
        _scan(memoryview(buf), scan)
    return scan


def _scan(buf, scan):
    size = scan.size
    if bytes(buf[:8]) != MAGIC:
        scan.defect = 'no MCAP magic at the start: not an MCAP file'
        return
    if buf[8] != OP_HEADER or 17 + _u64(buf, 9) > size:
        scan.defect = 'no MCAP header record'
        scan.defect_offset = 8
        return
    pos = scan.good_end = 17 + _u64(buf, 9)
    pending = None  # the last chunk, while its message index records come
    try:
        while True:
            if pos + 9 > size:
                raise _Bad('the file ends without a footer')
            op, length = buf[pos], _u64(buf, pos + 1)
            end = pos + 9 + length
            if end > size:
                raise _Bad(f'record 0x{op:02x} of {length} B runs past the end of the file')
            body = buf[pos + 9:end]
            if op == OP_MESSAGE_INDEX:
                if pending is None:
                    raise _Bad('message index without a chunk before it')
                cid = _parse_message_index(body, pending)
                pending.index_offsets[cid] = pos
                if set(pending.index_offsets) == set(pending.index):
                    pending.index_end = end
            else:
                if pending is not None and not pending.index_end:
                    raise _Bad('a chunk\'s message indexes are incomplete')
                pending = None
                if op == OP_CHUNK:
                    pending = _parse_chunk(body, pos, end - pos, scan)
                    if not pending.index:
                        pending.index_end = end
                    scan.chunks.append(pending)
                elif _definition(op, body, scan) or op in (OP_METADATA, OP_ATTACHMENT):
                    pass
                elif op == OP_DATA_END:
                    scan.data_end = pos
                    scan.good_end = pos
                    break
                elif op == OP_MESSAGE:
                    raise _Bad('a message outside chunks (the bag tools write chunked files)')
                else:
                    raise _Bad(f'unexpected record opcode 0x{op:02x} in the data section')
            scan.good_end = pos = end
    except Exception as exc:  # noqa: BLE001 - whatever does not parse is the defect
        scan.defect = str(exc) if isinstance(exc, _Bad) else \
            f'a record does not parse ({type(exc).__name__}: {exc})'
        scan.defect_offset = pos
        return
    foot = size - FOOTER_SIZE
    scan.finished = (bytes(buf[size - len(MAGIC):]) == MAGIC and foot > scan.data_end
                     and buf[foot] == OP_FOOTER and _u64(buf, foot + 1) == 20)
    if scan.finished:
        try:
            _check_summary(buf, scan, foot)
        except Exception as exc:  # noqa: BLE001 - whatever does not parse is the defect
            scan.finished = False
            scan.defect = (f'the summary does not match the data ({exc})' if isinstance(exc, _Bad)
                           else f'the summary does not parse ({exc})')
            scan.defect_offset = getattr(exc, 'offset', foot)


def _check_summary(buf, scan, foot):
    """The summary section (schemas, channels, chunk indexes, statistics) against the data."""
    summary_start, offsets_start = _u64(buf, foot + 9), _u64(buf, foot + 17)
    if not summary_start:
        return  # no summary: readers scan the data section, checked above
    if not scan.data_end < summary_start <= foot or not (
            offsets_start == 0 or summary_start <= offsets_start <= foot):
        raise _Bad(f'the footer points at byte {summary_start}, outside the summary')
    chunks = {c.offset: c for c in scan.chunks}
    indexed = 0
    at = [summary_start]  # the record being checked, for the error
    try:
        for op, a, b in _records(buf, summary_start, foot):
            at[0] = a - 9
            indexed += _check_summary_record(op, buf[a:b], scan, chunks, summary_start, foot)
    except Exception as exc:  # noqa: BLE001 - said with the offset of the record
        exc.offset = at[0]
        raise
    if indexed and indexed != len(scan.chunks):
        raise _Bad(f'the summary indexes {indexed} of the {len(scan.chunks)} chunks')


def _check_summary_record(op, body, scan, chunks, summary_start, foot):
    """Check one summary record against the data; 1 for a chunk index, else 0."""
    if op == OP_SCHEMA:
        sid, schema = _parse_schema(body)
        if scan.schemas.get(sid, schema) != schema:
            raise _Bad(f'schema {sid} differs from the one in the data')
    elif op == OP_CHANNEL:
        cid, channel = _parse_channel(body)
        if scan.channels.get(cid, channel) != channel:
            raise _Bad(f'channel {cid} differs from the one in the data')
    elif op == OP_CHUNK_INDEX:
        start_ns, end_ns, offset, length = struct.unpack_from('<QQQQ', body, 0)
        c = chunks.get(offset)
        n = _u32(body, 32)
        offsets = dict(struct.iter_unpack('<HQ', body[36:36 + n]))
        if c is None or (start_ns, end_ns, length) != (c.start_ns, c.end_ns, c.length) \
                or offsets != c.index_offsets:
            raise _Bad('a chunk index does not match a chunk of the data')
        return 1
    elif op == OP_STATISTICS:
        total = _u64(body, 0)
        n = _u32(body, 42)
        per = dict(struct.iter_unpack('<HQ', body[46:46 + n]))
        if total != scan.message_count or {k: v for k, v in per.items() if v} != \
                {k: v for k, v in scan.counts.items() if v}:
            raise _Bad(f'statistics say {total} messages, the chunks hold '
                       f'{scan.message_count}')
    elif op == OP_SUMMARY_OFFSET:
        start, length = _u64(body, 1), _u64(body, 9)
        if not summary_start <= start <= start + length <= foot:
            raise _Bad(f'a summary offset points at byte {start}, outside the summary')
    elif op not in (OP_METADATA_INDEX, OP_ATTACHMENT_INDEX):
        raise _Bad(f'unexpected record opcode 0x{op:02x} in the summary')
    return 0


# -- repairing an MCAP file -------------------------------------------------------------------
def _record(out, op, body):
    out.write(bytes([op]) + struct.pack('<Q', len(body)) + body)


def _str(text):
    data = text.encode('utf8')
    return struct.pack('<I', len(data)) + data


def repair_mcap(scan):
    """Cut an unfinished file after its last whole record and write its summary and footer.

    The message indexes the last chunk lacks are written first; the file is then what a
    closed file of :mod:`robolab_ros.bag.flushing` is. Returns the number of bytes cut off.
    """
    cut = scan.good_end
    out = BytesIO()

    def here():
        return cut + out.tell()

    last = scan.chunks[-1] if scan.chunks else None
    if last is not None and not last.index_end:  # the index records after it are not all there
        for cid, entries in last.index.items():
            if cid not in last.index_offsets:
                last.index_offsets[cid] = here()
                _record(out, OP_MESSAGE_INDEX, struct.pack('<HI', cid, 16 * len(entries))
                        + b''.join(struct.pack('<QQ', t, o) for t, o in entries))
        last.index_end = here()
    _record(out, OP_DATA_END, struct.pack('<I', 0))
    groups = []  # (opcode, start, length) of each summary group, for the summary offsets

    def group(op, records):
        start = here()
        for rec in records:
            _record(out, op, rec)
        if here() > start:
            groups.append((op, start, here() - start))

    summary_start = here()
    group(OP_SCHEMA, [struct.pack('<H', sid) + _str(name) + _str(enc) + _str(data)
                      for sid, (name, enc, data) in sorted(scan.schemas.items())])
    group(OP_CHANNEL, [struct.pack('<HH', cid, sid) + _str(topic) + _str(enc)
                       + struct.pack('<I', len(meta)) + meta
                       for cid, (sid, topic, enc, meta) in sorted(scan.channels.items())])
    group(OP_CHUNK_INDEX, [_chunk_index(c) for c in scan.chunks])
    counts = scan.counts
    stats = b''.join(struct.pack('<HQ', cid, n) for cid, n in sorted(counts.items()))
    group(OP_STATISTICS, [struct.pack('<QHIIIIQQ', sum(counts.values()), len(scan.schemas),
                                      len(scan.channels), 0, 0, len(scan.chunks),
                                      scan.start_ns if counts else 0, scan.end_ns)
                          + struct.pack('<I', len(stats)) + stats])
    offsets_start = here()
    for op, start, length in groups:
        _record(out, OP_SUMMARY_OFFSET, bytes([op]) + struct.pack('<QQ', start, length))
    _record(out, OP_FOOTER, struct.pack('<QQI', summary_start, offsets_start, 0))
    out.write(MAGIC)
    with open(scan.path, 'r+b') as f:
        f.truncate(cut)
        f.seek(cut)
        f.write(out.getbuffer())
        f.flush()
        os.fsync(f.fileno())
    return scan.size - cut


def _chunk_index(c):
    offsets = b''.join(struct.pack('<HQ', cid, off)
                       for cid, off in sorted(c.index_offsets.items(), key=lambda x: x[1]))
    return (struct.pack('<QQQQ', c.start_ns, c.end_ns, c.offset, c.length)
            + struct.pack('<I', len(offsets)) + offsets
            + struct.pack('<Q', c.index_end - c.offset - c.length) + _str(c.compression)
            + struct.pack('<QQ', c.compressed_size, c.uncompressed_size))


# -- reading what a file holds ----------------------------------------------------------------
@dataclass
class FileIndex:
    """What one storage file holds: per topic (name, type) its definition, QoS and count."""

    path: Path
    topics: dict  # (name, type) -> {'msgdef', 'rihs01', 'qos', 'count'}
    start_ns: int
    end_ns: int
    message_count: int
    note: str  # 'complete', or what the repair did


def _rihs01(msgtype, msgdef):
    """The type hash of a stored definition ('' if it does not parse)."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(msgdef, msgtype))
        return store.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - no hash is what the metadata can then say
        return ''


def _mcap_index(scan, note):
    from rosbags.rosbag2.storage_mcap import get_qos

    counts = scan.counts
    topics = {}
    for cid, (sid, topic, _, meta) in sorted(scan.channels.items()):
        name, _, msgdef = scan.schemas.get(sid, ('', '', ''))
        key = (topic, name)
        entry = topics.setdefault(key, {'msgdef': msgdef, 'rihs01': '', 'qos': [], 'count': 0})
        try:
            entry['qos'] += get_qos(meta)
        except Exception:  # noqa: BLE001, S110 - QoS unknown; the player falls back
            pass
        entry['count'] += counts.get(cid, 0)
    for (_, msgtype), entry in topics.items():
        entry['rihs01'] = _rihs01(msgtype, entry['msgdef'])
    return FileIndex(scan.path, topics, scan.start_ns, scan.end_ns, scan.message_count, note)


def index_mcap(path):
    """The :class:`FileIndex` of an MCAP file, after repairing it if it is unfinished."""
    scan = scan_mcap(path)
    if scan.finished:
        return _mcap_index(scan, 'complete')
    where = f'{path.name} is damaged at byte {scan.defect_offset} of {scan.size}'
    if scan.data_end or _finished_footer(path):
        raise BagError(f'{where}: {scan.defect or "no valid footer after the data end"}; it '
                       'was closed, so it was damaged afterwards: not changed')
    if not scan.good_end:
        raise BagError(f'{where}: {scan.defect}; nothing to recover')
    try:
        cut = repair_mcap(scan)
    except OSError as exc:
        raise BagError(f'writing the index of {path}: {exc.strerror or exc}; free some space '
                       'and run reindex again') from None
    rescan = scan_mcap(path)
    if not rescan.finished:
        raise BagError(f'{path.name} is still unreadable after the repair ({rescan.defect} at '
                       f'byte {rescan.defect_offset})')
    note = (f'unfinished: {scan.defect} at byte {scan.defect_offset}; '
            + (f'{cut} B after the last whole chunk cut off, ' if cut else '')
            + 'index written')
    return _mcap_index(rescan, note)


def index_sqlite(path):
    """The :class:`FileIndex` of a .db3 file (opened read-write: SQLite rolls a killed file
    back to its last commit)."""
    try:
        db = sqlite3.connect(f'file:{path}?mode=rw', uri=True)
        try:
            check = db.execute('PRAGMA quick_check').fetchone()[0]
            if check != 'ok':
                raise BagError(f'{path.name} is damaged (sqlite quick_check: '
                               f'{"; ".join(check.splitlines()[:3])}); SQLite cannot repair it')
            rows = db.execute('SELECT id, name, type, offered_qos_profiles, '
                              'type_description_hash FROM topics').fetchall()
            defs = dict(db.execute('SELECT topic_type, encoded_message_definition FROM '
                                   'message_definitions').fetchall())
            stats = {tid: (n, lo, hi) for tid, n, lo, hi in db.execute(
                'SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages '
                'GROUP BY topic_id')}
        finally:
            db.close()
    except sqlite3.Error as exc:
        raise BagError(f'{path.name} cannot be read by SQLite ({exc})') from None
    from rosbags.rosbag2.metadata import parse_qos

    topics = {}
    for tid, name, msgtype, qos, rihs01 in rows:
        try:
            offered = parse_qos(qos)
        except Exception:  # noqa: BLE001 - QoS unknown; the player falls back
            offered = []
        n = stats.get(tid, (0, None, None))[0]
        topics[(name, msgtype)] = {'msgdef': defs.get(msgtype, ''), 'qos': offered,
                                   'count': n, 'rihs01': rihs01}
    counted = [s for s in stats.values() if s[0]]
    return FileIndex(path, topics, min((s[1] for s in counted), default=NO_MESSAGES_START),
                     max((s[2] for s in counted), default=0), sum(s[0] for s in counted),
                     'complete')


# -- the bag ------------------------------------------------------------------------------------
def _number(path):
    m = re.search(r'_(\d+)$', path.stem)
    return (int(m.group(1)) if m else -1, path.name)


def storage_files(bag):
    """The storage files of bag directory ``bag`` in order, and the unfinished ones found in
    their own directory (``BAG/BAG_N/BAG_N.ext``): ``(files, nested)``."""
    files, nested = [], []
    for p in sorted(bag.iterdir()):
        if p.is_file() and p.suffix in ('.mcap', '.db3'):
            files.append(p)
        elif p.is_dir():
            for ext in ('.mcap', '.db3'):
                inner = p / f'{p.name}{ext}'
                if inner.is_file():
                    nested.append(inner)
    return files, nested


def _move_up(inner, bag):
    """Move an unfinished file out of its own directory into the bag directory."""
    target = bag / inner.name
    if target.exists():
        raise BagError(f'{inner} and {target} both exist; move one away and run reindex again')
    if inner.suffix == '.db3':  # let SQLite roll back beside its journal first
        index_sqlite(inner)
    inner.replace(target)
    for leftover in inner.parent.iterdir():
        if leftover.name != 'metadata.yaml':
            return target  # something of the user's: leave the directory
    shutil.rmtree(inner.parent, ignore_errors=True)
    return target


@dataclass
class ReindexResult:
    """What :func:`reindex` found and did, file by file."""

    path: Path
    storage: str
    files: list  # FileIndex, in order
    message_count: int
    metadata: dict


def reindex(path):
    """Rebuild bag ``path``'s metadata.yaml from its storage files (see the module docstring).

    Raises :class:`BagError` when ``path`` is no bag directory, holds no storage files, mixes
    storage formats, or a file cannot be recovered (nothing is written then).
    """
    bag = Path(path)
    if not bag.is_dir():
        raise BagError(f'bag {bag} does not exist' if not bag.exists() else
                       f'bag {bag} is not a directory')
    files, nested = storage_files(bag)
    suffixes = {p.suffix for p in files + nested}
    if not suffixes:
        raise BagError(f'bag {bag} has no storage files (.mcap or .db3)')
    if len(suffixes) > 1:
        raise BagError(f'bag {bag} mixes storage formats {sorted(suffixes)}')
    storage = {v: k for k, v in STORAGE_SUFFIX.items()}[suffixes.pop()]
    old = _old_metadata(bag)
    rolled_back = {p.name for p in nested if Path(f'{p}-journal').exists()}
    files = sorted(files + [_move_up(p, bag) for p in nested], key=_number)
    (bag / RESERVE_NAME).unlink(missing_ok=True)  # the space a killed recorder held
    index = index_mcap if storage == 'mcap' else index_sqlite
    indexed = [index(p) for p in files]
    for fi in indexed:
        if fi.path.name in rolled_back:
            fi.note = 'unfinished: SQLite rolled it back to its last commit'
        elif fi.path.suffix == '.db3' and fi.path.name in {p.name for p in nested}:
            fi.note = 'unfinished: what it had committed is kept'

    topics = {}
    records = []
    for fi in indexed:
        records.append(FileRecord(fi.path.name, fi.start_ns, fi.end_ns, fi.message_count))
        for (name, msgtype), e in fi.topics.items():
            t = topics.get((name, msgtype))
            if t is None:
                t = topics[(name, msgtype)] = TopicRecord(
                    name, msgtype, e['msgdef'], e['rihs01'] or old.get((name, msgtype), ''),
                    [])
            for q in e['qos']:
                if q not in t.offered_qos:
                    t.offered_qos.append(q)
            t.message_count += e['count']
    distro = 'jazzy'
    meta = bag_metadata(storage, list(topics.values()), records, distro)
    try:
        write_metadata(bag, meta)
    except OSError as exc:
        raise BagError(f'writing {bag / "metadata.yaml"}: {exc.strerror or exc}') from None
    return ReindexResult(bag, storage, indexed, sum(f.message_count for f in indexed), meta)


def _old_metadata(bag):
    """{(topic, type): type hash} of an existing metadata.yaml (empty if there is none)."""
    try:
        from robolab_ros.bag.storage import read_metadata

        info = read_metadata(bag)
        return {(t['topic_metadata']['name'], t['topic_metadata']['type']):
                t['topic_metadata'].get('type_description_hash', '')
                for t in info['topics_with_message_count']}
    except Exception:  # noqa: BLE001 - a missing or garbled one is what reindex replaces
        return {}


def format_reindex(result):
    """The lines ``bag reindex`` prints."""
    meta = result.metadata['rosbag2_bagfile_information']
    lines = [f'reindexed {result.path}: {len(result.files)} {result.storage} file'
             f'{"s" if len(result.files) != 1 else ""}, {result.message_count} messages, '
             f'{meta["duration"]["nanoseconds"] / 1e9:.3f} s; metadata.yaml written']
    for fi in result.files:
        lines.append(f'  {fi.path.name}: {fi.message_count} messages ({fi.note})')
    return '\n'.join(lines)


# -- checking before reading ------------------------------------------------------------------
def check_storage_files(path, meta):
    """Raise one :class:`BagError` if a storage file of the bag is damaged or unfinished.

    MCAP: the whole data section is scanned (chunk lengths and checksums); sqlite3:
    ``PRAGMA quick_check``. ``meta`` is the bag's checked metadata dict.
    """
    bag = Path(path)
    for name in meta['relative_file_paths']:
        file = bag / Path(name).name
        if not file.is_file():
            raise BagError(f'bag {bag}: storage file {name} is missing')
        if meta['storage_identifier'] == 'mcap':
            try:
                scan = scan_mcap(file)
            except (OSError, ValueError) as exc:
                raise BagError(f'bag {bag}: {name} cannot be read ({exc})') from None
            if scan.defect or not scan.finished:
                what = scan.defect or 'no valid footer after the data'
                hint = ('an unfinished recording? `robolab bag reindex` recovers the messages '
                        'before it' if not scan.data_end and not _finished_footer(file)
                        else 'the file was damaged after it was closed')
                raise BagError(f'bag {bag}: {name} is damaged at byte {scan.defect_offset} '
                               f'of {scan.size}: {what} ({hint})')
        else:
            _check_sqlite(bag, file)


def _finished_footer(file):
    size = file.stat().st_size
    if size < FOOTER_SIZE:
        return False
    with open(file, 'rb') as f:
        f.seek(size - FOOTER_SIZE)
        tail = f.read()
    return tail[0] == OP_FOOTER and tail.endswith(MAGIC)


def _check_sqlite(bag, file):
    if Path(f'{file}-journal').exists() or Path(f'{file}-wal').exists():
        raise BagError(f'bag {bag}: {file.name} has an uncommitted journal (an unfinished '
                       'recording? `robolab bag reindex` rolls it back)')
    try:
        db = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
        try:
            check = db.execute('PRAGMA quick_check').fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error as exc:
        raise BagError(f'bag {bag}: {file.name} cannot be read by SQLite ({exc})') from None
    if check != 'ok':
        raise BagError(f'bag {bag}: {file.name} is damaged (sqlite quick_check: '
                       f'{"; ".join(check.splitlines()[:3])})')
