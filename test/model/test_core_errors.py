"""Errors of the model core name the problem (STYLE.md: errors)."""
import numpy as np
import pytest

from flexarm_model import Dynamics, Mechanism, ModelError
from flexarm_model.elements import SpatialBeam


def test_node_repeated_in_an_element_is_rejected():
    M = Mechanism(dim=3)
    M.add_point("a", (0, 0, 0))
    M.add_frame("f")
    with pytest.raises(ModelError, match=r"element 'x': a node appears twice"):
        M.add_element(SpatialBeam("x", ("a", "f", "a", "f")))


def test_element_of_another_dimension_is_rejected():
    """A spatial beam in a planar mechanism would index x with the wrong slot sizes."""
    M = Mechanism(dim=2)
    M.add_point("a", (0, 0))
    M.add_frame("fa")
    M.add_point("b", (1, 0))
    M.add_frame("fb")
    with pytest.raises(ModelError, match=r"element 'x': built for dim 3, the mechanism has "
                                         r"dim 2"):
        M.add_element(SpatialBeam("x", ("a", "fa", "b", "fb")))


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_massless_flexible_coordinate_is_named(backend):
    """Torsion of a beam without rotary inertia has no mass: the error says which coordinate."""
    M = Mechanism(dim=3)
    M.add_point("a", (0, 0, 0), fixed=True)
    M.add_frame("fa", fixed=True)
    M.add_point("b", (1, 0, 0))
    M.add_frame("fb")
    b = M.add_element(SpatialBeam("beam", ("a", "fa", "b", "fb")),
                      roles={k: "flexible" for k in SpatialBeam.def_names[1:]})
    b.set_section(EA=1e6, GJ=1e3, EIy=1e3, EIz=1e3, rhoA=1.0)
    M.finalize()
    with pytest.raises(ModelError, match=r"'beam.torsion' carries no mass"):
        Dynamics(M, backend=backend).rhs(0.0, np.zeros(2 * M.n_q))
