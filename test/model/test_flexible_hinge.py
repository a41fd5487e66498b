"""Flexible hinges (elements/flexible_hinge.py): a rigid link on a torsional spring.

A rigid link of length L turns about a fixed hinge whose rotation theta is flexible with
stiffness k (N m/rad) and damping c (N m s/rad); a point mass m at the tip and an inertia
J_T on the tip frame give J = m L^2 + J_T about the hinge axis. Without gravity the
equation of motion is exactly linear, J theta'' + c theta' + k theta = 0, for any
amplitude (the axis is fixed), and its closed form is the textbook underdamped free
response (Rao, Mechanical Vibrations, 5th ed., sec. 2.6, viscously damped free vibration):

    omega_n = sqrt(k / J),  zeta = c / (2 sqrt(k J)),  omega_d = omega_n sqrt(1 - zeta^2),
    theta(t) = exp(-zeta omega_n t) (theta0 cos omega_d t
                                     + (theta0' + zeta omega_n theta0) / omega_d sin omega_d t).

The same link hanging under gravity g has omega_n^2 = (k + m g L) / J for small motions,
and under a dead tip load F normal to the undeflected link the static rotation solves
k theta = F L cos theta. Planar and spatial (an oblique axis), through every path: the
reference jets and the compiled element evaluation (KIN and DYN), LINEAR, STATIC, the
compiled RADAU5 and TR-BDF2 integrators and ``flexarm simulate``/``modes``.
"""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, ModelError, simulate
from flexarm_model.cli import main
from flexarm_model.elements import FlexiblePlanarHinge, FlexibleSpatialHinge
from flexarm_model.linear import linearize
from flexarm_model.modelfile import load_string
from flexarm_model.statics import static_equilibrium

L, M_TIP, J_TIP, K, C = 0.8, 2.0, 0.05, 150.0, 0.8
J = M_TIP * L ** 2 + J_TIP
G = 9.81
#: an oblique hinge axis and a link direction normal to it (spatial case)
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
LINK = np.cross(AXIS, [1.0, 0.0, 0.0])
LINK /= np.linalg.norm(LINK)


def _fmt(v):
    return "[" + ", ".join(repr(float(x)) for x in np.atleast_1d(v)) + "]"


def link_yaml(dim, gravity=False, load=None, hanging=False, spring=None, roles=None):
    """A rigid link on a flexible hinge as a model file (text)."""
    spring = spring if spring is not None else f"{{stiffness: {K!r}, damping: {C!r}}}"
    roles = roles if roles is not None else "{rotation: flexible}"
    if dim == 2:
        d = np.array([0.0, -1.0]) if hanging else np.array([1.0, 0.0])
        grav = f"gravity: [0.0, {-G!r}]" if gravity else ""
        hinge = "type: planar_hinge"
        beam = "planar_beam"
        origin = "[0.0, 0.0]"
        inertia = repr(J_TIP)
    else:
        d = LINK
        grav = f"gravity: [0.0, 0.0, {-G!r}]" if gravity else ""
        hinge = f"type: spatial_hinge, axis: {_fmt(AXIS)}"
        beam = "spatial_beam"
        origin = "[0.0, 0.0, 0.0]"
        inertia = repr(J_TIP)  # J_TIP about every axis: J_T = J_TIP on the hinge axis
    loads = "" if load is None else f"loads:\n  - {{node: T, force: {_fmt(load)}}}\n"
    return f"""
name: link_on_spring
dim: {dim}
{grav}
nodes:
  O:  {{position: {origin}, fixed: true}}
  fO: {{type: frame, fixed: true}}
  fL: {{type: frame}}
  T:  {{position: {_fmt(L * d)}}}
  fT: {{type: frame}}
elements:
  - {{name: joint, {hinge}, nodes: [fO, fL], deformations: {roles},
     spring: {spring}}}
  - {{name: link, type: {beam}, nodes: [O, fL, T, fT]}}
masses:
  - {{name: tip, node: T, mass: {M_TIP!r}}}
  - {{name: tip_inertia, node: fT, inertia: {inertia}}}
{loads}outputs:
  tip: T
"""


def closed_form(t, th0, thd0, k=K, c=C, j=J):
    wn = np.sqrt(k / j)
    zeta = c / (2 * np.sqrt(k * j))
    wd = wn * np.sqrt(1 - zeta ** 2)
    return np.exp(-zeta * wn * t) * (th0 * np.cos(wd * t)
                                     + (thd0 + zeta * wn * th0) / wd * np.sin(wd * t))


def tip_of(dim, theta):
    """Tip position of the link turned by theta about the hinge axis (Rodrigues)."""
    if dim == 2:
        return L * np.array([np.cos(theta), np.sin(theta)])
    a, d = AXIS, LINK
    return L * (d * np.cos(theta) + np.cross(a, d) * np.sin(theta))


DIMS = pytest.mark.parametrize("dim", [2, 3], ids=["planar", "spatial"])


@DIMS
def test_builds_the_flexible_class_with_the_spring(dim):
    mech = load_string(link_yaml(dim), "link.yaml")
    el = mech.element("joint")
    assert isinstance(el, FlexiblePlanarHinge if dim == 2 else FlexibleSpatialHinge)
    assert mech.flexible_names == ["joint.rotation"] and mech.n_q == 1
    assert_allclose(mech.K_eps, [[K]], rtol=0, atol=0)
    assert_allclose(mech.C_eps, [[C]], rtol=0, atol=0)


@DIMS
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_kin_and_accelerations_are_the_torsional_spring_law(dim, backend, rng):
    """KIN puts the tip at L (cos, sin) of theta about the axis; eq. 13 gives
    theta'' = -(k theta + c theta') / J exactly, at any amplitude (no gravity)."""
    mech = load_string(link_yaml(dim), "link.yaml")
    dyn = Dynamics(mech, backend=backend)
    for th in np.linspace(-1.2, 1.2, 7):
        thd = rng.uniform(-3, 3)
        kin = dyn.kin.solve(np.array([th]), np.array([thd]))
        assert_allclose(mech.output_position(kin.x, "tip"), tip_of(dim, th), rtol=0, atol=1e-10)
        qdd = dyn.accelerations(0.0, np.array([th]), np.array([thd]))
        assert_allclose(qdd, [-(K * th + C * thd) / J], rtol=1e-10, atol=1e-10)


@DIMS
def test_compiled_radau_free_response_is_the_damped_closed_form(dim):
    """Compiled RADAU5 (simulate, method Radau) from theta0 = 0.4 rad, theta0' = -1 rad/s."""
    mech = load_string(link_yaml(dim), "link.yaml")
    t = np.linspace(0.0, 2.0, 201)
    res = simulate(Dynamics(mech), 2.0, np.array([0.4, -1.0]), rtol=1e-10, atol=1e-12,
                   t_eval=t)
    assert res.success, res.message
    assert "compiled" in res.stats["integrator"].lower() or "radau5" in res.stats["integrator"].lower()
    assert_allclose(res.q[:, 0], closed_form(t, 0.4, -1.0), rtol=0, atol=1e-7)
    # the response did decay: the closed form is not trivially matched
    assert abs(res.q[-1, 0]) < 0.6 * 0.4


def test_python_backend_with_scipy_and_compiled_trbdf2_match_the_closed_form():
    """The reference jets under scipy's Radau, and the compiled TR-BDF2 stages (Dynamics.step,
    h = 0.5 ms, second order: error ~ (h omega)^2 omega t / 12 ~ 1e-5 rad here)."""
    mech = load_string(link_yaml(2), "link.yaml")
    t = np.linspace(0.0, 1.0, 101)
    res = simulate(Dynamics(mech, backend="python"), 1.0, np.array([0.4, -1.0]),
                   rtol=1e-10, atol=1e-12, t_eval=t, compiled=False)
    assert res.success and res.stats["integrator"] == "scipy Radau"
    assert_allclose(res.q[:, 0], closed_form(t, 0.4, -1.0), rtol=0, atol=1e-7)
    dyn = Dynamics(mech)
    assert dyn._compiled_plant("trbdf2") is not None
    y, h = np.array([0.4, -1.0]), 5e-4
    th = [y[0]]
    for k in range(2000):
        y = dyn.step(y, None, h, t=k * h)
        th.append(y[0])
    tk = np.arange(2001) * h
    assert_allclose(th, closed_form(tk, 0.4, -1.0), rtol=0, atol=5e-5)


@DIMS
def test_modes_are_omega_n_and_the_damping_ratio(dim):
    """LINEAR: the constrained mode at omega_n / 2 pi and the system mode's damping ratio zeta."""
    mech = load_string(link_yaml(dim), "link.yaml")
    lm = linearize(mech, np.zeros(1))
    f, _ = lm.constrained_modes()
    wn = np.sqrt(K / J)
    assert f == pytest.approx([wn / (2 * np.pi)], rel=1e-9)
    fs, zeta = lm.system_modes()
    assert fs == pytest.approx([wn / (2 * np.pi)], rel=1e-9)
    assert zeta == pytest.approx([C / (2 * np.sqrt(K * J))], rel=1e-9)


def test_hanging_link_frequency_adds_gravity_stiffness():
    """Hanging under gravity: static equilibrium at theta = 0 and omega_n^2 = (k + m g L) / J."""
    mech = load_string(link_yaml(2, gravity=True, hanging=True), "link.yaml")
    st = static_equilibrium(mech)
    assert_allclose(st.q, [0.0], atol=1e-12)
    f, _ = linearize(mech, st.q).constrained_modes()
    assert f == pytest.approx([np.sqrt((K + M_TIP * G * L) / J) / (2 * np.pi)], rel=1e-8)


@DIMS
def test_static_rotation_under_a_tip_load(dim):
    """STATIC: a dead load F normal to the undeflected link: k theta = F L cos theta."""
    F = 60.0
    normal = np.array([0.0, 1.0]) if dim == 2 else np.cross(AXIS, LINK)
    mech = load_string(link_yaml(dim, load=F * normal), "link.yaml")
    th = static_equilibrium(mech).q[0]
    assert 0.2 < th < 0.4
    assert K * th == pytest.approx(F * L * np.cos(th), rel=1e-9)


def test_cli_modes_and_simulate(tmp_path, capsys):
    """``flexarm modes`` reports omega_n / 2 pi and zeta; ``flexarm simulate --from-rigid``
    (compiled RADAU5) released at theta = 0 under a tip load: a step response that
    overshoots the static rotation (zeta = 2.8 %: peak 1.9 x) and stays below 2 x."""
    path = tmp_path / "link.yaml"
    path.write_text(link_yaml(2))
    assert main(["modes", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["constrained_hz"] == pytest.approx([np.sqrt(K / J) / (2 * np.pi)], rel=1e-9)
    assert out["system_damping_ratio"] == pytest.approx([C / (2 * np.sqrt(K * J))], rel=1e-9)
    text = link_yaml(2, load=[0.0, 60.0])
    loaded = tmp_path / "loaded.yaml"
    loaded.write_text(text)
    assert main(["simulate", str(loaded), "--t-end", "0.3", "--from-rigid", "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert "radau" in sim["integrator"].lower() and "scipy" not in sim["integrator"].lower()
    th_static = static_equilibrium(load_string(text, "l")).q[0]
    # t = 0.3 s is near the first peak (half a period pi / omega_d = 0.296 s)
    assert 1.7 * th_static < sim["q_final"]["joint.rotation"] < 2.0 * th_static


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


BAD = [
    ("negative-stiffness", dict(spring="{stiffness: -5.0}"),
     ["elements[0] 'joint'", "field 'spring.stiffness'",
      "expected a positive stiffness (N m/rad), got -5"]),
    ("huge-stiffness", dict(spring="{stiffness: 1.0e20}"),
     ["field 'spring.stiffness'", "expected a value in [1e-09, 1e+13] N/m or N m/rad",
      "got 1e+20"]),
    ("negative-damping", dict(spring="{stiffness: 5.0, damping: -1.0}"),
     ["elements[0] 'joint'", "field 'spring.damping'",
      "expected a nonnegative damping (N m s/rad), got -1"]),
    ("missing-stiffness", dict(spring="{damping: 1.0}"),
     ["elements[0] 'joint'", "field 'spring.stiffness'", "missing required field"]),
    ("free-length-on-a-hinge", dict(spring="{stiffness: 5.0, free_length: 1.0}"),
     ["field 'spring.free_length'", "unknown field; valid: stiffness, damping"]),
    ("flexible-without-spring", dict(spring=None),
     ["elements[0] 'joint'", "field 'spring'", "missing required field",
      "torsional stiffness"]),
    ("spring-on-rigid-rotation", dict(roles="{rotation: released}"),
     ["field 'spring'", "expected 'deformations.rotation: flexible', got released"]),
]


@pytest.mark.parametrize("label,kw,pieces", BAD, ids=[b[0] for b in BAD])
def test_bad_spring_is_one_line_naming_file_entry_field(tmp_path, capsys, label, kw, pieces):
    text = link_yaml(2, **{k: v for k, v in kw.items() if v is not None})
    if kw.get("spring", "") is None:
        text = text.replace(f",\n     spring: {{stiffness: {K!r}, damping: {C!r}}}", "")
    line = _one_line(capsys, tmp_path, text)
    for p in pieces:
        assert p in line, f"{p!r} not in {line!r}"


def test_flexible_misalignment_is_refused(tmp_path, capsys):
    """Only a hinge's rotation can be flexible: a flexible misalignment is one line."""
    line = _one_line(capsys, tmp_path, link_yaml(
        3, roles="{rotation: flexible, misalignment_y: flexible}"))
    assert "field 'deformations.misalignment_y'" in line
    assert "expected rigid, released or input, got flexible" in line


def test_element_damping_on_a_hinge_is_refused(tmp_path, capsys):
    text = link_yaml(2).replace("nodes: [fO, fL],", "nodes: [fO, fL], damping: 0.01,")
    line = _one_line(capsys, tmp_path, text)
    assert "field 'damping'" in line and "'spring.damping' (N m s/rad)" in line


def test_spring_on_a_beam_is_refused(tmp_path, capsys):
    text = link_yaml(2).replace("nodes: [O, fL, T, fT]}", "nodes: [O, fL, T, fT], "
                                "spring: {stiffness: 1.0}}")
    line = _one_line(capsys, tmp_path, text)
    assert "elements[1] 'link'" in line and "field 'spring'" in line
    assert "only hinges and spring_damper elements take a spring" in line


def test_python_api_checks_the_spring():
    with pytest.raises(ValueError, match="a flexible hinge needs its stiffness"):
        FlexiblePlanarHinge("j", ("a", "b"), 2)
    with pytest.raises(ValueError, match="stiffness must be > 0 and finite, got -1"):
        FlexiblePlanarHinge("j", ("a", "b"), 2, stiffness=-1.0)
    with pytest.raises(ValueError, match="damping must be >= 0 and finite, got nan"):
        FlexibleSpatialHinge("j", ("a", "b"), 3, stiffness=1.0, damping=np.nan)
    with pytest.raises(ModelError, match="unknown deformation 'twist'"):
        load_string(link_yaml(2, roles="{twist: flexible}"), "x")
