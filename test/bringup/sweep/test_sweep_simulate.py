"""The sweep's ``simulate`` job on a LocalCluster of 2 workers: each row equals the
``flexarm simulate --json`` run of the same model file and options (real Dask, real CLI)."""
import contextlib
import io
import json
import math
from pathlib import Path

import yaml

from flexarm_bringup.sweep import load_spec, read_results, run_sweep
from flexarm_bringup.sweep.job import warm_up
from flexarm_model.cli import main
from flexarm_model.models import builtin_path

REL = 1e-12
T_END = 0.4


def cli_json(tmp_path, mass, duration):
    """``flexarm simulate MODEL.yaml --from-rigid --t-end T --json`` of the two-link arm with
    the payload and the drive duration written into a model file."""
    data = yaml.safe_load(Path(builtin_path("two_link_flexible")).read_text())
    data["masses"][0]["mass"] = mass
    data["drives"]["theta1"]["duration"] = duration
    p = tmp_path / f"two_link_m{mass}_d{duration}.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["simulate", str(p), "--from-rigid", "--t-end", str(T_END), "--json"]) == 0
    return json.loads(buf.getvalue())


def test_simulate_grid_rows_equal_the_command_line(client, tmp_path):
    spec = load_spec({"model": "two_link_flexible", "job": "simulate",
                      "base": {"simulate.t_end": T_END, "simulate.from_rigid": True},
                      "grid": {"masses.payload.mass": [0.5, 1.0],
                               "drives.theta1.duration": [0.3, 1.0]}})
    # fill the disk cache here first (as the closed-loop tests' warm_kernels): the workers
    # then only load the simulate job's kernels
    warm_up(spec.job, spec.model_data, spec.settings(spec.rows[0]), "two_link_flexible")
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client, progress=False, say=None)
    assert res["ran"] == 4 and res["failed"] == 0
    rows = read_results(out)
    assert [r["row_index"] for r in rows] == [0, 1, 2, 3]
    peaks = set()
    for r in rows:
        ref = cli_json(tmp_path, r["masses.payload.mass"], r["drives.theta1.duration"])
        assert r["integrator"] == ref["integrator"] and r["nfev"] == ref["nfev"]
        assert math.isclose(r["max_tip_deflection"], ref["max_tip_deflection"], rel_tol=REL)
        assert math.isclose(r["t_final"], T_END, rel_tol=REL)
        n = 0
        for name, comps in ref["extrema"].items():
            for c, ex in comps.items():
                for k, v in ex.items():
                    assert math.isclose(r[f"extrema.{name}.{c}.{k}"], v, rel_tol=REL,
                                        abs_tol=1e-300), (r["key"], name, c, k)
                    n += 1
        assert n >= 4 * 6
        for q, v in ref["q_final"].items():
            assert math.isclose(r[f"q_final.{q}"], v, rel_tol=REL, abs_tol=1e-300)
        peaks.add(r["extrema.link2_tip.1.max_abs"])
    assert len(peaks) == 4          # the four rows differ
    assert all(r["kernel_compiles"] == 0 for r in rows)
    md = (out / "summary.md").read_text()
    assert md.count("\n| ") == 5 and "max tip deflection (m)" in md and "peak abs link2_tip[1]" in md
    assert (out / "plots" / "drives.theta1.duration.png").is_file()
