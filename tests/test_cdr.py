"""The nodes' hand-written CDR (ptsmc_ros.runtime.cdr) against rclpy's own serialization.

Random sensor_msgs/JointState and std_msgs/Float64MultiArray messages (empty, odd-length and
multi-byte names and frame ids, 0..12 joints, arrays of any length, NaN/inf/-0/denormals, NaN
payloads): the parser gives what ``deserialize_message`` gives (bit for bit, also from its cache);
the builders give ``serialize_message``'s bytes on every defined byte (rclpy's estimated length and
padding are not deterministic, see the module), zeros in the padding, and round-trip through
``deserialize_message``; every truncation and every crafted corruption is a ValueError; random byte
flips are a ValueError or what rclpy reads from the same bytes.
"""
from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ptsmc_ros.runtime.cdr import (
    ClockBuilder,
    Float64MultiArrayBuilder,
    JointStateBuilder,
    JointStateParser,
    parse_float64_multi_array,
    parse_joint_state,
)

SPECIAL = [float("nan"), float("inf"), float("-inf"), -0.0, 5e-324, 1.7976931348623157e308,
           struct.unpack("<d", struct.pack("<Q", 0x7FF8DEADBEEF0001))[0]]
text = st.text(alphabet=st.sampled_from("abcxyz_019/äöü€日😀"), max_size=9)
values = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.sampled_from(SPECIAL)),
                  max_size=12)


@st.composite
def joint_states(draw) -> JointState:
    m = JointState(name=draw(st.lists(text, max_size=12)))
    m.header.frame_id = draw(st.one_of(st.just(""), text))
    m.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    m.header.stamp.nanosec = draw(st.integers(0, 2**32 - 1))
    for field in ("position", "velocity", "effort"):
        n = draw(st.sampled_from([0, len(m.name), len(m.name), draw(st.integers(0, 12))]))
        setattr(m, field, draw(st.lists(st.sampled_from(SPECIAL) | st.floats(width=64), min_size=n, max_size=n)))
    return m


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype="<f8").view("<u8")


def assert_same(parsed, m: JointState) -> None:
    sec, nanosec, frame_id, names, position, velocity, effort = parsed
    assert (sec, nanosec, frame_id, list(names)) == (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id,
                                                     list(m.name))
    for got, want in ((position, m.position), (velocity, m.velocity), (effort, m.effort)):
        assert np.array_equal(bits(got), bits(want))


def defined(m: JointState) -> np.ndarray:
    """Which bytes of the exact serialization are data (not alignment padding): a layout walk."""
    mask: list[bool] = [True] * 4

    def put(n: int, align: int) -> None:
        while (len(mask) - 4) % align:
            mask.append(False)
        mask.extend([True] * n)

    def string(s: str) -> None:
        put(4, 4)
        mask.extend([True] * (len(s.encode()) + 1))

    put(8, 4)
    string(m.header.frame_id)
    put(4, 4)
    for name in m.name:
        string(name)
    for array in (m.position, m.velocity, m.effort):
        put(4, 4)
        if len(array):
            put(8 * len(array), 8)
    return np.array(mask)


def assert_defined_equal(built: bytes, reference: bytes, mask: np.ndarray) -> None:
    assert len(built) == mask.size <= len(reference)
    a, r = np.frombuffer(built, np.uint8), np.frombuffer(reference, np.uint8, count=mask.size)
    assert np.array_equal(a[mask], r[mask]) and not a[~mask].any()


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(joint_states(), min_size=1, max_size=4), st.booleans())
def test_joint_state_parse_and_build_match_rclpy(messages: list[JointState], repeat_names: bool) -> None:
    parser = JointStateParser()  # one per stream: its name cache sees repeats and changes
    for i, m in enumerate(messages):
        if repeat_names and i:
            m.name, m.header.frame_id = list(messages[0].name), messages[0].header.frame_id
        data = serialize_message(m)
        assert_same(parse_joint_state(data), m)
        assert_same(parser.parse(data), m)
        assert_same(parser.parse(data), deserialize_message(data, JointState))
        builder = JointStateBuilder(list(m.name), m.header.frame_id, len(m.position), len(m.velocity), len(m.effort))
        built = builder.build(m.header.stamp.sec, m.header.stamp.nanosec, m.effort, m.position, m.velocity)
        assert_defined_equal(built, data, defined(m))
        assert_same(parser.parse(built), deserialize_message(built, JointState))


@settings(max_examples=300, deadline=None)
@given(values)
def test_float64_multi_array_parse_and_build_match_rclpy(data: list[float]) -> None:
    msg = Float64MultiArray(data=data)
    reference = serialize_message(msg)
    builder = Float64MultiArrayBuilder(len(data))
    mask = np.array([True] * 16 + ([False] * 4 + [True] * 8 * len(data) if data else []))
    for built in (builder.build(np.array(data)), builder.pack(*data)):
        assert_defined_equal(built, reference, mask)
        assert np.array_equal(bits(deserialize_message(built, Float64MultiArray).data), bits(data))
    dims, offset, parsed = parse_float64_multi_array(reference)
    assert dims == [] and offset == 0 and np.array_equal(bits(parsed), bits(data))


def test_clock_builder_matches_rclpy() -> None:
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 12345, 678900000
    assert ClockBuilder().build(12345, 678900000) == serialize_message(msg)[:12]


GOOD = JointStateBuilder(["j1", "joint_2", "x"], "base", 3, 3, 3).build(7, 8, [5.0] * 3, [1.0, 2.0, 3.0], [0.0] * 3)


def _patched(offset: int, fmt: str, value) -> bytes:
    b = bytearray(GOOD)
    struct.pack_into(fmt, b, offset, value)
    return bytes(b)


@pytest.mark.parametrize("corrupt", [
    b"", GOOD[:4], b"\x00\x00" + GOOD[2:], b"\x00\x03" + GOOD[2:],  # empty, header only, big endian, PL_CDR
    _patched(12, "<I", 0xFFFFFFFF), _patched(12, "<I", 0), _patched(20, "<B", 0x41),  # frame_id: huge, 0, no NUL
    _patched(24, "<I", 0xFFFFFFFF), _patched(24, "<I", 4),  # name count: huge, one more than there are
    _patched(28, "<I", 0x7FFFFFFF), _patched(36, "<I", 0), _patched(40, "<B", 0), _patched(40, "<B", 0xFF),
    _patched(56, "<I", 0xFFFFFFFF), _patched(56, "<I", 2**29),  # position count: huge
], ids=lambda b: f"{len(b)} bytes")
def test_malformed_joint_states_are_refused(corrupt: bytes) -> None:
    primed = JointStateParser()
    primed.parse(GOOD)
    for parse in (parse_joint_state, primed.parse):
        with pytest.raises(ValueError):
            parse(corrupt)


def test_every_truncation_is_refused() -> None:
    primed = JointStateParser()
    primed.parse(GOOD)
    for n in range(len(GOOD)):
        for parse in (parse_joint_state, primed.parse):
            with pytest.raises(ValueError):
                parse(GOOD[:n])


@settings(max_examples=2000, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(GOOD) - 1), st.integers(0, 255)), min_size=1, max_size=3))
def test_random_byte_flips_are_refused_or_read_as_rclpy_reads_them(flips: list[tuple[int, int]]) -> None:
    data = bytearray(GOOD)
    for offset, value in flips:
        data[offset] = value
    data = bytes(data)
    try:
        parsed = parse_joint_state(data)
    except ValueError:
        return
    assert_same(parsed, deserialize_message(data, JointState))  # accepted: every count fits the buffer
