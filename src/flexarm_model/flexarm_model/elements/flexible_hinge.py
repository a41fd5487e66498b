"""Flexible hinges: a hinge rotation with a torsional spring and damper (flexible joint).

The classic model of a joint driven through a harmonic drive or a gearbox (Spong, 1987,
"Modeling and control of elastic joint robots"): the hinge rotation e1 (rad) is a
flexible deformation with the elastic and damping moment
sigma = k e1 + c e1_dot (N m), entering eq. 13 through K_eps and C_eps. The deformation
functions are those of the rigid hinges (:mod:`flexarm_model.elements.hinge`), so the
compiled passes evaluate them unchanged; only the stiffness is new. The spatial hinge's
misalignments stay rigid (only the rotation may be flexible).
"""
import numpy as np

from .hinge import PlanarHinge, SpatialHinge


def _torsion_spring(el, stiffness, damping):
    """Check k > 0 (N m/rad), c >= 0 (N m s/rad) and store them on ``el``."""
    if stiffness is None:
        raise ValueError(f"element {el.name!r}: a flexible hinge needs its stiffness (N m/rad)")
    if not (np.isfinite(stiffness) and stiffness > 0):
        raise ValueError(f"element {el.name!r}: stiffness must be > 0 and finite, got {stiffness}")
    if not (np.isfinite(damping) and damping >= 0):
        raise ValueError(f"element {el.name!r}: damping must be >= 0 and finite, got {damping}")
    el.k, el.c = float(stiffness), float(damping)
    n = el.n_def
    el.stiffness = np.zeros((n, n))
    el.stiffness[0, 0] = el.k
    el.damping = None
    if el.c:
        el.damping = np.zeros((n, n))
        el.damping[0, 0] = el.c


class FlexiblePlanarHinge(PlanarHinge):
    """Planar hinge whose rotation e1 = phi_q - phi_p - offset has stiffness k and damping c.

    Parameters
    ----------
    name, nodes, dim
        As :class:`~flexarm_model.elements.hinge.PlanarHinge`.
    stiffness : float
        k > 0 (N m/rad).
    damping : float
        c >= 0 (N m s/rad).
    """

    def __init__(self, name, nodes, dim=2, stiffness=None, damping=0.0):
        super().__init__(name, nodes, dim)
        _torsion_spring(self, stiffness, damping)


class FlexibleSpatialHinge(SpatialHinge):
    """Spatial hinge about ``axis`` whose rotation has stiffness k and damping c.

    Parameters
    ----------
    name, nodes, dim, axis
        As :class:`~flexarm_model.elements.hinge.SpatialHinge`.
    stiffness : float
        k > 0 (N m/rad), on the rotation only.
    damping : float
        c >= 0 (N m s/rad).
    """

    def __init__(self, name, nodes, dim=3, axis=(0.0, 0.0, 1.0), stiffness=None, damping=0.0):
        super().__init__(name, nodes, dim, axis=axis)
        _torsion_spring(self, stiffness, damping)
