"""Read a flexarm bag back with ``rosbags`` (no ROS needed) into time histories.

:func:`read_bag` returns a :class:`BagData` with, per topic, the bag
timestamps, header stamps and the numeric content, for plots and summaries.
"""
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

NS_PER_S = 1_000_000_000
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"


def marker_array_stamp(raw):
    """Stamp (ns) of the first marker of a serialized MarkerArray, None if it is empty."""
    import struct
    fmt = "<" if bytes(raw[1:2]) == b"\x01" else ">"
    if struct.unpack_from(fmt + "I", raw, 4)[0] == 0:
        return None
    sec, nsec = struct.unpack_from(fmt + "iI", raw, 8)
    return sec * NS_PER_S + nsec


def _stamp(t):
    return int(t.sec) * NS_PER_S + int(t.nanosec)


class JointSeries:
    """A JointState topic: t_ns (N,), names, position, velocity, effort (N, n), empty if absent."""

    def __init__(self):
        self.t_ns, self.position, self.velocity, self.effort = [], [], [], []
        self.names = None
        self.name_changes = 0

    def add(self, t_ns, msg):
        names = tuple(msg.name)
        if self.names is None:
            self.names = names
        elif names != self.names:
            self.name_changes += 1
        self.t_ns.append(t_ns)
        self.position.append(np.asarray(msg.position, float))
        self.velocity.append(np.asarray(msg.velocity, float))
        self.effort.append(np.asarray(msg.effort, float))

    def freeze(self):
        self.t_ns = np.array(self.t_ns, np.int64)
        for k in ("position", "velocity", "effort"):
            rows = getattr(self, k)
            width = max((r.size for r in rows), default=0)
            setattr(self, k, np.array(rows) if width and all(r.size == width for r in rows)
                    else np.zeros((len(rows), 0)))
        return self

    def column(self, name, field="position"):
        return getattr(self, field)[:, self.names.index(name)]


class PointSeries:
    """A PointStamped topic: t_ns (N,), p (N, 3)."""

    def __init__(self):
        self.t_ns, self.p = [], []

    def add(self, t_ns, msg):
        self.t_ns.append(t_ns)
        self.p.append((msg.point.x, msg.point.y, msg.point.z))

    def freeze(self):
        self.t_ns = np.array(self.t_ns, np.int64)
        self.p = np.array(self.p, float).reshape(-1, 3)
        return self


class BagData:
    """What a flexarm bag holds.

    Attributes
    ----------
    counts : dict topic -> int
        Messages per topic (from reading them all).
    bag_time_ns : dict topic -> ndarray
        Bag timestamps per topic, in file order.
    stamps_ns : dict topic -> ndarray
        Header stamps (``clock`` for /clock) per topic, in file order.
    joint : dict topic -> JointSeries (JointState topics)
    point : dict topic -> PointSeries (PointStamped topics)
    trajectory : JointTrajectory message or None (the last one)
    status : list of (stamp_ns, {key: value}, message) of sim_status
    hardware_id : str or None (sim_status's hardware_id: the sim's model name)
    metadata : dict (the parsed metadata.yaml)
    storage : str (storage identifier)
    """


def read_bag(path):
    """Read every message of a flexarm bag (MCAP or sqlite3) at ``path``."""
    path = Path(path)
    ts = get_typestore(Stores.ROS2_JAZZY)
    out = BagData()
    out.counts, out.bag_time_ns, out.stamps_ns = {}, {}, {}
    out.joint, out.point, out.trajectory, out.status = {}, {}, None, []
    out.hardware_id = None
    import yaml
    out.metadata = yaml.safe_load((path / "metadata.yaml").read_text())
    info = out.metadata.get("rosbag2_bagfile_information", {})
    out.storage = info.get("storage_identifier")
    out.version = info.get("version")
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, t_bag, raw in reader.messages():
            topic, mtype = conn.topic, conn.msgtype
            if mtype == MARKER_ARRAY:
                # counted and stamped from the bytes; read_markers deserializes them
                st = marker_array_stamp(raw)
                out.counts[topic] = out.counts.get(topic, 0) + 1
                out.bag_time_ns.setdefault(topic, []).append(t_bag)
                out.stamps_ns.setdefault(topic, []).append(t_bag if st is None else st)
                continue
            msg = ts.deserialize_cdr(raw, mtype)
            clock = mtype == "rosgraph_msgs/msg/Clock"
            head = getattr(msg, "header", None)
            # a type without a header (a topic given to recorder_node): the bag time
            st = _stamp(msg.clock) if clock else _stamp(head.stamp) if head is not None else t_bag
            out.counts[topic] = out.counts.get(topic, 0) + 1
            out.bag_time_ns.setdefault(topic, []).append(t_bag)
            out.stamps_ns.setdefault(topic, []).append(st)
            if mtype == "sensor_msgs/msg/JointState":
                out.joint.setdefault(topic, JointSeries()).add(st, msg)
            elif mtype == "geometry_msgs/msg/PointStamped":
                out.point.setdefault(topic, PointSeries()).add(st, msg)
            elif mtype == "trajectory_msgs/msg/JointTrajectory":
                out.trajectory = msg
            elif mtype == "diagnostic_msgs/msg/DiagnosticArray":
                for s in msg.status:
                    out.status.append((st, {kv.key: kv.value for kv in s.values}, s.message))
                    out.hardware_id = s.hardware_id or out.hardware_id
    for topic in types:
        out.counts.setdefault(topic, 0)
    out.types = types
    out.bag_time_ns = {k: np.array(v, np.int64) for k, v in out.bag_time_ns.items()}
    out.stamps_ns = {k: np.array(v, np.int64) for k, v in out.stamps_ns.items()}
    for d in (out.joint, out.point):
        for k in d:
            d[k].freeze()
    return out
