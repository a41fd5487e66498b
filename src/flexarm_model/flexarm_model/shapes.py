"""The drawn shape of a mechanism at q: beam centre lines, hinges, cylinders, masses (ROS-free).

KIN (:class:`~flexarm_model.kinematics.Kinematics`) gives the nodal
coordinates x = F(q): end points and end frames of every element. Between
its ends a beam's centre line is the cubic Hermite interpolant of the end
positions and the end tangents ``l0 e_x`` (the vector fixed in each end frame
that lies along the chord in the reference configuration):

    r(s) = H1(s) x_p + H2(s) l0 e_x^p + H3(s) x_q + H4(s) l0 e_x^q,   0 <= s <= 1,
    H1 = 1 - 3 s^2 + 2 s^3,  H2 = s - 2 s^2 + s^3,  H3 = 3 s^2 - 2 s^3,  H4 = s^3 - s^2,

the interpolation of the element's consistent mass matrix
(:data:`flexarm_model.elements.HERMITE_MASS`). In the chord frame it is the
classical transverse Hermite deflection l0 (H2 t_p + H4 t_q) with the end slopes
t_p, t_q of the bending deformations; r(0) = x_p and r(1) = x_q exactly (the
KIN node positions).

:class:`ArmShape` evaluates it for the deformed arm (``shape(q)``, optionally
with the flexible deformations exaggerated, eps -> scale eps) and for the
nominal rigid-link arm (``nominal(e0)``: eps = 0 at the planned actuator
coordinates). Everything is in world axes, metres; planar models get z = 0.
"""
import numpy as np

from .elements import (PlanarBeam, PlanarHinge, PointMass, SliderTruss, SpatialBeam,
                       SpatialHinge, Truss)
from .elements.base import body_basis
from .kinematics import Kinematics
from .rotations import frame_from_axis

#: Points per beam centre line (both ends included).
DEFAULT_SAMPLES = 9
#: Cylinder body and rod each span this fraction of the reference length (they overlap).
BODY_FRACTION = 0.6


def hermite_weights(s):
    """Cubic Hermite basis (H1, H2, H3, H4) at parameters s (n,) -> (n, 4)."""
    s = np.asarray(s, float)
    s2, s3 = s * s, s * s * s
    return np.stack((1 - 3 * s2 + 2 * s3, s - 2 * s2 + s3, 3 * s2 - 2 * s3, s3 - s2), axis=1)


class BeamLine:
    """A beam's sampled centre line: ``name``, ``points`` (n, 3) m, ``flexible`` (bool)."""

    __slots__ = ("name", "points", "flexible")

    def __init__(self, name, points, flexible):
        self.name, self.points, self.flexible = name, points, flexible


class ArmGeometry:
    """What is drawn of the mechanism at one configuration (world axes, m).

    Attributes
    ----------
    q : ndarray (n_q,)
        The generalized coordinates drawn (after any exaggeration).
    beams : list of BeamLine
    hinges : list of (name, position (3,), axis (3,) unit)
    cylinders : list of (name, body (2, 3), rod (2, 3))
        Slider trusses (actuators): the body from the first node, the rod from the second.
    trusses : list of (name, (2, 3))
        Plain trusses.
    masses : list of (name, position (3,), mass kg)
    tip : ndarray (3,) or None
        The monitored output point.
    """

    def __init__(self):
        self.q = None
        self.beams, self.hinges, self.cylinders, self.trusses, self.masses = [], [], [], [], []
        self.tip = None

    def segments(self):
        """Every beam polyline and truss/cylinder chord as line segments (k, 2, 3)."""
        segs = [np.stack((b.points[:-1], b.points[1:]), axis=1) for b in self.beams]
        segs += [np.stack((body[0], rod[0]))[None] for _, body, rod in self.cylinders]
        segs += [ends[None] for _, ends in self.trusses]
        return np.concatenate(segs) if segs else np.zeros((0, 2, 3))


class ShapeArrays:
    """Everything drawn of the arm at one configuration, as arrays in one flat buffer.

    Filled in place by :meth:`ArmShape.arrays` (nothing allocated per call); the fields
    are views of ``flat`` (world axes, m): ``beams`` (n_b, n_s, 3) centre lines,
    ``hinge_pos`` / ``hinge_axis`` (n_h, 3), ``body`` / ``rod`` (n_c, 2, 3) cylinder
    segments, ``trusses`` (n_t, 2, 3), ``masses`` (n_m, 3), ``tip`` (3,) (zeros without
    an output). ``segments`` (k, 2, 3), filled on request (:meth:`ArmShape.segments`), is
    a separate buffer.
    """

    def __init__(self, n_b, n_s, n_h, n_c, n_t, n_m, n_seg):
        sizes = {"beams": (n_b, n_s, 3), "hinge_pos": (n_h, 3), "hinge_axis": (n_h, 3),
                 "body": (n_c, 2, 3), "rod": (n_c, 2, 3), "trusses": (n_t, 2, 3),
                 "masses": (n_m, 3), "tip": (3,)}
        self.flat = np.zeros(sum(int(np.prod(v)) for v in sizes.values()))
        at = 0
        for name, shape in sizes.items():
            n = int(np.prod(shape))
            setattr(self, name, self.flat[at:at + n].reshape(shape))
            at += n
        self.segments = np.zeros((n_seg, 2, 3))


class ArmShape:
    """Evaluates :class:`ArmGeometry` of one mechanism (a workspace: keeps KIN predictors).

    Parameters
    ----------
    mech : Mechanism
        Finalized; never modified.
    samples : int
        Points per beam centre line (>= 2).
    output : str or None
        Output point reported as ``tip`` (default the first of ``mech.outputs``).
    """

    def __init__(self, mech, samples=DEFAULT_SAMPLES, output=None):
        if int(samples) < 2:
            raise ValueError(f"samples must be >= 2, got {samples}")
        self.mech = mech
        self.samples = int(samples)
        self.W = hermite_weights(np.linspace(0.0, 1.0, self.samples))
        self.output = output if output is not None else next(iter(mech.outputs), None)
        if self.output is not None and self.output not in mech.outputs:
            raise ValueError(f"model {mech.name!r} has no output {self.output!r}; outputs: "
                             f"{', '.join(mech.outputs) or 'none'}")
        self._kin = Kinematics(mech)
        self._kin_nominal = Kinematics(mech)
        flex = set(int(k) for k in mech.idx_eps)
        self._beams, self._hinges, self._sliders, self._trusses = [], [], [], []
        frame_point = {}
        for n, el in enumerate(mech.elements):
            if isinstance(el, (SpatialBeam, PlanarBeam)):
                sl = mech.def_slices[n]
                is_flex = any(k in flex for k in range(sl.start, sl.stop))
                self._beams.append((el, is_flex))
                frame_point.setdefault(el.nodes[1], el.nodes[0])
                frame_point.setdefault(el.nodes[3], el.nodes[2])
            elif isinstance(el, (SpatialHinge, PlanarHinge)):
                self._hinges.append(el)
            elif isinstance(el, SliderTruss):
                self._sliders.append(el)
            elif isinstance(el, Truss):
                self._trusses.append(el)
        self._hinge_points = [self._hinge_point(h, frame_point) for h in self._hinges]
        self._masses = [(el.name, el.nodes[0], el.m) for el in mech.elements
                        if isinstance(el, PointMass)]
        self._tables()

    def _tables(self):
        """Index tables of the vectorized evaluation (:meth:`arrays`): every drawn point is
        a gather of 3 entries of x padded with one zero (planar models: z = 0)."""
        m = self.mech
        self._n_x = n_x = m.n_x

        def p3(name):
            i = m.nodes[name].index
            return list(i) + [n_x] * (3 - len(i))
        nb = len(self._beams)
        self._beam_ends = np.array([[p3(el.nodes[0]), p3(el.nodes[2])]
                                    for el, _ in self._beams], dtype=np.intp).reshape(nb, 2, 3)
        self._beam_l0 = np.array([el.l0 for el, _ in self._beams])
        self._beam_frames = np.array([[m.nodes[el.nodes[1]].index, m.nodes[el.nodes[3]].index]
                                      for el, _ in self._beams], dtype=np.intp).reshape(
            nb, 2, 4 if m.dim == 3 else 1)
        if m.dim == 3:
            self._beam_basis = np.array([[el._bx_p, el._bx_q] for el, _ in self._beams],
                                        dtype=float).reshape(nb, 2, 3, 4, 4)
        else:
            self._beam_basis = np.array([[el._bx_p, el._bx_q] for el, _ in self._beams],
                                        dtype=float).reshape(nb, 2)
        # hinges: the point (none: the origin, the padded zero) and, spatial, the axis as
        # quadratic forms in the first frame's Euler parameters (R(lam) a, a fixed in it)
        self._hinge_idx = np.array([p3(pt) if pt is not None else [n_x] * 3
                                    for pt in self._hinge_points], dtype=np.intp).reshape(-1, 3)
        self._spatial_hinges = [k for k, h in enumerate(self._hinges)
                                if isinstance(h, SpatialHinge)]
        self._hinge_lam = np.array([m.nodes[self._hinges[k].nodes[0]].index
                                    for k in self._spatial_hinges], dtype=np.intp).reshape(-1, 4)
        self._hinge_basis = np.array([
            body_basis(3, m.nodes[self._hinges[k].nodes[0]].x0,
                       frame_from_axis(self._hinges[k].axis)[:, 0])
            for k in self._spatial_hinges]).reshape(-1, 3, 4, 4)
        self._slider_idx = np.array([[p3(el.nodes[0]), p3(el.nodes[1])] for el in self._sliders],
                                    dtype=np.intp).reshape(-1, 2, 3)
        self._slider_l0 = np.array([el.l0 for el in self._sliders])
        self._truss_idx = np.array([[p3(el.nodes[0]), p3(el.nodes[1])] for el in self._trusses],
                                   dtype=np.intp).reshape(-1, 2, 3)
        self._mass_idx = np.array([p3(node) for _, node, _ in self._masses],
                                  dtype=np.intp).reshape(-1, 3)
        self._tip_idx = (np.array(p3(m.outputs[self.output]), dtype=np.intp)
                         if self.output is not None else np.full(3, n_x, dtype=np.intp))
        self._shapes = (nb, self.samples, len(self._hinges), len(self._sliders),
                        len(self._trusses), len(self._masses))
        # segments (k, 2, 3) of the polylines and chords, as gathers from the flat buffer
        probe = self.new_arrays(n_seg=0)
        probe.flat[:] = np.arange(probe.flat.size)
        segs = [np.stack((b[:-1], b[1:]), axis=1) for b in probe.beams]
        segs += [np.stack((body[0], rod[0]))[None] for body, rod in zip(probe.body, probe.rod)]
        segs += [ends[None] for ends in probe.trusses]
        self._seg_idx = (np.concatenate(segs).astype(np.intp) if segs
                         else np.zeros((0, 2, 3), dtype=np.intp))
        self._linear_map()

    def new_arrays(self, n_seg=None):
        """A :class:`ShapeArrays` sized for this mechanism (the buffers :meth:`arrays` fills)."""
        return ShapeArrays(*self._shapes, len(self._seg_idx) if n_seg is None else n_seg)

    def _hinge_point(self, hinge, frame_point):
        """The point node a hinge sits at: the point of a beam end that carries one of its
        frames; a hinge between frames that no beam carries (a base turning a column that is
        only a frame) takes the point of the nearest hinge chained to it."""
        seen, todo = set(), list(hinge.nodes)
        while todo:
            f = todo.pop(0)
            if f in frame_point:
                return frame_point[f]
            seen.add(f)
            for h in self._hinges:
                if f in h.nodes:
                    todo.extend(g for g in h.nodes if g not in seen and g not in todo)
        return None

    # ------------------------------------------------------------------ evaluation
    def shape(self, q, scale=1.0):
        """The deformed arm at q = (e^m, eps^m), flexible deformations times ``scale``.

        Raises ConvergenceError / SingularConfigurationError from KIN.
        """
        x, qq = self.coordinates(q, scale)
        return self.from_coordinates(x, qq)

    def nominal(self, e0):
        """The nominal rigid-link arm: eps = 0 at the actuator coordinates e0 (n_m,)."""
        x, qq = self.coordinates(e0, nominal=True)
        return self.from_coordinates(x, qq)

    def coordinates(self, q, scale=1.0, nominal=False, seed=None):
        """Nodal coordinates x = F(q) of the drawn arm (KIN, positions only) and the q
        solved at: the deformed arm at q with the flexible deformations times ``scale``, or
        (``nominal``) the rigid-link arm at the actuator coordinates q (n_m,). Checks shapes
        like :meth:`shape` and :meth:`nominal`. ``seed``: a Kinematics workspace of the same
        mechanism whose last solution (near q: the simulator's) predicts this one (deformed
        arm, ``scale`` 1 only; the result is the same, with fewer Newton iterations)."""
        m = self.mech
        if nominal:
            e0 = np.asarray(q, float)
            if e0.shape != (m.n_m,):
                raise ValueError(f"e0 has shape {e0.shape}, expected ({m.n_m},) = actuators "
                                 f"{', '.join(m.input_names)}")
            qq = np.zeros(m.n_q)
            qq[:m.n_m] = e0
            return self._kin_nominal.solve(qq, second=False, positions_only=True).x, qq
        qq = np.array(q, float)
        if qq.shape != (m.n_q,):
            raise ValueError(f"q has shape {qq.shape}, expected ({m.n_q},) = mechanism.n_q")
        if scale != 1.0:
            qq[m.n_m:] *= scale
        elif seed is not None:
            self._kin.seed_from(seed)
        return self._kin.solve(qq, second=False, positions_only=True).x, qq

    def arrays(self, x, out):
        """Fill ``out`` (:meth:`new_arrays`) with the drawn arm at nodal coordinates x (n_x,).

        Everything but two normalizations is linear in z = (x, 0, 1, features), the
        features being the products lam_j lam_l of the Euler parameters of every frame
        node used (spatial; the end tangents l0 e_x and hinge axes R(lam) a are quadratic
        forms in lam) or cos and sin of the beam end angles (planar): the beams' Hermite
        centre lines (the module docstring; ends exactly the KIN node positions), hinge
        points and axes, the cylinders' pivots, trusses, masses and the tip are one sparse
        product (:meth:`_linear_map`, three numpy calls); then the hinge axes are made unit
        and the cylinders' body and rod ends placed along their chords. Returns ``out``.
        """
        z = self._z
        z[:self._n_x] = x
        if self.mech.dim == 3:
            L = np.take(x, self._feat_idx, out=self._feat_lam)    # (n_f, 4)
            np.multiply(L[:, :, None], L[:, None, :], out=self._z_feat)
        else:
            ph = np.take(x, self._feat_idx, out=self._feat_phi)
            ph += self._feat_off
            np.cos(ph, out=self._z_cos)
            np.sin(ph, out=self._z_sin)
        terms = np.take(z, self._lin_cols, out=self._lin_buf)
        terms *= self._lin_vals
        np.add.reduceat(terms, self._lin_starts, out=out.flat)
        if len(self._hinges):
            ax = out.hinge_axis
            ax /= np.sqrt(np.einsum("hi,hi->h", ax, ax))[:, None]
        if len(self._sliders):
            a, b = out.body[:, 0], out.rod[:, 0]               # the pivots
            d = b - a
            length = np.sqrt(np.einsum("ci,ci->c", d, d))
            d /= np.maximum(length, 1e-300)[:, None]           # unit (zero if length 0)
            l0 = self._slider_l0
            body_len = np.minimum(BODY_FRACTION * l0, length)
            rod_len = np.minimum(length, np.maximum(BODY_FRACTION * l0,
                                                    length - body_len + 0.05 * l0))
            out.body[:, 1] += body_len[:, None] * d             # from a (the map put a there)
            out.rod[:, 1] -= rod_len[:, None] * d               # from b
        return out

    def _linear_map(self):
        """The sparse map z -> ShapeArrays.flat of :meth:`arrays` (rows in ``flat``'s order:
        each row a run of (column, value) terms, at least one)."""
        m = self.mech
        n_x = self._n_x
        PAD, ONE, F0 = n_x, n_x + 1, n_x + 2
        tag = self.new_arrays(n_seg=0)
        tag.flat[:] = np.arange(tag.flat.size)
        rows = [dict() for _ in range(tag.flat.size)]

        def add(r, col, val):
            r = int(r)
            rows[r][col] = rows[r].get(col, 0.0) + val

        def point(r3, idx3):
            for d in range(3):
                add(r3[d], int(idx3[d]), 1.0)
        spatial = m.dim == 3
        if spatial:
            frames = []
            for el, _ in self._beams:
                frames += [el.nodes[1], el.nodes[3]]
            frames += [self._hinges[k].nodes[0] for k in self._spatial_hinges]
            frames = list(dict.fromkeys(frames))
            fcol = {f: F0 + 16 * i for i, f in enumerate(frames)}
            self._feat_idx = np.array([m.nodes[f].index for f in frames],
                                      dtype=np.intp).reshape(-1, 4)
            n_z = F0 + 16 * len(frames)
        else:
            self._feat_idx = self._beam_frames.reshape(-1).copy()            # (n_b * 2,)
            self._feat_off = self._beam_basis.reshape(-1).astype(float)
            n_z = F0 + 2 * len(self._feat_idx)
        W, last = self.W, self.samples - 1
        for b, (el, _) in enumerate(self._beams):
            ends = self._beam_ends[b]
            for s in range(self.samples):
                r3 = tag.beams[b, s]
                if s == 0 or s == last:                    # exact: the KIN node positions
                    point(r3, ends[0 if s == 0 else 1])
                    continue
                for d in range(3):
                    add(r3[d], int(ends[0, d]), W[s, 0])
                    add(r3[d], int(ends[1, d]), W[s, 2])
                for k, w in ((0, W[s, 1]), (1, W[s, 3])):   # tangents l0 e_x of both ends
                    c = w * self._beam_l0[b]
                    if spatial:
                        col = fcol[el.nodes[1 + 2 * k]]
                        for d in range(3):
                            for jl, v in enumerate(self._beam_basis[b, k, d].ravel()):
                                if v != 0.0:
                                    add(r3[d], col + jl, c * v)
                    else:
                        col = F0 + 2 * (2 * b + k)
                        add(r3[0], col, c)                    # cos
                        add(r3[1], col + 1, c)                # sin
        for h in range(len(self._hinges)):
            point(tag.hinge_pos[h], self._hinge_idx[h])
            if h in self._spatial_hinges:
                i = self._spatial_hinges.index(h)
                col = fcol[self._hinges[h].nodes[0]]
                for d in range(3):
                    for jl, v in enumerate(self._hinge_basis[i, d].ravel()):
                        if v != 0.0:
                            add(tag.hinge_axis[h, d], col + jl, v)
            else:
                add(tag.hinge_axis[h, 2], ONE, 1.0)
        for c in range(len(self._sliders)):
            for e in range(2):
                point(tag.body[c, e], self._slider_idx[c, 0])
                point(tag.rod[c, e], self._slider_idx[c, 1])
        for t in range(len(self._trusses)):
            for e in range(2):
                point(tag.trusses[t, e], self._truss_idx[t, e])
        for k in range(len(self._masses)):
            point(tag.masses[k], self._mass_idx[k])
        point(tag.tip, self._tip_idx)
        cols, vals, starts = [], [], []
        for r in rows:
            starts.append(len(cols))
            items = list(r.items()) or [(PAD, 0.0)]        # an empty row: one zero term
            cols += [c for c, _ in items]
            vals += [v for _, v in items]
        self._lin_cols = np.array(cols, dtype=np.intp)
        self._lin_vals = np.array(vals)
        self._lin_starts = np.array(starts, dtype=np.intp)
        self._lin_buf = np.zeros(len(cols))
        self._z = np.zeros(n_z)
        self._z[ONE] = 1.0
        if spatial:
            n_f = len(self._feat_idx)
            self._feat_lam = np.zeros((n_f, 4))
            self._z_feat = self._z[F0:].reshape(n_f, 4, 4)
        else:
            n_e = len(self._feat_idx)
            self._feat_phi = np.zeros(n_e)
            self._z_cos = self._z[F0::2][:n_e]
            self._z_sin = self._z[F0 + 1::2][:n_e]

    def segments(self, arrays):
        """Fill and return ``arrays.segments``: every beam polyline segment and truss /
        cylinder chord (k, 2, 3), as :meth:`ArmGeometry.segments`."""
        np.take(arrays.flat, self._seg_idx, out=arrays.segments)
        return arrays.segments

    def from_coordinates(self, x, q=None):
        """:class:`ArmGeometry` from nodal coordinates x (n_x,) = F(q) (its own arrays)."""
        return self.geometry(self.arrays(x, self.new_arrays()), q)

    def geometry(self, a, q=None):
        """:class:`ArmGeometry` whose arrays are views of the :class:`ShapeArrays` ``a``."""
        g = ArmGeometry()
        g.q = q
        for (el, is_flex), p in zip(self._beams, a.beams):
            g.beams.append(BeamLine(el.name, p, is_flex))
        for h, pos, axis in zip(self._hinges, a.hinge_pos, a.hinge_axis):
            g.hinges.append((h.name, pos, axis))
        for el, body, rod in zip(self._sliders, a.body, a.rod):
            g.cylinders.append((el.name, body, rod))
        for el, ends in zip(self._trusses, a.trusses):
            g.trusses.append((el.name, ends))
        for (name, _, mass), pos in zip(self._masses, a.masses):
            g.masses.append((name, pos, mass))
        if self.output is not None:
            g.tip = a.tip
        return g
