"""The loop's messages as bytes (robolab_ros/ros/cdr.py) against rclpy's own serializer.

The independent reference is rclpy (rmw_fastrtps's type support): what the writers produce
must read back through ``deserialize_message`` as the message they were given, and every
reading of bytes from ``serialize_message`` must equal the message, on the fast path (a layout
seen before) and off it. (Bytes are not compared with ``serialize_message``'s: it leaves its
padding bytes as they were in its buffer and, when an array is empty, sends a few more.)
"""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from robolab_ros.ros.cdr import (Float64ArrayWriter, JointStateBytes, JointStateWriter,
                                 read_float64_array)

IIWA = [f'lbr_iiwa_joint_{i}' for i in range(1, 8)]
rng = np.random.default_rng(7)


def joint_state(names, frame_id='', sec=12, nanosec=345_678_901, n=None, counts=None):
    n = len(names) if n is None else n
    counts = counts or (n, n, n)
    msg = JointState(name=list(names), position=rng.normal(size=counts[0]).tolist(),
                     velocity=rng.normal(size=counts[1]).tolist(),
                     effort=rng.normal(size=counts[2]).tolist())
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


def assert_read_equals(result, msg):
    sec, nanosec, names, q, qd, tau = result
    assert (sec, nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert list(names) == list(msg.name)
    for got, want in ((q, msg.position), (qd, msg.velocity), (tau, msg.effort)):
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, np.asarray(want, float))


# names whose lengths put the arrays at every alignment, frame ids of several lengths
LAYOUTS = [
    (IIWA, ''),
    (IIWA, 'world'),
    (['a'], 'ab'),
    (['ab', 'abc'], 'abc'),
    (['joint_1', 'j2', 'long_joint_name_3'], 'base_link'),
    ([], ''),
]


@pytest.mark.parametrize('names, frame_id', LAYOUTS)
def test_writer_writes_what_rclpy_writes(names, frame_id):
    writer = JointStateWriter(names, frame_id)
    for _ in range(3):
        msg = joint_state(names, frame_id, sec=int(rng.integers(0, 2**31 - 1)),
                          nanosec=int(rng.integers(0, 10**9)))
        raw = writer.encode(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.position,
                            msg.velocity, msg.effort)
        back = deserialize_message(raw, JointState)
        assert back == msg
        assert len(raw) <= len(serialize_message(msg))


@pytest.mark.parametrize('names, frame_id', LAYOUTS)
def test_reader_reads_what_rclpy_reads_on_and_off_the_fast_path(names, frame_id):
    reader = JointStateBytes()
    first = joint_state(names, frame_id)
    assert_read_equals(reader.read(serialize_message(first)), first)    # learns the layout
    assert reader.layout is not None
    for _ in range(3):                                                  # the fast path
        msg = joint_state(names, frame_id, sec=int(rng.integers(0, 1000)))
        raw = serialize_message(msg)
        assert reader.layout.matches(raw)
        assert_read_equals(reader.read(raw), msg)


def test_a_changed_layout_is_read_by_rclpy_and_then_learnt():
    reader = JointStateBytes()
    reader.read(serialize_message(joint_state(IIWA)))
    changes = [
        joint_state(list(reversed(IIWA))),                   # same sizes, other names
        joint_state(IIWA, frame_id='w'),                     # other frame id
        joint_state(IIWA, counts=(7, 7, 0)),                 # no efforts (allowed by the msg)
        joint_state(IIWA, counts=(7, 6, 7)),                 # short velocity
        joint_state(IIWA[:6]),
        joint_state(IIWA, counts=(0, 0, 0)),
        joint_state(IIWA, counts=(0, 7, 7)),
        joint_state(IIWA, counts=(7, 0, 7)),
        joint_state(IIWA, counts=(0, 0, 7)),
    ]
    for msg in changes:
        raw = serialize_message(msg)
        assert_read_equals(reader.read(raw), msg)
        assert_read_equals(reader.read(raw), msg)            # now on the fast path
        assert reader.layout.matches(raw)


def test_non_finite_values_pass_through_unchanged():
    # the reader only decodes: rejecting NaN is the JointStateReader's job (one warning)
    reader = JointStateBytes()
    reader.read(serialize_message(joint_state(IIWA)))
    msg = joint_state(IIWA)
    msg.position[3] = float('nan')
    msg.velocity[0] = float('inf')
    _, _, _, q, qd, _ = reader.read(serialize_message(msg))
    assert np.isnan(q[3]) and np.isinf(qd[0])


@pytest.mark.parametrize('n', [0, 1, 7, 12])
def test_float64_array_both_ways(n):
    data = rng.normal(size=n)
    writer = Float64ArrayWriter(n)
    raw = writer.encode(data)
    assert deserialize_message(raw, Float64MultiArray) == Float64MultiArray(data=data.tolist())
    np.testing.assert_array_equal(read_float64_array(
        serialize_message(Float64MultiArray(data=data.tolist()))), data)
    np.testing.assert_array_equal(read_float64_array(raw), data)


def test_float64_array_with_a_layout_is_read_by_rclpy():
    msg = Float64MultiArray(data=[1.0, 2.0, 3.0])
    msg.layout.dim = [MultiArrayDimension(label='joints', size=3, stride=3)]
    msg.layout.data_offset = 0
    np.testing.assert_array_equal(read_float64_array(serialize_message(msg)), [1.0, 2.0, 3.0])


# -- JointStateReader: the node's joint order, and one warning per bad message ---------------

class Logger:
    def __init__(self):
        self.lines = []

    def warn(self, text, throttle_duration_sec=None):
        self.lines.append(text)


def test_reader_gives_the_node_order_from_messages_and_from_bytes():
    from robolab_ros.ros.joint_states import JointStateReader
    shuffled = [IIWA[i] for i in (3, 0, 6, 1, 5, 2, 4)]
    typed, raw = JointStateReader(IIWA, Logger()), JointStateReader(IIWA, Logger())
    for _ in range(3):
        msg = joint_state(shuffled)
        want = {name: (p, v, e) for name, p, v, e in zip(msg.name, msg.position, msg.velocity,
                                                         msg.effort)}
        for got in (typed.read(msg, effort=True),
                    raw.read_raw(serialize_message(msg), effort=True)):
            t, q, qd, tau = got
            assert t == pytest.approx(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                                      abs=1e-12)
            np.testing.assert_array_equal(np.c_[q, qd, tau], [want[j] for j in IIWA])


@pytest.mark.parametrize('change, words', [
    (lambda m: m.position.__setitem__(2, float('nan')), 'non-finite'),
    (lambda m: m.velocity.__setitem__(0, float('inf')), 'non-finite'),
    (lambda m: setattr(m, 'name', IIWA[:6] + ['other']), 'do not hold'),
    (lambda m: setattr(m, 'velocity', m.velocity[:5]), 'velocities'),
])
def test_reader_rejects_a_bad_message_with_one_warning_either_way(change, words):
    from robolab_ros.ros.joint_states import JointStateReader
    for read in ('read', 'read_raw'):
        log = Logger()
        reader = JointStateReader(IIWA, log)
        good = joint_state(IIWA)
        arg = (lambda m: m) if read == 'read' else serialize_message
        assert getattr(reader, read)(arg(good)) is not None
        bad = joint_state(IIWA)
        change(bad)
        assert getattr(reader, read)(arg(bad)) is None
        assert len(log.lines) == 1 and words in log.lines[0]
        assert getattr(reader, read)(arg(good)) is not None      # and recovers
