"""The deformed arm as visualization_msgs/MarkerArray (RViz, Foxglove), published by the sim.

:class:`MarkerStream` is the sim's marker publisher: every ``1 / marker_rate_hz``
of *simulated* time it draws the arm at the measured q with
:class:`flexarm_model.shapes.ArmShape` and publishes one MarkerArray on
``markers`` in frame ``world`` (the sim's ``frame_id``), stamped with the
measurement's simulation time. Namespaces and ids (the same in every message):

``beams`` (id k: LINE_STRIP)
    each beam's centre line sampled along its cubic Hermite shape (flexible links
    blue and thick, rigid brackets grey), flexible deformations times
    ``deflection_scale``;
``cylinders`` (0: LINE_LIST bodies, 1: LINE_LIST rods)
    the slider trusses (hydraulic cylinders), body from the lower pivot, rod from
    the upper one; ``trusses`` (0: LINE_LIST) plain trusses;
``hinges`` (id k: CYLINDER along the hinge axis), ``masses`` (id k: SPHERE, size
    growing with the mass);
``tip_path`` (0: LINE_STRIP)
    the tip positions of every marker message so far (at most ``TIP_PATH_MAX``);
``nominal`` (0: LINE_LIST)
    the nominal rigid-link arm (flexible deformations zero at the planned actuator
    coordinates e0(t)), faint;
``text`` (0: TEXT_VIEW_FACING)
    ``t = 1.234 s  deflection x50``: simulation time and exaggeration factor.

The first message starts with a DELETEALL marker (clears a previous run's markers in
RViz). Why in the sim and not a node of its own: the sim has q and the plan at every
step, so a marker costs a KIN solve of the nominal arm (and of the deformed one when it
is exaggerated; else the measurement's F(q)), the shape arrays and an encoding
(:class:`ArmFrameEncoder`) every 1/30 s of simulated time,
and nothing at the other steps; a separate node would take every joint_states message
(500 Hz) only to drop most of them, a cost per control step that the lock-step loop
would pay (bench/bench_markers.py measures the sim's cost).

Messages go out as serialized bytes (:func:`encode_marker_array`, plain little-endian
CDR as every ROS 2 RMW uses), checked once against rclpy's own deserializer when the
stream is made; building rclpy Marker objects point by point costs about a millisecond
per message.
"""
import math
import struct
import time

import numpy as np

from flexarm_model.defaults import DEFLECTION_SCALE, MARKER_RATE_HZ

#: Topic of the marker arrays (relative to the sim's namespace).
MARKERS = "markers"
#: Longest tip path kept (points); older ones are dropped.
TIP_PATH_MAX = 2000

# visualization_msgs/Marker constants
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST = 0, 1, 2, 3, 4, 5
TEXT_VIEW_FACING = 9
ADD, DELETE, DELETEALL = 0, 2, 3

COLORS = {
    "flexible": (0.20, 0.45, 0.85, 1.0),
    "rigid": (0.45, 0.45, 0.45, 1.0),
    "body": (0.15, 0.15, 0.15, 1.0),
    "rod": (0.78, 0.78, 0.80, 1.0),
    "truss": (0.55, 0.35, 0.15, 1.0),
    "hinge": (0.95, 0.60, 0.10, 1.0),
    "mass": (0.80, 0.10, 0.10, 1.0),
    "tip_path": (0.10, 0.70, 0.20, 1.0),
    "nominal": (0.60, 0.60, 0.60, 0.35),
    "text": (1.0, 1.0, 1.0, 1.0),
}


class MarkerSpec:
    """One Marker's content (the fields flexarm sets; the rest are empty/zero)."""

    __slots__ = ("ns", "id", "type", "action", "position", "orientation", "scale", "color",
                 "points", "text")

    def __init__(self, ns, id, type, action=ADD, position=(0.0, 0.0, 0.0),
                 orientation=(0.0, 0.0, 0.0, 1.0), scale=(1.0, 1.0, 1.0),
                 color=(1.0, 1.0, 1.0, 1.0), points=None, text=""):
        self.ns, self.id, self.type, self.action = ns, int(id), int(type), int(action)
        self.position, self.orientation = position, orientation
        self.scale, self.color = scale, color
        self.points = None if points is None else np.ascontiguousarray(points, np.float64)
        self.text = text


def quats_z_to(axes, out=None):
    """Quaternions (x, y, z, w) (n, 4) turning the z axis onto the unit vectors axes (n, 3)
    (the shortest arc; an axis along -z gets the half turn about x). Plain floats: a
    handful of hinges, where numpy's per-call cost would dominate."""
    a = np.asarray(axes, float).reshape(-1, 3)
    q = np.empty((len(a), 4)) if out is None else out
    for k, (ax, ay, az) in enumerate(a.tolist()):
        w = 1.0 + az
        if w < 1e-9:
            q[k] = (1.0, 0.0, 0.0, 0.0)
            continue
        n = math.sqrt(w * w + ax * ax + ay * ay)
        q[k] = (-ay / n, ax / n, 0.0, w / n)     # v = z x a = (-a_y, a_x, 0)
    return q


def arm_specs(geom, nominal=None, tip_path=None, text="", text_position=(0.0, 0.0, 1.0),
              delete_all=False):
    """The MarkerSpecs of one frame (see the module docstring for namespaces and ids).

    Parameters
    ----------
    geom : flexarm_model.shapes.ArmGeometry
        The (exaggerated) deformed arm.
    nominal : ArmGeometry, optional
        The nominal rigid-link arm (ghost).
    tip_path : ndarray (k, 3), optional
    text : str
    delete_all : bool
        Start with a DELETEALL marker.
    """
    out = []
    if delete_all:
        out.append(MarkerSpec("", 0, ARROW, action=DELETEALL))
    for k, b in enumerate(geom.beams):
        out.append(MarkerSpec("beams", k, LINE_STRIP, scale=(0.04 if b.flexible else 0.02, 0, 0),
                              color=COLORS["flexible" if b.flexible else "rigid"],
                              points=b.points))
    if geom.cylinders:
        out.append(MarkerSpec("cylinders", 0, LINE_LIST, scale=(0.06, 0, 0), color=COLORS["body"],
                              points=np.concatenate([body for _, body, _ in geom.cylinders])))
        out.append(MarkerSpec("cylinders", 1, LINE_LIST, scale=(0.025, 0, 0), color=COLORS["rod"],
                              points=np.concatenate([rod for _, _, rod in geom.cylinders])))
    if geom.trusses:
        out.append(MarkerSpec("trusses", 0, LINE_LIST, scale=(0.015, 0, 0),
                              color=COLORS["truss"],
                              points=np.concatenate([ends for _, ends in geom.trusses])))
    quats = quats_z_to([axis for _, _, axis in geom.hinges]) if geom.hinges else ()
    for k, ((_, pos, _), quat) in enumerate(zip(geom.hinges, quats)):
        out.append(MarkerSpec("hinges", k, CYLINDER, position=tuple(pos),
                              orientation=tuple(quat), scale=(0.08, 0.08, 0.12),
                              color=COLORS["hinge"]))
    m_max = max((m for _, _, m in geom.masses), default=1.0) or 1.0
    for k, (_, pos, m) in enumerate(geom.masses):
        d = 0.06 + 0.08 * (m / m_max) ** (1.0 / 3.0)
        out.append(MarkerSpec("masses", k, SPHERE, position=tuple(pos), scale=(d, d, d),
                              color=COLORS["mass"]))
    if nominal is not None:
        segs = nominal.segments()
        out.append(MarkerSpec("nominal", 0, LINE_LIST, scale=(0.015, 0, 0),
                              color=COLORS["nominal"], points=segs.reshape(-1, 3)))
    if text:
        out.append(MarkerSpec("text", 0, TEXT_VIEW_FACING, position=tuple(text_position),
                              scale=(0, 0, 0.08), color=COLORS["text"], text=text))
    if tip_path is not None and len(tip_path):   # last: the one marker that grows
        pts = tip_path if len(tip_path) >= 2 else np.repeat(tip_path, 2, axis=0)
        out.append(MarkerSpec("tip_path", 0, LINE_STRIP, scale=(0.01, 0, 0),
                              color=COLORS["tip_path"], points=pts))
    return out


# ---------------------------------------------------------------------- CDR encoding
class _Writer:
    """Plain little-endian CDR (XCDR1): alignment counted from after the 4-byte header."""

    __slots__ = ("buf",)

    def __init__(self):
        self.buf = bytearray(b"\x00\x01\x00\x00")

    def align(self, n):
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf.extend(b"\x00" * pad)

    def u32(self, v):
        self.align(4)
        self.buf.extend(struct.pack("<I", v))

    def i32(self, v):
        self.align(4)
        self.buf.extend(struct.pack("<i", v))

    def string(self, s):
        data = s.encode("utf-8")
        self.u32(len(data) + 1)
        self.buf.extend(data)
        self.buf.append(0)

    def f64(self, values):
        self.align(8)
        self.buf.extend(struct.pack(f"<{len(values)}d", *values))

    def f32(self, values):
        self.align(4)
        self.buf.extend(struct.pack(f"<{len(values)}f", *values))

    def stamp(self, sec, nsec):
        self.align(4)
        self.buf.extend(struct.pack("<iI", sec, nsec))


def _encode_marker(w, m, sec, nsec, frame_id, slots=None):
    """Append one Marker to writer w; with ``slots`` (a list) record where the parts that
    change between frames went: (stamp, pose, points, text) byte offsets."""
    w.stamp(sec, nsec)
    at_stamp = len(w.buf) - 8
    w.string(frame_id)
    w.string(m.ns)
    w.i32(m.id)
    w.i32(m.type)
    w.i32(m.action)
    w.align(8)
    at_pose = len(w.buf)
    w.f64(tuple(m.position) + tuple(m.orientation) + tuple(m.scale))
    w.f32(m.color)
    w.stamp(0, 0)                    # lifetime
    w.buf.append(0)                  # frame_locked
    n = 0 if m.points is None else len(m.points)
    w.u32(n)
    at_points = None
    if n:
        w.align(8)
        at_points = len(w.buf)
        w.buf.extend(m.points.tobytes())
    w.u32(0)                         # colors
    w.string("")                     # texture_resource
    w.stamp(0, 0)                    # texture.header
    w.string("")
    w.string("")                     # texture.format
    w.u32(0)                         # texture.data
    w.u32(0)                         # uv_coordinates
    w.string(m.text)
    at_text = len(w.buf) - len(m.text.encode("utf-8")) - 1
    w.string("")                     # mesh_resource
    w.string("")                     # mesh_file.filename
    w.u32(0)                         # mesh_file.data
    w.buf.append(0)                  # mesh_use_embedded_materials
    if slots is not None:
        slots.append((at_stamp, at_pose, at_points, at_text))


def _layout_key(m):
    return (m.ns, m.id, m.type, m.action, tuple(m.scale), tuple(m.color),
            0 if m.points is None else len(m.points), len(m.text.encode("utf-8")))


class MarkerEncoder:
    """:func:`encode_marker_array` with a template: the bytes of every marker but the last
    are kept from the previous frame when the layout (names, types, sizes, colors, point
    counts, text length) is the same, and only stamps, poses, points and text are
    overwritten; the last marker (the growing tip path) is always encoded afresh."""

    def __init__(self, frame_id="world"):
        self.frame_id = frame_id
        self._key = None
        self._template = None
        self._slots = None
        self.rebuilds = 0

    def encode(self, specs, t_ns):
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        head, last = specs[:-1], specs[-1:]
        key = (len(specs),) + tuple(_layout_key(m) for m in head)
        if key != self._key:
            w = _Writer()
            w.u32(len(specs))
            slots = []
            for m in head:
                _encode_marker(w, m, sec, nsec, self.frame_id, slots)
            self._key, self._template, self._slots = key, bytes(w.buf), slots
            self.rebuilds += 1
        buf = bytearray(self._template)
        stamp = struct.pack("<iI", sec, nsec)
        pose = struct.Struct("<7d")
        for m, (at_s, at_p, at_pts, at_t) in zip(head, self._slots):
            buf[at_s:at_s + 8] = stamp
            buf[at_p:at_p + 56] = pose.pack(*m.position, *m.orientation)
            if at_pts is not None:
                data = m.points.tobytes()
                buf[at_pts:at_pts + len(data)] = data
            if m.text:
                t = m.text.encode("utf-8")
                buf[at_t:at_t + len(t)] = t
        w = _Writer()
        w.buf = buf
        for m in last:
            _encode_marker(w, m, sec, nsec, self.frame_id)
        return bytes(w.buf)


class ArmFrameEncoder:
    """The marker bytes of the arm straight from :meth:`ArmShape.arrays
    <flexarm_model.shapes.ArmShape.arrays>`: no ArmGeometry, MarkerSpec or per-marker
    encoding per frame.

    :meth:`fill` evaluates the deformed and the nominal arm into preallocated buffers;
    :meth:`encode` writes the frame into a template of the whole message (every marker
    but the last, the growing tip path) with one gather-scatter of all points and poses,
    the stamps and the text, then encodes the last marker. The template, and the map
    from the buffers to its float64 slots, is made from the general path
    (:func:`arm_specs` and :class:`MarkerEncoder`) whenever the layout changes (the
    first frame with its DELETEALL, a text of another length), and checked there: the
    fast bytes must equal the general ones, else :attr:`fast` is False and every frame
    takes the general path.
    """

    def __init__(self, shape, frame_id="world", text_position=(0.0, 0.0, 1.0)):
        self.shape, self.frame_id = shape, frame_id
        self.text_position = tuple(text_position)
        self.encoder = MarkerEncoder(frame_id)
        self.deformed, self.nominal = shape.new_arrays(), shape.new_arrays()
        self.has_nominal = False
        self._quat = np.zeros((len(self.deformed.hinge_pos), 4))
        tag = shape.new_arrays()
        tag.flat[:] = np.arange(tag.flat.size)
        self._tag = tag                 # index of every field entry in ``flat``
        self._key = None
        self.fast = True
        self.rebuilds = 0

    def fill(self, x, x_nominal=None):
        """Evaluate the deformed arm at nodal coordinates x (and the nominal arm at
        x_nominal); returns the deformed arm's :class:`ShapeArrays` (its ``tip``)."""
        self.shape.arrays(x, self.deformed)
        self.has_nominal = x_nominal is not None
        if self.has_nominal:
            self.shape.arrays(x_nominal, self.nominal)
            self.shape.segments(self.nominal)
        quats_z_to(self.deformed.hinge_axis, out=self._quat)
        return self.deformed

    def specs(self, tip_path, text, delete_all=False):
        """The frame's MarkerSpecs by the general path (:func:`arm_specs`)."""
        sh = self.shape
        return arm_specs(sh.geometry(self.deformed),
                         sh.geometry(self.nominal) if self.has_nominal else None,
                         tip_path, text, self.text_position, delete_all=delete_all)

    def encode(self, tip_path, text, t_ns, delete_all=False):
        """Serialized MarkerArray of the filled frame (equal to ``encode_marker_array(
        self.specs(...), t_ns)``)."""
        key = (delete_all, self.has_nominal, len(text.encode("utf-8")),
               tip_path is not None and len(tip_path) > 0)
        if key != self._key or not self.fast:
            specs = self.specs(tip_path, text, delete_all)
            data = self.encoder.encode(specs, t_ns)
            if self.fast and key != self._key:
                self._key = key
                self.rebuilds += 1
                self.fast = (self._make_map(specs, t_ns)
                             and self._fast(tip_path, text, t_ns) == data)
            return data
        return self._fast(tip_path, text, t_ns)

    def _sources(self):
        """The frame's values, one vector: deformed flat, nominal segments, hinge
        quaternions, an identity quaternion."""
        return np.concatenate((self.deformed.flat, self.nominal.segments.ravel(),
                               self._quat.ravel(), (0.0, 0.0, 0.0, 1.0)))

    def _make_map(self, specs, t_ns):
        """Map the template's float64 slots to :meth:`_sources`; False if a marker is not
        one this encoder knows how to fill."""
        tag, n_flat = self._tag, self.deformed.flat.size
        n_seg = self.nominal.segments.size
        at_quat = n_flat + n_seg
        ident = at_quat + self._quat.size
        dst, src, stamps = [], [], []
        head = specs[:-1]
        for m, (at_s, at_p, at_pts, at_t) in zip(head, self.encoder._slots):
            stamps.append(at_s)
            if at_pts is not None:
                if (at_pts - 4) % 8:
                    return False
                if m.ns == "beams":
                    idx = tag.beams[m.id].ravel()
                elif m.ns == "cylinders":
                    idx = (tag.body if m.id == 0 else tag.rod).ravel()
                elif m.ns == "trusses":
                    idx = tag.trusses.ravel()
                elif m.ns == "nominal":
                    idx = n_flat + np.arange(n_seg)
                else:
                    return False
                if len(idx) != 3 * len(m.points):
                    return False
                dst.append((at_pts - 4) // 8 + np.arange(len(idx)))
                src.append(idx)
            if m.ns in ("hinges", "masses"):
                if (at_p - 4) % 8:
                    return False
                if m.ns == "hinges":
                    idx = np.concatenate((tag.hinge_pos[m.id],
                                          at_quat + 4 * m.id + np.arange(4)))
                else:
                    idx = np.concatenate((tag.masses[m.id], ident + np.arange(4)))
                dst.append((at_p - 4) // 8 + np.arange(7))
                src.append(idx)
            elif m.ns not in ("beams", "cylinders", "trusses", "nominal", "text", ""):
                return False
        self._template = self.encoder._template
        self._dst = np.concatenate(dst).astype(np.intp) if dst else np.zeros(0, np.intp)
        self._src = np.concatenate(src).astype(np.intp) if src else np.zeros(0, np.intp)
        self._stamp_at = (np.repeat(np.array(stamps, np.intp), 8)
                          + np.tile(np.arange(8), len(stamps)))
        self._stamp_rep = np.tile(np.arange(8), len(stamps))
        texts = [at_t for m, (_, _, _, at_t) in zip(head, self.encoder._slots) if m.text]
        self._text_at = texts
        self._last_from_specs = specs[-1].ns != "tip_path"
        if not self._last_from_specs:
            # the tip path's bytes around its points: the same in every frame of this layout
            # but for the stamp and the count (the points start 8-aligned after the count)
            w = _Writer()
            w.buf = bytearray(self._template)
            n0, slots = len(w.buf), []
            two = MarkerSpec("tip_path", 0, LINE_STRIP, scale=(0.01, 0, 0),
                             color=COLORS["tip_path"], points=np.zeros((2, 3)))
            _encode_marker(w, two, 0, 0, self.frame_id, slots)
            at_s, _, at_pts, _ = slots[0]
            at_n = at_pts - 4 if struct.unpack_from("<I", w.buf, at_pts - 4)[0] == 2 else (
                at_pts - 8)
            self._tip_prefix = bytearray(w.buf[n0:at_n])
            self._tip_stamp = at_s - n0
            self._tip_pad = bytes(at_pts - at_n - 4)
            self._tip_suffix = bytes(w.buf[at_pts + 48:])
        return True

    def _fast(self, tip_path, text, t_ns):
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        stamp = struct.pack("<iI", sec, nsec)
        buf = bytearray(self._template)
        f8 = np.frombuffer(buf, "<f8", count=(len(buf) - 4) // 8, offset=4)
        f8[self._dst] = self._sources()[self._src]
        u8 = np.frombuffer(buf, np.uint8)
        u8[self._stamp_at] = np.frombuffer(stamp, np.uint8)[self._stamp_rep]
        if self._text_at:
            t = text.encode("utf-8")
            for at in self._text_at:
                buf[at:at + len(t)] = t
        del f8, u8                      # no exported views: the buffer may grow
        if self._last_from_specs:
            w = _Writer()
            w.buf = buf
            for m in self.specs(tip_path, text)[-1:]:
                _encode_marker(w, m, sec, nsec, self.frame_id)
            return bytes(w.buf)
        pts = tip_path if len(tip_path) >= 2 else np.repeat(tip_path, 2, axis=0)
        pre = self._tip_prefix
        pre[self._tip_stamp:self._tip_stamp + 8] = stamp
        buf += pre
        buf += struct.pack("<I", len(pts))
        buf += self._tip_pad
        buf += np.ascontiguousarray(pts, np.float64).tobytes()
        buf += self._tip_suffix
        return bytes(buf)


def encode_marker_array(specs, t_ns, frame_id="world"):
    """Serialized visualization_msgs/MarkerArray (CDR bytes for ``Publisher.publish``).

    Every marker gets header (stamp ``t_ns`` ns, ``frame_id``), lifetime 0 (forever),
    frame_locked false, no per-point colors, texture, UV coordinates or mesh.
    """
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    w = _Writer()
    w.u32(len(specs))
    for m in specs:
        _encode_marker(w, m, sec, nsec, frame_id)
    return bytes(w.buf)


def marker_array_msg(specs, t_ns, frame_id="world"):
    """The same MarkerArray as an rclpy message (the reference of the encoder)."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    out = MarkerArray()
    for s in specs:
        m = Marker()
        m.header.stamp = Time(sec=sec, nanosec=nsec)
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = s.ns, s.id, s.type, s.action
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in s.position)
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
         m.pose.orientation.w) = (float(v) for v in s.orientation)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in s.scale)
        m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in s.color)
        if s.points is not None:
            m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in s.points]
        m.text = s.text
        out.markers.append(m)
    return out


def same_markers(a, b):
    """Two MarkerArray messages carry the same content (floats compared exactly, colors
    as float32)."""
    if len(a.markers) != len(b.markers):
        return False
    for x, y in zip(a.markers, b.markers):
        if (x.header.stamp.sec, x.header.stamp.nanosec, x.header.frame_id, x.ns, x.id, x.type,
                x.action, x.text) != (y.header.stamp.sec, y.header.stamp.nanosec,
                                      y.header.frame_id, y.ns, y.id, y.type, y.action, y.text):
            return False
        for f in ("pose.position", "pose.orientation", "scale", "color"):
            u, v = x, y
            for part in f.split("."):
                u, v = getattr(u, part), getattr(v, part)
            keys = ("r", "g", "b", "a") if f == "color" else ("x", "y", "z", "w")
            cast = np.float32 if f == "color" else float   # ColorRGBA is float32
            if any(cast(getattr(u, k, 0.0)) != cast(getattr(v, k, 0.0)) for k in keys):
                return False
        if [(p.x, p.y, p.z) for p in x.points] != [(p.x, p.y, p.z) for p in y.points]:
            return False
    return True


# ---------------------------------------------------------------------- parameters
def check_marker_rate(rate_hz, control_rate_hz):
    """The reason ``marker_rate_hz`` is unusable, or None."""
    r = float(rate_hz)
    if not math.isfinite(r) or r <= 0:
        return f"marker_rate_hz must be > 0 Hz (simulated time), got {r:g}"
    if r > control_rate_hz:
        return (f"marker_rate_hz must be <= the control rate rate_hz = {control_rate_hz:g} Hz "
                f"(markers go out at control steps), got {r:g}")
    return None


def check_deflection_scale(scale):
    """The reason ``deflection_scale`` is unusable, or None."""
    s = float(scale)
    if not math.isfinite(s) or s < 0:
        return f"deflection_scale must be finite and >= 0 (1: true deflection), got {s:g}"
    return None


class MarkerStream:
    """The sim's marker publisher (declares its parameters on ``node``).

    Parameters (of the node)
    ------------------------
    publish_markers (bool, read-only): publish ``markers`` at all (default true).
    marker_rate_hz (double, Hz of simulated time): 0 < rate <= rate_hz (default 30).
    deflection_scale (double): flexible deformations drawn times this (>= 0; 1 true size,
        0 the arm with rigid links at the measured actuator coordinates).
    """

    def __init__(self, node, mech, control_rate_hz, frame_id="world", output=None):
        from rcl_interfaces.msg import SetParametersResult
        from visualization_msgs.msg import MarkerArray

        from flexarm_model.shapes import ArmShape
        from flexarm_ros.topics import QOS_STREAM
        from flexarm_ros.node import declare
        self._result = SetParametersResult
        self.node, self.mech = node, mech
        self.control_rate_hz = float(control_rate_hz)
        self.frame_id = frame_id
        self.enabled = declare(node, "publish_markers", True, "publish the deformed arm as "
                               "visualization_msgs/MarkerArray on markers", read_only=True)
        rate = declare(node, "marker_rate_hz", min(MARKER_RATE_HZ, self.control_rate_hz),
                       "marker rate in simulated time, 0 < rate <= rate_hz", "Hz")
        scale = declare(node, "deflection_scale", DEFLECTION_SCALE, "flexible deformations "
                        "drawn times this "
                        "(1: true size; >= 0)")
        for reason in (check_marker_rate(rate, self.control_rate_hz),
                       check_deflection_scale(scale)):
            if reason:
                raise ValueError(f"parameter {reason}")
        self.scale = float(scale)
        self._set_rate(rate)
        node.add_on_set_parameters_callback(self._on_set_parameters)
        self.count = 0
        self.failures = 0
        #: CPU time (s, this thread) spent drawing, encoding and publishing the markers
        self.cpu_s = 0.0
        self.pub = None
        if not self.enabled:
            return
        self.shape = ArmShape(mech, output=output)
        self.pub = node.create_publisher(MarkerArray, MARKERS, QOS_STREAM)
        self._tip = np.zeros((TIP_PATH_MAX, 3))
        self._n_tip = 0
        self._next_ns = 0
        ref = self.shape.nominal(np.zeros(mech.n_m))
        top = max(float(b.points[:, 2].max()) for b in ref.beams) if ref.beams else 0.0
        self._text_at = (0.0, 0.0, top + 0.3)
        self.encoder = ArmFrameEncoder(self.shape, frame_id, self._text_at)
        self.raw = self._self_check(ref)

    def _self_check(self, geom):
        """Encoder output deserializes (rclpy) to the reference message; else plain messages."""
        from rclpy.serialization import deserialize_message
        from visualization_msgs.msg import MarkerArray
        tip = geom.tip[None] if geom.tip is not None else None
        enc = MarkerEncoder(self.frame_id)
        ok = True
        try:
            for k, t_ns in enumerate((1_234_567_891, 2_000_000_003)):   # template made, reused
                specs = arm_specs(geom, geom, None if tip is None else np.repeat(tip, k + 1, 0),
                                  f"self check {k}")
                for s in specs:
                    if s.points is not None:
                        s.points = s.points + 0.001 * k
                got = deserialize_message(enc.encode(specs, t_ns), MarkerArray)
                ok = ok and same_markers(got, marker_array_msg(specs, t_ns, self.frame_id))
            ok = ok and enc.rebuilds == 1
        except Exception:  # noqa: BLE001 - any failure means: do not use the encoder
            ok = False
        if not ok:
            self.node.get_logger().warn("marker encoder self-check failed: publishing "
                                        "ordinary (slower) MarkerArray messages")
        return ok

    def _set_rate(self, rate):
        self.rate_hz = float(rate)
        self.period_ns = max(1, int(round(1e9 / self.rate_hz)))

    def _on_set_parameters(self, params):
        checks = {"marker_rate_hz": lambda v: check_marker_rate(v, self.control_rate_hz),
                  "deflection_scale": check_deflection_scale}
        for p in params:
            if p.name in checks:
                reason = checks[p.name](p.value)
                if reason:
                    return self._result(successful=False, reason=reason)
        for p in params:
            if p.name == "marker_rate_hz":
                self._set_rate(p.value)
            elif p.name == "deflection_scale":
                self.scale = float(p.value)
        return self._result(successful=True)

    def due(self, t_ns):
        """A marker is due at simulation time t_ns (ns)."""
        return self.pub is not None and t_ns >= self._next_ns

    def publish(self, t_ns, q, e0=None, seed=None, x=None):
        """Draw and publish the arm at q (and the nominal arm at e0); never raises.
        ``seed``: the simulator's Kinematics workspace, KIN's predictor (ArmShape.coordinates);
        ``x``: F(q) if the caller has it (used at ``deflection_scale`` 1: no KIN solve)."""
        c0 = time.thread_time()
        try:
            return self._publish(t_ns, q, e0, seed, x)
        finally:
            self.cpu_s += time.thread_time() - c0

    def _publish(self, t_ns, q, e0, seed, x_q):
        self._next_ns = (int(t_ns) // self.period_ns + 1) * self.period_ns
        try:
            if x_q is not None and self.scale == 1.0:
                x = x_q
            else:
                x, _ = self.shape.coordinates(q, self.scale, seed=seed)
            x_nom = None if e0 is None else self.shape.coordinates(e0, nominal=True)[0]
        except Exception as exc:  # noqa: BLE001 - a drawing failure must not stop the sim
            self.failures += 1
            self.node.get_logger().warn(f"markers at t = {t_ns / 1e9:.6g} s skipped: {exc}",
                                        throttle_duration_sec=5.0)
            return False
        arm = self.encoder.fill(x, x_nom)
        if self.shape.output is not None:
            if self._n_tip == TIP_PATH_MAX:
                self._tip[:-1] = self._tip[1:]
                self._n_tip -= 1
            self._tip[self._n_tip] = arm.tip
            self._n_tip += 1
        text = f"t = {t_ns / 1e9:.3f} s   deflection x{self.scale:g}"
        tip = self._tip[:self._n_tip]
        if self.raw:
            self.pub.publish(self.encoder.encode(tip, text, t_ns, delete_all=self.count == 0))
        else:
            specs = self.encoder.specs(tip, text, delete_all=self.count == 0)
            self.pub.publish(marker_array_msg(specs, t_ns, self.frame_id))
        self.count += 1
        return True
