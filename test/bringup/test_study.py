"""``flexarm study``: one row per comparison case, study.json / study.md written.

Runs on the small planar ROS test model (test/support/models/flex2.yaml, 0.1 s task) so
that all 13 rows take seconds; the paper's table is in docs/results.md (from a real
``flexarm study`` run).
"""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_bringup import study
from flexarm_model.cli import main
from flexarm_model.models import load_model

from e2e_util import FLEX2

REQUIRED = ("max_tip_error_m", "residual_vibration_m", "settling_time_s",
            "final_actuator_error", "final_static_tip_error_m", "max_tracking_error_m")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    assert main(["study", FLEX2, "--out", str(out), "--tail", "0.6", "--quiet"]) == 0
    return json.loads((out / "study.json").read_text()), out


def test_every_case_has_a_row_with_the_metrics(result):
    res, out = result
    keys = [r["key"] for r in res["rows"]]
    assert keys == [c.key for c in study.all_cases()]
    groups = {r["group"] for r in res["rows"]}
    assert groups == {"plant", "gains", "feed-forward", "linearizations", "beta", "controller"}
    for r in res["rows"]:
        for k in REQUIRED:
            assert k in r["metrics"], (r["key"], k)
        assert r["metrics"]["max_tip_error_m"] > 0
    md = (out / "study.md").read_text()
    assert md.count("\n| ") == len(keys) + 1          # header + one line per row
    assert "in-process" in res["loop"]


def test_baseline_equal_rows_share_one_run(result):
    res, _ = result
    rows = {r["key"]: r for r in res["rows"]}
    for k in ("gains_scheduled", "ff_on", "n13", "beta08", "ctrl_pd"):
        assert rows[k]["metrics"] == rows["plant_flexible"]["metrics"]
    assert rows["n1"]["metrics"] != rows["n13"]["metrics"]
    assert rows["plant_rigid"]["settings"]["plant"] == "rigid"


def test_rigid_plant_has_no_deflection_part(result):
    """p - y_s = (F(e) - F(e0)) + ((p - F(e)) - (y_s - y0)): on the rigid plant p = F(e) and
    y_s = y0, so the deflection part vanishes; on the flexible plant it does not."""
    res, _ = result
    rows = {r["key"]: r["metrics"] for r in res["rows"]}
    assert rows["plant_rigid"]["tip_error_from_deflection_m"] < 1e-10
    assert rows["plant_flexible"]["tip_error_from_deflection_m"] > \
        100 * rows["plant_rigid"]["tip_error_from_deflection_m"]


def test_without_feedforward_the_pd_holds_the_weight_through_an_error(result):
    """Without u0 the PD alone must hold the arm at B: at rest du = -Kp de = u_hold, so the
    final actuator error is de = -Kp^-1 u_hold with the last schedule point's Kp and the
    holding force u_hold of STATIC (gravity, flex2's 3 kg). With u0 it is orders smaller."""
    from flexarm_model import static_equilibrium
    res, _ = result
    rows = {r["key"]: r["metrics"] for r in res["rows"]}
    mech = load_model(FLEX2)
    s = study.Study(FLEX2, tail_s=0.6)
    sch = s.schedule(study.Case("x", "x", "x"))
    de = np.array([rows["ff_off"]["final_actuator_errors"][n] for n in mech.input_names])
    e_end = s.table.e[-1] + de
    u_hold = static_equilibrium(mech, e_m=e_end).u
    assert_allclose(de, -np.linalg.solve(sch.Kp[-1], u_hold), rtol=0.02)
    assert rows["ff_off"]["final_actuator_error"] > 100 * rows["ff_on"]["final_actuator_error"]
    assert rows["ff_off"]["settling_time_s"] is None or \
        rows["ff_off"]["settling_time_s"] > rows["ff_on"]["settling_time_s"]


def test_rigid_variant_has_no_flexible_coordinates():
    rigid = study.rigid_variant(FLEX2)
    flex = load_model(FLEX2)
    assert rigid.n_eps == 0 and flex.n_eps > 0
    assert rigid.input_names == flex.input_names


def test_unknown_case_is_rejected(tmp_path, capsys):
    assert main(["study", FLEX2, "--out", str(tmp_path), "--cases", "n7"]) == 2
    assert "unknown case(s) n7" in capsys.readouterr().err


def test_state_feedback_rows(result):
    """The LQR, LQG and servo rows: their own runs, stable at every schedule point (radius
    reported), converged to the same rest at B as the PD."""
    res, _ = result
    rows = {r["key"]: r for r in res["rows"]}
    assert rows["ctrl_lqg"]["settings"]["sensor_noise_std"] == list(study.LQG_NOISE) or \
        tuple(rows["ctrl_lqg"]["settings"]["sensor_noise_std"]) == study.LQG_NOISE
    assert rows["ctrl_servo"]["settings"]["plant"] == "pure"
    for k in ("ctrl_lqr", "ctrl_lqg", "ctrl_servo"):
        m = rows[k]["metrics"]
        assert rows[k]["settings"]["controller"] == k[5:]
        assert m != rows["ctrl_pd"]["metrics"]
        lo, hi = m["loop_spectral_radius"]
        assert 0 < lo <= hi < 1
        # the LQG row has sensor noise (study.LQG_NOISE): on this light test arm the default
        # (cheap-control) weights turn it into a jitter of about 0.45 mrad at rest
        assert m["final_actuator_error"] < (1e-3 if rows[k]["settings"]["sensor_noise_std"]
                                            else 1e-4)
        assert m["tip_error_from_deflection_m"] > 0
