"""rosbags' storage writers made crash-tolerant: what is flushed survives a SIGKILL.

rosbags' MCAP writer keeps the open chunk (up to 1 MiB) in memory and buffers the file, and
its sqlite3 writer commits once, at close; a recorder killed with SIGKILL (the OOM killer, a
launcher giving up on it) loses everything of a file that was not closed. These subclasses
add ``flush()``, which :class:`robolab_ros.bag.storage.BagWriter` calls every
``flush_period_s`` (as rosbag2's writer cache flushes to the storage plugin):

- MCAP: the open chunk is closed and written, with its message indexes, in one unbuffered
  write; the chunk carries a CRC-32 of its content (rosbags writes 0, "no checksum"), so a
  damaged chunk is found by every reader. ``good_offset`` is the end of the last chunk written
  whole. The file has no summary or footer until it is closed: ``robolab bag reindex``
  (:mod:`robolab_ros.bag.reindex`) cuts a killed file at its last whole chunk and writes them.
- sqlite3: ``COMMIT``; a killed file is rolled back to the last commit by SQLite itself.

They override rosbags internals (``McapWriter.close_chunk``, its ``PendingChunk``), pinned
by test/test_bag_faults.py.
"""

import errno
import zlib
from collections import defaultdict
from io import BytesIO

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import (McapWriter, PendingChunk, write_record, write_string,
                                          write_uint16, write_uint32, write_uint64)
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

NO_MESSAGES_START = 2**63 - 1


def write_all(raw, data):
    """Write all of ``data`` to the unbuffered file ``raw`` (a short write is retried)."""
    view = memoryview(data)
    while view:
        n = raw.write(view)
        if not n:
            raise OSError(errno.ENOSPC, 'No space left on device')
        view = view[n:]


class FlushingMcapWriter(McapWriter):
    """rosbags' MCAP writer, unbuffered, with ``flush()`` and checksummed chunks."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        self.bio.flush()
        self.bio = self.bio.detach()  # the raw file: every write reaches the kernel at once
        self.good_offset = self.bio.tell()

    def close_chunk(self):
        """Write the pending chunk and its message indexes in one write (replaces rosbags')."""
        chunk = self.chunk
        raw = chunk.bio.getvalue()
        compressed = self.compressor(raw)
        start = self.good_offset
        out = BytesIO()
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, len(raw))
        write_uint32(rec, zlib.crc32(raw))
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        write_record(out, 0x06, rec)
        chunk_length = out.tell()
        offsets = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, start + out.tell()))
            rec = BytesIO()
            write_uint16(rec, cid)
            write_uint32(rec, len(msgs) * 16)
            for stamp, offset in msgs:
                write_uint64(rec, stamp)
                write_uint64(rec, offset)
            write_record(out, 0x07, rec)
        index = BytesIO()  # the chunk index record of the summary, as rosbags builds it
        write_uint64(index, chunk.message_start_time)
        write_uint64(index, chunk.message_end_time)
        write_uint64(index, start)
        write_uint64(index, chunk_length)
        write_uint32(index, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(index, cid)
            write_uint64(index, offset)
        write_uint64(index, out.tell() - chunk_length)
        write_string(index, self.compression)
        write_uint64(index, len(compressed))
        write_uint64(index, len(raw))
        write_all(self.bio, out.getbuffer())
        self.good_offset += out.tell()
        self.chunks.append(index)
        self.chunk = PendingChunk(NO_MESSAGES_START, 0, BytesIO(), defaultdict(list))

    def flush(self):
        """Write the open chunk, if it holds anything (messages, schemas or channels)."""
        if self.chunk.bio.tell():
            self.close_chunk()


class CommittingSqlite3Writer(Sqlite3Writer):
    """rosbags' sqlite3 writer with ``flush()`` = COMMIT."""

    def flush(self):
        self.conn.commit()


class FlushingWriter(Writer):
    """rosbags' rosbag2 ``Writer`` over the flushing storage writers."""

    STORAGE_PLUGINS = {StoragePlugin.SQLITE3: CommittingSqlite3Writer,
                       StoragePlugin.MCAP: FlushingMcapWriter}
