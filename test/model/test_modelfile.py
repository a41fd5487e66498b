"""Model files (YAML): the loader, its error messages, and section properties.

Every bad file must raise ModelError whose message names the file, the entry
(e.g. ``elements[1] 'link'``) and the field, so a user can find the mistake
without reading a traceback (STYLE.md: errors).
"""
import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import ModelError
from flexarm_model.modelfile import load_file, load_string
from flexarm_model import sections
from flexarm_model.rotations import axis_angle

# A well-posed planar pendulum: one input hinge, one rigid link, a bob.
PENDULUM = """\
name: pend
dim: 2
gravity: [0.0, -9.81]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  P:  {position: [1.0, 0.0]}
  fP: {type: frame}
elements:
  - name: hinge
    type: planar_hinge
    nodes: [fO, f1]
    deformations: {rotation: {role: input, name: theta}}
  - name: link
    type: planar_beam
    nodes: [O, f1, P, fP]
    section: {EA: 1.0e6, EI: 100.0, rhoA: 0.5}
masses:
  - {name: bob, node: P, mass: 1.0}
outputs:
  tip: P
"""


def write(tmp_path, text, name="model.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def replace(old, new, text=PENDULUM):
    assert old in text, old
    return text.replace(old, new)


def test_template_is_well_posed(tmp_path):
    mech = load_file(write(tmp_path, PENDULUM))
    assert mech.input_names == ["theta"]
    assert mech.n_q == 1 and mech.flexible_names == []
    assert mech.task == {}
    assert mech.source.endswith("model.yaml")


# (label, modified file text, pieces the message must contain in order: file, entry, field, what)
BAD = [
    ("malformed YAML",
     replace("    nodes: [O, f1, P, fP]\n", "    nodes: [O, f1, P, fP\n"),
     [r"line \d+, column \d+", "malformed YAML"]),
    ("malformed YAML tab/indent",
     replace("  fO: {type: frame, fixed: true}\n", "   fO: {type: frame, fixed: true}\n"),
     [r"line 6", "malformed YAML"]),
    ("duplicate key",
     replace("  fP: {type: frame}\n", "  fP: {type: frame}\n  fP: {type: frame}\n"),
     [r"line \d+", "duplicate key 'fP'"]),
    ("unknown element type",
     replace("type: planar_beam", "type: planar_bean"),
     [r"elements\[1\] 'link'", "field 'type'", "unknown element type 'planar_bean'",
      "valid: truss, slider_truss, planar_beam, spatial_beam, planar_hinge, spatial_hinge"]),
    ("missing field (element nodes)",
     replace("    nodes: [O, f1, P, fP]\n", ""),
     [r"elements\[1\] 'link'", "field 'nodes'", "missing required field"]),
    ("missing field (element name)",
     replace("  - name: link\n", "  - description: link\n"),
     [r"elements\[1\]", "field 'name'", "missing required field"]),
    ("missing field (point position)",
     replace("  P:  {position: [1.0, 0.0]}\n", "  P:  {type: point}\n"),
     ["nodes 'P'", "field 'position'", "missing required field"]),
    ("missing dim",
     replace("dim: 2\n", ""),
     ["field 'dim'", "missing required field"]),
    ("negative stiffness",
     replace("EI: 100.0", "EI: -100.0"),
     [r"elements\[1\] 'link'", r"field 'section.EI'", "must be positive, got -100.0"]),
    ("zero stiffness",
     replace("EA: 1.0e6", "EA: 0"),
     [r"elements\[1\] 'link'", r"field 'section.EA'", "must be positive"]),
    ("negative mass",
     replace("mass: 1.0", "mass: -1.0"),
     [r"masses\[0\] 'bob'", "field 'mass'", "must be positive"]),
    ("zero-length element",
     replace("  P:  {position: [1.0, 0.0]}\n", "  P:  {position: [0.0, 0.0]}\n"),
     [r"elements\[1\] 'link'", "field 'nodes'", "zero-length element", "'O' and 'P'"]),
    ("unknown node",
     replace("nodes: [O, f1, P, fP]", "nodes: [O, f1, Q, fP]"),
     [r"elements\[1\] 'link'", r"field 'nodes\[2\]'", "unknown node 'Q'"]),
    ("wrong node kind",
     replace("nodes: [O, f1, P, fP]", "nodes: [O, f1, fP, P]"),
     [r"elements\[1\] 'link'", r"field 'nodes\[2\]'", "'fP' is a frame node"]),
    ("node twice in an element",
     replace("nodes: [O, f1, P, fP]", "nodes: [O, f1, P, f1]"),
     [r"elements\[1\] 'link'", r"field 'nodes\[3\]'", "appears twice"]),
    ("unknown deformation",
     replace("    section: {EA: 1.0e6, EI: 100.0, rhoA: 0.5}\n",
             "    section: {EA: 1.0e6, EI: 100.0, rhoA: 0.5}\n"
             "    deformations: {bending_x: flexible}\n"),
     [r"elements\[1\] 'link'", r"field 'deformations.bending_x'", "unknown deformation",
      "valid: elongation, bending_p, bending_q"]),
    ("unknown role",
     replace("{rotation: {role: input, name: theta}}", "{rotation: {role: driven}}"),
     [r"elements\[0\] 'hinge'", r"field 'deformations.rotation'", "unknown role 'driven'",
      "valid: rigid, released, input, flexible"]),
    ("wrong shape",
     replace("  P:  {position: [1.0, 0.0]}\n", "  P:  {position: [1.0, 0.0, 0.0]}\n"),
     ["nodes 'P'", "field 'position'", "expected 2 numbers, got 3"]),
    ("wrong type",
     replace("mass: 1.0", "mass: heavy"),
     [r"masses\[0\] 'bob'", "field 'mass'", "expected a number"]),
    ("unknown field (typo)",
     replace("    section: {EA", "    sectoin: {EA"),
     [r"elements\[1\] 'link'", "field 'sectoin'", "unknown field"]),
    ("unknown section property",
     replace("EI: 100.0", "EIy: 100.0"),
     [r"elements\[1\] 'link'", r"field 'section.EIy'", "unknown field", "valid: EA, EI"]),
    ("flexible without stiffness",
     replace("    section: {EA: 1.0e6, EI: 100.0, rhoA: 0.5}\n",
             "    section: {EA: 1.0e6, rhoA: 0.5}\n"
             "    deformations: {bending_p: flexible, bending_q: flexible}\n"),
     [r"elements\[1\] 'link'", r"field 'section.EI'", "missing", "'bending_p' is flexible"]),
    ("non-SI units",
     replace("dim: 2\n", "dim: 2\nunits: mm\n"),
     ["field 'units'", "only SI units"]),
    ("spatial element in a planar model",
     replace("type: planar_hinge", "type: spatial_hinge\n    axis: [0, 0, 1]"),
     [r"elements\[0\] 'hinge'", "field 'type'", "needs dim 3"]),
    ("over-constrained",
     replace("masses:\n", "  - name: strut\n    type: truss\n    nodes: [O, P]\nmasses:\n"),
     ["not well posed", "over-constrained", "link", "strut"]),
    ("under-constrained",
     replace("{rotation: {role: input, name: theta}}", "{rotation: released}"),
     ["not well posed", "under-constrained", "hinge", "link"]),
    ("output on an unknown node",
     replace("  tip: P\n", "  tip: Z\n"),
     ["outputs 'tip'", "unknown node 'Z'"]),
    ("load on a frame node",
     replace("outputs:\n", "loads:\n  - {node: fP, force: [0.0, 1.0]}\noutputs:\n"),
     [r"loads\[0\]", "field 'node'", "'fP' is a frame node"]),
]


@pytest.mark.parametrize("label,text,pieces", BAD, ids=[b[0] for b in BAD])
def test_bad_model_file(tmp_path, label, text, pieces):
    """Each bad file raises ModelError naming the file, then the entry and field, in order."""
    path = write(tmp_path, text, "bad_model.yaml")
    pattern = re.escape(str(path)) + ": .*" + ".*".join(pieces)
    with pytest.raises(ModelError, match=pattern):
        load_file(path)


def test_well_posedness_message_prefixed_with_file_once(tmp_path):
    path = write(tmp_path, replace("{rotation: {role: input, name: theta}}",
                                   "{rotation: released}"), "under.yaml")
    with pytest.raises(ModelError) as info:
        load_file(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: mechanism 'pend' is not well posed")
    assert msg.count(str(path)) == 1


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_file(tmp_path / "nope.yaml")


def test_empty_file(tmp_path):
    with pytest.raises(ModelError, match=r"empty\.yaml: empty model file"):
        load_file(write(tmp_path, "", "empty.yaml"))


def test_yaml12_floats():
    """1e6-style numbers are floats (PyYAML alone reads them as strings, YAML 1.2 does not)."""
    text = replace("section: {EA: 1.0e6, EI: 100.0, rhoA: 0.5}",
                   "section: {EA: 1e6, EI: 1E2, rhoA: 5e-1}")
    assert load_string(text).element("link").section == {"EA": 1e6, "EI": 100.0, "rhoA": 0.5}


def test_yaml_merge_keys_may_be_overridden():
    """An element copied with '<<: *anchor' and its name/nodes overridden is not a duplicate key."""
    text = (PENDULUM.replace("  - name: link\n", "  - &link\n    name: link\n")
            .replace("  fP: {type: frame}\n",
                     "  fP: {type: frame}\n  fQ: {type: frame}\n"
                     "  P2: {position: [2.0, 0.0]}\n  fP2: {type: frame}\n")
            .replace("masses:\n",
                     "  - {<<: *link, name: link2, nodes: [P, fQ, P2, fP2]}\n"
                     "  - name: hinge2\n    type: planar_hinge\n    nodes: [fP, fQ]\n"
                     "    deformations: {rotation: {role: input, name: theta2}}\nmasses:\n"))
    mech = load_string(text)
    assert mech.element("link2").section == mech.element("link").section
    assert mech.element("link2").nodes == ("P", "fQ", "P2", "fP2")
    assert mech.input_names == ["theta", "theta2"]


def test_task_and_description_kept():
    text = PENDULUM + "task: {tip: tip, A: [1.0, 0.0], duration: 2.0}\ndescription: a test\n"
    mech = load_string(text)
    assert mech.task == {"tip": "tip", "A": [1.0, 0.0], "duration": 2.0}
    assert mech.description == "a test"


SPATIAL = """\
name: frames
dim: 3
nodes:
  A:  {position: [0.0, 0.0, 0.0], fixed: true}
  fA: {type: frame, fixed: true}
  fB: {type: frame, orientation: ORI}
  B:  {position: [1.0, 0.0, 0.0]}
  fC: {type: frame}
elements:
  - name: h
    type: spatial_hinge
    nodes: [fA, fB]
    axis: [0.0, 0.0, 1.0]
    deformations: {rotation: {role: input, name: phi}}
  - name: arm
    type: spatial_beam
    nodes: [A, fB, B, fC]
    section: {rhoA: 1.0}
"""


@pytest.mark.parametrize("ori,expected", [
    ("{axis: [0.0, 0.0, 2.0], angle: 0.3}", axis_angle([0, 0, 1], 0.3)),
    ("[0.9553364891256060, 0.0, 0.0, 0.2955202066613396]", axis_angle([0, 0, 1], 0.6)),
    ("{euler: [1.0, 0.0, 0.0, 0.0]}", np.array([1.0, 0, 0, 0])),
])
def test_frame_orientation_forms(ori, expected):
    """Euler parameters directly, or axis-angle: (cos a/2, sin a/2 n) with n = axis/|axis|."""
    mech = load_string(SPATIAL.replace("ORI", ori))
    assert_allclose(mech.nodes["fB"].x0, expected, atol=1e-15)


def test_non_unit_euler_parameters_rejected():
    text = SPATIAL.replace("ORI", "[1.0, 0.1, 0.0, 0.0]")
    with pytest.raises(ModelError, match=r"<string>: nodes 'fB': field 'orientation': "
                                         r"Euler parameters must have unit norm"):
        load_string(text)


# ---------------------------------------------------------------------------- sections
def test_tube_section_closed_form():
    """Circular tube: A = pi (D^2 - d^2)/4, I = pi (D^4 - d^4)/64, J = 2 I, d = D - 2 t
    (Roark's Formulas for Stress and Strain, table 10.1)."""
    D, t = 0.1, 0.005
    d = D - 2 * t
    shape = sections.tube(D, t)
    A = math.pi * (D ** 2 - d ** 2) / 4
    I = math.pi * (D ** 4 - d ** 4) / 64
    assert shape["A"] == pytest.approx(A, rel=1e-14)
    assert shape["Iy"] == pytest.approx(I, rel=1e-14)
    assert shape["Iz"] == pytest.approx(I, rel=1e-14)
    assert shape["J"] == pytest.approx(2 * I, rel=1e-14)
    # solid bar limit t = D/2: A = pi D^2/4, I = pi D^4/64
    solid = sections.tube(D, D / 2)
    assert solid["A"] == pytest.approx(math.pi * D ** 2 / 4, rel=1e-14)


def test_rectangle_section_closed_form():
    """Rectangle b x h: A = b h, I_y = b h^3/12, I_z = h b^3/12; torsion of a square
    J = 0.1406 a^4 (Roark, table 10.7: beta = 0.141 for b/a = 1)."""
    b, h = 0.02, 0.05
    s = sections.rectangle(b, h)
    assert s["A"] == pytest.approx(b * h, rel=1e-14)
    assert s["Iy"] == pytest.approx(b * h ** 3 / 12, rel=1e-14)
    assert s["Iz"] == pytest.approx(h * b ** 3 / 12, rel=1e-14)
    a = 0.03
    assert sections.rectangle(a, a)["J"] == pytest.approx(0.1406 * a ** 4, rel=5e-3)


SPATIAL_TUBE = """\
name: tube_beam
dim: 3
nodes:
  A:  {position: [0.0, 0.0, 0.0], fixed: true}
  fA: {type: frame, fixed: true}
  B:  {position: [0.0, 0.0, 2.0]}
  fB: {type: frame}
elements:
  - name: beam
    type: spatial_beam
    nodes: [A, fA, B, fB]
    MATERIAL
    SHAPE
    deformations: {elongation: flexible, torsion: flexible, bending_xz_p: flexible,
                   bending_xz_q: flexible, bending_xy_p: flexible, bending_xy_q: flexible}
masses:
  - {node: B, mass: 1.0}
  - {node: fB, inertia: [1.0, 1.0, 1.0]}
"""


def test_material_and_tube_give_closed_form_section():
    """EA = E A, EI = E I, GJ = G 2 I with G = E / (2 (1 + nu)), rhoA = rho A."""
    E, nu, rho, D, t = 70e9, 0.33, 2700.0, 0.08, 0.004
    text = SPATIAL_TUBE.replace("MATERIAL", f"material: {{E: {E}, nu: {nu}, rho: {rho}}}").replace(
        "SHAPE", f"tube: {{outer_diameter: {D}, wall: {t}}}")
    mech = load_string(text)
    d = D - 2 * t
    A = math.pi * (D ** 2 - d ** 2) / 4
    I = math.pi * (D ** 4 - d ** 4) / 64
    G = E / (2 * (1 + nu))
    sec = mech.element("beam").section
    assert_allclose([sec["EA"], sec["EIy"], sec["EIz"], sec["GJ"], sec["rhoA"]],
                    [E * A, E * I, E * I, G * 2 * I, rho * A], rtol=1e-14)
    # and the element stiffness uses them: S11 = EA / l0, S22 = GJ / l0^3 (docs/formulation.md)
    l0 = 2.0
    assert_allclose(np.diag(mech.K_eps)[:2], [E * A / l0, G * 2 * I / l0 ** 3], rtol=1e-14)


def test_rotary_inertia_from_material():
    """rotary_inertia: true gives rhoIy = rho I_y, rhoIz = rho I_z (kg m), whose sum rho J
    is the torsional inertia per length of the section."""
    rho, D, t = 7850.0, 0.05, 0.004
    text = SPATIAL_TUBE.replace("MATERIAL", f"material: {{E: 210.0e9, nu: 0.3, rho: {rho}}}").replace(
        "SHAPE", f"tube: {{outer_diameter: {D}, wall: {t}}}\n    rotary_inertia: true")
    sec = load_string(text).element("beam").section
    d = D - 2 * t
    I = math.pi * (D ** 4 - d ** 4) / 64
    assert_allclose([sec["rhoIy"], sec["rhoIz"]], [rho * I, rho * I], rtol=1e-14)
    no_rho = text.replace(", rho: 7850.0", "")
    with pytest.raises(ModelError, match=r"field 'rotary_inertia': needs the density"):
        load_string(no_rho)


def test_material_with_G_and_rectangle_with_shear():
    E, G, rho, b, h, k = 200e9, 77e9, 7800.0, 0.03, 0.06, 5 / 6
    text = SPATIAL_TUBE.replace("MATERIAL", f"material: {{E: {E}, G: {G}, rho: {rho}}}").replace(
        "SHAPE", f"rectangle: {{width: {b}, height: {h}}}\n    shear_coefficient: {k}")
    sec = load_string(text).element("beam").section
    assert_allclose([sec["EA"], sec["EIy"], sec["EIz"], sec["kGAy"]],
                    [E * b * h, E * b * h ** 3 / 12, E * h * b ** 3 / 12, k * G * b * h], rtol=1e-14)


@pytest.mark.parametrize("material,shape,field,what", [
    ("{E: 70.0e9, nu: 0.6, rho: 2700.0}", "tube: {outer_diameter: 0.08, wall: 0.004}",
     "material", r"nu must lie in \(-1, 0.5\)"),
    ("{E: 70.0e9, rho: 2700.0}", "tube: {outer_diameter: 0.08, wall: 0.004}",
     "material", "missing G or nu"),
    ("{E: -70.0e9, nu: 0.3}", "tube: {outer_diameter: 0.08, wall: 0.004}",
     "material.E", "must be positive"),
    ("{E: 70.0e9, nu: 0.3}", "tube: {outer_diameter: 0.08, wall: 0.05}",
     "tube", "thicker than half the outer diameter"),
    ("{E: 70.0e9, nu: 0.3}", "tube: {outer_diameter: 0.08}",
     "tube.wall", "missing required field"),
    ("{E: 70.0e9, nu: 0.3}", "rectangle: {width: 0.0, height: 0.1}",
     "rectangle.width", "must be positive"),
])
def test_bad_material_or_shape(material, shape, field, what):
    text = SPATIAL_TUBE.replace("MATERIAL", f"material: {material}").replace("SHAPE", shape)
    expected = rf"<string>: elements\[0\] 'beam': field '{re.escape(field)}': .*{what}"
    with pytest.raises(ModelError, match=expected):
        load_string(text)


def test_material_needs_a_shape():
    text = SPATIAL_TUBE.replace("MATERIAL", "material: {E: 70.0e9, nu: 0.3}").replace("SHAPE", "")
    with pytest.raises(ModelError, match=r"elements\[0\] 'beam': field 'tube': .*needs both"):
        load_string(text)


def test_docs_complete_example_loads():
    """The complete example of docs/model-files.md is a valid model (examples are tests)."""
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[2] / "docs" / "model-files.md").read_text()
    section = doc.split("## A complete example", 1)[1]
    text = section.split("```yaml\n", 1)[1].split("```", 1)[0]
    mech = load_string(text, "docs/model-files.md")
    assert mech.input_names == ["lift", "slew"]
    assert mech.flexible_names == ["boom.torsion", "boom.vertical_root", "boom.vertical_tip",
                                   "boom.bending_xy_p", "boom.bending_xy_q"]
    assert mech.released_names == ["shoulder.rotation"]
    assert len(mech.idx_c) == 22
    assert mech.task["duration"] == 2.0
    assert_allclose(mech.f_x[mech.nodes["T"].index], [0.0, 0.0, -20.0])
