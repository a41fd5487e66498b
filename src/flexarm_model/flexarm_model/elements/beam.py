"""Planar and spatial beam elements (docs/formulation.md).

Deformations use only the chord and unit vectors of the nodal frames, hence
are invariant under rigid motion. The elongation carries the second-order
(arc-length) correction that gives geometric and centrifugal stiffening with
one element per link.
"""
import numpy as np

from ..jets import concat
from ..rotations import frame_from_axis
from .base import Element, POINT, FRAME, body_basis

HERMITE_MASS = np.array([[156.0, 22.0, 54.0, -13.0],
                         [22.0, 4.0, 13.0, -3.0],
                         [54.0, 13.0, 156.0, -22.0],
                         [-13.0, -3.0, -22.0, 4.0]]) / 420.0
"""Consistent mass of cubic Hermite interpolation in (x_p, l0 e_x^p, x_q, l0 e_x^q), per rhoA l0."""


def bending_block(EI, l0, phi=0.0):
    """Bending stiffness of one plane in the (e_p, e_q) parameters.

    ``EI/(l0^3 (1+phi)) [[4+phi, -(2-phi)], [-(2-phi), 4+phi]]``; phi = 12 EI/(k G A l0^2)
    is the Timoshenko shear parameter (0: Euler-Bernoulli). D^T S D gives the
    classical frame stiffness.
    """
    c = EI / (l0 ** 3 * (1.0 + phi))
    return c * np.array([[4.0 + phi, -(2.0 - phi)], [-(2.0 - phi), 4.0 + phi]])


class _BeamMass:
    """Consistent Hermite mass in the coordinates (x_p, l0 e_x^p, x_q, l0 e_x^q).

    Optional rotary inertia of the section, lumped half at each end: with
    rhoIy, rhoIz (kg m) the section's mass moments per length, the kinetic
    energy of the end frames is (l0/4) (rhoIz |e_y_dot|^2 + rhoIy |e_z_dot|^2)
    (second-moment form, docs/formulation.md, mass), appended as mass coordinates
    (e_y^p, e_z^p, e_y^q, e_z^q); planar: rhoI with (l0/4) rhoI phi_dot^2 per end.
    """

    def _build_mass(self):
        rhoA = self.section.get("rhoA")
        if not rhoA:
            return
        blocks = [np.kron(rhoA * self.l0 * HERMITE_MASS, np.eye(self.dim))]
        self._rotary = self._rotary_inertias()
        if self._rotary is not None:
            blocks.append(np.kron(np.diag(self._rotary), np.eye(self.dim)))
        from scipy.linalg import block_diag
        self.mass_matrix = block_diag(*blocks)

    def _rotary_inertias(self):
        h = self.l0 / 2
        if self.dim == 2:
            rI = self.section.get("rhoI")
            return None if not rI else np.array([h * rI, h * rI])
        rIy, rIz = self.section.get("rhoIy", 0.0), self.section.get("rhoIz", 0.0)
        if not (rIy or rIz):
            return None
        return np.array([h * rIz, h * rIy, h * rIz, h * rIy])

    def gravity_pattern(self, g):
        z = np.zeros(self.dim)
        out = [g, z, g, z]
        if self._rotary is not None:
            out += [z] * len(self._rotary)
        return np.concatenate(out)

    def mass_kernel_layout(self):
        code = "BEAM_MASS" if self._rotary is None else "BEAM_MASS_ROTARY"
        if self.dim == 2:
            return code, ("l0", "_bx_p", "_bx_q"), ()
        rotary = () if self._rotary is None else ("_by_p", "_bz_p", "_by_q", "_bz_q")
        return code, ("l0",), ("_bx_p", "_bx_q") + rotary

    def mass_coordinates(self, xe, second):
        ex_p = self.direction(xe, 1, self._bx_p, second).scale(self.l0)
        ex_q = self.direction(xe, 3, self._bx_q, second).scale(self.l0)
        parts = [self.point(xe, 0, second), ex_p, self.point(xe, 2, second), ex_q]
        if self._rotary is not None:
            if self.dim == 2:
                parts += [ex_p.scale(1 / self.l0), ex_q.scale(1 / self.l0)]
            else:
                parts += [self.direction(xe, 1, self._by_p, second),
                          self.direction(xe, 1, self._bz_p, second),
                          self.direction(xe, 3, self._by_q, second),
                          self.direction(xe, 3, self._bz_q, second)]
        return concat(parts)


class PlanarBeam(_BeamMass, Element):
    """Planar beam: e1 elongation, e2 = l0 n_p.e_l, e3 = -l0 n_q.e_l.

    Slots (point p, angle p, point q, angle q); n(phi) the frame normal.
    """

    slots = (POINT, FRAME, POINT, FRAME)
    def_names = ("elongation", "bending_p", "bending_q")
    _rotary = None

    def initialize(self, xe0):
        d = xe0[self._slot(2)] - xe0[self._slot(0)]
        self.l0 = float(np.linalg.norm(d))
        if self.l0 <= 1e-12:
            raise ValueError(f"element {self.name!r}: zero length")
        a = float(np.arctan2(d[1], d[0]))
        self._bx_p = body_basis(2, xe0[self._slot(1)], a)
        self._bx_q = body_basis(2, xe0[self._slot(3)], a)
        self._bn_p = self._bx_p + np.pi / 2
        self._bn_q = self._bx_q + np.pi / 2
        self._build_stiffness()
        self._build_mass()

    def deformations(self, xe, second):
        d = self.point(xe, 2, second) - self.point(xe, 0, second)
        l = d.dot(d).sqrt()
        el = d * l.reciprocal()
        e2 = self.direction(xe, 1, self._bn_p, second).dot(el).scale(self.l0)
        e3 = self.direction(xe, 3, self._bn_q, second).dot(el).scale(-self.l0)
        corr = (e2 * e2).scale(2) + e2 * e3 + (e3 * e3).scale(2)
        e1 = l - self.l0 + corr.scale(1.0 / (30 * self.l0))
        return concat([e1, e2, e3])

    section_keys = ("EA", "EI", "kGA", "rhoA", "rhoI")

    def kernel_layout(self):
        return "PLANAR_BEAM", ("l0", "_bn_p", "_bn_q"), ()

    def _build_stiffness(self):
        EA, EI, kGA = (self.section.get(k) for k in ("EA", "EI", "kGA"))
        S = np.zeros((3, 3))
        if EA is not None:
            S[0, 0] = EA / self.l0
        if EI is not None:
            phi = 0.0 if kGA is None else 12 * EI / (kGA * self.l0 ** 2)
            S[1:, 1:] = bending_block(EI, self.l0, phi)
        self._set_stiffness(S)


class SpatialBeam(_BeamMass, Element):
    """Spatial beam with six deformations (docs/formulation.md).

    e1 = l - l0 + (2 e3^2 + e3 e4 + 2 e4^2 + 2 e5^2 + e5 e6 + 2 e6^2) / (30 l0);
    e2 = l0 (e_z^p.e_y^q - e_y^p.e_z^q) / 2 (torsion);
    e3 = -l0 e_z^p.e_l, e4 = l0 e_z^q.e_l (bending in x-z, EI_y);
    e5 = l0 e_y^p.e_l, e6 = -l0 e_y^q.e_l (bending in x-y, EI_z).

    Slots (point p, Euler p, point q, Euler q). ``orientation`` is a vector
    in the element's x-y plane at the reference configuration (the e_y hint).
    """

    slots = (POINT, FRAME, POINT, FRAME)
    def_names = ("elongation", "torsion", "bending_xz_p", "bending_xz_q",
                 "bending_xy_p", "bending_xy_q")

    def __init__(self, name, nodes, dim=3, orientation=None):
        super().__init__(name, nodes, dim)
        self._rotary = None
        self.orientation = None if orientation is None else np.asarray(orientation, float)

    def initialize(self, xe0):
        d = xe0[self._slot(2)] - xe0[self._slot(0)]
        self.l0 = float(np.linalg.norm(d))
        if self.l0 <= 1e-12:
            raise ValueError(f"element {self.name!r}: zero length")
        try:
            Rx = frame_from_axis(d, self.orientation)
        except ValueError as exc:
            raise ValueError(f"element {self.name!r}: {exc}") from None
        self.frame0 = Rx
        lp, lq = xe0[self._slot(1)], xe0[self._slot(3)]
        self._bx_p, self._by_p, self._bz_p = (body_basis(3, lp, Rx[:, k]) for k in range(3))
        self._bx_q, self._by_q, self._bz_q = (body_basis(3, lq, Rx[:, k]) for k in range(3))
        self._build_stiffness()
        self._build_mass()

    def deformations(self, xe, second):
        l0 = self.l0
        d = self.point(xe, 2, second) - self.point(xe, 0, second)
        l = d.dot(d).sqrt()
        el = d * l.reciprocal()
        ey_p = self.direction(xe, 1, self._by_p, second)
        ez_p = self.direction(xe, 1, self._bz_p, second)
        ey_q = self.direction(xe, 3, self._by_q, second)
        ez_q = self.direction(xe, 3, self._bz_q, second)
        e2 = (ez_p.dot(ey_q) - ey_p.dot(ez_q)).scale(l0 / 2)
        e3 = ez_p.dot(el).scale(-l0)
        e4 = ez_q.dot(el).scale(l0)
        e5 = ey_p.dot(el).scale(l0)
        e6 = ey_q.dot(el).scale(-l0)
        corr = ((e3 * e3).scale(2) + e3 * e4 + (e4 * e4).scale(2)
                + (e5 * e5).scale(2) + e5 * e6 + (e6 * e6).scale(2))
        e1 = l - l0 + corr.scale(1.0 / (30 * l0))
        return concat([e1, e2, e3, e4, e5, e6])

    section_keys = ("EA", "GJ", "EIy", "EIz", "kGAy", "kGAz", "rhoA", "rhoIy", "rhoIz")

    def kernel_layout(self):
        return "SPATIAL_BEAM", ("l0",), ("_by_p", "_bz_p", "_by_q", "_bz_q")

    def _build_stiffness(self):
        EA, GJ, EIy, EIz, kGAy, kGAz = (self.section.get(k) for k in
                                        ("EA", "GJ", "EIy", "EIz", "kGAy", "kGAz"))
        S = np.zeros((6, 6))
        l0 = self.l0
        if EA is not None:
            S[0, 0] = EA / l0
        if GJ is not None:
            S[1, 1] = GJ / l0 ** 3
        if EIy is not None:
            phi = 0.0 if kGAz is None else 12 * EIy / (kGAz * l0 ** 2)
            S[2:4, 2:4] = bending_block(EIy, l0, phi)
        if EIz is not None:
            phi = 0.0 if kGAy is None else 12 * EIz / (kGAy * l0 ** 2)
            S[4:6, 4:6] = bending_block(EIz, l0, phi)
        self._set_stiffness(S)
