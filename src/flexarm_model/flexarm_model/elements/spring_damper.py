"""Passive linear spring-damper between two point nodes, planar or spatial."""
import numpy as np

from .truss import Truss


class SpringDamper(Truss):
    """Spring-damper of stiffness k, damping c and free length l_f between two points.

    Its one deformation is the elongation beyond the free length,
    e = |x_q - x_p| - l_f (the truss function of paper eq. 1 with l0 = l_f), and it
    is always flexible: the force it transmits (tension positive) is
    sigma = k e + c e_dot (N), entering eq. 13 through K_eps and C_eps. It carries
    no mass. The compiled passes evaluate it as the truss it is.

    Parameters
    ----------
    name : str
    nodes : (str, str)
        The two point nodes p and q.
    dim : int
        2 or 3.
    stiffness : float
        k > 0 (N/m).
    damping : float
        c >= 0 (N s/m).
    free_length : float, optional
        l_f > 0 (m); default the distance of the nodes in the reference configuration
        (unstressed there). With another value q = 0 is the configuration in which
        the spring has its free length, and the nodes' positions are KIN's first guess.
    """

    section_keys = ()
    default_role = "flexible"   # passive: its elongation is a flexible coordinate

    def __init__(self, name, nodes, dim, stiffness, damping=0.0, free_length=None):
        super().__init__(name, nodes, dim)
        for what, v, low in (("stiffness", stiffness, "> 0"), ("damping", damping, ">= 0"),
                             ("free length", free_length, "> 0")):
            if v is None and what == "free length":
                continue
            ok = np.isfinite(v) and (v > 0 if low == "> 0" else v >= 0)
            if not ok:
                raise ValueError(f"element {name!r}: {what} must be {low} and finite, got {v}")
        self.k, self.c = float(stiffness), float(damping)
        self.free_length = None if free_length is None else float(free_length)

    def initialize(self, xe0):
        super().initialize(xe0)   # checks the nodes are apart; l0 = their distance
        if self.free_length is not None:
            self.reference_deformations = np.array([self.l0 - self.free_length])
            self.l0 = self.free_length

    def _build_stiffness(self):
        self.stiffness = np.array([[self.k]])
        self.damping = np.array([[self.c]]) if self.c else None
