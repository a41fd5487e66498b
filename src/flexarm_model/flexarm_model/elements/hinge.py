"""Hinge elements between two frame nodes (docs/formulation.md)."""
import numpy as np

from ..jets import atan2, concat
from ..rotations import frame_from_axis
from .base import Element, FRAME, body_basis


class PlanarHinge(Element):
    """Planar hinge: e1 = phi_q - phi_p - (phi_q0 - phi_p0), relative rotation (rad)."""

    slots = (FRAME, FRAME)
    def_names = ("rotation",)

    def initialize(self, xe0):
        self.offset = float(xe0[1] - xe0[0])

    def kernel_layout(self):
        return "PLANAR_HINGE", ("offset",), ()

    def deformations(self, xe, second):
        return self.coordinates(xe, 1, second) - self.coordinates(xe, 0, second) - self.offset


class SpatialHinge(Element):
    """Spatial hinge about ``axis`` (world vector at the reference configuration).

    With (e_x, e_y, e_z) the hinge frame (e_x along the axis) carried by the
    frame nodes p and q:

    * e1 = atan2(e_z^p.e_y^q - e_y^p.e_z^q, e_y^p.e_y^q + e_z^p.e_z^q):
      rotation of q relative to p about the axis (rad), kept continuous over
      turns by the assembly;
    * e2 = e_z^p.e_x^q, e3 = -e_y^p.e_x^q: small misalignments of the axes
      (about -y and -z); rigid for an ideal revolute joint.
    """

    slots = (FRAME, FRAME)
    def_names = ("rotation", "misalignment_y", "misalignment_z")
    angular = (0,)

    def __init__(self, name, nodes, dim=3, axis=(0.0, 0.0, 1.0)):
        super().__init__(name, nodes, dim)
        self.axis = np.asarray(axis, float)
        if np.linalg.norm(self.axis) < 1e-12:
            raise ValueError(f"element {name!r}: hinge axis is zero")

    def initialize(self, xe0):
        F = frame_from_axis(self.axis)
        lp, lq = xe0[self._slot(0)], xe0[self._slot(1)]
        self._p = [body_basis(3, lp, F[:, k]) for k in range(3)]
        self._q = [body_basis(3, lq, F[:, k]) for k in range(3)]

    def kernel_layout(self):
        return "SPATIAL_HINGE", (), ("_p[0]", "_p[1]", "_p[2]", "_q[0]", "_q[1]", "_q[2]")

    def deformations(self, xe, second):
        ex_p, ey_p, ez_p = (self.direction(xe, 0, b, second) for b in self._p)
        ex_q, ey_q, ez_q = (self.direction(xe, 1, b, second) for b in self._q)
        s = ez_p.dot(ey_q) - ey_p.dot(ez_q)
        c = ey_p.dot(ey_q) + ez_p.dot(ez_q)
        e1 = atan2(s, c)
        e2 = ez_p.dot(ex_q)
        e3 = -ey_p.dot(ex_q)
        return concat([e1, e2, e3])


class EulerNormalization(Element):
    """Normalization of a frame node's Euler parameters: e = (lam.lam - 1) / 2, always rigid."""

    slots = (FRAME,)
    def_names = ("normalization",)

    def kernel_layout(self):
        return "EULER_NORM", (), ()

    def deformations(self, xe, second):
        lam = self.coordinates(xe, 0, second)
        return (lam.dot(lam) - 1.0).scale(0.5)
