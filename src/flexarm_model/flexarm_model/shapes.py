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
from .kinematics import Kinematics
from .rotations import frame_from_axis, rotation_matrix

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
        self._hinge_axes = []
        for h in self._hinges:
            if isinstance(h, SpatialHinge):
                lam0 = mech.nodes[h.nodes[0]].x0
                self._hinge_axes.append(rotation_matrix(lam0).T @ frame_from_axis(h.axis)[:, 0])
            else:
                self._hinge_axes.append(None)
        self._masses = [(el.name, el.nodes[0], el.m) for el in mech.elements
                        if isinstance(el, PointMass)]
        # gather tables for the vectorized evaluation (one numpy pass per quantity)
        idx = lambda name: mech.nodes[name].index  # noqa: E731
        self._beam_ends = np.array([[idx(el.nodes[0]), idx(el.nodes[2])]
                                    for el, _ in self._beams]).reshape(len(self._beams), 2, -1)
        self._beam_l0 = np.array([el.l0 for el, _ in self._beams])
        self._beam_frames = np.array([[idx(el.nodes[1]), idx(el.nodes[3])]
                                      for el, _ in self._beams]).reshape(len(self._beams), 2, -1)
        if mech.dim == 3:
            self._beam_basis = np.array([[el._bx_p, el._bx_q] for el, _ in self._beams]
                                        ).reshape(len(self._beams), 2, 3, 4, 4)
        else:
            self._beam_basis = np.array([[el._bx_p, el._bx_q] for el, _ in self._beams]
                                        ).reshape(len(self._beams), 2)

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
        q = np.array(q, float)
        m = self.mech
        if q.shape != (m.n_q,):
            raise ValueError(f"q has shape {q.shape}, expected ({m.n_q},) = mechanism.n_q")
        if scale != 1.0:
            q[m.n_m:] *= scale
        return self._geometry(self._kin, q)

    def nominal(self, e0):
        """The nominal rigid-link arm: eps = 0 at the actuator coordinates e0 (n_m,)."""
        m = self.mech
        e0 = np.asarray(e0, float)
        if e0.shape != (m.n_m,):
            raise ValueError(f"e0 has shape {e0.shape}, expected ({m.n_m},) = actuators "
                             f"{', '.join(m.input_names)}")
        q = np.zeros(m.n_q)
        q[:m.n_m] = e0
        return self._geometry(self._kin_nominal, q)

    def _geometry(self, kin, q):
        x = kin.solve(q, second=False, positions_only=True).x
        return self.from_coordinates(x, q)

    def from_coordinates(self, x, q=None):
        """:class:`ArmGeometry` from nodal coordinates x (n_x,) = F(q)."""
        m = self.mech
        g = ArmGeometry()
        g.q = q
        P = lambda name: self._point(x, name)  # noqa: E731
        if self._beams:
            ends = self._pad3(x[self._beam_ends])                  # (n_b, 2, 3)
            lam = x[self._beam_frames]                             # (n_b, 2, 4) or (n_b, 2, 1)
            if m.dim == 3:
                ex = np.einsum("bkijl,bkj,bkl->bki", self._beam_basis, lam, lam)
            else:
                phi = lam[..., 0] + self._beam_basis
                ex = np.stack((np.cos(phi), np.sin(phi), np.zeros_like(phi)), axis=-1)
            tang = ex * self._beam_l0[:, None, None]
            nodal = np.stack((ends[:, 0], tang[:, 0], ends[:, 1], tang[:, 1]), axis=1)
            pts = np.einsum("sk,bkd->bsd", self.W, nodal)          # (n_b, n_s, 3)
            pts[:, 0], pts[:, -1] = ends[:, 0], ends[:, 1]        # exact ends
            for (el, is_flex), p in zip(self._beams, pts):
                g.beams.append(BeamLine(el.name, p, is_flex))
        for h, point, a in zip(self._hinges, self._hinge_points, self._hinge_axes):
            pos = P(point) if point is not None else np.zeros(3)
            if a is None:
                axis = np.array([0.0, 0.0, 1.0])
            else:
                axis = rotation_matrix(x[m.nodes[h.nodes[0]].index]) @ a
                axis /= np.linalg.norm(axis)
            g.hinges.append((h.name, pos, axis))
        for el in self._sliders:
            a, b = P(el.nodes[0]), P(el.nodes[1])
            d = b - a
            length = float(np.linalg.norm(d))
            u = d / length if length > 0 else np.zeros(3)
            body_len = min(BODY_FRACTION * el.l0, length)
            rod_len = min(length, max(BODY_FRACTION * el.l0, length - body_len + 0.05 * el.l0))
            g.cylinders.append((el.name, np.stack((a, a + body_len * u)),
                                np.stack((b, b - rod_len * u))))
        for el in self._trusses:
            g.trusses.append((el.name, np.stack((P(el.nodes[0]), P(el.nodes[1])))))
        for name, node, mass in self._masses:
            g.masses.append((name, P(node), mass))
        if self.output is not None:
            g.tip = P(m.outputs[self.output])
        return g

    @staticmethod
    def _pad3(p):
        if p.shape[-1] == 3:
            return p
        return np.concatenate((p, np.zeros(p.shape[:-1] + (1,))), axis=-1)

    def _point(self, x, name):
        p = x[self.mech.nodes[name].index]
        if p.size == 3:
            return p.copy()
        return np.array([p[0], p[1], 0.0])

    def _direction(self, el, x, slot):
        """World unit vector e_x of the beam's end frame in ``slot`` (1: p, 3: q)."""
        lam = x[self.mech.nodes[el.nodes[slot]].index]
        basis = el._bx_p if slot == 1 else el._bx_q
        if self.mech.dim == 3:
            return (basis @ lam) @ lam
        phi = lam[0] + basis
        return np.array([np.cos(phi), np.sin(phi), 0.0])
