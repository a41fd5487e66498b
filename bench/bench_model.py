#!/usr/bin/env python3
"""Benchmarks of the flexarm_model core (issue 2), written to bench/out/model.json.

1. Cost of one equation-of-motion evaluation (eq. 13: KIN + Mbar, h + the
   accelerations) of ``paper_manipulator``, compiled and reference backends:
   medians over repeated timed batches, CPU time of this process.
2. Real-time factor of ``flexarm simulate paper_manipulator --from-rigid
   --t-end 2`` (the command itself, run as a subprocess with its own timing of
   the integration, after its warm-up that loads the numba kernels; with the
   integrator it used and its step counts), and its tip error against a tight-tolerance reference
   (Radau, rtol 1e-10, atol 1e-12) at the same 201 samples. Target (issue 2):
   at least 10x faster than real time, tip error below 1e-6 m.
3. Cold compile of the numba kernels: a fresh process on an empty shared cache
   (``XDG_CACHE_HOME`` pointed at a new temporary directory) runs
   flexarm_model.warmup.load_kernels (what every node does first: the TR-BDF2 path)
   and one eq. 13 evaluation of ``paper_manipulator``; CPU time of the child (user +
   system, resource.getrusage) and wall time. ``--compile-reps N`` repeats it (median).
   Each run's ``profile`` (bench/compile_events.py): the CPU time inside numba's
   compiles, the signatures compiled and the largest contributors.

Usage: ``.venv/bin/python bench/bench_model.py [--quick] [--compile-reps N] [--only
eom|compile]`` (from the repo root; BLAS is limited to one thread at start, as the
programs do).
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"


def median_batch_us(f, n=200, repeats=7):
    f()
    ts = []
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(n):
            f()
        ts.append((time.process_time() - t0) / n * 1e6)
    return float(np.median(ts)), [float(t) for t in ts]


COLD = ("import json, sys; sys.path.insert(0, sys.argv[1]); import compile_events; "
        "compile_events.install(); "
        "from flexarm_model.warmup import load_kernels; load_kernels(); "
        "import numpy as np; from flexarm_model import Dynamics; "
        "from flexarm_model.models import load_model; M = load_model('paper_manipulator'); "
        "Dynamics(M).rhs(0.0, np.zeros(2 * M.n_q)); "
        "print(json.dumps(compile_events.summary()))")


def bench_compile(reps):
    """Cold compile of the kernels: CPU and wall time of a fresh process on an empty cache."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    runs = []
    for _ in range(reps):
        with tempfile.TemporaryDirectory(prefix="flexarm-cold-") as cache:
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            w0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", COLD, str(ROOT / "bench")],
                               env=dict(env, XDG_CACHE_HOME=cache),
                               capture_output=True, text=True)
            wall = time.perf_counter() - w0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if p.returncode != 0:
                raise SystemExit(f"bench_model: the cold compile failed: {p.stderr.strip()[-500:]}")
            runs.append({"cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                         "wall_s": wall,
                         "profile": json.loads(p.stdout.strip().splitlines()[-1])})
    return {"runs": runs, "cpu_s_median": float(np.median([r["cpu_s"] for r in runs])),
            "wall_s_median": float(np.median([r["wall_s"] for r in runs])),
            "numba_compile_cpu_s_median": float(np.median(
                [r["profile"]["total_cpu_s"] for r in runs])),
            "load_avg_after": os.getloadavg()}


def bench_eom():
    from flexarm_model import Dynamics
    from flexarm_model.models import load_model
    M = load_model("paper_manipulator")
    rng = np.random.default_rng(0)
    out = {"model": "paper_manipulator", "n_x": M.n_x, "n_q": M.n_q,
           "n_elements": len(M.elements)}
    for backend in ("compiled", "python"):
        dyn = Dynamics(M, backend=backend)
        states = [np.concatenate((1e-4 * rng.standard_normal(M.n_q), 1e-2 * rng.standard_normal(M.n_q)))
                  for _ in range(50)]
        it = iter(states * 1000)
        med, all_ = median_batch_us(lambda: dyn.rhs(0.0, next(it)), n=50 if backend == "python" else 200)
        out[f"rhs_us_{backend}"] = med
        out[f"rhs_us_{backend}_batches"] = all_
    out["speedup_compiled_vs_python"] = out["rhs_us_python"] / out["rhs_us_compiled"]
    return out


def run_cli(args):
    env = dict(os.environ)
    exe = ROOT / ".venv" / "bin" / "flexarm"
    cmd = [str(exe)] + args + ["--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout)


def bench_simulate(quick):
    from flexarm_model import Dynamics, Kinematics, simulate
    from flexarm_model.models import load_model
    M = load_model("paper_manipulator")
    t_end = 2.0
    samples = 201
    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for extra in ([], ["--rtol", "1e-4", "--atol", "1e-7"]):
            reps = []
            for r in range(1 if quick else 3):
                f = Path(tmp) / f"run{len(runs)}_{r}.npz"
                res = run_cli(["simulate", "paper_manipulator", "--from-rigid", "--t-end", str(t_end),
                               "--samples", str(samples), "--out", str(f)] + extra)
                reps.append((res, np.load(f)))
            runs.append((extra, reps))
    # tight reference of the same problem (actuators locked at 0, from rigid)
    presc = {n: (lambda t: (0.0, 0.0, 0.0)) for n in M.input_names}
    t_eval = np.linspace(0.0, t_end, samples)
    t0 = time.process_time()
    ref = simulate(Dynamics(M, prescribed=presc), t_end, np.zeros(2 * M.n_q), method="Radau",
                   rtol=1e-10, atol=1e-12, t_eval=t_eval)
    ref_cpu = time.process_time() - t0
    kin = Kinematics(M)
    tip_ref = np.array([M.output_position(kin.solve(q, second=False).x, "tip") for q in ref.q])
    out = {"t_end_s": t_end, "reference": {"method": "Radau", "rtol": 1e-10, "atol": 1e-12,
                                           "nfev": int(ref.nfev), "cpu_s": ref_cpu}, "runs": []}
    for extra, reps in runs:
        rtf = [r[0]["real_time_factor"] for r in reps]
        errs = [float(np.abs(r[1]["output_tip"] - tip_ref).max()) for r in reps]
        out["runs"].append({
            "command": "flexarm simulate paper_manipulator --from-rigid --t-end 2 " + " ".join(extra),
            "rtol": reps[0][0]["rtol"], "atol": reps[0][0]["atol"],
            "atol_rate": reps[0][0].get("atol_rate"), "nfev": reps[0][0]["nfev"],
            "integrator": reps[0][0].get("integrator"),
            "solver_stats": reps[0][0].get("solver_stats"),
            "warmup_s": [r[0].get("warmup_s") for r in reps],
            "wall_s": [r[0]["wall_time_s"] for r in reps],
            "real_time_factor_median": float(np.median(rtf)),
            "cpu_s": [r[0]["cpu_time_s"] for r in reps],
            "real_time_factor_cpu_median": float(np.median([t_end / r[0]["cpu_time_s"]
                                                            for r in reps])),
            "max_tip_error_m": max(errs),
            "max_tip_deflection_m": reps[0][0]["max_tip_deflection"],
            "target_real_time_factor": 10.0, "target_tip_error_m": 1e-6,
        })
    return out


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one repetition of the CLI runs")
    ap.add_argument("--compile-reps", type=int, default=1,
                    help="cold compiles to make (each 1-3 min; 0 skips them)")
    ap.add_argument("--only", choices=("eom", "compile"),
                    help="run only the eq. 13 evaluation or only the cold compile")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    result = {"machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                          "cpus": os.cpu_count(), "load_avg": os.getloadavg()}}
    if args.compile_reps > 0 and args.only in (None, "compile"):
        result["compile"] = bench_compile(args.compile_reps)
    if args.only in (None, "eom"):
        result["eom"] = bench_eom()
    if args.only is None:
        result["simulate"] = bench_simulate(args.quick)
    path = OUT / ("model.json" if args.only is None else f"model_{args.only}.json")
    path.write_text(json.dumps(result, indent=2))
    if "compile" in result:
        c = result["compile"]
        print(f"cold compile of the kernels (empty cache): CPU {c['cpu_s_median']:.1f} s, "
              f"wall {c['wall_s_median']:.1f} s (median of {len(c['runs'])}; "
              f"{c['numba_compile_cpu_s_median']:.1f} s CPU in numba's compiles)")
        for r in c["runs"][0]["profile"]["per_function_largest"][:6]:
            print(f"  {r['own_cpu_s']:6.2f} s  {r['function']}")
    if "eom" in result:
        e = result["eom"]
        print(f"eq. 13 evaluation (rhs), paper_manipulator: compiled {e['rhs_us_compiled']:.0f} us, "
              f"reference {e['rhs_us_python']:.0f} us (x{e['speedup_compiled_vs_python']:.1f})")
    for r in result.get("simulate", {}).get("runs", []):
        print(f"{r['command']}: real-time factor {r['real_time_factor_median']:.2f} "
              f"(over CPU time {r['real_time_factor_cpu_median']:.2f}) "
              f"(target 10), {r['integrator']}, nfev {r['nfev']}, "
              f"max tip error {r['max_tip_error_m']:.2e} m (target 1e-6)")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
