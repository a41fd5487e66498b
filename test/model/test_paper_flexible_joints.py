"""The built-in paper_manipulator_flexible_joints: the paper arm with flexible joints at
hinges 5 and 7 (its header and docs/paper-arm.md give the values and their reasoning).

It is paper_manipulator with each of the two hinges split into a released drive side and
a flexible hinge (a torsional spring and damper) to the link; stiff joint springs give
back the rigid-joint arm's modes, and its own modes are those the docs quote.
"""
import copy

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, static_equilibrium
from flexarm_model.cli.modes import nominal_point
from flexarm_model.linear import linearize
from flexarm_model.modelfile import build, parse_file
from flexarm_model.models import builtin_path, load_model

NAME = "paper_manipulator_flexible_joints"
JOINTS = {"shoulder_joint": (3.0e5, 730.0), "elbow_joint": (1.5e5, 275.0)}


def constrained_hz(mech, at_time=0.0):
    q0, qd, qdd, _, t = nominal_point(mech, at_time)
    return linearize(mech, q0, qd, qdd, t=t).constrained_modes()[0]


@pytest.fixture(scope="module")
def fj():
    return load_model(NAME)


def test_differs_from_paper_manipulator_only_in_the_joints():
    """Removing the drive-side frames and the joint springs (and re-attaching bracket 10 and
    the lever to the links) gives paper_manipulator's model data exactly."""
    data = parse_file(builtin_path(NAME))
    ref = parse_file(builtin_path("paper_manipulator"))
    d = copy.deepcopy(data)
    for n in ("fD5", "fD7"):
        del d["nodes"][n]
    d["elements"] = [e for e in d["elements"] if e["name"] not in JOINTS]
    swap = {"fD5": "fU0", "fD7": "fF0"}
    for e in d["elements"]:
        e["nodes"] = [swap.get(n, n) for n in e["nodes"]]
    for k in ("name", "description"):
        d.pop(k), ref.pop(k)
    assert d == ref


def test_joint_coordinates_stiffness_and_damping(fj):
    assert fj.n_m == 3 and fj.n_eps == 11
    for name, (k, c) in JOINTS.items():
        i = fj.flexible_names.index(f"{name}.rotation")
        assert fj.K_eps[i, i] == k and fj.C_eps[i, i] == c
        assert np.count_nonzero(fj.K_eps[i]) == 1 and np.count_nonzero(fj.C_eps[i]) == 1
    assert fj.released_names == ["shoulder", "elbow"]
    assert fj.total_mass() == pytest.approx(load_model("paper_manipulator").total_mass(),
                                            rel=1e-14)


def test_modes_are_those_documented(fj):
    """`flexarm modes`: 5.20, 10.46, 16.20 Hz at A and 5.76, 11.05, 13.28 Hz at B (header)."""
    assert_allclose(constrained_hz(fj, 0.0)[:4], [5.2018, 10.4607, 16.1984, 65.911], rtol=2e-4)
    assert_allclose(constrained_hz(fj, 2.0)[:3], [5.76, 11.05, 13.28], rtol=1e-3)


def test_stiff_joints_give_back_the_rigid_joint_arm():
    """With k = 1e11 N m/rad the joints' own modes move above 3 kHz and the arm's lowest
    modes are paper_manipulator's (10.46 Hz out of plane, 16.66 Hz in plane, ...)."""
    data = parse_file(builtin_path(NAME))
    for e in data["elements"]:
        if e["name"] in JOINTS:
            e["spring"] = {"stiffness": 1.0e11}
    stiff = build(data, "stiff.yaml")
    f_stiff = constrained_hz(stiff)
    f_ref = constrained_hz(load_model("paper_manipulator"))
    assert f_stiff.size == f_ref.size + 2 and f_stiff[-2] > 3000.0
    assert_allclose(f_stiff[:6], f_ref[:6], rtol=1e-4)


def test_gravity_deflects_the_joints_as_documented(fj):
    """Static equilibrium at A: the joints turn 3.06 and 2.63 mrad; the tip sags 10.2 mm."""
    st = static_equilibrium(fj)
    th = {n: st.q[fj.q_names.index(f"{n}.rotation")] for n in JOINTS}
    assert th["shoulder_joint"] == pytest.approx(3.06e-3, rel=2e-3)
    assert th["elbow_joint"] == pytest.approx(2.63e-3, rel=2e-3)
    rigid = st.q.copy()
    rigid[fj.n_m:] = 0.0
    kin = Dynamics(fj).kin
    sag = fj.output_position(kin.solve(st.q).x, "tip") - fj.output_position(
        kin.solve(rigid).x, "tip")
    assert sag[2] == pytest.approx(-10.2e-3, rel=5e-3)


def test_compiled_and_reference_accelerations_agree(fj, rng):
    """eq. 13 on this model: the compiled passes equal the reference jets (the joints add no
    compiled element type)."""
    q = 0.01 * rng.normal(size=fj.n_q)
    qd = 0.1 * rng.normal(size=fj.n_q)
    a = Dynamics(fj).accelerations(0.0, q.copy(), qd.copy())
    b = Dynamics(fj, backend="python").accelerations(0.0, q.copy(), qd.copy())
    assert_allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(b).max())
