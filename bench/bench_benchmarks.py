#!/usr/bin/env python3
"""The standard flexible-multibody benchmarks on the compiled path (issue 12), written to
bench/out/benchmarks.json.

For ``spin_up_beam`` (20 s, 8 elements, the spin-up drive) and ``two_link_flexible`` (2 s,
4 elements per link, cycloidal joints), with their drive profiles evaluated in the compiled
kernels:

* a reference: compiled Radau, rtol 1e-10 (tighter than a 0.1 ms second-order step);
* the fixed-step TR-BDF2 (compiled stages) at 1 ms: its CPU time, right-hand sides and the
  relative error of the peak transverse deflection against the reference;
* the compiled Radau at a ladder of tolerances: the same, and the cheapest setting whose
  peak is within 1e-4 relative of the reference (the accuracy rule of the issue).

CPU time (time.process_time) medians of 3 runs after a warm-up. The peak transverse
deflection is the largest |component 1| of the output ``tip_in_hub`` (spin-up) or
``link2_tip`` (two-link) over 4001 samples (Radau dense output; TR-BDF2 every step).
Targets: spin-up at most 0.5 s CPU, two-link at most 0.1 s CPU.

Usage: ``.venv/bin/python bench/bench_benchmarks.py [--quick]``
"""
import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from flexarm_model import Dynamics
from flexarm_model.models import load_model
from flexarm_model.outputs import all_outputs, time_series
from flexarm_model.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
CASES = {"spin_up_beam": (20.0, "tip_in_hub", 0.5), "two_link_flexible": (2.0, "link2_tip", 0.1)}


def dynamics(mech):
    pres = {n: d.profile for n, d in mech.drives.items() if d.mode == "motion"}
    return Dynamics(mech, prescribed=pres)


def peak(mech, q, out):
    spec = {out: all_outputs(mech)[out]}
    v, _ = time_series(mech, q, spec)
    return float(np.abs(v[out][:, 1]).max())


def radau(mech, t_end, rtol, t_eval):
    n = mech.n_q
    atol = np.concatenate((np.full(n, rtol * 1e-3), np.full(n, rtol * 6e-2)))
    dyn = dynamics(mech)
    s0 = np.zeros(2 * n)
    dyn.fix_prescribed(0.0, s0)
    c0 = time.process_time()
    r = simulate(dyn, t_end, s0, rtol=rtol, atol=atol, t_eval=t_eval, newton_tol=0.1)
    return time.process_time() - c0, r.q, int(r.nfev), r.stats


def trbdf2(mech, t_end, dt):
    dyn = dynamics(mech)
    n = mech.n_q
    y = np.zeros(2 * n)
    dyn.fix_prescribed(0.0, y)
    steps = int(round(t_end / dt))
    Q = np.empty((steps + 1, n))
    Q[0] = y[:n]
    c0 = time.process_time()
    for k in range(steps):
        y = dyn.step(y, None, dt, t=k * dt)
        Q[k + 1] = y[:n]
    cpu = time.process_time() - c0
    return cpu, Q, int(dyn._stepper("trbdf2").n_rhs)


def median_cpu(fn, reps):
    runs = [fn() for _ in range(reps)]
    return statistics.median(r[0] for r in runs), runs[0]


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one repetition, fewer tolerances")
    args = ap.parse_args()
    reps = 1 if args.quick else 3
    ladder = (1e-5, 1e-6) if args.quick else (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7)
    results = {"machine": platform.node(), "python": platform.python_version(), "cases": {}}
    for name, (t_end, out, target) in CASES.items():
        mech = load_model(name)
        t_eval = np.linspace(0.0, t_end, 4001)
        radau(mech, 1e-3 * t_end, 1e-6, None)        # warm-up: load the kernels
        _, q_ref, nf_ref, _ = radau(mech, t_end, 1e-10, t_eval)
        p_ref = peak(mech, q_ref, out)
        case = {"t_end": t_end, "output": out, "n_q": mech.n_q, "target_cpu_s": target,
                "reference": {"integrator": "compiled Radau rtol 1e-10", "peak": p_ref,
                              "nfev": nf_ref}}
        cpu, (_, Q, nrhs) = median_cpu(lambda: trbdf2(mech, t_end, 1e-3), reps)
        case["trbdf2_1ms"] = {"cpu_s": cpu, "nfev": nrhs,
                              "peak_rel_error": abs(peak(mech, Q, out) - p_ref) / p_ref}
        rows = []
        for rtol in ladder:
            cpu, (_, q, nf, st) = median_cpu(lambda: radau(mech, t_end, rtol, t_eval), reps)
            rows.append({"rtol": rtol, "cpu_s": cpu, "nfev": nf, "n_steps": st["n_steps"],
                         "njev": st["njev"],
                         "peak_rel_error": abs(peak(mech, q, out) - p_ref) / p_ref})
        case["radau"] = rows
        ok = [r for r in rows if r["peak_rel_error"] <= 1e-4]
        case["radau_at_rule"] = min(ok, key=lambda r: r["cpu_s"]) if ok else None
        results["cases"][name] = case
        print(json.dumps({name: case}, indent=1))
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "benchmarks.json"
    path.write_text(json.dumps(results, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
