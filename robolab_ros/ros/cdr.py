"""The 500 Hz loop's two messages as CDR bytes: sensor_msgs/JointState and
std_msgs/Float64MultiArray, read from raw subscriptions and published as bytes.

Why: rclpy turns every message into Python objects and back (JointState: a header, a list of
seven ``str``, three ``array.array``), and at 500 Hz that conversion is a fifth of what a
plant or a controller spends on messages. Measured here (2026-12-17, a 500 Hz JointState
publisher and an echoing Float64MultiArray subscriber, 10 s, two runs each): typed 17.1-17.4 %
+ 16.6-17.9 % of a core, bytes 13.8-14.1 % + 12.3-13.1 %.

The bytes are XCDR1 little endian, what rmw_fastrtps writes: a 4-byte encapsulation header
``00 01 00 00``, then the fields in order, each aligned to its size counted from the end of
that header (strings are a uint32 length including the NUL, then the characters and the NUL;
sequences a uint32 count, then the elements). A message's *layout* is everything but its
stamp and its numbers: the encapsulation, frame id, joint names and array lengths. A
publisher keeps one layout, so the reader learns it from the first message (decoded by
rclpy's own ``deserialize_message``) and then reads the numbers of every message with the same
layout straight from the bytes; any other message goes through rclpy again, so the shortcut
never gives a different answer (``test/test_cdr.py`` checks both paths against rclpy's
``serialize_message``).
"""

import struct

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

ENCAPSULATION = b'\x00\x01\x00\x00'      # CDR, little endian
_BODY = len(ENCAPSULATION)                 # alignment counts from here
_STAMP = struct.Struct('<iI')              # builtin_interfaces/Time: int32 sec, uint32 nanosec
_U32 = struct.Struct('<I')


def _align(offset, size):
    """``offset`` (from the start of the bytes) moved up to a multiple of ``size`` of the body."""
    body = offset - _BODY
    return _BODY + (body + size - 1) // size * size


class JointStateLayout:
    """Where everything of one JointState layout sits: ``frame_id``, ``names`` and the lengths
    of position, velocity and effort fix every offset.

    ``fields`` are the (offset, bytes) of what is not a number: the frame id, the names and
    the array counts. Padding is not among them: rmw_fastrtps leaves its bytes as they were in
    its buffer, so they differ between messages of one layout.
    """

    def __init__(self, frame_id, names, n_position, n_velocity, n_effort):
        self.names = tuple(names)
        self.counts = (n_position, n_velocity, n_effort)
        fields = []
        off = self._string(fields, _BODY + _STAMP.size, frame_id)
        off = self._count(fields, off, len(self.names))
        for name in self.names:
            off = self._string(fields, off, name)
        self.data_at = []
        for count in self.counts:
            off = self._count(fields, off, count)
            if count:
                off = _align(off, 8)
            self.data_at.append(off)
            off += 8 * count
        self.size = off
        self.fields = _merge(fields)
        # the three arrays as slices of one float64 view that starts at the positions: the
        # count and padding between two arrays are 8 bytes, one float64 of the view
        start = next((at for at, c in zip(self.data_at, self.counts) if c), self.size)
        self.slices = [slice((at - start) // 8, (at - start) // 8 + c) if c else slice(0, 0)
                       for at, c in zip(self.data_at, self.counts)]
        self.span = (start, (self.size - start) // 8)

    @staticmethod
    def _string(fields, off, text):
        off = _align(off, 4)
        data = text.encode()
        fields.append((off, _U32.pack(len(data) + 1) + data + b'\0'))
        return off + 4 + len(data) + 1

    @staticmethod
    def _count(fields, off, count):
        off = _align(off, 4)
        fields.append((off, _U32.pack(count)))
        return off + 4

    def matches(self, raw):
        """Whether ``raw`` has this layout (bytes after ``size`` are ignored: rclpy sends
        a few when an array is empty)."""
        if len(raw) < self.size:
            return False
        for at, b in self.fields:
            if raw[at:at + len(b)] != b:
                return False
        return True

    def template(self):
        """Bytes of this layout with every number 0 and every padding byte 0."""
        buf = bytearray(self.size)
        buf[:_BODY] = ENCAPSULATION
        for at, b in self.fields:
            buf[at:at + len(b)] = b
        return buf


def _merge(fields):
    """Adjacent (offset, bytes) fields joined, so a layout is checked in a few comparisons."""
    merged = []
    for at, b in fields:
        if merged and merged[-1][0] + len(merged[-1][1]) == at:
            merged[-1] = (merged[-1][0], merged[-1][1] + b)
        else:
            merged.append((at, b))
    return merged


class JointStateBytes:
    """Read JointState bytes: ``read(raw) -> (sec, nanosec, names, position, velocity, effort)``,
    the arrays as read-only float64 numpy arrays in the message's own joint order."""

    def __init__(self):
        self.layout = None

    def read(self, raw):
        layout = self.layout
        if layout is None or not layout.matches(raw):
            return self._learn(raw)
        sec, nanosec = _STAMP.unpack_from(raw, _BODY)
        start, count = layout.span
        view = np.frombuffer(raw, '<f8', count, start)
        p, v, e = layout.slices
        return sec, nanosec, layout.names, view[p], view[v], view[e]

    def _learn(self, raw):
        msg = deserialize_message(raw, JointState)
        layout = JointStateLayout(msg.header.frame_id, msg.name, len(msg.position),
                                  len(msg.velocity), len(msg.effort))
        self.layout = layout if raw[:_BODY] == ENCAPSULATION and layout.matches(raw) else None
        stamp = msg.header.stamp
        return (stamp.sec, stamp.nanosec, tuple(msg.name), np.asarray(msg.position, float),
                np.asarray(msg.velocity, float), np.asarray(msg.effort, float))


class JointStateWriter:
    """Write JointState bytes for fixed ``names`` (and ``frame_id``): ``encode(sec, nanosec,
    position, velocity, effort) -> bytes``, each array of ``len(names)`` values."""

    def __init__(self, names, frame_id=''):
        n = len(names)
        self.layout = JointStateLayout(frame_id, names, n, n, n)
        self._buf = self.layout.template()
        self._arrays = [np.frombuffer(self._buf, '<f8', n, at) for at in self.layout.data_at]

    def encode(self, sec, nanosec, position, velocity, effort):
        _STAMP.pack_into(self._buf, _BODY, sec, nanosec)
        for dst, src in zip(self._arrays, (position, velocity, effort)):
            dst[:] = src
        return bytes(self._buf)


# std_msgs/Float64MultiArray: layout.dim (a sequence of MultiArrayDimension), layout.data_offset
# (uint32), data (sequence of float64). Without dimensions, the bytes are: count 0, offset,
# the data count, 4 bytes of padding, the data.
_F64_DIMS, _F64_OFFSET, _F64_COUNT, _F64_DATA = 4, 8, 12, 20


def read_float64_array(raw):
    """``data`` of Float64MultiArray bytes as a float64 numpy array (a read-only view when the
    message has no ``layout.dim``, which is what every command of the loop is)."""
    if len(raw) >= _F64_COUNT + 4 and raw[:_BODY] == ENCAPSULATION and \
            _U32.unpack_from(raw, _F64_DIMS)[0] == 0:
        count = _U32.unpack_from(raw, _F64_COUNT)[0]
        if count == 0:
            return np.empty(0)
        if len(raw) >= _F64_DATA + 8 * count:
            return np.frombuffer(raw, '<f8', count, _F64_DATA)
    return np.asarray(deserialize_message(raw, Float64MultiArray).data, float)


class Float64ArrayWriter:
    """Write Float64MultiArray bytes of ``n`` values and no ``layout``: ``encode(data)``."""

    def __init__(self, n):
        self._buf = bytearray(_F64_DATA + 8 * n if n else _F64_COUNT + 4)
        self._buf[:_BODY] = ENCAPSULATION
        _U32.pack_into(self._buf, _F64_COUNT, n)
        self._data = np.frombuffer(self._buf, '<f8', n, _F64_DATA) if n else np.empty(0)

    def encode(self, data):
        self._data[:] = data
        return bytes(self._buf)
