"""Lumped masses and nodal inertias as mass coordinates (docs/formulation.md).

Each mass element maps its node coordinates to mass coordinates w with a
constant mass matrix M_w; the kinetic energy is w_dot^T M_w w_dot / 2.
A rigid body's rotational energy is written with the columns r_i of its
rotation matrix: T = sum_ij Pi_ij r_i_dot.r_j_dot / 2 with the
second-moment tensor Pi = tr(J)/2 I - J, so that M_w = Pi (x) I3 is constant.
"""
import numpy as np

from ..jets import concat
from .base import Element, POINT, FRAME, body_basis


class PointMass(Element):
    """Lumped point mass m (kg) at a point node; gravity acts on it."""

    slots = (POINT,)

    def __init__(self, name, nodes, dim, m):
        super().__init__(name, nodes, dim)
        if not m >= 0:
            raise ValueError(f"element {name!r}: mass must be >= 0, got {m}")
        self.m = float(m)
        self.mass_matrix = self.m * np.eye(dim)

    def gravity_pattern(self, g):
        return np.asarray(g, float)

    def mass_kernel_layout(self):
        return "POINT_MASS", (), ()

    def mass_coordinates(self, xe, second):
        return self.point(xe, 0, second)


class NodeInertia(Element):
    """Rotational inertia at a frame node about the node's point (its centre of mass).

    Parameters
    ----------
    J : float or (3, 3) array
        Planar: the polar moment (kg m^2). Spatial: the inertia tensor in world
        axes at the reference configuration (kg m^2), symmetric positive semidefinite.
    """

    slots = (FRAME,)

    def __init__(self, name, nodes, dim, J):
        super().__init__(name, nodes, dim)
        self.J = np.atleast_2d(np.asarray(J, float)) if dim == 3 else float(J)
        if dim == 3:
            if self.J.shape != (3, 3) or not np.allclose(self.J, self.J.T):
                raise ValueError(f"element {name!r}: inertia must be a symmetric 3x3 tensor")
            if np.linalg.eigvalsh(self.J).min() < -1e-12 * max(1.0, abs(self.J).max()):
                raise ValueError(f"element {name!r}: inertia tensor is not positive semidefinite")
        elif self.J < 0:
            raise ValueError(f"element {name!r}: inertia must be >= 0, got {self.J}")

    def initialize(self, xe0):
        if self.dim == 2:
            self._b = [body_basis(2, xe0, 0.0)]
            self.mass_matrix = self.J * np.eye(2)
            return
        # body axes of the node = world axes at the reference configuration
        self._b = [body_basis(3, xe0, np.eye(3)[:, k]) for k in range(3)]
        Pi = 0.5 * np.trace(self.J) * np.eye(3) - self.J
        self.mass_matrix = np.kron(Pi, np.eye(3))

    def gravity_pattern(self, g):
        return np.zeros(self.mass_matrix.shape[0])

    def mass_kernel_layout(self):
        if self.dim == 2:
            return "NODE_INERTIA", ("_b[0]",), ()
        return "NODE_INERTIA", (), ("_b[0]", "_b[1]", "_b[2]")

    def mass_coordinates(self, xe, second):
        return concat([self.direction(xe, 0, b, second) for b in self._b])


class DriveInertia(Element):
    """Inertia of an actuator's own drive, acting on its actuator coordinate.

    The kinetic energy of the drive is ``m_d e_dot^2 / 2`` with e the actuated
    deformation of ``actuator`` (a cylinder stroke, m, or a hinge rotation,
    rad) and m_d the drive inertia (kg or kg m^2): a motor rotor and its screw
    or gear reflected to the actuator coordinate (J_rotor (2 pi / lead)^2 for
    a ball screw, J_rotor N^2 for a gear of ratio N), or for a hydraulic
    cylinder its piston and rod and the oil in its lines reflected to the
    piston. The mass coordinate is that deformation itself, w = e(x), so Mbar
    (eq. 10) gains exactly m_d on the diagonal entry of the actuator
    coordinate; the drive carries no weight (it is balanced on its own axis).

    The paper models its actuators as pure force sources (m_d = 0). A sampled
    collocated PD loop needs a drive inertia: see docs/results.md.

    Parameters
    ----------
    name : str
    actuator : Element
        The actuator element (added to the same mechanism).
    deformation : str
        Its actuated deformation (``'elongation'``, ``'rotation'``).
    inertia : float
        m_d >= 0 (kg for a stroke, kg m^2 for a rotation).
    """

    def __init__(self, name, actuator, deformation, inertia):
        self.slots = actuator.slots
        super().__init__(name, actuator.nodes, actuator.dim)
        if deformation not in actuator.def_names:
            raise ValueError(f"element {name!r}: {actuator.name!r} has no deformation "
                             f"{deformation!r}; valid: {', '.join(actuator.def_names)}")
        if not (np.isfinite(inertia) and inertia >= 0):
            raise ValueError(f"element {name!r}: drive inertia must be >= 0 and finite, "
                             f"got {inertia}")
        self.actuator = actuator
        self.deformation = deformation
        self.inertia = float(inertia)
        k = actuator.def_names.index(deformation)
        self.mass_matrix = np.zeros((actuator.n_def, actuator.n_def))
        self.mass_matrix[k, k] = self.inertia

    def gravity_pattern(self, g):
        return np.zeros(self.mass_matrix.shape[0])

    def mass_kernel_data(self):
        from ..kernels import DRIVE_BASE
        t, par, bases = self.actuator.kernel_data()
        return DRIVE_BASE + t, par, bases

    def mass_coordinates(self, xe, second):
        return self.actuator.deformations(xe, second)
