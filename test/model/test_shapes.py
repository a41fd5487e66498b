"""The drawn arm (flexarm_model.shapes) against KIN and the Hermite beam shape.

* element ends: the sampled centre line of every beam starts and ends at the KIN node
  positions (python backend, a separate workspace) to 1e-9 m;
* interior points: the cubic Hermite shape evaluated independently -- end frames from
  scipy's rotation matrices, the basis polynomials solved from their end conditions
  (numpy.polynomial), the deflection split into chord and transverse parts in the chord
  frame -- at the published deformations q, to 1e-9 m;
* physics: one Euler-Bernoulli element is exact for a cantilever with a tip load,
  w(x) = P x^2 (3 L - x) / (6 EI) (Gere & Timoshenko, Mechanics of Materials, table of
  beam deflections), so the sampled line of STATIC follows it.
"""
import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.spatial.transform import Rotation

from flexarm_model import Kinematics, Mechanism, static_equilibrium
from flexarm_model.elements import SpatialBeam
from flexarm_model.models import load_model
from flexarm_model.shapes import ArmShape

ATOL_M = 1e-9


def quat_matrix(lam):
    lam = np.asarray(lam, float)
    return Rotation.from_quat([lam[1], lam[2], lam[3], lam[0]]).as_matrix()


def hermite_basis():
    """H1..H4 on [0, 1] from their end values and slopes (value/slope at 0, value/slope at 1)."""
    V = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [1, 1, 1, 1], [0, 1, 2, 3]], float)
    conds = np.eye(4)[[0, 1, 2, 3]]      # H1: r(0) = 1; H2: r'(0) = 1; H3: r(1) = 1; H4: r'(1) = 1
    return [Polynomial(np.linalg.solve(V, c)) for c in conds]


def independent_centre_line(mech, el, x, s):
    """Centre line of beam ``el`` at nodal coordinates x, in its chord frame, at s (n,)."""
    pos = lambda n: x[mech.nodes[n].index]  # noqa: E731
    lam = lambda n: x[mech.nodes[n].index]  # noqa: E731
    xp, xq = pos(el.nodes[0]), pos(el.nodes[2])
    ax0 = el.frame0[:, 0]
    tp = quat_matrix(lam(el.nodes[1])) @ quat_matrix(mech.nodes[el.nodes[1]].x0).T @ ax0
    tq = quat_matrix(lam(el.nodes[3])) @ quat_matrix(mech.nodes[el.nodes[3]].x0).T @ ax0
    chord = xq - xp
    l = np.linalg.norm(chord)
    el_ = chord / l
    # transverse slopes (components normal to the chord) and axial parts of the end tangents
    tp_n, tq_n = tp - (tp @ el_) * el_, tq - (tq @ el_) * el_
    H1, H2, H3, H4 = hermite_basis()
    axial = (H3(s) * l + el.l0 * (H2(s) * (tp @ el_) + H4(s) * (tq @ el_)))
    transverse = el.l0 * (H2(s)[:, None] * tp_n + H4(s)[:, None] * tq_n)
    return xp + axial[:, None] * el_ + transverse


def published_q(mech, rng):
    """A configuration as joint_states carries it: STATIC at a task point plus vibration."""
    e = np.array([0.06, 0.05, 0.3])
    st = static_equilibrium(mech, e_m=e)
    q = st.q.copy()
    q[mech.n_m:] += 2e-3 * rng.standard_normal(mech.n_eps)
    return q


@pytest.fixture(scope="module")
def paper():
    return load_model("paper_manipulator")


def test_beam_ends_are_kin_node_positions(paper, rng):
    q = published_q(paper, rng)
    g = ArmShape(paper).shape(q)
    x = Kinematics(paper, backend="python").solve(q, second=False).x
    beams = {el.name: el for el in paper.elements if isinstance(el, SpatialBeam)}
    assert {b.name for b in g.beams} == set(beams)
    for b in g.beams:
        el = beams[b.name]
        np.testing.assert_allclose(b.points[0], x[paper.nodes[el.nodes[0]].index], rtol=0,
                                   atol=ATOL_M)
        np.testing.assert_allclose(b.points[-1], x[paper.nodes[el.nodes[2]].index], rtol=0,
                                   atol=ATOL_M)
    np.testing.assert_allclose(g.tip, x[paper.nodes["T"].index], rtol=0, atol=ATOL_M)
    flexible = {b.name for b in g.beams if b.flexible}
    assert flexible == {"upper_arm", "forearm"}


def test_interior_points_follow_the_hermite_shape(paper, rng):
    q = published_q(paper, rng)
    shape = ArmShape(paper, samples=11)
    g = shape.shape(q)
    x = Kinematics(paper, backend="python").solve(q, second=False).x
    s = np.linspace(0, 1, 11)
    beams = {el.name: el for el in paper.elements if isinstance(el, SpatialBeam)}
    for b in g.beams:
        want = independent_centre_line(paper, beams[b.name], x, s)
        np.testing.assert_allclose(b.points, want, rtol=0, atol=ATOL_M, err_msg=b.name)
    # the flexible links really bend: the interior leaves the chord by much more than 1e-9
    ua = next(b for b in g.beams if b.name == "upper_arm")
    chord = ua.points[-1] - ua.points[0]
    off = ua.points - ua.points[0] - np.outer((ua.points - ua.points[0]) @ chord, chord) / (
        chord @ chord)
    assert np.abs(off).max() > 1e-4


def test_exaggeration_scales_the_flexible_deformations(paper, rng):
    q = published_q(paper, rng)
    scale = 20.0
    g = ArmShape(paper).shape(q, scale=scale)
    qs = q.copy()
    qs[paper.n_m:] *= scale
    x = Kinematics(paper, backend="python").solve(qs, second=False).x
    np.testing.assert_allclose(g.tip, x[paper.nodes["T"].index], rtol=0, atol=ATOL_M)
    np.testing.assert_allclose(g.q, qs)


def test_nominal_arm_is_rigid_at_the_planned_actuators(paper):
    e0 = np.array([0.05, 0.04, 0.2])
    g = ArmShape(paper).nominal(e0)
    q = np.zeros(paper.n_q)
    q[:3] = e0
    x = Kinematics(paper, backend="python").solve(q, second=False).x
    np.testing.assert_allclose(g.tip, x[paper.nodes["T"].index], rtol=0, atol=ATOL_M)
    for b in g.beams:   # zero deformation: every beam is straight
        d = b.points - b.points[0]
        u = d[-1] / np.linalg.norm(d[-1])
        np.testing.assert_allclose(d - np.outer(d @ u, u), 0.0, atol=ATOL_M)


def test_hinges_cylinders_masses(paper, rng):
    g = ArmShape(paper).shape(published_q(paper, rng))
    hinges = {name: (p, a) for name, p, a in g.hinges}
    assert set(hinges) == {"base", "shoulder", "elbow"}
    x = Kinematics(paper).solve(g.q, second=False).x
    np.testing.assert_allclose(hinges["elbow"][0], x[paper.nodes["E"].index], atol=ATOL_M)
    np.testing.assert_allclose(hinges["base"][1], [0, 0, 1], atol=1e-9)     # base axis vertical
    cyl = {name: (body, rod) for name, body, rod in g.cylinders}
    assert set(cyl) == {"cylinder_1", "cylinder_2"}
    body, rod = cyl["cylinder_1"]
    np.testing.assert_allclose(body[0], x[paper.nodes["P1"].index], atol=ATOL_M)
    np.testing.assert_allclose(rod[0], x[paper.nodes["Q1"].index], atol=ATOL_M)
    # body and rod overlap along the chord: the rod's inner end lies inside the body
    assert np.linalg.norm(rod[1] - body[0]) < np.linalg.norm(body[1] - body[0])
    assert {name: m for name, _, m in g.masses} == {"bearing": 10.0, "end_effector": 30.0}


def test_tip_loaded_cantilever_matches_euler_bernoulli():
    L, EI, P = 1.0, 2.0e4, 5.0     # m, N m^2, N: tip deflection P L^3 / (3 EI) = 83 um
    mech = Mechanism(dim=3, name="cantilever_tip_load")
    mech.add_point("A", [0, 0, 0], fixed=True)
    mech.add_frame("fA", fixed=True)
    mech.add_point("B", [L, 0, 0])
    mech.add_frame("fB")
    beam = SpatialBeam("beam", ("A", "fA", "B", "fB"), orientation=(0, 1, 0))
    beam.set_section(EA=1e9, GJ=1e4, EIy=EI, EIz=EI)
    mech.add_element(beam, roles={k: "flexible" for k in beam.def_names})
    mech.add_load("B", [0, 0, -P])
    mech.add_output("tip", "B")
    mech.finalize()
    st = static_equilibrium(mech)
    g = ArmShape(mech, samples=21).shape(st.q)
    pts = g.beams[0].points
    xs = pts[:, 0]
    w = -P * xs ** 2 * (3 * L - xs) / (6 * EI)
    tip = P * L ** 3 / (3 * EI)
    # geometric nonlinearity is O((tip / L)^2) relative: far below 1e-4 here
    np.testing.assert_allclose(pts[:, 2], w, rtol=0, atol=1e-4 * tip)
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"samples": 1}, "samples must be >= 2"),
    ({"output": "nose"}, "no output 'nose'"),
])
def test_bad_arguments(paper, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ArmShape(paper, **kwargs)


def test_bad_q(paper):
    with pytest.raises(ValueError, match=r"q has shape \(3,\), expected \(12,\)"):
        ArmShape(paper).shape(np.zeros(3))
