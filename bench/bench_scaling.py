#!/usr/bin/env python3
"""Cost against the size of the model (issue 13), written to bench/out/scaling.json.

The clamped planar cantilever of issue 13 (L = 1 m, EI = 100 N m^2, EA = 1e7 N, rhoA = 1 kg/m,
meshed into N beam elements with ``elements: N``), for N = 4 ... 256:

1. CPU cost of one right-hand side (``Dynamics.rhs``: KIN + eq. 13 + the accelerations)
   under gravity at random small states, dense and banded structure (the dense one up to
   ``--dense-max``), medians of timed batches after a warm-up, the batches of all sizes
   interleaved (a slow spell of a shared host falls on all of them);
2. CPU cost per implicit step: the released cantilever (static deflection under a tip
   force Fy = -1 N, no gravity, no damping, the load removed at t = 0), 1 s simulated by
   the compiled Radau with the structure Dynamics chooses (``auto``) and with the dense one
   (up to ``--dense-released-max``), CPU time / steps (after a warm-up run, the runs of
   all sizes interleaved round by round), its right-hand sides, Jacobians and LU
   factorizations, and the tip deflection at t = 0.5 and 1 s against the Euler-Bernoulli
   modal reference of the issue (30 modes): v(0.5) = -8.897648e-4 m, v(1) = 2.588827e-3 m;
   the banded runs with the positions error norm (``--error-norm``, default rtol 2e-4,
   atol 2.5e-7 m: the loosest of the tolerances tried whose tip error keeps a fifth of the
   1e-5 m rule in hand, docs/benchmarks.md), the dense ones (small N) with the state norm
   at rtol 1e-3; the median of 7 runs of each size, the sizes interleaved round by round;
3. CPU cost per fixed TR-BDF2 step (``Dynamics.step``, h = 1 ms, the default Newton
   tolerances) of the released cantilever for N = 16, 64, 256, with the structure Dynamics
   chooses (``auto``: the banded Newton matrix from N = 8 on) and the dense one (up to
   ``--dense-trbdf2-max``): medians of batches of steps after a warm-up, Jacobians
   included, with the right-hand sides and Jacobians per step (``--trbdf2-only``: this
   part alone, to bench/out/scaling_trbdf2.json);
4. the ratios cost(64) / cost(16) (target at most 4: linear in N) and the targets of the
   released cantilever (0.15 s CPU at N = 64, 0.6 s at N = 256, tip within 1e-5 m).

Usage: ``.venv/bin/python bench/bench_scaling.py [--quick]`` (repo root, scripts/env.sh sourced).
"""
import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
REF = {0.5: -8.897648e-4, 1.0: 2.588827e-3}


def cantilever(n, gravity=True):
    """The built-in cantilever_release (L = 1 m, EI = 100 N m^2, EA = 1e7 N, rhoA = 1 kg/m;
    its tip force Fy = -1 N acts in STATIC only) meshed into n elements, under gravity or not."""
    from flexarm_model.models import load_model
    return load_model("cantilever_release", overrides={
        "elements.beam.elements": n, "gravity": [0.0, -9.81] if gravity else [0.0, 0.0]})


def rhs_timer(n, structure):
    """A batch timer of the right-hand side of the cantilever with n elements under gravity
    (random small states, after a warm-up): a function returning the CPU time of one call
    in us, averaged over a batch."""
    from flexarm_model import Dynamics
    M = cantilever(n)
    dyn = Dynamics(M, structure=structure)
    rng = np.random.default_rng(0)
    ys = [np.concatenate((1e-5 * rng.standard_normal(M.n_q), 1e-3 * rng.standard_normal(M.n_q)))
          for _ in range(8)]
    dyn.rhs(0.0, ys[0])
    k = max(5, int(4000 / n))

    def batch():
        t0 = time.process_time()
        for i in range(k):
            dyn.rhs(0.0, ys[i % 8])
        return (time.process_time() - t0) / k * 1e6
    return batch


def rhs_costs_us(cases, repeats=7):
    """Median CPU us per right-hand side of each (n, structure) case, the batches of all
    cases interleaved round by round: a slow spell of a shared host falls on every case
    alike, so the ratios between the sizes (the linear-cost target) are measured at the
    same conditions."""
    timers = {c: rhs_timer(*c) for c in cases}
    ts = {c: [] for c in cases}
    for _ in range(repeats):
        for c in cases:
            ts[c].append(timers[c]())
    return {c: float(np.median(v)) for c, v in ts.items()}


def static_deflection(n):
    """q of the static equilibrium under the released tip force (STATIC, no gravity)."""
    from flexarm_model.statics import static_equilibrium
    return static_equilibrium(cantilever(n, gravity=False)).q


def released(n, structure, rtol, atol, repeats=3, error_norm="positions", newton_tol=None):
    """The released cantilever: CPU per 1 s simulated and per step, tip errors.

    ``newton_tol``: kappa of the Newton stopping rule (None: the integrator's default,
    min(0.03, sqrt(rtol)), 0.014 at rtol 2e-4).

    ``error_norm="positions"`` (banded structure only): atol in m on the node displacements;
    "state": atol / N on the bending coordinates, 100 atol / N on their rates, 1e-3 and 1 on
    the elongations and their rates (the tolerances before the positions norm)."""
    from flexarm_model import Dynamics
    from flexarm_model.simulation import simulate
    M = cantilever(n, gravity=False)
    y0 = np.concatenate((static_deflection(n), np.zeros(M.n_q)))
    tip = M.nodes["tip"].index[1]
    if error_norm == "state":
        el = np.array(["elongation" in s for s in M.q_names])
        atol = np.r_[np.where(el, 1e-3, atol / n), np.where(el, 1.0, 100 * atol / n)]
    cpu = []
    for _ in range(repeats):
        dyn = Dynamics(M, structure=structure)
        if dyn.banded is None and error_norm == "positions":
            return None
        t0 = time.process_time()
        res = simulate(dyn, 1.0, y0, rtol=rtol, atol=atol, t_eval=[0.0, 0.5, 1.0],
                       error_norm=error_norm, newton_tol=newton_tol)
        cpu.append(time.process_time() - t0)
    v = [float(dyn.kin.solve(res.q[k].copy(), positions_only=True).x[tip]) for k in range(3)]
    err = max(abs(v[1] - REF[0.5]), abs(v[2] - REF[1.0]))
    s = res.stats
    c = float(np.median(cpu))
    return {"N": n, "structure": "banded" if dyn.banded is not None else "dense",
            "cpu_s": c, "cpu_s_runs": cpu, "n_steps": s["n_steps"], "nfev": int(res.nfev),
            "njev": s["njev"], "nlu": s["nlu"], "cpu_per_step_us": c / s["n_steps"] * 1e6,
            "tip_v0": v[0], "tip_v05": v[1], "tip_v1": v[2], "tip_error_m": err,
            "integrator": s.get("integrator"), "error_norm": error_norm,
            "newton_tol": newton_tol, "n_newton": s["n_newton"],
            "success": bool(res.success)}


def trbdf2_cost(n, structure, steps=40, repeats=3, h=1e-3):
    """The released cantilever on the fixed-step TR-BDF2: CPU per step (median of batches
    of ``steps`` after a warm-up of 5), right-hand sides and Jacobians per step."""
    from flexarm_model import Dynamics
    M = cantilever(n, gravity=False)
    dyn = Dynamics(M, structure=structure)
    stepper = dyn._stepper("trbdf2")
    y = np.concatenate((static_deflection(n), np.zeros(M.n_q)))
    k = 0
    for _ in range(5):
        y = dyn.step(y, None, h, t=k * h)
        k += 1
    per, rhs0, jac0 = [], stepper.n_rhs, stepper.n_jacobians
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(steps):
            y = dyn.step(y, None, h, t=k * h)
            k += 1
        per.append((time.process_time() - t0) / steps * 1e6)
    m = steps * repeats
    return {"N": n, "n_q": M.n_q, "newton_structure": stepper.newton_structure,
            "cpu_per_step_us": float(np.median(per)), "cpu_per_step_us_batches": per,
            "rhs_per_step": (stepper.n_rhs - rhs0) / m,
            "jacobians_per_step": (stepper.n_jacobians - jac0) / m}


def trbdf2_section(out, dense_max, quick):
    out["trbdf2"] = {"auto": {}, "dense": {}}
    for n in (16, 64, 256):
        for st in ("auto", "dense"):
            if st == "dense" and n > dense_max:
                continue
            r = trbdf2_cost(n, st, repeats=1 if quick else 3)
            out["trbdf2"][st][n] = r
            print(f"N={n} TR-BDF2 {st}: {r['newton_structure']} Newton matrix, "
                  f"{r['cpu_per_step_us']:.0f} us/step, {r['rhs_per_step']:.2f} rhs/step, "
                  f"{r['jacobians_per_step']:.3f} Jacobians/step", flush=True)
    a, d = out["trbdf2"]["auto"], out["trbdf2"]["dense"]
    out["trbdf2"]["dense_over_auto"] = {n: d[n]["cpu_per_step_us"] / a[n]["cpu_per_step_us"]
                                        for n in d if n in a}
    if 16 in a and 64 in a:
        out["trbdf2"]["auto_64_over_16"] = a[64]["cpu_per_step_us"] / a[16]["cpu_per_step_us"]


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N up to 64, fewer repeats")
    ap.add_argument("--dense-max", type=int, default=64,
                    help="largest N of the dense right-hand side timings")
    ap.add_argument("--dense-released-max", type=int, default=16,
                    help="largest N of the dense released-cantilever simulations")
    ap.add_argument("--rtol", type=float, default=2e-4)
    ap.add_argument("--atol", type=float, default=2.5e-7,
                    help="absolute tolerance of the released cantilever: with the positions "
                         "norm in m on the node displacements (2.5e-7: tip error 7.7e-6 m at "
                         "N = 64 against the 1e-5 m rule; 2e-7: 6.3e-6 m, 9 %% more steps); "
                         "with --error-norm state c / N on the bending coordinates, 100 c / N on "
                         "their rates, 1e-3 and 1 on the elongations and their rates "
                         "(before: --rtol 1e-3 --atol 1e-6)")
    ap.add_argument("--error-norm", choices=("positions", "state"), default="positions",
                    help="the compiled Radau's error norm for the released cantilever "
                         "(positions: banded structure only; the dense runs use state)")
    ap.add_argument("--newton-tol", type=float, default=0.1,
                    help="kappa of the compiled Radau's Newton stopping rule for the released "
                         "cantilever with the positions norm (the estimated remaining iteration "
                         "error at most kappa times the tolerance: 12-14 %% fewer right-hand "
                         "sides than the default, the same tip error against the modal "
                         "reference, docs/benchmarks.md); 0: the integrator's default "
                         "min(0.03, sqrt(rtol)) = 0.014")
    ap.add_argument("--dense-trbdf2-max", type=int, default=64,
                    help="largest N of the dense TR-BDF2 timings (its Jacobian costs 2 n_q "
                         "right-hand sides)")
    ap.add_argument("--trbdf2-only", action="store_true",
                    help="only the TR-BDF2 per-step costs, to bench/out/scaling_trbdf2.json")
    a = ap.parse_args()
    if a.trbdf2_only:
        out = {"machine": platform.node(), "python": sys.version.split()[0],
               "cpu_count": os.cpu_count()}
        trbdf2_section(out, a.dense_trbdf2_max, a.quick)
        OUT.mkdir(parents=True, exist_ok=True)
        path = OUT / "scaling_trbdf2.json"
        path.write_text(json.dumps(out, indent=2, default=float))
        print(f"wrote {path}")
        return
    Ns = [4, 8, 16, 32, 64] if a.quick else [4, 8, 16, 32, 64, 128, 256]
    out = {"machine": platform.node(), "python": sys.version.split()[0],
           "cpu_count": os.cpu_count(), "Ns": Ns, "rtol": a.rtol, "atol": a.atol,
           "error_norm": a.error_norm, "newton_tol": a.newton_tol,
           "rhs_us": {"banded": {}, "dense": {}, "auto": {}}, "released": {"auto": {}, "dense": {}}}
    cases = [(n, st) for n in Ns for st in ("banded", "dense", "auto")
             if not (st == "dense" and n > a.dense_max)]
    for (n, st), us in rhs_costs_us(cases, repeats=3 if a.quick else 7).items():
        out["rhs_us"][st][n] = us
    for n in Ns:
        print(f"N={n}: rhs {out['rhs_us']['banded'][n]:.1f} us banded, "
              f"{out['rhs_us']['dense'].get(n, float('nan')):.1f} us dense, "
              f"{out['rhs_us']['auto'][n]:.1f} us auto", flush=True)

    def released_case(n, st):
        if st == "dense":   # the dense path has the state norm only (tolerances as before)
            return released(n, st, 1e-3, 1e-6, repeats=1, error_norm="state")
        r = released(n, st, a.rtol, a.atol, repeats=1, error_norm=a.error_norm,
                     newton_tol=(a.newton_tol or None) if a.error_norm == "positions"
                     else None)
        if r is None:   # auto chose the dense path (small N)
            r = released(n, st, 1e-3, 1e-6, repeats=1, error_norm="state")
        return r

    # the runs of all sizes interleaved round by round (as the right-hand sides): the ratio
    # of the per-step costs is measured under the same host conditions
    cases = [(n, st) for n in Ns for st in ("auto", "dense")
             if not (st == "dense" and n > a.dense_released_max)]
    for n, st in cases:   # warm-up (the first banded run loads its kernels)
        if not (st == "dense" and n >= 16):
            released_case(n, st)
    for rnd in range(1 if a.quick else 7):
        for n, st in cases:
            r = released_case(n, st)
            if rnd == 0:
                out["released"][st][n] = r
            else:
                out["released"][st][n]["cpu_s_runs"] += r["cpu_s_runs"]
    for n, st in cases:
        r = out["released"][st][n]
        r["cpu_s"] = float(np.median(r["cpu_s_runs"]))
        r["cpu_s_min"] = float(min(r["cpu_s_runs"]))   # a slow spell of the host inflates the median
        r["cpu_per_step_us"] = r["cpu_s"] / r["n_steps"] * 1e6
        print(f"N={n} {st}: {r['structure']} ({r['error_norm']} norm) {r['cpu_s']:.3f} s CPU, "
              f"{r['n_steps']} steps, "
              f"{r['cpu_per_step_us']:.0f} us/step, tip errors "
              f"{r['tip_v05'] - REF[0.5]:.2e}, {r['tip_v1'] - REF[1.0]:.2e} m",
              flush=True)
    trbdf2_section(out, a.dense_trbdf2_max, a.quick)
    ratios = {}
    for key, d in (("rhs_banded", out["rhs_us"]["banded"]), ("rhs_auto", out["rhs_us"]["auto"]),
                   ("step_auto", {n: r["cpu_per_step_us"] for n, r in out["released"]["auto"].items()}),
                   ("released_cpu_auto", {n: r["cpu_s"] for n, r in out["released"]["auto"].items()})):
        if 16 in d and 64 in d:
            ratios[key + "_64_over_16"] = d[64] / d[16]
    out["ratios"] = ratios
    rel = out["released"]["auto"]
    out["targets"] = {
        "rhs_64_over_16_at_most_4": ratios.get("rhs_auto_64_over_16", np.inf) <= 4,
        "step_64_over_16_at_most_4": ratios.get("step_auto_64_over_16", np.inf) <= 4,
        "released_N64_cpu_at_most_0.15_s": 64 in rel and rel[64]["cpu_s"] <= 0.15,
        "released_N256_cpu_at_most_0.6_s": 256 in rel and rel[256]["cpu_s"] <= 0.6,
        "released_tip_within_1e-5_m": all(r["tip_error_m"] <= 1e-5 for n, r in rel.items() if n >= 64),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "scaling.json"
    path.write_text(json.dumps(out, indent=2, default=float))
    print(json.dumps({"ratios": ratios, "targets": out["targets"]}, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
