#!/usr/bin/env python3
"""Benchmark of ``flexarm sweep`` on Dask (issue 15), written to bench/out/sweep.json.

The same rows (the paper's arm, a grid of end-effector mass and beta, short tail) run

1. directly: :func:`flexarm_bringup.sweep.job.closed_loop_metrics` in this process,
   one after the other (the model built once, as a worker does);
2. through :func:`flexarm_bringup.sweep.run_sweep` on a LocalCluster of 1 and of 2
   worker processes (one thread each).

Each cluster is started and its workers warmed first (:func:`~flexarm_bringup.sweep.
execute.warm_workers`: kernels loaded, the model built), which is timed apart as the
sweep's fixed start-up (``startup_wall_s``, paid once per sweep, whatever its size).

Reported: rows per minute (wall clock of :func:`run_sweep` with the workers warm:
submission, the rows, writing each row's Parquet part and merging them) with 1 and 2
workers and their ratio (aim: >= 1.8), also with the start-up included; and the per-row
overhead of Dask against the direct calls in CPU time (aim: < 5 %): (CPU of every process
of the sweep during :func:`run_sweep`: this one, which runs the scheduler, the nannies
and the workers - CPU of the direct calls) / CPU of the direct calls (the sweep's summary
and plots are left out). CPU time is used because the machine may be shared; the load
average is recorded beside the figures.

Usage: ``.venv/bin/python bench/bench_sweep.py [--rows N] [--tail S]`` (from the repo
root, ``scripts/env.sh`` sourced).
"""
import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"


def spec_of(n_rows, tail_s):
    from flexarm_bringup.sweep import load_spec
    betas = [0.7 + 0.2 * i / max(1, n_rows // 2 - 1) for i in range(max(1, n_rows // 2))]
    return load_spec({"name": "bench", "model": "paper_manipulator",
                      "base": {"loop.tail_s": tail_s},
                      "grid": {"masses.end_effector.mass": [28.0, 32.0],
                               "controller.beta": betas}}, source="bench")


def direct(spec):
    from flexarm_bringup.sweep.job import closed_loop_metrics, warm_up
    warm_up(spec.job, spec.model_data, spec.settings(spec.rows[0]), "bench")
    cpu, wall = [], []
    for r in spec.rows:
        c0, t0 = time.process_time(), time.perf_counter()
        closed_loop_metrics(spec.model_data, spec.settings(r), "bench")
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    return {"rows": len(spec.rows), "cpu_s": sum(cpu), "wall_s": sum(wall),
            "median_row_cpu_s": statistics.median(cpu),
            "median_row_wall_s": statistics.median(wall),
            "rows_per_min_wall": 60.0 * len(cpu) / sum(wall)}


def tree_cpu_s():
    """CPU time (user + system, s) of this process and all its descendants alive now:
    the scheduler and the nannies (in this process or its children) and the workers."""
    import psutil
    me = psutil.Process()
    total = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def on_dask(spec, n_workers):
    from flexarm_bringup.sweep import run_sweep
    from flexarm_bringup.sweep.execute import open_client, warm_workers
    t_up = time.perf_counter()
    client, cluster = open_client(workers=n_workers, dashboard=None)
    try:
        client.wait_for_workers(n_workers)
        warm_workers(client, spec, spec.rows[0])
        startup = time.perf_counter() - t_up
        with tempfile.TemporaryDirectory() as out:
            w0 = client.run(time.process_time)
            tree0 = tree_cpu_s()
            c0, t0 = time.process_time(), time.perf_counter()
            res = run_sweep(spec, out, client=client, progress=False, say=None, summary=False)
            wall = time.perf_counter() - t0
            cpu_client = time.process_time() - c0
            tree = tree_cpu_s() - tree0
            w1 = client.run(time.process_time)
            import pyarrow.parquet as pq
            rows = pq.read_table(Path(out) / "results.parquet").to_pylist()
    finally:
        client.close()
        cluster.close()
    cpu_workers = sum(w1[a] - w0[a] for a in w1 if a in w0)
    return {"workers": n_workers, "rows": len(rows), "failed": res["failed"],
            "startup_wall_s": startup, "wall_s": wall,
            "rows_per_min_wall": 60.0 * len(rows) / wall,
            "rows_per_min_wall_with_startup": 60.0 * len(rows) / (wall + startup),
            "cpu_all_processes_s": tree, "cpu_workers_s": cpu_workers,
            "cpu_client_and_scheduler_s": cpu_client,
            "cpu_rows_s": sum(r["cpu_s"] for r in rows),
            "median_row_cpu_s": statistics.median(r["cpu_s"] for r in rows),
            "kernel_compiles": sum(r["kernel_compiles"] for r in rows)}


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=48)
    ap.add_argument("--tail", type=float, default=0.5)
    args = ap.parse_args()
    spec = spec_of(args.rows, args.tail)
    load0 = os.getloadavg()
    d = direct(spec)
    one = on_dask(spec, 1)
    two = on_dask(spec, 2)
    load1 = os.getloadavg()
    total = one["cpu_all_processes_s"]
    out = {
        "benchmark": "bench_sweep.py", "model": "paper_manipulator", "rows": len(spec.rows),
        "tail_s": args.tail, "python": sys.version.split()[0], "machine": platform.machine(),
        "cpus": os.cpu_count(), "loadavg_start": load0, "loadavg_end": load1,
        "direct": d, "dask_1_worker": one, "dask_2_workers": two,
        "speedup_2_vs_1_wall": two["rows_per_min_wall"] / one["rows_per_min_wall"],
        "dask_overhead_per_row_cpu": (total - d["cpu_s"]) / d["cpu_s"],
        "dask_overhead_per_row_cpu_s": (total - d["cpu_s"]) / len(spec.rows),
        "dask_overhead_in_row_cpu": (one["cpu_rows_s"] - d["cpu_s"]) / d["cpu_s"],
        "dask_overhead_per_row_cpu_2_workers": (two["cpu_all_processes_s"] - d["cpu_s"])
        / d["cpu_s"],
        "aims": {"speedup_2_vs_1": 1.8, "overhead": 0.05},
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "sweep.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("speedup_2_vs_1_wall", "dask_overhead_per_row_cpu",
                                          "dask_overhead_per_row_cpu_2_workers",
                                          "loadavg_start", "loadavg_end")}))
    print(f"direct {d['rows_per_min_wall']:.1f} rows/min, dask 1 worker "
          f"{one['rows_per_min_wall']:.1f}, 2 workers {two['rows_per_min_wall']:.1f} "
          f"(wall); written {OUT / 'sweep.json'}")


if __name__ == "__main__":
    main()
