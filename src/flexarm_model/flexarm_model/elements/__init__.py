"""Finite elements: deformation functions e = D(x) and mass coordinates w = W(x)."""
from .base import Element, POINT, FRAME
from .truss import Truss, SliderTruss
from .beam import PlanarBeam, SpatialBeam, HERMITE_MASS, bending_block
from .hinge import PlanarHinge, SpatialHinge, EulerNormalization
from .mass import PointMass, NodeInertia, DriveInertia
from .flexible_hinge import FlexiblePlanarHinge, FlexibleSpatialHinge
from .spring_damper import SpringDamper

__all__ = ["Element", "POINT", "FRAME", "Truss", "SliderTruss", "PlanarBeam", "SpatialBeam",
           "HERMITE_MASS", "bending_block", "PlanarHinge", "SpatialHinge", "EulerNormalization",
           "PointMass", "NodeInertia", "DriveInertia", "FlexiblePlanarHinge",
           "FlexibleSpatialHinge", "SpringDamper"]
