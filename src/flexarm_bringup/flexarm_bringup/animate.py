"""An animation of a recorded run: the deformed arm from the side and from above (ROS-free).

Made from a bag (rosbags, matplotlib; no ROS needed):

* if the bag has the sim's ``markers`` topic (visualization_msgs/MarkerArray), the
  frames are exactly those markers: what RViz or Foxglove show;
* otherwise the arm is drawn from ``joint_states`` with the model
  (:class:`flexarm_model.shapes.ArmShape`; ``model`` argument, default the model named in
  ``sim_status``), with the nominal arm from ``setpoint`` when it is there.

Each frame has two panels, the side view (world x-z) and the top view (x-y), with
the beams, cylinders, hinges, masses, the tip path so far and the faint nominal arm;
the title gives the simulation time and the deflection scale. :func:`animate` writes
``animation.gif`` (matplotlib's Pillow writer) and, where ffmpeg is installed,
``animation.mp4``; :func:`render_frame` writes one frame as PNG.
"""
import os
import shutil
from pathlib import Path

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .bagio import MARKER_ARRAY, NS_PER_S  # noqa: E402

#: Default frames per second and most frames of an animation (every k-th marker message).
FPS = 15
MAX_FRAMES = 60
#: Marker types drawn (visualization_msgs/Marker constants).
_SPHERE, _CYLINDER, _LINE_STRIP, _LINE_LIST, _TEXT, _DELETEALL = 2, 3, 4, 5, 9, 3
_VIEWS = (("side view (x-z)", 0, 2, "z (m)"), ("top view (x-y)", 0, 1, "y (m)"))


class Frame:
    """One picture: simulation time ``t_ns`` and the markers (MarkerSpec-like objects)."""

    __slots__ = ("t_ns", "markers")

    def __init__(self, t_ns, markers):
        self.t_ns, self.markers = int(t_ns), markers


def find_bag(source):
    """(bag directory, default output directory) of a bag or a ``flexarm run`` directory."""
    p = Path(source)
    if (p / "metadata.yaml").is_file():
        return p, p.parent
    if (p / "bag" / "metadata.yaml").is_file():
        return p / "bag", p
    if not p.exists():
        raise FileNotFoundError(f"no such bag or run directory: {p}")
    raise ValueError(f"{p} is neither a rosbag2 directory (metadata.yaml) nor a flexarm run "
                     f"directory (bag/metadata.yaml)")


def read_marker_frames(bag, topic=None):
    """Frames from the MarkerArray topic of a bag (the first one, or ``topic``); [] if none."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from flexarm_sim.markers import MarkerSpec
    ts = get_typestore(Stores.ROS2_JAZZY)
    frames = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.msgtype == MARKER_ARRAY
                 and (topic is None or c.topic == topic)]
        if not conns:
            return []
        conns = [c for c in conns if c.topic == conns[0].topic]
        for _, t_bag, raw in reader.messages(connections=conns):
            msg = ts.deserialize_cdr(raw, MARKER_ARRAY)
            specs, t_ns = [], None
            for m in msg.markers:
                if m.action == _DELETEALL:
                    continue
                if t_ns is None:
                    t_ns = int(m.header.stamp.sec) * NS_PER_S + int(m.header.stamp.nanosec)
                pts = (np.array([(p.x, p.y, p.z) for p in m.points]) if len(m.points)
                       else None)
                specs.append(MarkerSpec(m.ns, m.id, m.type, m.action,
                                        (m.pose.position.x, m.pose.position.y,
                                         m.pose.position.z), scale=(m.scale.x, m.scale.y,
                                                                    m.scale.z),
                                        color=(m.color.r, m.color.g, m.color.b, m.color.a),
                                        points=pts, text=m.text))
            frames.append(Frame(t_bag if t_ns is None else t_ns, specs))
    return frames


def joint_state_frames(bag, model=None, namespace="flexarm", rate_hz=30.0, scale=1.0):
    """Frames drawn from joint_states with the model (bags without markers)."""
    from flexarm_model.models import load_model
    from flexarm_model.shapes import ArmShape
    from flexarm_sim.markers import arm_specs

    from .bagio import read_bag
    data = read_bag(bag)
    ns = "/" + namespace.strip("/")
    js = data.joint.get(f"{ns}/joint_states")
    if js is None or not len(js.t_ns):
        raise ValueError(f"bag {bag} has neither a MarkerArray topic nor {ns}/joint_states "
                         f"to draw the arm from; topics: {', '.join(sorted(data.counts))}")
    if model is None:
        model = data.hardware_id
        if model is None:
            raise ValueError(f"bag {bag}: no sim_status names the model; give it (--model)")
    mech = load_model(model)
    if list(js.names) != list(mech.q_names):
        raise ValueError(f"bag {bag}: joint_states names {list(js.names)[:4]}... are not the "
                         f"coordinates of model {mech.name!r} ({mech.q_names[:4]}...)")
    sp = data.joint.get(f"{ns}/setpoint")
    shape = ArmShape(mech)
    period = int(round(NS_PER_S / rate_hz))
    frames, path, next_ns = [], [], None
    for k, t in enumerate(js.t_ns):
        if next_ns is not None and t < next_ns:
            continue
        next_ns = (int(t) // period + 1) * period
        geom = shape.shape(js.position[k], scale)
        nominal = None
        if sp is not None and len(sp.t_ns):
            j = min(int(np.searchsorted(sp.t_ns, t)), len(sp.t_ns) - 1)
            nominal = shape.nominal(sp.position[j])
        if geom.tip is not None:
            path.append(geom.tip)
        frames.append(Frame(t, arm_specs(geom, nominal, np.array(path) if path else None,
                                         f"t = {t / NS_PER_S:.3f} s   deflection x{scale:g}")))
    return frames


def _limits(frames):
    pts = [m.points for f in frames for m in f.markers if m.points is not None]
    pts += [np.asarray(m.position, float)[None] for f in frames for m in f.markers
            if m.type in (_SPHERE, _CYLINDER)]
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * max(float((hi - lo).max()), 0.1)
    return lo - pad, hi + pad


def _lw(width_m):
    return max(0.8, 60.0 * float(width_m))


class _Painter:
    """Two panels whose artists are made once per (panel, ns, id) and updated per frame."""

    def __init__(self, frames, dpi=80):
        self.fig, self.axes = plt.subplots(1, 2, figsize=(10, 4.6), dpi=dpi)
        lo, hi = _limits(frames)
        for ax, (title, i, j, ylabel) in zip(self.axes, _VIEWS):
            ax.set_title(title, fontsize=10)
            ax.set_xlim(lo[i], hi[i])
            ax.set_ylim(lo[j], hi[j])
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
        self.title = self.fig.suptitle("", fontsize=11)
        self.artists = {}
        self.fig.tight_layout()

    def draw(self, frame):
        seen = set()
        text = ""
        for m in frame.markers:
            if m.type == _TEXT:
                text = m.text
                continue
            for k, (ax, (_, i, j, _)) in enumerate(zip(self.axes, _VIEWS)):
                key = (k, m.ns, m.id)
                seen.add(key)
                art = self.artists.get(key)
                if m.type in (_LINE_STRIP, _LINE_LIST) and m.points is not None:
                    p = m.points
                    if m.type == _LINE_LIST:   # segments: break the line between pairs
                        n = len(p) // 2 * 2
                        seg = p[:n].reshape(-1, 2, 3)
                        p = np.concatenate([seg, np.full((len(seg), 1, 3), np.nan)],
                                           axis=1).reshape(-1, 3)
                    if art is None:
                        (art,) = ax.plot([], [], color=m.color[:3], alpha=m.color[3],
                                         lw=_lw(m.scale[0]), solid_capstyle="round",
                                         zorder=1 if m.ns == "nominal" else 2)
                        self.artists[key] = art
                    art.set_data(p[:, i], p[:, j])
                    art.set_visible(True)
                elif m.type in (_SPHERE, _CYLINDER):
                    pos = np.asarray(m.position, float)
                    if art is None:
                        (art,) = ax.plot([], [], "o" if m.type == _SPHERE else "s",
                                         color=m.color[:3], alpha=m.color[3],
                                         ms=max(3.0, 90.0 * float(m.scale[0])),
                                         zorder=4 if m.type == _CYLINDER else 3)
                        self.artists[key] = art
                    art.set_data([pos[i]], [pos[j]])
                    art.set_visible(True)
        for key, art in self.artists.items():
            if key not in seen:
                art.set_visible(False)
        self.title.set_text(text or f"t = {frame.t_ns / NS_PER_S:.3f} s")


def pick(frames, max_frames=MAX_FRAMES):
    """At most ``max_frames`` frames, evenly spaced, the last one always included."""
    if len(frames) <= max_frames:
        return list(frames)
    idx = np.unique(np.round(np.linspace(0, len(frames) - 1, max_frames)).astype(int))
    return [frames[k] for k in idx]


def load_frames(source, model=None, topic=None):
    """(frames, bag directory, default output directory, how) of a bag or run directory."""
    bag, out_dir = find_bag(source)
    frames = read_marker_frames(bag, topic)
    how = "markers"
    if not frames:
        frames, how = joint_state_frames(bag, model), "joint_states"
    if not frames:
        raise ValueError(f"bag {bag}: no frames to animate")
    return frames, bag, out_dir, how


def render_frame(frames, k, path, dpi=80):
    """Frame k (an index into ``frames``) as a PNG at ``path``."""
    painter = _Painter(frames, dpi)
    painter.draw(frames[k])
    painter.fig.savefig(path)
    plt.close(painter.fig)
    return Path(path)


def write_gif(painter, frames, path, fps):
    """Draw every frame and save them as a looping GIF (Pillow). Each frame is reduced to
    64 colours with Pillow's fast octree quantizer without dithering (the pictures are
    flat lines and text): about ten times faster than matplotlib's PillowWriter, whose
    median-cut palette per frame took most of the time."""
    from PIL import Image
    images = []
    canvas = painter.fig.canvas
    for f in frames:
        painter.draw(f)
        canvas.draw()
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(),
                                "raw", "RGBA", 0, 1)
        images.append(rgba.convert("RGB").quantize(colors=64,
                                                   method=Image.Quantize.FASTOCTREE,
                                                   dither=Image.Dither.NONE))
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=int(round(1000.0 / fps)), loop=0)
    return Path(path)


def animate(source, out=None, fps=FPS, max_frames=MAX_FRAMES, model=None, mp4=True, dpi=80,
            say=None):
    """Write the animation of a run (``animation.gif``, and ``.mp4`` where ffmpeg exists).

    Parameters
    ----------
    source : path
        A bag directory or a ``flexarm run`` output directory.
    out : path, optional
        The GIF to write (default ``<run dir>/animation.gif``, or ``<bag>-animation.gif``
        beside a bare bag).
    fps : float
        Frames per second of the animation (the frames are spread over the run, so the
        animation plays at about real speed when fps matches their spacing).
    max_frames : int
        Most frames (evenly picked from the marker messages).

    Returns
    -------
    dict
        ``animation`` (GIF path), ``animation_mp4`` (path or None), ``animation_note``
        (why no mp4), ``animation_frames``, ``animation_source`` ('markers' or
        'joint_states').
    """
    from matplotlib.animation import FFMpegWriter, FuncAnimation
    say = say or (lambda s: None)
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if int(max_frames) < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    frames, bag, out_dir, how = load_frames(source, model)
    frames = pick(frames, int(max_frames))
    if out is None:
        gif = (out_dir / "animation.gif" if bag.name == "bag"
               else bag.parent / f"{bag.name}-animation.gif")
    else:
        gif = Path(out)
    if gif.suffix.lower() != ".gif":
        raise ValueError(f"--out {gif}: the animation is a GIF; give a file name ending in .gif")
    gif.parent.mkdir(parents=True, exist_ok=True)
    painter = _Painter(frames, dpi)
    write_gif(painter, frames, gif, fps)
    result = {"animation": str(gif), "animation_frames": len(frames),
              "animation_source": how, "animation_mp4": None, "animation_note": None}
    if mp4 and shutil.which("ffmpeg"):
        path = gif.with_suffix(".mp4")
        anim = FuncAnimation(painter.fig, lambda k: painter.draw(frames[k]),
                             frames=len(frames), blit=False)
        anim.save(str(path), writer=FFMpegWriter(fps=fps))
        result["animation_mp4"] = str(path)
    elif mp4:
        result["animation_note"] = "no mp4: ffmpeg is not installed (the GIF has every frame)"
    plt.close(painter.fig)
    say(f"wrote {gif} ({len(frames)} frames from {how})"
        + (f" and {result['animation_mp4']}" if result["animation_mp4"] else "")
        + (f"; {result['animation_note']}" if result["animation_note"] else ""))
    return result
