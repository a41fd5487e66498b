"""``flexarm sweep`` on a LocalCluster of 2 worker processes (real Dask, real loop).

Runs on the small planar test model (test/support/models/flex2.yaml, a 0.1 s task) with short
tails so that a row takes a fraction of a second.
"""
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from flexarm_bringup import study
from flexarm_bringup.sweep import load_spec, read_results, run_sweep
from flexarm_bringup.sweep.store import flatten
from flexarm_model.cli import main

from paths import FLEX2

#: The metrics that are not figures of the run (timings) are not compared.
NOT_COMPARED = ("wall_s",)
REL = 1e-12


def grid_spec(**extra):
    return {"model": FLEX2, "base": {"loop.tail_s": 0.3},
            "grid": {"masses.tip_mass.mass": [1.5, 2.0], "controller.beta": [0.7, 0.8, 0.9]},
            **extra}


def single_run(tmp_path, mass, beta, tail_s=0.3):
    """The equivalent single run through the study's own code: a model file with the mass
    written into it, loaded by name, and :meth:`Study.run_case` (its own plan, schedule)."""
    data = yaml.safe_load(Path(FLEX2).read_text())
    for m in data["masses"]:
        if m["name"] == "tip_mass":
            m["mass"] = mass
    p = tmp_path / f"flex2_m{mass}.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))   # same node order as the file
    m, _ = study.Study(str(p), tail_s=tail_s).run_case(study.Case("x", "x", "x", beta=beta))
    return flatten(m)


def test_grid_2x3_gives_6_rows_with_the_metrics_of_single_runs(client, tmp_path):
    spec = load_spec(grid_spec())
    res = run_sweep(spec, tmp_path / "out", client=client, progress=False, say=None)
    assert res["ran"] == 6 and res["failed"] == 0
    rows = read_results(tmp_path / "out")
    assert [r["row_index"] for r in rows] == list(range(6))
    assert len({r["run_uid"] for r in rows}) == 6
    for r in rows:
        ref = single_run(tmp_path, r["masses.tip_mass.mass"], r["controller.beta"])
        compared = 0
        for k, v in ref.items():
            if k in NOT_COMPARED or not isinstance(v, (int, float)) or isinstance(v, bool):
                continue
            assert math.isclose(r[k], v, rel_tol=REL, abs_tol=1e-300), (r["key"], k, r[k], v)
            compared += 1
        assert compared > 20
    # workers loaded the compiled kernels from the disk cache and compiled none
    assert all(r["kernel_compiles"] == 0 and r["kernel_cache_hits"] > 0 for r in rows)
    # each worker built each of the two model variants at most once
    by_worker = {}
    for r in rows:
        by_worker[r["worker"]] = max(by_worker.get(r["worker"], 0), r["model_builds"])
    assert len(by_worker) == 2 and max(by_worker.values()) <= 2
    assert (tmp_path / "out" / "summary.md").read_text().count("\n| ") == 7
    assert (tmp_path / "out" / "plots" / "controller.beta.png").is_file()


def test_worker_killed_mid_sweep_every_row_once(client, tmp_path):
    spec = load_spec({"model": FLEX2, "base": {"loop.tail_s": 1.0},
                      "grid": {"controller.beta": [0.7, 0.75, 0.8, 0.85, 0.9, 0.95],
                               "controller.n_points": [1, 3]}})
    killed = {}

    def kill_one(rec, flat, c):
        if killed:
            return
        busy = [w for w, ks in c.processing().items() if ks]
        pid = c.run(os.getpid, workers=busy[:1])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed["pid"] = pid
    res = run_sweep(spec, tmp_path / "out", client=client, progress=False, say=None,
                    on_record=kill_one)
    assert killed
    rows = read_results(tmp_path / "out")
    assert sorted(r["row_index"] for r in rows) == list(range(12))
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    assert res["lost_and_rerun"] >= 1        # the scheduler ran the killed worker's row again
    assert len(list((tmp_path / "out" / "rows").glob("*.parquet"))) == 12
    client.wait_for_workers(2, timeout=60)    # the nanny restarted it, for the next tests


def _wait_for(pred, timeout, what):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_interrupted_sweep_resumes_without_running_a_row_twice(client, tmp_path):
    spec_file = tmp_path / "spec.yaml"
    # rows 0-7 are short (a 1.5 s tail, about 0.15 s each), rows 8-15 long (a 30 s tail,
    # about 2 s each, sent after the short ones): when two rows are written, the sweep
    # has at least four long rows of work left, so the interrupt finds it running
    # however fast or loaded the machine is
    spec_file.write_text(yaml.safe_dump({
        "model": FLEX2,
        "grid": {"loop.tail_s": [1.5, 30.0],
                 "controller.beta": [0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05]}}))
    out = tmp_path / "out"
    cmd = [str(Path(sys.executable).parent / "flexarm"), "sweep", str(spec_file), "--out",
           str(out), "--workers", "2", "--dashboard", ":0", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait_for(lambda: len(list((out / "rows").glob("row-*.parquet"))) >= 2 or
                  proc.poll() is not None, 180, "two finished rows")
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and "interrupted" in err
    before = {r["row_index"]: r["run_uid"] for r in read_results(out)}  # merged on interrupt
    assert 2 <= len(before) < 16
    spec = load_spec(spec_file)
    with pytest.raises(ValueError, match="give --resume"):
        run_sweep(spec, out, client=client, progress=False, say=None)
    res = run_sweep(spec, out, client=client, resume=True, progress=False, say=None)
    assert res["skipped"] == len(before) and res["ran"] == 16 - len(before)
    rows = read_results(out)
    assert sorted(r["row_index"] for r in rows) == list(range(16))
    for r in rows:       # the rows finished before the interrupt were not run again
        if r["row_index"] in before:
            assert r["run_uid"] == before[r["row_index"]]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("args, message", [
    (["--scheduler", "tcp://127.0.0.1:{port}"], "cannot reach the Dask scheduler at tcp://"),
    (["--scheduler", "127.0.0.1:8786"], "scheduler address must look like tcp://HOST:8786"),
    (["--workers", "0"], "expected an integer >= 1"),
])
def test_bad_cluster_arguments_are_one_line_errors(tmp_path, capsys, args, message):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(grid_spec()))
    args = [a.format(port=_free_port()) for a in args]
    assert main(["sweep", str(spec_file), "--out", str(tmp_path / "out")] + args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "out" / "rows").exists()     # before any row ran


def test_bad_spec_from_the_command_line(tmp_path, capsys):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(grid_spec(random={"n": 3, "params": {
        "controller.beta": {"uniform": [0.7, 0.9]}}})))
    assert main(["sweep", str(spec_file), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs a 'seed'" in err and "\n" not in err and str(spec_file) in err
    assert not (tmp_path / "out").exists()


def test_a_failing_row_records_its_error_and_the_sweep_goes_on(client, tmp_path):
    """B far out of reach: that row's plan fails (TrajectoryError), the others run."""
    spec = load_spec({"model": FLEX2, "base": {"loop.tail_s": 0.2},
                      "grid": {"task.B": [[0.55, 0.52], [5.0, 5.0]]}})
    res = run_sweep(spec, tmp_path / "out", client=client, progress=False, say=None)
    rows = read_results(tmp_path / "out")
    assert [r["status"] for r in rows] == ["ok", "error"] and res["failed"] == 1
    assert rows[1]["error"] and "\n" not in rows[1]["error"]
    assert json.loads(rows[1]["task.B"]) == [5.0, 5.0]


def test_workers_run_with_the_sweep_settings_and_all_are_warmed(client):
    """The local cluster's workers carry WORKER_CONFIG (Dask's profiler and monitors
    slowed down), also when their nanny restarts them, and warm_workers loads the
    kernels on every worker before a row."""
    import dask
    from flexarm_bringup.sweep.execute import WORKER_CONFIG, warm_workers
    from flexarm_bringup.sweep.job import kernel_stats

    def settings():
        return {k: dask.config.get(k) for k in WORKER_CONFIG}
    for addr, got in client.run(settings).items():
        assert got == WORKER_CONFIG, addr
    client.restart()                          # fresh worker processes: nothing loaded
    for addr, got in client.run(settings).items():
        assert got == WORKER_CONFIG, ("restarted", addr)   # the nanny kept the settings
    assert all(s["kernel_cache_hits"] == 0 for s in client.run(kernel_stats).values())
    spec = load_spec(grid_spec())
    out = warm_workers(client, spec, spec.rows[0])
    workers = set(client.scheduler_info()["workers"])
    assert set(out) == workers and len(workers) == 2
    for addr, s in client.run(kernel_stats).items():
        assert s["kernel_cache_hits"] > 0 and s["kernel_compiles"] == 0, (addr, s)


def test_the_docs_give_remote_workers_the_same_settings():
    """docs/sweep.md's exports for ``dask worker`` are WORKER_CONFIG, as Dask reads them."""
    import dask
    from flexarm_bringup.sweep.execute import WORKER_CONFIG
    doc = (Path(__file__).resolve().parents[3] / "docs" / "sweep.md").read_text()
    env = dict(line.split(None, 1)[1].split("=", 1) for line in doc.splitlines()
               if line.startswith("export DASK_"))
    cfg = dask.config.collect_env(env)
    got = {k: dask.config.get(k, config=cfg) for k in WORKER_CONFIG}
    assert got == WORKER_CONFIG
