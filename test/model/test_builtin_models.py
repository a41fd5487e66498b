"""Built-in models: each loads by name, finalizes (well posed) and has a static equilibrium;
the paper manipulator reconstruction meets its design brief (docs/paper-arm.md)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import eigh

from flexarm_model import Dynamics, Kinematics, static_equilibrium
from flexarm_model.models import builtin_names, builtin_path, load_model

EXPECTED = {"cantilever", "pendulum", "double_pendulum", "four_bar", "slider_crank",
            "spin_up_beam", "two_link_flexible", "paper_manipulator"}


def test_builtin_names():
    assert EXPECTED <= set(builtin_names())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_builtin_loads_and_static_converges(name):
    mech = load_model(name)
    assert mech.finalized and mech.name == name
    assert "tip" in mech.outputs
    st = static_equilibrium(mech)
    assert np.all(np.isfinite(st.q)) and np.all(np.isfinite(st.u))
    # equilibrium: the generalized force on the flexible coordinates vanishes
    if mech.n_eps:
        h = Dynamics(mech).terms(st.q, np.zeros(mech.n_q)).h[mech.n_m:]
        K = np.abs(mech.K_eps).max()
        assert np.abs(h).max() <= 1e-8 * max(K * np.abs(st.q[mech.n_m:]).max(), 1.0)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_builtin_reduced_mass_matrix_positive_definite(name):
    """Every generalized coordinate carries inertia (else DYN cannot be integrated)."""
    mech = load_model(name)
    Mbar = Dynamics(mech).terms(mech.q0(), np.zeros(mech.n_q)).Mbar
    assert np.linalg.eigvalsh(Mbar).min() > 1e-9 * np.abs(Mbar).max()


def test_load_by_path_equals_by_name():
    a, b = load_model("four_bar"), load_model(builtin_path("four_bar"))
    assert a.q_names == b.q_names and np.array_equal(a.x0, b.x0)


def test_unknown_model_name():
    with pytest.raises(FileNotFoundError, match=r"'no_such_model' is neither a built-in model"):
        load_model("no_such_model")


def test_model_roles():
    assert load_model("pendulum").input_names == ["theta"]
    assert load_model("double_pendulum").input_names == ["theta1", "theta2"]
    fb = load_model("four_bar")
    assert fb.input_names == ["crank"] and len(fb.released_names) == 3 and fb.n_eps == 0
    sc = load_model("slider_crank")
    assert sc.input_names == ["crank"] and sc.n_eps == 2 and sc.released_names == ["slider"]
    sp = load_model("spin_up_beam")
    assert sp.input_names == ["theta"] and sp.n_eps == 24      # 8 extensible elements
    tl = load_model("two_link_flexible")
    assert tl.input_names == ["theta1", "theta2"] and tl.n_eps == 24   # 4 + 4 elements
    assert load_model("cantilever").n_eps == 24


def test_spin_up_beam_values():
    """Kane, Ryan and Banerjee (1987): L = 10 m, rhoA = 1.2 kg/m, EI = 14000 N m^2,
    EA = 2.8e7 N; the spin-up drive Omega = 6 rad/s, Ts = 15 s."""
    mech = load_model("spin_up_beam")
    beams = [e for e in mech.elements if type(e).__name__ == "PlanarBeam"]
    assert [b.name for b in beams] == [f"beam.{k}" for k in range(1, 9)]
    assert sum(b.l0 for b in beams) == pytest.approx(10.0, rel=1e-14)
    for b in beams:
        assert b.section["rhoA"] == 1.2 and b.section["EI"] == 14000.0
        assert b.section["EA"] == 2.8e7
    assert mech.total_mass() == pytest.approx(12.0, rel=1e-12)
    d = mech.drives["theta"]
    assert (d.mode, d.profile.kind, d.profile.params["omega"], d.profile.params["ts"]) == (
        "motion", "spin_up", 6.0, 15.0)


def test_cantilever_section_and_gravity_sag():
    """Steel tube D = 50 mm, t = 4 mm, L = 1 m: EI = E pi (D^4 - d^4)/64; the Hermite
    elements with consistent load reproduce the nodal deflection of a uniformly loaded
    cantilever exactly, w(L) = q L^4 / (8 EI) with q = rhoA g (Timoshenko & Gere)."""
    mech = load_model("cantilever")
    E, rho, D, t, L = 210e9, 7850.0, 0.05, 0.004, 1.0
    d = D - 2 * t
    I = math.pi * (D ** 4 - d ** 4) / 64
    A = math.pi * (D ** 2 - d ** 2) / 4
    for el in mech.elements[:4]:
        assert el.section["EIy"] == pytest.approx(E * I, rel=1e-14)
        assert el.section["rhoA"] == pytest.approx(rho * A, rel=1e-14)
    st = static_equilibrium(mech)
    tip = mech.output_position(st.x, "tip")
    sag = rho * A * 9.81 * L ** 4 / (8 * E * I)
    assert tip[2] == pytest.approx(-sag, rel=1e-6)


# ------------------------------------------------------------------ paper manipulator
@pytest.fixture(scope="module")
def pm():
    return load_model("paper_manipulator")


def test_paper_manipulator_coordinates(pm):
    """docs/paper-arm.md: actuators e1, e2 (cylinder strokes) and e3 (base rotation); 9 flexible:
    upper arm torsion + 4 bending, forearm 4 bending; shoulder and elbow released."""
    assert pm.input_names == ["e1", "e2", "e3"]
    assert len(pm.flexible_names) == 9
    assert sum(n.startswith("upper_arm.") for n in pm.flexible_names) == 5
    assert "upper_arm.torsion" in pm.flexible_names
    assert sum(n.startswith("forearm.") for n in pm.flexible_names) == 4
    assert not any(n.endswith(("elongation", "torsion")) for n in pm.flexible_names
                   if n.startswith("forearm."))
    assert sorted(pm.released_names) == ["elbow", "shoulder"]
    kinds = {e.name: type(e).__name__ for e in pm.elements}
    assert kinds["cylinder_1"] == kinds["cylinder_2"] == "SliderTruss"
    assert kinds["base"] == "SpatialHinge"
    assert_allclose(pm.gravity, [0.0, 0.0, -9.81])


def test_paper_manipulator_masses(pm):
    """Bearing assembly 10 kg at the top of the column, end effector 30 kg at the tip."""
    masses = {e.name: e for e in pm.elements if type(e).__name__ == "PointMass"}
    assert masses["bearing"].m == 10.0 and masses["bearing"].nodes == ("S",)
    assert masses["end_effector"].m == 30.0 and masses["end_effector"].nodes == (pm.outputs["tip"],)


def test_paper_manipulator_lowest_constrained_frequency(pm):
    """Design brief: the lowest constrained natural frequency (actuators locked, about the
    static equilibrium; eq. 18: K_eps against the eps-eps block of Mbar) lies between a
    few Hz and about 15 Hz with the 30 kg tip."""
    st = static_equilibrium(pm)
    Mbar = Dynamics(pm).terms(st.q, np.zeros(pm.n_q)).Mbar
    ee = slice(pm.n_m, None)
    f = np.sqrt(eigh(pm.K_eps, Mbar[ee, ee], eigvals_only=True)) / (2 * np.pi)
    assert 3.0 <= f[0] <= 15.0, f


def test_paper_manipulator_task(pm):
    """The task: A is the rigid tip at the reference configuration; B is reachable along the
    straight line with the three actuators (Newton on e so that the rigid tip hits the
    path point), with base rotation and in-plane motion both taking part and the
    cylinders' moment arms away from zero (no aligned, singular configuration)."""
    task = pm.task
    for k in ("tip", "A", "B", "duration", "t_acc", "initial_disturbance"):
        assert k in task
    assert 1.5 <= task["duration"] <= 2.5 and 0 < task["t_acc"] < task["duration"] / 2
    assert task["initial_disturbance"]["e2"] == -0.01
    assert task["initial_disturbance"]["e3"] == -0.005
    assert_allclose(pm.output_position(pm.x0, task["tip"]), task["A"], atol=1e-9)
    A, B = np.array(task["A"]), np.array(task["B"])
    kin = Kinematics(pm)
    tip = pm.nodes[pm.outputs[task["tip"]]].index
    nodes = {n: pm.nodes[n].index for n in ("S", "E", "P1", "Q1", "Q2", "R2")}
    q = np.zeros(pm.n_q)
    for s in np.linspace(0.0, 1.0, 6):
        p = A + s * (B - A)
        for _ in range(20):
            r = kin.solve(q, second=False)
            res = pm.output_position(r.x, task["tip"]) - p
            if np.abs(res).max() < 1e-10:
                break
            q[:pm.n_m] -= np.linalg.solve(r.DF[tip][:, :pm.n_m], res)
        assert np.abs(res).max() < 1e-10
        P = {n: r.x[i] for n, i in nodes.items()}
        arm1 = np.linalg.norm(np.cross(P["Q1"] - P["S"], _unit(P["Q1"] - P["P1"])))
        arm2 = np.linalg.norm(np.cross(P["R2"] - P["E"], _unit(P["R2"] - P["Q2"])))
        assert arm1 > 0.1 and arm2 > 0.1
    e_B = q[:pm.n_m]
    assert abs(e_B[2]) > 0.3                       # base rotation (rad)
    assert abs(e_B[0]) > 0.05 and abs(e_B[1]) > 0.05   # both cylinders move (m)


def _unit(v):
    return v / np.linalg.norm(v)
