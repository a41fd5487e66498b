"""Meshing (``elements: N`` on a beam) and outputs in moving frames, rotations, deflections:
generated names, the same mechanics as a hand-written mesh, one-line errors, and
``flexarm simulate --out/--json`` writing every output."""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model.cli import main
from flexarm_model.errors import ModelError
from flexarm_model.kinematics import Kinematics
from flexarm_model.modelfile import load_string
from flexarm_model.outputs import all_outputs, value
from flexarm_model.statics import static_equilibrium

MESHED = """\
name: meshed
dim: 2
gravity: [0.0, -9.81]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  P:  {position: [1.2, 0.0]}
  fP: {type: frame}
elements:
  - name: hinge
    type: planar_hinge
    nodes: [fO, f1]
    deformations: {rotation: {role: input, name: theta}}
  - name: arm
    type: planar_beam
    nodes: [O, f1, P, fP]
    elements: 3
    section: {EA: 1.0e7, EI: 500.0, rhoA: 2.0}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: {role: flexible, name: bq}}
OUTPUTS
"""

BY_HAND = """\
name: by_hand
dim: 2
gravity: [0.0, -9.81]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  N1: {position: [0.4, 0.0]}
  g1: {type: frame}
  N2: {position: [0.8, 0.0]}
  g2: {type: frame}
  P:  {position: [1.2, 0.0]}
  fP: {type: frame}
elements:
  - {name: hinge, type: planar_hinge, nodes: [fO, f1], deformations: {rotation: {role: input, name: theta}}}
  - &b
    name: a1
    type: planar_beam
    nodes: [O, f1, N1, g1]
    section: {EA: 1.0e7, EI: 500.0, rhoA: 2.0}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: flexible}
  - {<<: *b, name: a2, nodes: [N1, g1, N2, g2]}
  - {<<: *b, name: a3, nodes: [N2, g2, P, fP]}
outputs: {tip: P}
"""


def test_generated_names():
    m = load_string(MESHED.replace("OUTPUTS", "outputs: {mid: arm.1, tip: P}"))
    assert [e.name for e in m.elements] == ["hinge", "arm.1", "arm.2", "arm.3"]
    assert ["arm.1", "arm.f1", "arm.2", "arm.f2"] == [n for n in m.nodes if n.startswith("arm")]
    assert_allclose(m.nodes["arm.2"].x0, [0.8, 0.0])
    assert m.q_names[:4] == ["theta", "arm.1.elongation", "arm.1.bending_p", "bq.1"]
    assert m.q_names[-1] == "bq.3"
    assert m.outputs == {"mid": "arm.1", "tip": "P"}


def test_meshed_equals_the_hand_written_mesh():
    a = load_string(MESHED.replace("OUTPUTS", "outputs: {tip: P}"))
    b = load_string(BY_HAND)
    sa, sb = static_equilibrium(a), static_equilibrium(b)
    assert_allclose(sa.q, sb.q, rtol=1e-12, atol=1e-15)
    assert_allclose(a.output_position(sa.x, "tip"), b.output_position(sb.x, "tip"), atol=1e-14)
    # the cantilever's tip sag under its own weight, q L^4 / (8 EI), to the mesh's accuracy
    assert_allclose(-a.output_position(sa.x, "tip")[1], 2 * 9.81 * 1.2 ** 4 / (8 * 500), rtol=1e-3)


@pytest.mark.parametrize("n,expect", [
    ("0", "field 'elements': expected a positive integer (the number of beam elements), got 0"),
    ("2.5", "got 2.5"),
    ("true", "got True"),
    ("'4'", "got '4'"),
])
def test_bad_element_counts(n, expect):
    with pytest.raises(ModelError) as ei:
        load_string(MESHED.replace("elements: 3", f"elements: {n}").replace("OUTPUTS", ""),
                    source="arm.yaml")
    msg = str(ei.value)
    assert msg.startswith("arm.yaml: elements[1] 'arm': ") and "\n" not in msg and expect in msg


def test_meshing_errors():
    bad_input = MESHED.replace("elongation: flexible,", "elongation: input,").replace("OUTPUTS", "")
    with pytest.raises(ModelError, match=r"^arm.yaml: elements\[1\] 'arm': field "
                                         r"'deformations.elongation': expected rigid, released"):
        load_string(bad_input, source="arm.yaml")
    hinge = MESHED.replace("nodes: [fO, f1]\n", "nodes: [fO, f1]\n    elements: 2\n").replace(
        "OUTPUTS", "")
    with pytest.raises(ModelError, match="only a planar_beam or spatial_beam is meshed"):
        load_string(hinge, source="arm.yaml")
    taken = MESHED.replace("  P:  {", "  arm.2: {position: [3.0, 0.0]}\n  P:  {").replace(
        "OUTPUTS", "")
    with pytest.raises(ModelError, match="generated node 'arm.2' is already a node"):
        load_string(taken, source="arm.yaml")


OUT = """outputs:
  tip: P
  tip_root: {point: P, frame: f1, origin: O}
  tip_defl: {deflection: P, frame: f1}
  tip_defl_world: {deflection: P}
  tip_rot: {rotation: fP}
  tip_rel: {rotation: fP, relative_to: f1}
"""


def test_outputs_in_moving_frames():
    m = load_string(MESHED.replace("OUTPUTS", OUT))
    specs = all_outputs(m)
    assert set(specs) == {"tip", "tip_root", "tip_defl", "tip_defl_world", "tip_rot", "tip_rel"}
    kin, kr = Kinematics(m), Kinematics(m)
    q = np.zeros(m.n_q)
    q[0] = 0.7                     # hub turned
    q[m.q_names.index("bq.3")] = 0.01
    q[m.q_names.index("arm.2.bending_p")] = -0.004
    x = kin.solve(q, second=False).x
    qr = np.zeros(m.n_q)
    qr[0] = 0.7
    xr = kr.solve(qr, second=False).x
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s], [s, c]])
    p, pr = m.output_position(x, "tip"), m.output_position(xr, "tip")
    assert_allclose(value(m, specs["tip_root"], x, xr), R.T @ p, atol=1e-14)
    assert_allclose(value(m, specs["tip_defl_world"], x, xr), p - pr, atol=1e-14)
    assert_allclose(value(m, specs["tip_defl"], x, xr), R.T @ (p - pr), atol=1e-14)
    assert_allclose(pr, [1.2 * c, 1.2 * s], atol=1e-12)
    phi = x[m.nodes["fP"].index][0]
    assert_allclose(value(m, specs["tip_rot"], x, xr), [phi])
    assert_allclose(value(m, specs["tip_rel"], x, xr), [phi - 0.7], atol=1e-14)
    assert abs(phi - 0.7) > 1e-3


def test_spatial_rotation_outputs():
    from flexarm_model.models import load_model
    from flexarm_model.outputs import parse_output
    m = load_model("paper_manipulator")
    frames = [n for n, nd in m.nodes.items() if nd.kind == "frame" and not nd.fixed]
    o_vec = parse_output(m, "r", {"rotation": frames[0]}, "x")
    o_ax = parse_output(m, "r", {"rotation": frames[0], "axis": [0, 0, 2]}, "x")
    kin = Kinematics(m)
    q = np.zeros(m.n_q)
    q[m.input_names.index("e3")] = 0.3      # base rotation about z
    x = kin.solve(q, second=False).x
    rv = value(m, o_vec, x)
    assert_allclose(value(m, o_ax, x), [rv[2]], atol=1e-12)
    with pytest.raises(ModelError, match="field 'axis': expected a non-zero vector of 3 numbers"):
        parse_output(m, "r", {"rotation": frames[0], "axis": [0, 0, 0]}, "x")


@pytest.mark.parametrize("spec,expect", [
    ("{point: P, frame: O}", "field 'frame': expected a frame node, got point node 'O'"),
    ("{rotation: P}", "field 'rotation': expected a frame node, got point node 'P'"),
    ("{deflection: fP}", "field 'deflection': expected a point node, got frame node 'fP'"),
    ("{point: P, frame: nope}", "field 'frame': expected a frame node, got unknown node 'nope'"),
    ("{rotation: fP, axis: [0, 0, 1]}", "field 'axis': expected no axis in a planar model"),
    ("{point: P, speed: 1}", "field 'speed': unknown field of a point output"),
    ("{frame: f1}", "expected exactly one of 'point', 'rotation' or 'deflection'"),
    ("fP", "node 'fP' is a frame node; an output must be a point node (a frame's rotation: "
           "{rotation: fP})"),
])
def test_output_errors_are_one_line(spec, expect):
    with pytest.raises(ModelError) as ei:
        load_string(MESHED.replace("OUTPUTS", f"outputs:\n  bad: {spec}\n"), source="arm.yaml")
    msg = str(ei.value)
    assert msg.startswith("arm.yaml: outputs 'bad': ") and "\n" not in msg and expect in msg


def test_simulate_writes_every_output(tmp_path, capsys):
    f = tmp_path / "m.yaml"
    f.write_text(MESHED.replace("OUTPUTS", OUT))
    out = tmp_path / "run.npz"
    assert main(["simulate", str(f), "--from-rigid", "--t-end", "0.2", "--samples", "21",
                 "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    data = np.load(out)
    assert data["output_tip_root"].shape == (21, 2) and data["output_tip_rot"].shape == (21, 1)
    assert (tmp_path / "run.png").stat().st_size > 1000 and payload["plot"] == str(tmp_path / "run.png")
    # released from rigid under gravity with the hub locked: the tip falls, most at the end
    ex = payload["extrema"]["tip_defl"]["1"]
    assert ex["min"] == pytest.approx(data["output_tip_defl"][:, 1].min()) and ex["min"] < -1e-3
    assert ex["t_min"] == pytest.approx(data["t"][np.argmin(data["output_tip_defl"][:, 1])])
    # hub locked at 0: the root frame is the world frame, the deflections agree
    assert_allclose(data["output_tip_defl"], data["output_tip_defl_world"], atol=1e-12)
    assert payload["outputs"]["tip_rel"]["unit"] == "rad"
