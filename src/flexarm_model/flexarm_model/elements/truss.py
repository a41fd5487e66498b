"""Truss and slider-truss elements (paper eq. 1)."""
import numpy as np

from .base import Element, POINT


class Truss(Element):
    """Two-node truss: e1 = |x_q - x_p| - l0 (paper eq. 1).

    Planar or spatial. Stiffness S11 = EA / l0 when flexible.
    """

    slots = (POINT, POINT)
    def_names = ("elongation",)

    def initialize(self, xe0):
        d = xe0[self._slot(1)] - xe0[self._slot(0)]
        self.l0 = float(np.linalg.norm(d))
        if self.l0 <= 1e-12:
            raise ValueError(f"element {self.name!r}: zero length (nodes {self.nodes[0]!r} "
                             f"and {self.nodes[1]!r} coincide)")
        self._build_stiffness()

    def deformations(self, xe, second):
        d = self.point(xe, 1, second) - self.point(xe, 0, second)
        return d.dot(d).sqrt() - self.l0

    def kernel_layout(self):
        return "TRUSS", ("l0",), ()

    section_keys = ("EA",)

    def _build_stiffness(self):
        EA = self.section.get("EA")
        if EA is not None:
            self._set_stiffness(np.array([[EA / self.l0]]))


class SliderTruss(Truss):
    """Slider-truss (hydraulic cylinder): its elongation is an actuator stroke (m).

    Identical deformation function to :class:`Truss` (paper eq. 1); the
    elongation is normally declared an actuator input e^m whose dual is the
    cylinder force (N, positive extending).
    """
