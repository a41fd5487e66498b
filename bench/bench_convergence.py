#!/usr/bin/env python3
"""Mesh and step convergence of the two standard benchmarks (issue 12), written to
bench/out/convergence.json and printed as the tables of docs/benchmarks.md.

For ``spin_up_beam`` (20 s, the spin-up drive) and ``two_link_flexible`` (2 s, cycloidal
joints), meshed with 1, 2, 4, 8 and 16 cubic Hermite beam elements (per link), the peak
transverse deflection (largest |component 1| of ``tip_in_hub`` or ``link2_tip``):

* with the compiled Radau at rtol 1e-9 (the time error well below the mesh error), sampled
  at 4001 points (dense output);
* with the fixed-step TR-BDF2 (second order, compiled stages) at the steps 4, 2, 1 and
  0.5 ms (peak over every step).

and the observed order of the mesh convergence, log2 |P(N) - P(2N)| / |P(2N) - P(4N)|,
against 4, the order of the eigenvalue error of a cubic Hermite beam element. The CPU time
(time.process_time) of each run is recorded too (one run each, not a speed benchmark).

Usage: ``.venv/bin/python bench/bench_convergence.py [--quick]`` (``--quick``: element
counts 1 to 8, steps 2 and 1 ms)
"""
import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from flexarm_model import Dynamics
from flexarm_model.modelfile import load_string
from flexarm_model.models import builtin_path
from flexarm_model.outputs import all_outputs, time_series
from flexarm_model.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
#: model -> (simulated time s, output whose component 1 is the transverse deflection,
#:           the element count in the built-in file)
CASES = {"spin_up_beam": (20.0, "tip_in_hub", 8), "two_link_flexible": (2.0, "link2_tip", 4)}


def meshed(name, n):
    """The built-in model ``name`` with ``elements: n`` on every meshed beam."""
    text = Path(builtin_path(name)).read_text()
    n0 = CASES[name][2]
    assert f"elements: {n0}\n" in text
    return load_string(text.replace(f"elements: {n0}\n", f"elements: {n}\n"),
                       source=f"{name} with {n} elements")


def _dynamics(mech):
    pres = {k: d.profile for k, d in mech.drives.items() if d.mode == "motion"}
    dyn = Dynamics(mech, prescribed=pres)
    s0 = np.zeros(2 * mech.n_q)
    dyn.fix_prescribed(0.0, s0)
    return dyn, s0


def peak(mech, q, out):
    """Largest |transverse deflection| (component 1 of output ``out``) along ``q``."""
    v, _ = time_series(mech, q, {out: all_outputs(mech)[out]})
    return float(np.abs(v[out][:, 1]).max())


def peak_radau(mech, t_end, out, rtol=1e-9, samples=4001):
    """Peak deflection with the compiled Radau; returns (peak, cpu s, right-hand sides)."""
    dyn, s0 = _dynamics(mech)
    n = mech.n_q
    atol = np.concatenate((np.full(n, rtol * 1e-3), np.full(n, rtol * 6e-2)))
    c0 = time.process_time()
    r = simulate(dyn, t_end, s0, rtol=rtol, atol=atol,
                 t_eval=np.linspace(0.0, t_end, samples), newton_tol=0.1)
    cpu = time.process_time() - c0
    if not r.success:
        raise RuntimeError(f"{mech.name}: Radau failed at t = {r.t[-1]}: {r.message}")
    return peak(mech, r.q, out), cpu, int(r.nfev)


def peak_trbdf2(mech, t_end, out, dt):
    """Peak deflection with the fixed-step TR-BDF2 at step ``dt`` (every step sampled)."""
    dyn, y = _dynamics(mech)
    n = mech.n_q
    steps = int(round(t_end / dt))
    Q = np.empty((steps + 1, n))
    Q[0] = y[:n]
    c0 = time.process_time()
    for k in range(steps):
        y = dyn.step(y, None, dt, t=k * dt)
        Q[k + 1] = y[:n]
    return peak(mech, Q, out), time.process_time() - c0


def observed_orders(peaks):
    """log2 |P(N) - P(2N)| / |P(2N) - P(4N)| for each N with 2N and 4N in ``peaks``."""
    out = {}
    for n in sorted(peaks):
        if 2 * n in peaks and 4 * n in peaks:
            a, b = abs(peaks[n] - peaks[2 * n]), abs(peaks[2 * n] - peaks[4 * n])
            out[n] = math.log2(a / b) if a > 0 and b > 0 else float("nan")
    return out


def table(name, case):
    """The markdown table of one case (element counts x integrators)."""
    steps = case["trbdf2_steps_s"]
    head = ("| elements | n_q | Radau rtol 1e-9 (m) | "
            + " | ".join(f"TR-BDF2 {1e3 * dt:g} ms (m)" for dt in steps) + " |")
    lines = [f"{name}: peak |transverse deflection| of {case['output']} over "
             f"{case['t_end']:g} s", "", head, "|" + "---|" * (3 + len(steps))]
    for row in case["rows"]:
        cells = [f"{row['elements']}", f"{row['n_q']}", f"{row['radau_peak']:.6e}"]
        cells += [f"{p:.6e}" for p in row["trbdf2_peaks"]]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("observed mesh order (Radau): " + ", ".join(
        f"N = {n}: {p:.2f}" for n, p in case["observed_order"].items())
        + f" (expected {case['expected_order']})")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="element counts 1-8, steps 2, 1 ms")
    args = ap.parse_args()
    counts = (1, 2, 4, 8) if args.quick else (1, 2, 4, 8, 16)
    steps = (2e-3, 1e-3) if args.quick else (4e-3, 2e-3, 1e-3, 5e-4)
    results = {"machine": platform.node(), "python": platform.python_version(), "cases": {}}
    for name, (t_end, out, _) in CASES.items():
        peak_radau(meshed(name, 1), 1e-3 * t_end, out)     # warm-up: load the kernels
        rows = []
        for n in counts:
            mech = meshed(name, n)
            p, cpu, nfev = peak_radau(mech, t_end, out)
            tr = [peak_trbdf2(mech, t_end, out, dt) for dt in steps]
            rows.append({"elements": n, "n_q": mech.n_q, "radau_peak": p, "radau_cpu_s": cpu,
                         "radau_nfev": nfev, "trbdf2_peaks": [t[0] for t in tr],
                         "trbdf2_cpu_s": [t[1] for t in tr]})
            print(f"{name} N={n}: Radau {p:.8e} ({cpu:.2f} s) TR-BDF2 "
                  + " ".join(f"{t[0]:.8e}" for t in tr), flush=True)
        case = {"t_end": t_end, "output": out, "trbdf2_steps_s": list(steps), "rows": rows,
                "expected_order": 4,
                "observed_order": observed_orders({r["elements"]: r["radau_peak"]
                                                   for r in rows})}
        results["cases"][name] = case
        print(table(name, case) + "\n", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / ("convergence_quick.json" if args.quick else "convergence.json")
    path.write_text(json.dumps(results, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
