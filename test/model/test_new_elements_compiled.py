"""The flexible hinges and the spring_damper on every compiled element path.

They reuse the compiled hinge and truss formulas (a free length is the truss's l0), so
each compiled pass -- the directional jets of evaluate_all, the scalar values of KIN's
residuals, the scalar Jacobian and the scalar curvature -- must give the reference jets'
values, Jacobians and ((D^2 e) a) a, planar and spatial, at deformed configurations; and
the Python API gives a spring-damper the flexible role by default.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, Mechanism, kernels
from flexarm_model.elements import (FlexiblePlanarHinge, FlexibleSpatialHinge, PlanarBeam,
                                    PointMass, SpatialBeam, SpringDamper, Truss, NodeInertia)

RTOL, ATOL = 1e-12, 1e-12


def planar():
    M = Mechanism(dim=2, gravity=(0, -9.81), name="planar-new")
    M.add_point("O", (0, 0), fixed=True)
    M.add_frame("fO", fixed=True)
    M.add_frame("fL", 0.3)
    M.add_point("T", (0.9, 0.2))
    M.add_frame("fT", -0.2)
    M.add_point("A", (1.1, -0.3))
    M.add_point("B", (0.4, -0.6), fixed=True)
    M.add_element(FlexiblePlanarHinge("joint", ("fO", "fL"), 2, stiffness=120.0, damping=0.4),
                  roles={"rotation": "flexible"})
    M.add_element(PlanarBeam("link", ("O", "fL", "T", "fT"), 2))
    M.add_element(Truss("arm", ("T", "A"), 2))
    M.add_element(SpringDamper("spring", ("B", "A"), 2, stiffness=300.0, damping=2.0,
                               free_length=0.7))
    M.add_element(PointMass("m", ("T",), 2, 2.0))
    M.add_element(PointMass("mA", ("A",), 2, 0.5))
    M.add_element(NodeInertia("J", ("fT",), 2, 0.05))
    return M.finalize()


def spatial():
    M = Mechanism(dim=3, gravity=(0, 0, -9.81), name="spatial-new")
    M.add_point("O", (0, 0, 0), fixed=True)
    M.add_frame("fO", fixed=True)
    M.add_frame("fL")
    M.add_point("T", (0.8, 0.1, 0.3))
    M.add_frame("fT")
    M.add_point("A", (1.0, -0.2, 0.1))
    M.add_point("B", (0.5, -0.5, -0.4), fixed=True)
    M.add_point("C", (1.4, 0.3, -0.5), fixed=True)
    M.add_point("D", (1.3, -0.6, 0.6), fixed=True)
    M.add_element(FlexibleSpatialHinge("joint", ("fO", "fL"), 3, axis=(0.2, -0.4, 1.0),
                                       stiffness=150.0, damping=0.3),
                  roles={"rotation": "flexible"})
    M.add_element(SpatialBeam("link", ("O", "fL", "T", "fT")))
    M.add_element(Truss("arm", ("T", "A"), 3))
    for name, p, lf in (("s1", "B", 0.72), ("s2", "C", None)):
        M.add_element(SpringDamper(name, (p, "A"), 3, stiffness=300.0, damping=1.0,
                                   free_length=lf))
    M.add_element(PointMass("m", ("T",), 3, 2.0))
    M.add_element(PointMass("mA", ("A",), 3, 0.5))
    M.add_element(NodeInertia("J", ("fT",), 3, np.diag([0.05, 0.04, 0.03])))
    return M.finalize()


BUILDS = pytest.mark.parametrize("build", [planar, spatial], ids=["planar", "spatial"])


@BUILDS
def test_roles_and_stiffness(build):
    M = build()
    springs = [e.name for e in M.elements if isinstance(e, SpringDamper)]
    assert M.flexible_names == ["joint.rotation"] + [f"{s}.elongation" for s in springs]
    assert np.all(np.diag(M.K_eps) > 0) and np.all(np.diag(M.C_eps) > 0)


@BUILDS
def test_every_compiled_pass_matches_the_reference_jets(build):
    M = build()
    ce = M.compiled()
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = M.x0 + 0.1 * rng.standard_normal(M.n_x)
        a = rng.standard_normal(M.n_x)
        e, De, jets = M.deformations(x, second=True)
        s_ref = M.deformation_curvature(jets, a)
        v, D, s = ce(x, a)
        assert_allclose(v, e, rtol=RTOL, atol=ATOL)
        assert_allclose(D, De, rtol=RTOL, atol=ATOL)
        assert_allclose(s, s_ref, rtol=1e-11, atol=1e-11)
        v = np.full(M.n_e, np.nan)
        kernels.evaluate_values(x, M.dim, *ce.table[:7], v)
        assert_allclose(v, e, rtol=RTOL, atol=ATOL)
        v, D = np.full(M.n_e, np.nan), np.zeros((M.n_e, M.n_x))
        kernels.evaluate_jacobian(x, M.dim, *ce.table[:7], v, D)
        assert_allclose(v, e, rtol=RTOL, atol=ATOL)
        assert_allclose(D, De, rtol=RTOL, atol=ATOL)
        s = np.full(M.n_e, np.nan)
        kernels.evaluate_curvature(x, a, M.dim, *ce.table[:7], s)
        assert_allclose(s, s_ref, rtol=1e-11, atol=1e-11)


@BUILDS
def test_kin_and_dyn_agree_across_backends(build):
    M = build()
    rng = np.random.default_rng(9)
    dc, dp = Dynamics(M), Dynamics(M, backend="python")
    for _ in range(3):
        q = 0.05 * rng.standard_normal(M.n_q)
        qd = rng.standard_normal(M.n_q)
        assert_allclose(dc.kin.solve(q).x, dp.kin.solve(q).x, rtol=0, atol=1e-11)
        a, b = dc.accelerations(0.0, q.copy(), qd.copy()), dp.accelerations(0.0, q.copy(), qd.copy())
        assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
