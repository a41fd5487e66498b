#!/usr/bin/env python3
"""The in-process closed loop of the paper task (issue 12), written to bench/out/loop.json.

The three cores without ROS (:class:`flexarm_bringup.closed_loop.LoopSetup`, what
bench/bench_ros.py calls ``in_process``): paper_manipulator, its task, 500 Hz, the task's
initial disturbance, 1 s tail (1501 steps of 2 ms). CPU time (time.process_time) of
``setup.run()``, median of ``--reps`` runs after a warm-up, as ms per step and the
real-time factor over CPU time (target at least 15).

The loop runs its periods in one compiled call (:func:`flexarm_model.kernels.pd_loop.
pd_loop_block`: PD law, TR-BDF2 step, measurement) until a period needs Python (a new
iteration matrix, about 8 times per run). A second pass splits the CPU time: inside
``pd_loop_block`` and inside the compiled calls of the periods that run through the cores
(the TR-BDF2 step, :func:`flexarm_model.kernels.plant_trbdf2`; the tip's KIN solve of the
measurement, :func:`~flexarm_model.kernels.kinematics_positions`; other KIN solves,
:func:`~flexarm_model.kernels.kinematics_solve`; :func:`~flexarm_model.kernels.plant_rhs`
(the Jacobians); :func:`~flexarm_model.kernels.unwrap_angles`), each wrapped in a
process_time pair; the rest is Python (the wrappers add about 1 us per call to it). A third
pass (``per_period``) runs every period through the cores (``SimCore.compiled_pd_ok``
false, what the ROS nodes do), with the same split, and the medians of ``--reps`` such runs
(``per_period_cpu_s``): the same bits, for comparison.

Usage: ``.venv/bin/python bench/bench_loop.py [--reps N]``
"""
import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
KERNELS = ("plant_trbdf2", "kinematics_positions", "kinematics_solve", "plant_rhs",
           "unwrap_angles")


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    from flexarm_bringup.closed_loop import LoopSetup
    from flexarm_model import kernels
    from flexarm_model.kernels import pd_loop
    from flexarm_model.models import load_model
    from flexarm_sim.node import task_disturbance
    mech = load_model("paper_manipulator")
    base = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=1.0,
                     disturbance=task_disturbance(mech))

    def run(compiled=True):
        s = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=1.0,
                      disturbance=task_disturbance(mech), table=base.table,
                      schedule=base.schedule)
        if not compiled:
            s.sim.compiled_pd_ok = lambda: False
        c0 = time.process_time()
        h = s.run()
        return time.process_time() - c0, len(h.t_ns) - 1, h.t_ns[-1] / 1e9

    run()                                           # warm-up
    runs, per_period = [], []
    for _ in range(args.reps):                      # interleaved: the same load for both
        runs.append(run())
        per_period.append(run(compiled=False)[0])
    cpu = statistics.median(r[0] for r in runs)
    steps, sim_s = runs[0][1], runs[0][2]

    def split(compiled):
        acc = {k: 0.0 for k in ("pd_loop_block",) + KERNELS}
        targets = [(kernels, k) for k in KERNELS] + [(pd_loop, "pd_loop_block")]
        originals = [(mod, k, getattr(mod, k)) for mod, k in targets]

        def wrapped(name, f):
            def g(*a):
                c0 = time.process_time()
                r = f(*a)
                acc[name] += time.process_time() - c0
                return r
            return g

        for mod, k, f in originals:
            setattr(mod, k, wrapped(k, f))
        try:
            split_cpu = run(compiled)[0]
        finally:
            for mod, k, f in originals:
                setattr(mod, k, f)
        return {"cpu_s": split_cpu,
                **{f"{k}_ms_per_step": v / steps * 1e3 for k, v in acc.items()},
                "python_ms_per_step": (split_cpu - sum(acc.values())) / steps * 1e3}

    pp = statistics.median(per_period)
    res = {"machine": platform.node(), "python": platform.python_version(),
           "load_avg_1min": os.getloadavg()[0], "model": "paper_manipulator", "rate_hz": 500.0,
           "steps": steps, "simulated_s": sim_s, "cpu_s": [r[0] for r in runs],
           "cpu_s_median": cpu, "ms_per_step": cpu / steps * 1e3,
           "real_time_factor_cpu": sim_s / cpu, "target_real_time_factor": 15.0,
           "split": split(True),
           "per_period_cpu_s": per_period, "per_period_ms_per_step": pp / steps * 1e3,
           "per_period_real_time_factor_cpu": sim_s / pp,
           "per_period_split": split(False)}
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "loop.json"
    path.write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
