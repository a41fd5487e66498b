"""``flexarm modes``, ``flexarm linearize``, ``flexarm invdyn`` (in-process ``cli.main``)."""
import json

import numpy as np
import pytest
import scipy.io

from flexarm_model.cli import main
from flexarm_model.models import load_model


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_modes_static_equilibrium_pendulum(capsys):
    """A model without a task: modes about the static equilibrium; the CLI reports the library's
    numbers (the physics of the pendulum mode is checked against the closed form in
    test_linearize.py)."""
    out = run_json(capsys, "modes", "pendulum")
    assert out["nominal"] == "static equilibrium" and out["time"] is None
    assert out["constrained_hz"] == []
    assert len(out["system_hz"]) == len(out["system_damping_ratio"]) == 1
    from flexarm_model.linear import linearize
    from flexarm_model import static_equilibrium
    mech = load_model("pendulum")
    st = static_equilibrium(mech)
    lm = linearize(mech, st.q)
    f_ref = np.sqrt(lm.stiffness()[0, 0] / lm.M0[0, 0]) / (2 * np.pi)
    assert out["system_hz"][0] == pytest.approx(f_ref, rel=1e-9)


def test_modes_cantilever_sorted(capsys):
    out = run_json(capsys, "modes", "cantilever")
    f = out["constrained_hz"]
    assert f == sorted(f) and len(f) == load_model("cantilever").n_eps
    assert out["system_hz"] == sorted(out["system_hz"])
    assert out["system_hz"][0] == pytest.approx(f[0], rel=1e-9)  # no actuators: same modes


def test_modes_paper_manipulator_on_the_task(capsys):
    """On the task trajectory: the lowest constrained frequency lies in the band docs/paper-arm.md
    asks of the reconstruction (a few Hz to about 15 Hz); the base hinge is a rigid-body mode."""
    out = run_json(capsys, "modes", "paper_manipulator", "--at-time", "1.0")
    assert out["time"] == 1.0
    f = out["constrained_hz"]
    assert len(f) == 9 and f == sorted(f) and 3.0 < f[0] < 15.0
    assert out["system_hz"][0] == 0.0 and out["system_damping_ratio"][0] is None
    assert out["flexible_modes_controllable"] is True


def test_linearize_writes_schedule(capsys, tmp_path):
    out_file = tmp_path / "pm.mat"
    out = run_json(capsys, "linearize", "paper_manipulator", "--out", str(out_file), "--points", "5")
    m = scipy.io.loadmat(out_file)
    assert m["A"].shape == (5, 24, 24) and m["B"].shape == (5, 24, 3)
    np.testing.assert_allclose(np.ravel(m["t"]), (np.arange(5) + 0.5) * 2.0 / 5, rtol=1e-14)
    np.testing.assert_allclose(np.ravel(m["lowest_constrained_hz"]), out["lowest_constrained_hz"])
    assert out["inputs"] == ["u_e1", "u_e2", "u_e3"]
    assert out["outputs"][-3:] == ["tip_x", "tip_y", "tip_z"]


def test_linearize_npz_without_task(tmp_path, capsys):
    assert main(["linearize", "cantilever", "--out", str(tmp_path / "c.npz")]) == 0
    z = np.load(tmp_path / "c.npz")
    assert z["A"].shape[0] == 1


def test_invdyn_paper_manipulator(capsys):
    """y0 runs from the task's A to B; the peaks are the largest |u0| of the plan."""
    mech = load_model("paper_manipulator")
    out = run_json(capsys, "invdyn", "paper_manipulator", "--dt", "0.01")
    np.testing.assert_allclose(out["y0_start"], mech.task["A"], atol=1e-9)
    np.testing.assert_allclose(out["y0_end"], mech.task["B"], atol=1e-9)
    assert set(out["u0_peak"]) == {"e1", "e2", "e3"}
    for p in out["u0_peak"].values():
        assert p["abs_max"] == pytest.approx(abs(p["value"])) and 0.0 <= p["t"] <= 2.0


@pytest.mark.parametrize("argv, match", [
    (["invdyn", "pendulum"], "has no task"),
    (["modes", "pendulum", "--at-time", "0.5"], "has no task"),
    (["modes", "paper_manipulator", "--at-time", "7"], r"must lie in \[0, 2\] s"),
    (["linearize", "paper_manipulator", "--out", "x.txt"], "must end in .mat or .npz"),
    (["linearize", "cantilever", "--out", "x.mat", "--points", "3"], "has no task"),
    (["invdyn", "no_such_model"], "neither a built-in model"),
])
def test_cli_errors(argv, match, capsys):
    """User errors: one line ``flexarm: error: ...`` on stderr, exit status 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexarm: error: ")
    import re
    assert re.search(match, err), err
