"""Drive profiles (flexarm_model.profiles): every kind's formula, its derivatives, tables and
the plan, the drives of a model file and of the command line, and one-line errors."""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline

from flexarm_model import profiles as P
from flexarm_model.cli import main
from flexarm_model.errors import ModelError
from flexarm_model.invdyn import interpolate_samples
from flexarm_model.modelfile import load_string
from flexarm_model.trajectory import TrapezoidalProfile

HINGE_BEAM = """\
name: hb
dim: 2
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
  - name: beam
    type: planar_beam
    nodes: [O, f1, P, fP]
    section: {EA: 1.0e7, EI: 500.0, rhoA: 2.0}
    deformations: {bending_p: flexible, bending_q: flexible}
outputs:
  tip: P
"""

CASES = [
    ("ramp", {"from": 0.5, "to": 2.0, "duration": 1.5, "t0": 0.2}),
    ("cycloidal", {"to": 1.5707963, "duration": 1.0}),
    ("spin_up", {"omega": 6.0, "ts": 15.0}),
    ("trapezoidal", {"from": -1.0, "to": 1.0, "duration": 2.0, "t_acc": 0.5}),
]


def _fd_check(p, times, h=1e-6, tol=1e-6):
    """Rate and acceleration of p are the central differences of its value and rate."""
    for t in times:
        e0, ed0, edd0 = p(t)
        ep, edp, _ = p(t + h)
        em, edm, _ = p(t - h)
        scale = 1.0 + abs(ed0) + abs(edd0)
        assert abs((ep - em) / (2 * h) - ed0) < tol * scale, (p, t)
        assert abs((edp - edm) / (2 * h) - edd0) < 1e3 * tol * scale, (p, t)


@pytest.mark.parametrize("kind,params", CASES)
def test_rates_are_derivatives_of_values(kind, params):
    p = P.make_profile(kind, params)
    T = params.get("duration", params.get("ts"))
    t0 = params.get("t0", 0.0)
    # away from the kinks of the ramp and the trapezoid
    times = t0 + T * np.array([0.13, 0.37, 0.61, 0.88]) + 0.01
    _fd_check(p, times)


def test_spin_up_closed_form():
    om, ts = 6.0, 15.0
    p = P.make_profile("spin_up", {"omega": om, "ts": ts})
    for t in (0.5, 7.0, 14.9):
        want = om / ts * (t ** 2 / 2 + (ts / (2 * np.pi)) ** 2 * (np.cos(2 * np.pi * t / ts) - 1))
        assert_allclose(p(t)[0], want, rtol=1e-13, atol=1e-15)
    assert p(20.0) == (om * (20.0 - ts / 2), om, 0.0)
    assert p(-1.0) == (0.0, 0.0, 0.0)
    # continuous at ts: value, rate and acceleration
    a, b = p(ts - 1e-9), p(ts + 1e-9)
    assert_allclose(a, b, atol=1e-7)


def test_cycloidal_and_ramp_end_values():
    c = P.make_profile("cycloidal", {"to": np.pi / 2, "duration": 1.0})
    assert_allclose(c(0.5), (np.pi / 4, np.pi, 0.0), atol=1e-12)
    assert c(1.0) == (np.pi / 2, 0.0, 0.0) and c(3.0) == (np.pi / 2, 0.0, 0.0)
    r = P.make_profile("ramp", {"from": 1.0, "to": 3.0, "duration": 2.0, "t0": 1.0})
    assert r(0.0) == (1.0, 0.0, 0.0) and r(2.0) == (2.0, 1.0, 0.0) and r(5.0) == (3.0, 0.0, 0.0)


def test_trapezoidal_matches_the_task_profile():
    p = P.make_profile("trapezoidal", {"from": 0.0, "to": 1.0, "duration": 2.0, "t_acc": 0.5})
    ref = TrapezoidalProfile(2.0, 0.5)
    for t in np.linspace(-0.5, 2.5, 31) + 0.013:   # off the acceleration jumps
        assert_allclose(p(t), ref(t), atol=1e-14)


def test_table_reproduces_the_c2_spline(tmp_path, rng):
    t = np.cumsum(rng.uniform(0.1, 0.4, 9))
    v = np.sin(t) + rng.normal(0, 0.05, t.size)
    f = tmp_path / "drive.csv"
    f.write_text("t,theta\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(t, v)))
    p = P.make_profile("table", {"file": "drive.csv"}, base_dir=str(tmp_path))
    sp = CubicSpline(t, v)
    for tk in np.linspace(t[0], t[-1], 57):
        assert_allclose(p(tk), (sp(tk), sp(tk, 1), sp(tk, 2)), atol=1e-10)
    # beyond the ends: the end rate, no acceleration
    e, ed, edd = p(t[-1] + 1.0)
    assert_allclose((e, ed, edd), (v[-1] + sp(t[-1], 1), sp(t[-1], 1), 0.0), atol=1e-12)
    # continuous velocity and acceleration across every knot
    for tk in t[1:-1]:
        assert_allclose(p(tk - 1e-9)[1:], p(tk + 1e-9)[1:], atol=1e-6)


def test_table_segments_are_the_plans_hermite(rng):
    """The compiled quintic Hermite is the plan's interpolation (invdyn.interpolate_samples)."""
    t = np.cumsum(rng.uniform(0.05, 0.2, 6))
    e, ed, edd = rng.normal(size=(3, 6))
    knots = np.column_stack((t, e, ed, edd))
    p = P._table("plan", {}, knots)
    for tk in np.linspace(t[0], t[-1], 23):
        want = interpolate_samples(t, e[:, None], ed[:, None], edd[:, None], tk)
        assert_allclose(p(tk), [w[0] for w in want], atol=1e-11)


TWO_LINK = """\
name: two_link
dim: 2
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  E:  {position: [1.0, 0.0]}
  fE: {type: frame}
  f2: {type: frame}
  T:  {position: [1.0, 1.0]}
  fT: {type: frame}
elements:
  - {name: j1, type: planar_hinge, nodes: [fO, f1], deformations: {rotation: {role: input, name: a1}}}
  - {name: l1, type: planar_beam, nodes: [O, f1, E, fE], section: {rhoA: 1.0}}
  - {name: j2, type: planar_hinge, nodes: [fE, f2], deformations: {rotation: {role: input, name: a2}}}
  - {name: l2, type: planar_beam, nodes: [E, f2, T, fT], section: {rhoA: 1.0}}
drives:
  a1: {motion: plan}
  j2: {motion: plan}
outputs: {tip: T}
task: {tip: tip, A: [1.0, 1.0], B: [0.6, 1.3], duration: 1.0, t_acc: 0.3}
"""


def test_plan_profile_follows_the_task():
    from flexarm_model.invdyn import plan_task
    mech = load_string(TWO_LINK)
    plan = plan_task(mech)
    for i, name in enumerate(("a1", "a2")):
        d = mech.drives[name]
        assert d.mode == "motion" and d.profile.kind == "plan"
        for t in (0.0, 0.123, 0.5, 0.77, 1.0):
            want = interpolate_samples(plan.t, plan.e, plan.e_dot, plan.e_dd, t)
            assert_allclose(d.profile(t), [w[i] for w in want], atol=1e-10)
        assert_allclose(d.profile(2.0), (plan.e[-1, i], 0.0, 0.0), atol=1e-9)


def test_model_file_drives_and_element_names():
    mech = load_string(HINGE_BEAM.replace(
        "outputs:", "drives:\n  hinge: {motion: spin_up, omega: 2.0, ts: 1.5}\noutputs:"))
    d = mech.drives["theta"]                      # the element 'hinge' names its one actuator
    assert d.profile.kind == "spin_up" and d.profile.params["omega"] == 2.0


@pytest.mark.parametrize("drive,expect", [
    ("theta: {motion: wobble, to: 1}",
     "drives 'theta': unknown profile kind 'wobble'; expected one of constant, ramp"),
    ("theta: {motion: ramp, to: 1}", "drives 'theta': field 'duration': missing parameter of a ramp profile"),
    ("theta: {motion: ramp, to: .nan, duration: 1}",
     "drives 'theta': field 'to': expected a finite number, got nan"),
    ("theta: {motion: ramp, to: 1, duration: -1}",
     "drives 'theta': field 'duration': expected a positive number, got -1"),
    ("theta: {motion: ramp, to: 1, duration: 1, speed: 3}", "unknown parameter 'speed' of a ramp profile"),
    ("theta: {motion: ramp, force: ramp, to: 1, duration: 1}", "expected exactly one of 'motion' or 'force'"),
    ("beam: {motion: constant, value: 1}",
     "drives 'beam': expected an actuator (a deformation with role input), got 'beam'"),
    ("beam.bending_p: {motion: constant, value: 1}", "got 'beam.bending_p'; actuators: theta"),
    ("theta: {motion: trapezoidal, to: 1, duration: 1, t_acc: 0.6}",
     "field 't_acc': expected at most duration/2 = 0.5 s, got 0.6 s"),
    ("theta: {motion: plan}", "the task's plan failed: model 'hb' defines no task"),
])
def test_model_file_drive_errors_are_one_line(drive, expect):
    with pytest.raises(ModelError) as ei:
        load_string(HINGE_BEAM.replace("outputs:", f"drives:\n  {drive}\noutputs:"), source="arm.yaml")
    msg = str(ei.value)
    assert msg.startswith("arm.yaml: drives ") and "\n" not in msg
    assert expect in msg


@pytest.mark.parametrize("rows,expect", [
    ("0,0\n1,1\n", "expected at least 3 rows (t, value), got 2"),
    ("0,0\n1,1\n1,2\n", "data row 3: expected times that increase, got t = 1 s after t = 1 s"),
    ("0,0\n1,nan\n2,2\n", "data row 2: expected finite numbers, got [1.0, nan]"),
    ("0,0\n1\n2,2\n", "row 2: expected two columns (t, value), got 1"),
    ("0,0\n1,x\n2,2\n", "row 2: expected numbers (t, value)"),
])
def test_csv_table_errors(tmp_path, rows, expect):
    (tmp_path / "d.csv").write_text(rows)
    with pytest.raises(ModelError) as ei:
        P.make_profile("table", {"file": "d.csv"}, where="arm.yaml: drives 'theta'",
                       base_dir=str(tmp_path))
    msg = str(ei.value)
    assert msg.startswith("arm.yaml: drives 'theta': field 'file': ") and "\n" not in msg
    assert expect in msg


def test_csv_missing_file(tmp_path):
    with pytest.raises(ModelError, match="cannot read .*nope.csv"):
        P.make_profile("table", {"file": "nope.csv"}, base_dir=str(tmp_path))


def test_cli_drive_runs_the_profile(tmp_path, capsys):
    f = tmp_path / "hb.yaml"
    f.write_text(HINGE_BEAM)
    assert main(["simulate", str(f), "--from-rigid", "--t-end", "0.3",
                 "--drive", "theta=cycloidal:to=0.5,duration=0.25", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["drives"]["theta"] == {"mode": "motion", "kind": "cycloidal",
                                      "params": {"to": 0.5, "duration": 0.25, "from": 0.0,
                                                 "t0": 0.0}}
    assert_allclose(out["q_final"]["theta"], 0.5, atol=1e-12)
    # the beam swung: its tip left the rigid-body position
    assert out["max_tip_deflection"] > 1e-4


def test_cli_force_profile_turns_the_arm(tmp_path, capsys):
    f = tmp_path / "hb.yaml"
    f.write_text(HINGE_BEAM)
    assert main(["simulate", str(f), "--from-rigid", "--t-end", "0.2",
                 "--force", "theta=constant:value=3.0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # torque 3 N m on a 2 kg, 1 m beam (J = 2/3 kg m^2): theta ~ 0.5 (3 / (2/3)) 0.2^2 = 0.09
    assert_allclose(out["q_final"]["theta"], 0.09, rtol=0.05)


@pytest.mark.parametrize("argv,expect", [
    (["--drive", "theta=spin_up:omega=6"], "--drive 'theta=spin_up:omega=6': field 'ts': missing parameter"),
    (["--drive", "theta"], "expected NAME=KIND[:KEY=VALUE,...]"),
    (["--drive", "nope=constant:value=1"], "got 'nope'; actuators: theta"),
    (["--drive", "theta=constant:value=inf"], "field 'value': expected a finite number, got inf"),
    (["--drive", "theta=constant:value=1", "--e", "theta=0.2"],
     "--e theta: actuator 'theta' has a motion profile"),
])
def test_cli_drive_errors(tmp_path, capsys, argv, expect):
    f = tmp_path / "hb.yaml"
    f.write_text(HINGE_BEAM)
    assert main(["simulate", str(f), "--t-end", "0.1"] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and expect in err
