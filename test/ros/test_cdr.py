"""The serialized fast path (flexarm_ros.cdr): templates equal rclpy's messages, and
the raw readers treat every message exactly as the message path does."""
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_ros import cdr  # noqa: E402
from flexarm_ros.messages import BadMessage, time_msg  # noqa: E402
from flexarm_ros.joint_states import (DeltaUReader, JointStateReader, delta_u_msg,  # noqa: E402
                                  parse_delta_u)

ACT = ["e1", "e2"]
KNOWN = ACT + ["upper.bending_q", "fore.bending_q"]
RNG = np.random.default_rng(7)

# names and frames of every length mod 4 and mod 8, empty arrays before/between/after
LAYOUTS = [
    (ACT, "", 2, 2, 2),
    (KNOWN, "", 4, 4, 4),
    (["e1", "e2", "e3"], "", 0, 0, 3),                 # delta_u of the paper arm
    (["a"], "w", 1, 0, 1),
    (["ab", "abc", "abcd", "abcde", "abcdef"], "world", 5, 5, 0),
    ([], "frame_x", 0, 0, 0),
    (["upper_arm.bending_xz_p", "x" * 13], "ab", 0, 2, 0),
]


def _values(n):
    return [RNG.standard_normal(k) * 10.0 ** RNG.integers(-8, 8, k) for k in n]


def _msg(names, frame, t_ns, vals):
    m = JointState(name=list(names), position=vals[0].tolist(), velocity=vals[1].tolist(),
                   effort=vals[2].tolist())
    m.header.stamp = time_msg(t_ns)
    m.header.frame_id = frame
    return m


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda x: f"{len(x[0])}names-{x[1] or 'noframe'}")
def test_joint_state_template_is_rclpys_message_and_reads_back(layout):
    names, frame, *n = layout
    codec = cdr.JointStateCodec(names, frame, *n)
    for t_ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        vals = _values(n)
        data = codec.encode(t_ns, *vals)
        assert deserialize_message(data, JointState) == _msg(names, frame, t_ns, vals)
        ref = serialize_message(_msg(names, frame, t_ns, vals))   # rclpy's own bytes
        for raw in (data, ref):
            t, *arrays = codec.decode(raw)
            assert t == t_ns
            for a, v in zip(arrays, vals):
                assert (a is None and v.size == 0) or a.tolist() == v.tolist()


def test_joint_state_decode_declines_every_other_layout():
    codec = cdr.JointStateCodec(KNOWN, "", 4, 4, 4)
    vals = _values((4, 4, 4))
    good = serialize_message(_msg(KNOWN, "", 5, vals))
    assert codec.decode(good) is not None
    others = [
        _msg(KNOWN[::-1], "", 5, vals),                        # order
        _msg(["e1", "e2", "upper.bending_q", "fore.bending_X"], "", 5, vals),
        _msg(KNOWN, "w", 5, vals),                             # frame
        _msg(KNOWN, "", 5, [vals[0], vals[1][:3], vals[2]]),   # a count
        _msg(KNOWN, "", 5, [vals[0], vals[1], vals[2][:0]]),
        _msg(KNOWN + ["x"], "", 5, _values((5, 5, 5))),
    ]
    for m in others:
        assert codec.decode(serialize_message(m)) is None, m
    assert codec.decode(good[:-1]) is None                   # truncated
    assert codec.decode(b"\x00\x00" + good[2:]) is None      # big-endian encapsulation
    assert codec.decode(b"") is None


def test_garbage_in_the_padding_is_not_compared():
    codec = cdr.JointStateCodec(["a"], "w", 1, 1, 1)      # padding after "w\0" and "a\0"
    data = bytearray(codec.encode(7, [1.0], [2.0], [3.0]))
    pads = [i for i in range(12, codec.size) if not any(a <= i < b for a, b, _ in codec._runs)
            and not any(at <= i < at + 8 for at in codec._arrays if at is not None)]
    assert pads
    for i in pads:
        data[i] = 0xA5
    data = bytes(data)
    assert deserialize_message(data, JointState).effort.tolist() == [3.0]
    assert codec.decode(data)[3].tolist() == [3.0]


def test_point_and_clock_templates():
    p = cdr.PointStampedCodec("world")
    for frame in ("", "w", "world", "abcdefgh"):
        c = cdr.PointStampedCodec(frame)
        m = deserialize_message(c.encode(3_000_000_007, [1.5, -2e-9, 7e5]), PointStamped)
        assert m.header.frame_id == frame and (m.point.x, m.point.y, m.point.z) == (
            1.5, -2e-9, 7e5)
        assert m.header.stamp.sec == 3 and m.header.stamp.nanosec == 7
    with pytest.raises(ValueError):
        p.encode(0, [1.0, 2.0])
    c = cdr.ClockCodec()
    for t_ns in (0, 2_000_000, 4_294_967_295 * 10 ** 9 // 4):
        data = c.encode(t_ns)
        m = deserialize_message(data, Clock)
        assert m.clock.sec * 10 ** 9 + m.clock.nanosec == t_ns
        assert c.decode(data) == t_ns == cdr.raw_stamp_ns(data)
        assert c.decode(serialize_message(m)) == t_ns
    assert c.decode(data + b"\x00") is None


def test_a_codec_that_fails_its_self_check_is_not_used(monkeypatch):
    monkeypatch.setattr(cdr.JointStateCodec, "self_check",
                        lambda self: (_ for _ in ()).throw(cdr.CodecError("broken")))
    warnings = []

    class Log:
        def warning(self, text):
            warnings.append(text)
    assert cdr.make(cdr.JointStateCodec, ACT, logger=Log()) is None
    assert "broken" in warnings[0]
    monkeypatch.setattr(cdr, "ENABLED", False)
    assert cdr.make(cdr.ClockCodec) is None


# ------------------------------------------------------------------ raw readers
def _same(fn_msg, fn_raw, msg):
    """fn_raw(serialized msg) gives what fn_msg(msg) gives, result or BadMessage text."""
    def outcome(fn, arg):
        try:
            return "ok", fn(arg)
        except BadMessage as exc:
            return "bad", str(exc)
    a, b = outcome(fn_msg, msg), outcome(fn_raw, serialize_message(msg))
    assert a[0] == b[0], (a, b)
    if a[0] == "bad":
        assert a[1] == b[1]
    else:
        assert a[1][0] == b[1][0]
        for x, y in zip(a[1][1:], b[1][1:]):
            assert x.tolist() == y.tolist()
    return b


DU_CASES = [
    (ACT, [1.0, -2.5]), (["e2", "e1"], [2.0, 1.0]), ([], [3.0, 4.0]),
    (ACT, [1.0]), (ACT, [1.0, math.nan]), (ACT, [math.inf, 0.0]),
    (["e1", "bogus"], [1.0, 2.0]), (["e1", "e1"], [1.0, 2.0]), (["e1"], [1.0, 2.0]),
]


def test_delta_u_reader_equals_parse_delta_u():
    reader = DeltaUReader(ACT)
    for _ in range(2):                 # fast path first (or not), and again
        for names, effort in DU_CASES:
            msg = JointState(name=names, effort=effort)
            msg.header.stamp = time_msg(8_000_000)
            _same(lambda m: parse_delta_u(m, ACT), reader.read_raw, msg)
    assert reader.fast == 2            # the two good messages with names = actuators
    t, du = reader.read_raw(cdr.JointStateCodec(ACT, "", 0, 0, 2).encode(
        4_000_000, effort=[0.5, 0.25]))
    assert t == 4_000_000 and du.tolist() == [0.5, 0.25]
    # the controller's message, both ways
    assert reader.read_raw(serialize_message(delta_u_msg(ACT, [1.0, 2.0], 6)))[1].tolist() == [
        1.0, 2.0]


def _js(names, pos, vel, t_ns=6_000_000):
    m = JointState(name=names, position=pos, velocity=vel)
    m.header.stamp = time_msg(t_ns)
    return m


JS_CASES = [
    (KNOWN, [1.0, 2.0, 3.0, 4.0], [0.1, 0.2, 0.3, 0.4]),
    (["fore.bending_q", "e2", "e1"], [9.0, 2.0, 1.0], [0.9, 0.2, 0.1]),
    (KNOWN, [math.nan, 2.0, 3.0, 4.0], [0.1, 0.2, 0.3, 0.4]),       # same layout, NaN
    (KNOWN, [1.0, 2.0, 3.0, 4.0], [0.1, math.inf, 0.3, 0.4]),
    (KNOWN, [1.0, 2.0, math.nan, 4.0], [0.1, 0.2, 0.3, 0.4]),      # NaN off the actuators
    (["e1", "e2", "wrist"], [0.0] * 3, [0.0] * 3),
    (["e1"], [0.0], [0.0]),
    (ACT, [0.0, 0.0], [0.0]),
    (KNOWN, [1.0, 2.0, 3.0, 4.0], [0.1, 0.2, 0.3, 0.4]),
]


def test_joint_state_reader_raw_equals_read():
    raw_reader = JointStateReader(ACT, KNOWN)
    for _ in range(2):
        for names, pos, vel in JS_CASES:
            _same(JointStateReader(ACT, KNOWN).read, raw_reader.read_raw, _js(names, pos, vel))
    assert raw_reader.fast >= 3
    # the sim's own bytes: learned from the first, fast after that
    r = JointStateReader(ACT, KNOWN)
    enc = cdr.JointStateCodec(KNOWN)
    for k in range(3):
        q = np.arange(4.0) + k
        t, e, ed = r.read_raw(enc.encode(k * 2_000_000, q, -q, 2 * q))
        assert t == k * 2_000_000 and e.tolist() == q[:2].tolist() and ed.tolist() == (
            -q[:2]).tolist()
    assert r.fast == 2


def test_malformed_bytes_are_bad_messages_not_crashes():
    for data in (b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00" + b"\xff" * 40,
                 serialize_message(_js(KNOWN, [1.0] * 4, [0.0] * 4))[:30]):
        with pytest.raises(BadMessage, match="cannot deserialize"):
            JointStateReader(ACT, KNOWN).read_raw(data)
        with pytest.raises(BadMessage, match="cannot deserialize"):
            DeltaUReader(ACT).read_raw(data)
