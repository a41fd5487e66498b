"""The spring_damper element (elements/spring_damper.py) against the mass-spring-damper.

A mass m slides on a straight frictionless guide (a rigid beam whose elongation is
released) and hangs from a spring-damper of stiffness k, damping c and free length l_f
along the guide, gravity g along it. The spring's elongation e = l - l_f is the one
generalized coordinate and m e'' + c e' + k e = m g exactly. Closed forms (Rao,
Mechanical Vibrations, 5th ed., sec. 2.6, viscously damped free vibration): the static
elongation e_s = m g / k, and about it the underdamped free response

    omega_n = sqrt(k / m),  zeta = c / (2 sqrt(k m)),  omega_d = omega_n sqrt(1 - zeta^2),
    e(t) - e_s = exp(-zeta omega_n t) (d0 cos omega_d t + (e0' + zeta omega_n d0) / omega_d
                                        sin omega_d t),  d0 = e0 - e_s.

Planar and spatial, through the reference jets and the compiled element evaluation (KIN,
DYN), LINEAR, STATIC, the compiled RADAU5 and TR-BDF2 integrators and the command line;
beside a rigid truss (a lever held by the spring); and the model file's one-line errors.
"""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from flexarm_model import Dynamics, simulate
from flexarm_model.cli import main
from flexarm_model.elements import SpringDamper
from flexarm_model.linear import linearize
from flexarm_model.modelfile import load_string
from flexarm_model.statics import static_equilibrium

from modelkit import central_jacobian

M, K, C, G = 1.5, 400.0, 1.2, 9.81
L_GEOM, L_FREE = 0.5, 0.45
E_S = M * G / K


def guide_yaml(dim, free_length=L_FREE, spring=None):
    """Mass on a vertical guide, hanging from a spring_damper (model file text)."""
    spring = spring or (f"{{stiffness: {K!r}, damping: {C!r}"
                        + (f", free_length: {free_length!r}}}" if free_length else "}"))
    if dim == 2:
        o, p, g, beam = "[0.0, 0.0]", f"[0.0, {-L_GEOM!r}]", f"[0.0, {-G!r}]", "planar_beam"
    else:
        o, p, g, beam = ("[0.0, 0.0, 0.0]", f"[0.0, 0.0, {-L_GEOM!r}]",
                         f"[0.0, 0.0, {-G!r}]", "spatial_beam")
    return f"""
name: mass_spring_damper
dim: {dim}
gravity: {g}
nodes:
  O:  {{position: {o}, fixed: true}}
  fO: {{type: frame, fixed: true}}
  P:  {{position: {p}}}
  fP: {{type: frame}}
elements:
  - {{name: guide, type: {beam}, nodes: [O, fO, P, fP], deformations: {{elongation: released}}}}
  - {{name: spring, type: spring_damper, nodes: [O, P], spring: {spring}}}
masses:
  - {{name: slider, node: P, mass: {M!r}}}
outputs:
  mass: P
"""


def closed_form(t, e0, ed0, k=K, c=C, m=M):
    wn = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    es = m * G / k
    d0 = e0 - es
    return es + np.exp(-zeta * wn * t) * (d0 * np.cos(wd * t)
                                          + (ed0 + zeta * wn * d0) / wd * np.sin(wd * t))


DIMS = pytest.mark.parametrize("dim", [2, 3], ids=["planar", "spatial"])


@DIMS
def test_deformation_is_the_elongation_beyond_the_free_length(dim, rng):
    """e = |x_q - x_p| - l_f: reference jets, compiled evaluation and central differences
    agree; e(x0) = l_geom - l_f; the element is flexible by default with K = k, C = c."""
    mech = load_string(guide_yaml(dim), "msd.yaml")
    el = mech.element("spring")
    assert isinstance(el, SpringDamper) and mech.flexible_names == ["spring.elongation"]
    assert_allclose(mech.K_eps, [[K]], rtol=0, atol=0)
    assert_allclose(mech.C_eps, [[C]], rtol=0, atol=0)
    assert el.deformations(np.concatenate([mech.x0[mech.nodes[n].index] for n in el.nodes]),
                           False).v == pytest.approx([L_GEOM - L_FREE], abs=1e-15)
    ce = mech.compiled(mass=False)
    n = mech.elements.index(el)
    sl, cols = mech.def_slices[n], mech.el_coords[n]
    for _ in range(5):
        x = mech.x0 + rng.normal(scale=0.05, size=mech.n_x)
        jet = el.deformations(x[cols], True)
        v, D, s = ce(x, np.zeros(mech.n_x))
        assert_allclose(v[sl], jet.v, rtol=0, atol=1e-14)
        assert_allclose(D[sl][:, cols], jet.g, rtol=0, atol=1e-13)
        fd = central_jacobian(lambda xe: el.deformations(xe, False).v, x[cols])
        assert_allclose(jet.g, fd, rtol=0, atol=1e-7)
        a = rng.normal(size=mech.n_x)
        _, _, s = ce(x, a)
        assert_allclose(s[sl], np.einsum("ijk,j,k->i", jet.H, a[cols], a[cols]), rtol=1e-10,
                        atol=1e-12)


@DIMS
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_kin_and_accelerations_are_the_spring_law(dim, backend, rng):
    """KIN puts the mass at l_f + e below O; eq. 13 gives e'' = g - (k e + c e') / m."""
    mech = load_string(guide_yaml(dim), "msd.yaml")
    dyn = Dynamics(mech, backend=backend)
    for e in np.linspace(-0.1, 0.1, 5):
        ed = rng.uniform(-1, 1)
        kin = dyn.kin.solve(np.array([e]), np.array([ed]))
        p = mech.output_position(kin.x, "mass")
        assert_allclose(p[-1], -(L_FREE + e), rtol=0, atol=1e-12)
        assert_allclose(p[:-1], 0.0, atol=1e-12)
        qdd = dyn.accelerations(0.0, np.array([e]), np.array([ed]))
        assert_allclose(qdd, [G - (K * e + C * ed) / M], rtol=1e-10, atol=1e-10)


@DIMS
def test_static_elongation_and_modes(dim):
    """STATIC: e_s = m g / k (the mass m g / k below the free length); LINEAR about it:
    the constrained mode at omega_n / 2 pi and the system mode's damping ratio zeta."""
    mech = load_string(guide_yaml(dim), "msd.yaml")
    st = static_equilibrium(mech)
    assert st.q == pytest.approx([E_S], rel=1e-10)
    assert mech.output_position(st.x, "mass")[-1] == pytest.approx(-(L_FREE + E_S), rel=1e-12)
    lm = linearize(mech, st.q)
    f, _ = lm.constrained_modes()
    assert f == pytest.approx([np.sqrt(K / M) / (2 * np.pi)], rel=1e-9)
    fs, zeta = lm.system_modes()
    assert fs == pytest.approx([np.sqrt(K / M) / (2 * np.pi)], rel=1e-9)   # |lambda| = omega_n
    assert zeta == pytest.approx([C / (2 * np.sqrt(K * M))], rel=1e-9)
    # without a free length the spring is unstressed at the nodes' positions
    mech0 = load_string(guide_yaml(dim, free_length=None), "msd.yaml")
    assert mech0.element("spring").l0 == pytest.approx(L_GEOM, abs=1e-15)
    st0 = static_equilibrium(mech0)
    assert mech0.output_position(st0.x, "mass")[-1] == pytest.approx(-(L_GEOM + E_S), rel=1e-12)


@DIMS
def test_compiled_radau_free_response_is_the_damped_closed_form(dim):
    """Compiled RADAU5 released from e0 = 0 (free length), at rest: the damped oscillation
    about e_s of the closed form."""
    mech = load_string(guide_yaml(dim), "msd.yaml")
    t = np.linspace(0.0, 2.0, 201)
    res = simulate(Dynamics(mech), 2.0, np.array([0.0, 0.0]), rtol=1e-10, atol=1e-12, t_eval=t)
    assert res.success and "scipy" not in res.stats["integrator"]
    assert_allclose(res.q[:, 0], closed_form(t, 0.0, 0.0), rtol=0, atol=1e-9)
    assert res.q[:, 0].max() > 1.8 * E_S      # it overshoots: zeta = 2.4 %


def test_python_backend_with_scipy_and_compiled_trbdf2_match_the_closed_form():
    mech = load_string(guide_yaml(2), "msd.yaml")
    t = np.linspace(0.0, 1.0, 101)
    res = simulate(Dynamics(mech, backend="python"), 1.0, np.array([0.02, -0.3]),
                   rtol=1e-10, atol=1e-12, t_eval=t, compiled=False)
    assert res.success and res.stats["integrator"] == "scipy Radau"
    assert_allclose(res.q[:, 0], closed_form(t, 0.02, -0.3), rtol=0, atol=1e-9)
    dyn = Dynamics(mech)
    assert dyn._compiled_plant("trbdf2") is not None
    y, h = np.array([0.02, -0.3]), 5e-4
    e = [y[0]]
    for k in range(2000):
        y = dyn.step(y, None, h, t=k * h)
        e.append(y[0])
    assert_allclose(e, closed_form(np.arange(2001) * h, 0.02, -0.3), rtol=0, atol=2e-5)


def test_beside_a_rigid_truss():
    """A rigid truss lever O -> P (length a, horizontal) held by a vertical spring_damper
    B -> P below P (unstressed at the reference), a dead load F down at P. The lever angle
    theta solves the moment balance about O independently of the model:
    F a cos(theta) = k (l(theta) - l0) (dl/dtheta) with l the spring's length."""
    a, hgt, F = 0.6, 0.3, 20.0
    text = f"""
dim: 2
nodes:
  O: {{position: [0.0, 0.0], fixed: true}}
  B: {{position: [{a!r}, {-hgt!r}], fixed: true}}
  P: {{position: [{a!r}, 0.0]}}
elements:
  - {{name: lever, type: truss, nodes: [O, P]}}
  - {{name: strut, type: spring_damper, nodes: [B, P], spring: {{stiffness: {K!r}}}}}
masses:
  - {{node: P, mass: 1.0}}
loads:
  - {{node: P, force: [0.0, {-F!r}]}}
outputs:
  tip: P
"""
    mech = load_string(text, "lever.yaml")
    assert mech.element("lever").__class__.__name__ == "Truss"
    st = static_equilibrium(mech)
    p = mech.output_position(st.x, "tip")
    theta = np.arctan2(p[1], p[0])

    def length(th):
        return np.hypot(a * np.cos(th) - a, a * np.sin(th) + hgt)

    def moment(th, h=1e-7):
        dl = (length(th + h) - length(th - h)) / (2 * h)
        return F * a * np.cos(th) + K * (length(th) - hgt) * dl

    ref = brentq(moment, -0.3, 0.0, xtol=1e-14)
    assert -0.1 < ref < -0.05
    assert theta == pytest.approx(ref, abs=1e-8)
    assert st.q == pytest.approx([length(ref) - hgt], abs=1e-8)


def test_cli_simulate_and_modes(tmp_path, capsys):
    """``flexarm simulate --from-rigid`` (compiled RADAU5): released at the free length the mass
    passes near 2 e_s at half a period; ``flexarm modes`` about the static elongation."""
    path = tmp_path / "msd.yaml"
    path.write_text(guide_yaml(2))
    wn = np.sqrt(K / M)
    t_half = np.pi / (wn * np.sqrt(1 - (C / (2 * np.sqrt(K * M))) ** 2))
    assert main(["simulate", str(path), "--t-end", str(float(t_half)), "--from-rigid", "--json",
                 "--rtol", "1e-8", "--atol", "1e-11"]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert "scipy" not in sim["integrator"]
    assert sim["q_final"]["spring.elongation"] == pytest.approx(
        closed_form(t_half, 0.0, 0.0), abs=1e-7)
    assert main(["modes", str(path), "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)
    assert modes["constrained_hz"] == pytest.approx([wn / (2 * np.pi)], rel=1e-9)


# ---------------------------------------------------------------- bad input
def _one_line(capsys, tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    rc = main(["info", str(path)])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "", (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"flexarm: error: {path}: "), err
    return lines[0]


SPRING = f"spring: {{stiffness: {K!r}, damping: {C!r}, free_length: {L_FREE!r}}}"
BAD = [
    ("negative-stiffness", SPRING, "spring: {stiffness: -400.0}",
     ["elements[1] 'spring'", "field 'spring.stiffness'",
      "expected a positive stiffness (N/m), got -400"]),
    ("negative-damping", SPRING, "spring: {stiffness: 400.0, damping: -2.0}",
     ["field 'spring.damping'", "expected a nonnegative damping (N s/m), got -2"]),
    ("zero-free-length", SPRING, "spring: {stiffness: 400.0, free_length: 0.0}",
     ["field 'spring.free_length'", "expected a positive free length (m), got 0"]),
    ("missing-spring", ", " + SPRING, "",
     ["elements[1] 'spring'", "field 'spring'", "missing required field",
      "stiffness N/m"]),
    ("missing-stiffness", SPRING, "spring: {damping: 2.0}",
     ["field 'spring.stiffness'", "missing required field"]),
    ("string-stiffness", SPRING, "spring: {stiffness: stiff}",
     ["field 'spring.stiffness'", "expected a number, got a string 'stiff'"]),
    ("unknown-key", SPRING, "spring: {stiffness: 400.0, mass: 1.0}",
     ["field 'spring.mass'", "unknown field; valid: stiffness, damping, free_length"]),
    ("rigid-role", SPRING, SPRING + ", deformations: {elongation: rigid}",
     ["field 'deformations.elongation'", "expected flexible (a spring_damper is passive), "
                                         "got rigid"]),
    ("section", SPRING, SPRING + ", section: {EA: 1.0e6}",
     ["field 'section'", "a spring_damper takes no section"]),
    ("element-damping", SPRING, SPRING + ", damping: 0.01",
     ["field 'damping'", "'spring.damping' (N s/m)"]),
]


@pytest.mark.parametrize("label,old,new,pieces", BAD, ids=[b[0] for b in BAD])
def test_bad_spring_damper_is_one_line(tmp_path, capsys, label, old, new, pieces):
    text = guide_yaml(2)
    assert text.count(old) == 1
    line = _one_line(capsys, tmp_path, text.replace(old, new))
    for p in pieces:
        assert p in line, f"{p!r} not in {line!r}"


def test_massless_spring_end_is_refused(tmp_path, capsys):
    """A spring whose moving end carries no mass: the existing flexible-mass check names it."""
    line = _one_line(capsys, tmp_path, guide_yaml(2).replace(
        f"  - {{name: slider, node: P, mass: {M!r}}}", "  - {name: hub, node: O, mass: 1.0}"))
    assert "flexible deformation(s) spring.elongation carry no mass" in line


def test_python_api_checks_the_values():
    with pytest.raises(ValueError, match="stiffness must be > 0 and finite, got 0"):
        SpringDamper("s", ("a", "b"), 2, stiffness=0.0)
    with pytest.raises(ValueError, match="free length must be > 0 and finite, got -1"):
        SpringDamper("s", ("a", "b"), 3, stiffness=1.0, free_length=-1.0)
