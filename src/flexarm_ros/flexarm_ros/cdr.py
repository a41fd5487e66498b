"""Fixed-layout CDR codecs for the control-rate streams (JointState, PointStamped, Clock).

At 500 Hz the rclpy message path costs more than the numbers it carries: a
JointState of the paper arm (12 names) takes about 15 us to build and convert
to C before it is published, and about 20 us to convert back to Python objects
on the way in. The streams of one run never change their layout (the same
names, frame and array lengths every step), so the nodes publish serialized
bytes made from a template instead (``Publisher.publish(bytes)``, rclpy's
serialized-message path) and take their inputs raw (``raw=True``) and read the
numbers at fixed offsets.

The encoding is the one every ROS 2 RMW uses on the wire for these types:
plain (XCDR1) CDR, little endian, encapsulation header ``00 01 00 00``;
alignment relative to the byte after the header; a string is a uint32 length
(NUL included), the bytes and a NUL; a sequence is a uint32 count then its
elements (doubles aligned to 8). Each codec checks itself when it is made:
a message encoded from the template must deserialize, with rclpy's own type
support, to exactly the message it stands for (:meth:`JointStateCodec.self_check`);
if it does not, the codec raises :class:`CodecError` and the nodes fall back
to ordinary messages.

Decoding is a fast path only: :meth:`JointStateCodec.decode` returns None for
any message whose layout (encapsulation, frame, names, counts, length) is not
the template's, and the caller then deserializes it with rclpy and validates it
as before, so a message that is unusual, wrong or malformed is treated exactly
as it would be without this module. Padding bytes are never compared (other
serializers leave them uninitialized).
"""
import struct
import sys

import numpy as np

from flexarm_model.timebase import NS_PER_S

#: Set to False (before the nodes are made) to make them use ordinary messages only.
ENABLED = True
#: Encapsulation header of little-endian plain CDR.
CDR_LE = b"\x00\x01\x00\x00"
_HEAD = 4   # the encapsulation header precedes the aligned payload


class CodecError(RuntimeError):
    """The template encoding does not reproduce rclpy's message (the codec is unusable)."""


def _align(off, n):
    """Payload offset ``off`` (counted from after the header) rounded up to ``n``."""
    return off + (-off) % n


class _Builder:
    """Lays out a CDR payload; remembers which bytes are content (not padding)."""

    def __init__(self):
        self.buf = bytearray(CDR_LE)
        self.fixed = []          # (start, end) of bytes that every message of the layout shares

    @property
    def off(self):
        return len(self.buf) - _HEAD

    def pad(self, n):
        self.buf.extend(b"\x00" * ((-self.off) % n))

    def stamp(self):
        self.pad(4)
        at = len(self.buf)
        self.buf.extend(b"\x00" * 8)
        return at

    def uint32(self, v):
        self.pad(4)
        at = len(self.buf)
        self.buf.extend(struct.pack("<I", v))
        self.fixed.append((at, at + 4))

    def string(self, s):
        data = s.encode("utf-8")
        if b"\x00" in data:
            raise CodecError(f"string {s!r} contains NUL")
        self.uint32(len(data) + 1)
        at = len(self.buf)
        self.buf.extend(data + b"\x00")
        self.fixed.append((at, len(self.buf)))

    def doubles(self, n):
        """A sequence<double> of n entries; returns the byte offset of the first (or None)."""
        self.uint32(n)
        if n == 0:
            return None
        self.pad(8)
        at = len(self.buf)
        self.buf.extend(b"\x00" * (8 * n))
        return at

    def point(self):
        self.pad(8)
        at = len(self.buf)
        self.buf.extend(b"\x00" * 24)
        return at


def _merge(runs):
    """Adjacent (start, end) runs merged."""
    out = []
    for a, b in runs:
        if out and out[-1][1] == a:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def _as_f64(v, k):
    a = v if (type(v) is np.ndarray and v.dtype == np.float64) else np.asarray(v, np.float64)
    if a.shape != (k,):
        raise ValueError(f"array of shape {a.shape}, expected ({k},)")
    return a.tobytes()


def _check_little_endian():
    if sys.byteorder != "little":
        raise CodecError("the CDR templates are little endian; this host is big endian")


def _split(t_ns):
    t_ns = int(t_ns)
    return t_ns // NS_PER_S, t_ns % NS_PER_S


def raw_stamp_ns(data):
    """Integer ns of the builtin_interfaces/Time that starts a little-endian CDR message
    (a std_msgs/Header's stamp, or rosgraph_msgs/Clock's clock); None if ``data`` is not
    little-endian plain CDR or too short."""
    if len(data) < 12 or bytes(data[:2]) != CDR_LE[:2]:
        return None
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * NS_PER_S + nsec


class JointStateCodec:
    """sensor_msgs/JointState with fixed names, frame and array lengths.

    Parameters
    ----------
    names : sequence of str
    frame_id : str
    n_position, n_velocity, n_effort : int
        Lengths of the three arrays (0: empty).
    check : bool
        Run :meth:`self_check` (raises :class:`CodecError` on a mismatch).
    """

    def __init__(self, names, frame_id="", n_position=None, n_velocity=None, n_effort=None,
                 check=True):
        _check_little_endian()
        self.names = tuple(names)
        self.frame_id = frame_id
        n = len(self.names)
        self.n = (n if n_position is None else int(n_position),
                  n if n_velocity is None else int(n_velocity),
                  n if n_effort is None else int(n_effort))
        b = _Builder()
        self._stamp = b.stamp()
        b.string(frame_id)
        b.uint32(n)
        for nm in self.names:
            b.string(nm)
        self._arrays = tuple(b.doubles(k) for k in self.n)
        self._template = t = bytes(b.buf)
        self.size = len(t)
        # encode: the template cut around the stamp and the three arrays
        cuts = [(self._stamp, self._stamp + 8)] + [
            (at, at + 8 * k) for at, k in zip(self._arrays, self.n) if at is not None]
        edges = [0] + [x for c in cuts for x in c] + [self.size]
        self._pieces = [t[edges[i]:edges[i + 1]] for i in range(0, len(edges), 2)]
        self._which = [i for i, at in enumerate(self._arrays) if at is not None]
        # decode: everything after the stamp up to the first array is compared at once
        # (our encodings and the RMWs' zero the padding); if that fails, only the content
        # runs are (other serializers leave padding uninitialized)
        first = min([at for at in self._arrays if at is not None] + [self.size])
        self._head = (self._stamp + 8, first)
        self._head_val = t[self._head[0]:self._head[1]]
        self._runs = [(a, b_, t[a:b_]) for a, b_ in _merge(b.fixed)]
        self._tail_runs = [r for r in self._runs if r[0] >= self._head[1]]
        if check:
            self.self_check()

    @classmethod
    def like(cls, msg, check=True):
        """The codec of the layout of JointState ``msg``."""
        return cls(list(msg.name), msg.header.frame_id, len(msg.position), len(msg.velocity),
                   len(msg.effort), check=check)

    def encode(self, t_ns, position=None, velocity=None, effort=None):
        """Serialized JointState (bytes) stamped ``t_ns`` with the given arrays (float64)."""
        arrays = (position, velocity, effort)
        p = self._pieces
        parts = [p[0], struct.pack("<iI", *_split(t_ns)), p[1]]
        for j, i in enumerate(self._which):
            parts.append(_as_f64(arrays[i], self.n[i]))
            parts.append(p[j + 2])
        return b"".join(parts)

    def matches(self, data):
        """True if ``data`` has exactly this layout (padding not compared)."""
        if len(data) < self.size or data[:2] != CDR_LE[:2]:
            return False
        a, b = self._head
        rest = self._tail_runs if data[a:b] == self._head_val else self._runs
        for x, y, v in rest:
            if data[x:y] != v:
                return False
        return True

    def decode(self, data):
        """(t_ns, position, velocity, effort) (float64 arrays, copies; None for an empty
        array) of a serialized JointState of this layout, else None."""
        if not self.matches(data):
            return None
        sec, nsec = struct.unpack_from("<iI", data, self._stamp)
        out = [sec * NS_PER_S + nsec]
        for at, k in zip(self._arrays, self.n):
            out.append(None if at is None else np.frombuffer(data, np.float64, k, at).copy())
        return tuple(out)

    def self_check(self):
        """Encode distinctive values and compare with rclpy's deserialization of them."""
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState
        vals = [np.arange(1, k + 1) * (0.5 + j) - 1e-3 for j, k in enumerate(self.n)]
        t_ns = 1_234_567_890_123
        data = self.encode(t_ns, *vals)
        try:
            msg = deserialize_message(data, JointState)
        except Exception as exc:  # noqa: BLE001
            raise CodecError(f"JointState template does not deserialize: {exc}") from None
        got = (msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec,
               msg.header.frame_id, tuple(msg.name),
               [list(msg.position), list(msg.velocity), list(msg.effort)])
        want = (t_ns, self.frame_id, self.names, [list(v) for v in vals])
        if got != want:
            raise CodecError(f"JointState template decodes to {got}, expected {want}")
        back = self.decode(data)
        if back is None or back[0] != t_ns or any(
                (b is None) != (k == 0) or (b is not None and list(b) != list(v))
                for b, k, v in zip(back[1:], self.n, vals)):
            raise CodecError("JointState template does not decode back to its values")


class PointStampedCodec:
    """geometry_msgs/PointStamped with a fixed frame."""

    def __init__(self, frame_id="world", check=True):
        _check_little_endian()
        self.frame_id = frame_id
        b = _Builder()
        self._stamp = b.stamp()
        b.string(frame_id)
        self._point = b.point()
        t = bytes(b.buf)
        self.size = len(t)
        self._pre, self._mid = t[:self._stamp], t[self._stamp + 8:self._point]
        if check:
            self.self_check()

    def encode(self, t_ns, p):
        """Serialized PointStamped at p (3,) (m), stamped ``t_ns``."""
        return b"".join((self._pre, struct.pack("<iI", *_split(t_ns)), self._mid,
                         _as_f64(p, 3)))

    def self_check(self):
        from geometry_msgs.msg import PointStamped
        from rclpy.serialization import deserialize_message
        t_ns, p = 987_654_321_987, (1.25, -2.5e-3, 3.0e5)
        try:
            msg = deserialize_message(self.encode(t_ns, p), PointStamped)
        except Exception as exc:  # noqa: BLE001
            raise CodecError(f"PointStamped template does not deserialize: {exc}") from None
        got = (msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec, msg.header.frame_id,
               (msg.point.x, msg.point.y, msg.point.z))
        if got != (t_ns, self.frame_id, p):
            raise CodecError(f"PointStamped template decodes to {got}")


class ClockCodec:
    """rosgraph_msgs/Clock (a bare builtin_interfaces/Time)."""

    size = 12

    def __init__(self, check=True):
        _check_little_endian()
        if check:
            self.self_check()

    @staticmethod
    def encode(t_ns):
        return CDR_LE + struct.pack("<iI", *_split(t_ns))

    @staticmethod
    def decode(data):
        """t_ns of a serialized Clock, or None if it is not one (then deserialize it)."""
        if len(data) != 12:
            return None
        return raw_stamp_ns(data)

    def self_check(self):
        from rclpy.serialization import deserialize_message
        from rosgraph_msgs.msg import Clock
        t_ns = 2_147_483_647 * NS_PER_S + 999_999_999
        try:
            msg = deserialize_message(self.encode(t_ns), Clock)
        except Exception as exc:  # noqa: BLE001
            raise CodecError(f"Clock template does not deserialize: {exc}") from None
        got = msg.clock.sec * NS_PER_S + msg.clock.nanosec
        if got != t_ns or self.decode(self.encode(t_ns)) != t_ns:
            raise CodecError(f"Clock template decodes to {got} ns, expected {t_ns}")


def make(factory, *args, logger=None, **kwargs):
    """``factory(*args, **kwargs)``, or None if the codecs are disabled (:data:`ENABLED`) or
    the codec fails its self-check (logged as a warning to ``logger``)."""
    if not ENABLED:
        return None
    try:
        return factory(*args, **kwargs)
    except CodecError as exc:
        if logger is not None:
            logger.warning(f"serialized fast path off ({exc}); using rclpy messages")
        return None


def deserialize(data, msg_type):
    """rclpy message of serialized ``data``; raises ValueError (with the reason) if it is not
    a valid message of that type."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # noqa: BLE001 - any failure of the type support
        raise ValueError(f"cannot deserialize {len(data)} bytes as {msg_type.__name__}: "
                         f"{exc}") from None
