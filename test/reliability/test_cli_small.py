"""Small command-line behaviours of issue 9 item 9.

* ``simulate --out``: FILE.npz is written as named; an existing directory DIR gets
  DIR/<model>.npz; any other name (``x.txt``) or a missing directory is refused with
  one line before anything is simulated or written.
* ``linearize --points`` is capped by ``flexarm_model.limits.MAX_LINEARIZATIONS``, the
  same source as the controller node's ``n_points`` cap.
* a mistyped model name gets a "did you mean" (difflib) before the list of built-ins.
"""
import numpy as np
import pytest

from flexarm_model.cli import main

MAX_LINEARIZATIONS = 1000   # flexarm_model.limits.MAX_LINEARIZATIONS (test_controller_cap_is_the_same_limit)

SIM = ["simulate", "double_pendulum", "--drive", "force", "--from-rigid", "--t-end", "0.05",
       "--samples", "5"]


def error_line(capsys, argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flexarm: error: "), err
    return lines[0]


def test_simulate_out_existing_directory_writes_inside(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    assert main(SIM + ["--out", str(out)]) == 0
    printed = capsys.readouterr().out
    target = out / "double_pendulum.npz"
    assert f"saved: {target}" in printed
    assert not (tmp_path / "results.npz").exists()
    with np.load(target) as d:
        assert d["q"].shape == (5, 2) and list(d["q_names"]) == ["theta1", "theta2"]
    # a FILE.npz is written as named
    target = tmp_path / "run.npz"
    assert main(SIM + ["--out", str(target)]) == 0
    assert target.is_file() and f"saved: {target}" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["x.txt", "plain", "dir/"])
def test_simulate_out_other_names_refused_before_running(tmp_path, capsys, name):
    target = tmp_path / name
    line = error_line(capsys, SIM + ["--out", str(target) + ("/" if name.endswith("/") else "")])
    assert "--out: expected a FILE.npz or an existing directory" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "something was written"


def test_simulate_out_missing_directory_refused(tmp_path, capsys):
    line = error_line(capsys, SIM + ["--out", str(tmp_path / "nope" / "run.npz")])
    assert "--out: directory" in line and "does not exist" in line, line


def test_linearize_points_capped(tmp_path, capsys):
    line = error_line(capsys, ["linearize", "paper_manipulator", "--points", "100000",
                               "--out", tmp_path / "x.mat"])
    assert f"--points: expected an integer in [1, {MAX_LINEARIZATIONS}], got 100000" in line
    assert not (tmp_path / "x.mat").exists()


def test_controller_cap_is_the_same_limit():
    from flexarm_control.core import validate_settings
    from flexarm_model.limits import MAX_LINEARIZATIONS as source
    assert source == MAX_LINEARIZATIONS
    validate_settings(MAX_LINEARIZATIONS, 0.8)
    with pytest.raises(ValueError, match=rf"\[1, {MAX_LINEARIZATIONS}\]"):
        validate_settings(MAX_LINEARIZATIONS + 1, 0.8)


@pytest.mark.parametrize("typed,meant", [("paper_manipulatr", "paper_manipulator"),
                                         ("cantilevr", "cantilever"),
                                         ("four-bar", "four_bar")])
def test_mistyped_model_name_did_you_mean(capsys, typed, meant):
    line = error_line(capsys, ["info", typed])
    assert f"model {typed!r} is neither a built-in model nor an existing file " \
           f"(did you mean {meant!r}" in line, line
    assert "built-in models: cantilever," in line
    line = error_line(capsys, ["info", "zzzz"])   # nothing close: no suggestion
    assert "did you mean" not in line and "built-in models:" in line
