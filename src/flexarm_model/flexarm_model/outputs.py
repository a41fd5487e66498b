"""Monitored outputs: positions in moving frames, frame rotations, elastic deflections.

A model file's ``outputs:`` maps a name to (docs/model-files.md, Outputs)

* a point node, ``tip: T``: its position in world axes (m);
* ``{point: T, frame: F0, origin: O}``: the position of T relative to the point O (default
  the world origin) in the axes of frame node F0 as it moves, R_F0^T (x_T - x_O) (m);
* ``{rotation: F1}``, optionally ``relative_to: F0`` and (spatial) ``axis: [ax, ay, az]``: the
  rotation of frame F1 from its reference orientation, or relative to frame F0 (rad). Planar:
  the angle phi_F1 - phi_F0. Spatial: the rotation vector (3,) of R_F0^T R_F1, or with an
  axis n (in F0's axes) the angle 2 atan2(n . v, l0) of the relative Euler parameters
  (l0, v) about n;
* ``{deflection: T}``, optionally ``frame: F0``: the elastic deflection of point T, its
  position minus its position in the rigid mechanism with the same actuator coordinates
  (all flexible coordinates zero), in world axes or in F0's moving axes (m).

:func:`time_series` evaluates every output along a simulated motion.
"""
import numpy as np

from .errors import ModelError
from .rotations import rotation_matrix

KINDS = ("position", "rotation", "deflection")
KEYS = {"point": ("point", "frame", "origin", "description"),
        "rotation": ("rotation", "relative_to", "axis", "description"),
        "deflection": ("deflection", "frame", "description")}


class Output:
    """One monitored output (see the module docstring)."""

    __slots__ = ("name", "kind", "point", "frame", "origin", "relative_to", "axis", "size")

    def __init__(self, name, kind, point=None, frame=None, origin=None, relative_to=None,
                 axis=None, size=1):
        self.name, self.kind, self.point, self.frame = name, kind, point, frame
        self.origin, self.relative_to, self.axis, self.size = origin, relative_to, axis, size

    @property
    def unit(self):
        return "rad" if self.kind == "rotation" else "m"

    def __repr__(self):
        return f"Output({self.name!r}, {self.kind})"


def parse_output(mech, name, spec, where):
    """An :class:`Output` from a model file's mapping ``spec`` (``where``: file and entry)."""
    def fail(field, msg):
        f = f"field {field!r}: " if field else ""
        raise ModelError(f"{where}: {f}{msg}")

    heads = [k for k in KEYS if k in spec]
    if len(heads) != 1:
        fail(None, f"expected exactly one of 'point', 'rotation' or 'deflection', got "
                   f"{', '.join(map(str, spec)) or 'an empty mapping'}")
    head = heads[0]
    for k in spec:
        if k not in KEYS[head]:
            fail(k, f"unknown field of a {head} output; valid: {', '.join(KEYS[head])}")

    def node(field, kind):
        n = spec.get(field)
        nd = mech.nodes.get(n) if isinstance(n, str) else None
        if nd is None:
            fail(field, f"expected a {kind} node, got unknown node {n!r}")
        if nd.kind != kind:
            fail(field, f"expected a {kind} node, got {nd.kind} node {n!r}")
        return n

    dim = mech.dim
    if head == "point":
        return Output(name, "position", point=node("point", "point"),
                      frame=node("frame", "frame") if "frame" in spec else None,
                      origin=node("origin", "point") if "origin" in spec else None, size=dim)
    if head == "deflection":
        return Output(name, "deflection", point=node("deflection", "point"),
                      frame=node("frame", "frame") if "frame" in spec else None, size=dim)
    rel = node("relative_to", "frame") if "relative_to" in spec else None
    axis = None
    if "axis" in spec:
        if dim == 2:
            fail("axis", "expected no axis in a planar model (rotations are about z)")
        a = spec["axis"]
        ok = isinstance(a, list) and len(a) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in a)
        if not ok or not np.isfinite(np.array(a, float)).all() or np.linalg.norm(a) < 1e-12:
            fail("axis", f"expected a non-zero vector of 3 numbers, got {a!r}")
        axis = np.array(a, float) / np.linalg.norm(a)
    size = 1 if (dim == 2 or axis is not None) else 3
    return Output(name, "rotation", frame=node("rotation", "frame"), relative_to=rel, axis=axis,
                  size=size)


def all_outputs(mech):
    """Every output of a mechanism: the point outputs (world position) and the others."""
    out = {k: Output(k, "position", point=p, size=mech.dim) for k, p in mech.outputs.items()}
    out.update(getattr(mech, "output_specs", {}))
    return out


def _R(mech, x, frame):
    c = x[mech.nodes[frame].index]
    if mech.dim == 2:
        ca, sa = np.cos(c[0]), np.sin(c[0])
        return np.array([[ca, -sa], [sa, ca]])
    return rotation_matrix(c / np.linalg.norm(c))


def _quat_conj_mul(a, b):
    """Euler parameters of R(a)^T R(b): conj(a) (x) b."""
    a0, av = a[0], -a[1:]
    b0, bv = b[0], b[1:]
    return np.concatenate(([a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)))


def value(mech, out, x, x_rigid=None):
    """The value (out.size,) of one output at node coordinates x (x_rigid: deflections)."""
    nodes = mech.nodes
    if out.kind == "position":
        p = x[nodes[out.point].index].copy()
        if out.origin is not None:
            p -= x[nodes[out.origin].index]
        return _R(mech, x, out.frame).T @ p if out.frame is not None else p
    if out.kind == "deflection":
        d = x[nodes[out.point].index] - x_rigid[nodes[out.point].index]
        return _R(mech, x, out.frame).T @ d if out.frame is not None else d
    c = x[nodes[out.frame].index]
    if mech.dim == 2:
        ang = c[0] - (x[nodes[out.relative_to].index][0] if out.relative_to else 0.0)
        return np.array([ang])
    lam = c / np.linalg.norm(c)
    if out.relative_to is not None:
        c0 = x[nodes[out.relative_to].index]
        lam = _quat_conj_mul(c0 / np.linalg.norm(c0), lam)
    if lam[0] < 0:
        lam = -lam
    if out.axis is not None:
        return np.array([2.0 * np.arctan2(out.axis @ lam[1:], lam[0])])
    s = np.linalg.norm(lam[1:])
    if s < 1e-300:
        return np.zeros(3)
    return 2.0 * np.arctan2(s, lam[0]) * lam[1:] / s


def time_series(mech, q, outputs=None):
    """Every output along a motion: {name: (N, size)} for the rows of q (N, n_q).

    Also returns, for each point output (world position), the scalar deflection norm
    |x_T - x_T,rigid| as ``{name: (N,)}``: ``(values, deflection_norms)``.
    """
    from .kinematics import Kinematics
    outputs = all_outputs(mech) if outputs is None else outputs
    kin, kin_rigid = Kinematics(mech), Kinematics(mech)
    N = q.shape[0]
    vals = {k: np.empty((N, o.size)) for k, o in outputs.items()}
    norms = {k: np.empty(N) for k, o in outputs.items() if o.kind == "position" and o.frame is None
             and o.origin is None}
    for j in range(N):
        x = kin.solve(q[j], second=False).x
        qr = np.zeros(mech.n_q)
        qr[:mech.n_m] = q[j, :mech.n_m]
        xr = kin_rigid.solve(qr, second=False).x
        for k, o in outputs.items():
            vals[k][j] = value(mech, o, x, xr)
            if k in norms:
                norms[k][j] = np.linalg.norm(x[mech.nodes[o.point].index]
                                             - xr[mech.nodes[o.point].index])
    return vals, norms


def extrema(t, vals):
    """{name: {component: {min, t_min, max, t_max, max_abs, t_max_abs}}} of output series."""
    out = {}
    for k, v in vals.items():
        comps = {}
        for c in range(v.shape[1]):
            y = v[:, c]
            i0, i1, i2 = int(np.argmin(y)), int(np.argmax(y)), int(np.argmax(np.abs(y)))
            comps[str(c)] = {"min": float(y[i0]), "t_min": float(t[i0]), "max": float(y[i1]),
                             "t_max": float(t[i1]), "max_abs": float(abs(y[i2])),
                             "t_max_abs": float(t[i2])}
        out[k] = comps
    return out
