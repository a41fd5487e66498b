"""The compiled (numba) element kernels agree with the reference jets.

Two ways of computing the same thing (STYLE.md): :mod:`flexarm_model.kernels`
evaluates e = D(x), D_x and ((D^2 D) a) a with directional jets; the
reference :class:`flexarm_model.jets.Jet` path gives full Hessians. They must
agree to rounding for every element type, planar and spatial, deformations
and mass coordinates, and KIN/DYN must give the same results on both backends.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, Mechanism
from flexarm_model.elements import (NodeInertia, PlanarBeam, PlanarHinge, PointMass, SliderTruss,
                                    SpatialBeam, SpatialHinge, Truss)

RTOL, ATOL = 1e-12, 1e-12


def spatial_mechanism():
    """Every spatial element type; deformed random configurations are evaluated directly."""
    M = Mechanism(dim=3, gravity=(0, 0, -9.81), name="spatial-all")
    M.add_point("n0", (0, 0, 0), fixed=True)
    M.add_frame("f0", fixed=True)
    M.add_point("n1", (1.0, 0.2, 0.1))
    M.add_frame("f1")
    M.add_point("n2", (1.5, 0.5, 0.3))
    M.add_frame("f2")
    b = M.add_element(SpatialBeam("b0", ("n0", "f0", "n1", "f1"), orientation=(0, 1, 0)),
                      roles={k: "flexible" for k in SpatialBeam.def_names[1:]})
    b.set_section(EA=1e6, GJ=1e3, EIy=1e3, EIz=2e3, rhoA=2.0, rhoIy=0.01, rhoIz=0.02)
    M.add_element(SpatialHinge("h", ("f1", "f2"), axis=(0.3, 0.1, 1)), roles={"rotation": "input"})
    M.add_element(SliderTruss("t", ("n1", "n2"), 3), roles={"elongation": "input"})
    M.add_element(Truss("t2", ("n0", "n2"), 3))
    M.add_element(PointMass("m", ("n2",), 3, 3.0))
    M.add_element(NodeInertia("J", ("f2",), 3, np.diag([1.0, 2.0, 2.5])))
    return M.finalize(check=False)


def planar_mechanism():
    M = Mechanism(dim=2, gravity=(0, -9.81), name="planar-all")
    M.add_point("n0", (0, 0), fixed=True)
    M.add_frame("f0", 0.0, fixed=True)
    M.add_point("n1", (1.0, 0.3))
    M.add_frame("f1", 0.2)
    M.add_frame("f2", -0.1)
    b = M.add_element(PlanarBeam("b0", ("n0", "f1", "n1", "f2"), 2),
                      roles={"bending_p": "flexible", "bending_q": "flexible"})
    b.set_section(EA=1e6, EI=1e3, rhoA=2.0, rhoI=0.01)
    M.add_element(PlanarHinge("h", ("f0", "f1"), 2), roles={"rotation": "input"})
    M.add_element(Truss("t", ("n0", "n1"), 2))
    M.add_element(PointMass("m", ("n1",), 2, 3.0))
    M.add_element(NodeInertia("J", ("f2",), 2, 0.7))
    return M.finalize(check=False)


@pytest.mark.parametrize("build", [spatial_mechanism, planar_mechanism])
def test_kernels_match_reference_jets(build):
    M = build()
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = M.x0 + 0.1 * rng.standard_normal(M.n_x)
        a = rng.standard_normal(M.n_x)
        e, De, jets = M.deformations(x, second=True)
        v, D, s = M.compiled()(x, a)
        assert_allclose(v, e, rtol=RTOL, atol=ATOL)
        assert_allclose(D, De, rtol=RTOL, atol=ATOL)
        assert_allclose(s, M.deformation_curvature(jets, a), rtol=1e-11, atol=1e-11)
        w, Dw, wj = M.mass_coordinates(x, second=True)
        v, D, s = M.compiled(mass=True)(x, a)
        assert_allclose(v, w, rtol=RTOL, atol=ATOL)
        assert_allclose(D, Dw, rtol=RTOL, atol=ATOL)
        assert_allclose(s, M.mass_curvature(wj, a), rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize("build", [spatial_mechanism, planar_mechanism])
def test_values_only_path_matches_reference_jets(build):
    """kernels.evaluate_values (KIN's chord residuals: plain scalar formulas, no jets)
    gives the deformations of the reference jets, every element type."""
    from flexarm_model import kernels
    M = build()
    ce = M.compiled()
    rng = np.random.default_rng(11)
    for _ in range(5):
        x = M.x0 + 0.1 * rng.standard_normal(M.n_x)
        v = np.full(M.n_e, np.nan)
        kernels.evaluate_values(x, M.dim, *ce.table[:7], v)
        assert_allclose(v, M.deformations(x)[0], rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("build", [spatial_mechanism, planar_mechanism])
def test_scalar_jacobian_path_matches_reference_jets(build):
    """kernels.evaluate_jacobian (KIN's e and D_x from scalar formulas) gives the
    values and Jacobian of the reference jets, every element type."""
    from flexarm_model import kernels
    M = build()
    ce = M.compiled()
    rng = np.random.default_rng(13)
    for _ in range(5):
        x = M.x0 + 0.1 * rng.standard_normal(M.n_x)
        v = np.full(M.n_e, np.nan)
        D = np.zeros((M.n_e, M.n_x))
        kernels.evaluate_jacobian(x, M.dim, *ce.table[:7], v, D)
        e, De, _ = M.deformations(x)
        assert_allclose(v, e, rtol=RTOL, atol=ATOL)
        assert_allclose(D, De, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("build", [spatial_mechanism, planar_mechanism])
def test_scalar_curvature_path_matches_reference_jets(build):
    """kernels.evaluate_curvature (KIN's convective term from scalar value-rate-curvature
    triples) gives ((D^2 e) a) a of the reference Hessians, every element type."""
    from flexarm_model import kernels
    M = build()
    ce = M.compiled()
    rng = np.random.default_rng(12)
    for _ in range(5):
        x = M.x0 + 0.1 * rng.standard_normal(M.n_x)
        a = rng.standard_normal(M.n_x)
        s = np.full(M.n_e, np.nan)
        kernels.evaluate_curvature(x, a, M.dim, *ce.table[:7], s)
        _, _, jets = M.deformations(x, second=True)
        assert_allclose(s, M.deformation_curvature(jets, a), rtol=1e-11, atol=1e-11)


def flexible_arm():
    """A well-posed spatial arm: base hinge input, two flexible beams, tip mass."""
    M = Mechanism(dim=3, gravity=(0, 0, -9.81), name="arm")
    M.add_point("o", (0, 0, 0), fixed=True)
    M.add_frame("g", fixed=True)
    M.add_frame("fb")
    M.add_point("p1", (0.8, 0.0, 0.3))
    M.add_frame("f1")
    M.add_point("p2", (1.5, 0.2, 0.2))
    M.add_frame("f2")
    M.add_element(SpatialHinge("base", ("g", "fb"), axis=(0, 0, 1)), roles={"rotation": ("input", "e1")})
    flex = {k: "flexible" for k in SpatialBeam.def_names[1:]}
    for name, nodes in (("b1", ("o", "fb", "p1", "f1")), ("b2", ("p1", "f1", "p2", "f2"))):
        b = M.add_element(SpatialBeam(name, nodes), roles=flex)
        b.set_section(EA=1e8, GJ=2e4, EIy=3e4, EIz=3e4, rhoA=5.0, rhoIy=1e-3, rhoIz=1e-3)
    M.add_element(PointMass("tip", ("p2",), 3, 4.0))
    return M.finalize()


def test_kin_and_dyn_agree_across_backends():
    M = flexible_arm()
    rng = np.random.default_rng(3)
    fast, ref = Dynamics(M, backend="compiled"), Dynamics(M, backend="python")
    for _ in range(3):
        q = 1e-2 * rng.standard_normal(M.n_q)
        q[0] = rng.uniform(-3, 3)
        qd = rng.standard_normal(M.n_q)
        kf, kr = fast.kin.solve(q, qd), ref.kin.solve(q, qd)
        assert_allclose(kf.x, kr.x, atol=1e-12)
        assert_allclose(kf.DF, kr.DF, atol=1e-10)
        assert_allclose(kf.D2F_qdqd, kr.D2F_qdqd, atol=1e-9)
        Tf, Tr = fast.terms(q, qd), ref.terms(q, qd)
        assert_allclose(Tf.Mbar, Tr.Mbar, rtol=1e-10, atol=1e-10)
        assert_allclose(Tf.h, Tr.h, rtol=1e-9, atol=1e-8)


def test_hinge_angle_beyond_pi_is_continuous():
    """An input rotation of 5 rad (past +pi) is reached, not wrapped to 5 - 2 pi."""
    M = flexible_arm()
    dyn = Dynamics(M)
    q = np.zeros(M.n_q)
    q[0] = 5.0
    r = dyn.kin.solve(q)
    p = M.nodes["p1"].x0
    ang0 = np.arctan2(p[1], p[0])
    x1 = r.x[M.nodes["p1"].index]
    assert_allclose(np.arctan2(x1[1], x1[0]), np.angle(np.exp(1j * (ang0 + 5.0))), atol=1e-9)
    assert_allclose(r.e[M.idx_m[0]], 5.0, atol=1e-12)


def test_fused_rhs_matches_reference_with_mixed_inputs():
    """Dynamics.rhs (one compiled call) equals the reference path, with one actuator prescribed."""
    M = flexible_arm()
    presc = {"e1": lambda t: (0.3 * np.sin(t), 0.3 * np.cos(t), -0.3 * np.sin(t))}
    fast = Dynamics(M, prescribed=presc, backend="compiled")
    ref = Dynamics(M, prescribed=presc, backend="python")
    rng = np.random.default_rng(11)
    for t in (0.0, 0.4, 1.1):
        y = np.concatenate((1e-2 * rng.standard_normal(M.n_q), rng.standard_normal(M.n_q)))
        assert_allclose(fast.rhs(t, y, [5.0]), ref.rhs(t, y, [5.0]), rtol=1e-9, atol=1e-8)
