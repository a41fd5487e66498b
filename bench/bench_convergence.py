#!/usr/bin/env python3
"""Mesh and step convergence of the two standard benchmarks (issue 12), written to
bench/out/convergence.json and printed as the tables of docs/benchmarks.md.

For ``spin_up_beam`` (20 s, the spin-up drive) and ``two_link_flexible`` (2 s, cycloidal
joints), meshed with 1 to 32 (spin-up) or 1 to 16 (two-link) cubic Hermite beam elements
(per link), the peak transverse deflection (largest |component 1| of ``tip_in_hub`` or
``link2_tip``):

* with the compiled Radau at rtol 1e-9 (the time error well below the mesh error), sampled
  at 4001 points (dense output) and the peak refined by the parabola through the largest
  sample and its neighbours (:func:`peak`; the raw sample maximum is off by up to 1e-6 m on
  the two-link arm, 2 % of its change from 4 to 8 elements);
* with the fixed-step TR-BDF2 (second order, compiled stages) at the steps 4, 2, 1 and
  0.5 ms (peak over every step, refined the same way; up to 16 elements);
* the linear regime of the spin-up: the same beam and drive at Omega = 0.06 rad/s (the
  deflection 100 times smaller, the centrifugal stiffening, proportional to Omega^2, 10^4
  times smaller): the mesh convergence of the bending alone;

and the observed order of the mesh convergence, log2 |P(N) - P(2N)| / |P(2N) - P(4N)|, and
the fit P(N) = P_inf + a/N^4 + b/N^2 through the three finest meshes with its prediction of
the next coarser one (docs/benchmarks.md explains the two terms). The CPU time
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
#: the spin-up's hub rate in its linear regime (rad/s; the built-in drive has 6)
LINEAR_OMEGA = 0.06


def meshed(name, n, omega=None):
    """The built-in model ``name`` with ``elements: n`` on every meshed beam (and, for
    ``spin_up_beam``, the final hub rate ``omega`` rad/s instead of 6)."""
    text = Path(builtin_path(name)).read_text()
    n0 = CASES[name][2]
    assert f"elements: {n0}\n" in text
    text = text.replace(f"elements: {n0}\n", f"elements: {n}\n")
    if omega is not None:
        assert name == "spin_up_beam" and "omega: 6.0," in text
        text = text.replace("omega: 6.0,", f"omega: {float(omega)!r},")
    return load_string(text, source=f"{name} with {n} elements")


def _dynamics(mech):
    pres = {k: d.profile for k, d in mech.drives.items() if d.mode == "motion"}
    dyn = Dynamics(mech, prescribed=pres)
    s0 = np.zeros(2 * mech.n_q)
    dyn.fix_prescribed(0.0, s0)
    return dyn, s0


def peak(mech, q, out):
    """Largest |transverse deflection| (component 1 of output ``out``) along ``q`` (rows
    at equally spaced times), refined by the parabola through the largest sample and its
    two neighbours: the sampling error falls from O(dt^2) to O(dt^3)."""
    v, _ = time_series(mech, q, {out: all_outputs(mech)[out]})
    w = np.abs(v[out][:, 1])
    k = int(np.argmax(w))
    if 0 < k < len(w) - 1:
        a, b, c = w[k - 1], w[k], w[k + 1]
        curv = a - 2.0 * b + c
        if curv < 0.0:
            return float(b - (c - a) ** 2 / (8.0 * curv))
    return float(w[k])


def peak_radau(mech, t_end, out, rtol=1e-9, samples=4001, scale=1.0):
    """Peak deflection with the compiled Radau; returns (peak, cpu s, right-hand sides).
    ``scale``: the size of the motion relative to the built-in drive (atol scales with it)."""
    dyn, s0 = _dynamics(mech)
    n = mech.n_q
    atol = scale * np.concatenate((np.full(n, rtol * 1e-3), np.full(n, rtol * 6e-2)))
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


def two_term_fit(peaks):
    """P(N) = P_inf + a/N^4 + b/N^2 through the three finest meshes of ``peaks`` (the
    bending error of the cubic Hermite element and the error of one axial force per
    element, docs/benchmarks.md), and its prediction of the next coarser mesh.

    Returns dict with p_inf, a, b (m), the coarser N, its predicted and computed peak."""
    ns = sorted(peaks)
    fine = ns[-3:]
    A = np.array([[1.0, n ** -4.0, n ** -2.0] for n in fine])
    p_inf, a, b = np.linalg.solve(A, [peaks[n] for n in fine])
    out = {"from": fine, "p_inf": float(p_inf), "a": float(a), "b": float(b)}
    if len(ns) > 3:
        m = ns[-4]
        out.update(check_n=m, predicted=float(p_inf + a * m ** -4.0 + b * m ** -2.0),
                   computed=peaks[m])
    return out


def table(name, case):
    """The markdown table of one case (element counts x integrators)."""
    steps = case["trbdf2_steps_s"]
    cols = (["elements", "n_q", "Radau rtol 1e-9 (m)", "change from N/2 (m)"]
            + [f"TR-BDF2 {1e3 * dt:g} ms (m)" for dt in steps])
    head = "| " + " | ".join(cols) + " |"
    lines = [f"{case['title']}: peak |transverse deflection| of {case['output']} over "
             f"{case['t_end']:g} s", "", head, "|" + "---|" * (4 + len(steps))]
    prev = None
    for row in case["rows"]:
        cells = [f"{row['elements']}", f"{row['n_q']}", f"{row['radau_peak']:.9e}",
                 "" if prev is None else f"{row['radau_peak'] - prev:+.3e}"]
        prev = row["radau_peak"]
        tr = row["trbdf2_peaks"]
        cells += [f"{p:.9e}" for p in tr] if tr else ["-"] * len(steps)
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("observed mesh order (Radau), from N, 2N, 4N elements: " + ", ".join(
        f"N = {n}: {p:.2f}" for n, p in case["observed_order"].items()))
    f = case["fit"]
    line = (f"fit P_inf + a/N^4 + b/N^2 through N = {', '.join(map(str, f['from']))}: "
            f"P_inf = {f['p_inf']:.9e} m, a = {f['a']:.4g} m, b = {f['b']:.4g} m")
    if "check_n" in f:
        line += (f"; predicts N = {f['check_n']}: {f['predicted']:.9e} m "
                 f"(computed {f['computed']:.9e} m)")
    lines.append(line)
    return "\n".join(lines)


def run_case(title, name, counts, steps, omega=None, max_trbdf2=16):
    t_end, out, _ = CASES[name]
    scale = 1.0 if omega is None else omega / 6.0
    rows = []
    for n in counts:
        mech = meshed(name, n, omega)
        p, cpu, nfev = peak_radau(mech, t_end, out, scale=scale)
        tr = [peak_trbdf2(mech, t_end, out, dt) for dt in steps] if n <= max_trbdf2 else []
        rows.append({"elements": n, "n_q": mech.n_q, "radau_peak": p, "radau_cpu_s": cpu,
                     "radau_nfev": nfev, "trbdf2_peaks": [t[0] for t in tr],
                     "trbdf2_cpu_s": [t[1] for t in tr]})
        print(f"{title} N={n}: Radau {p:.10e} ({cpu:.2f} s) TR-BDF2 "
              + " ".join(f"{t[0]:.10e}" for t in tr), flush=True)
    peaks = {r["elements"]: r["radau_peak"] for r in rows}
    case = {"title": title, "model": name, "omega": omega, "t_end": t_end, "output": out,
            "trbdf2_steps_s": list(steps), "rows": rows,
            "observed_order": observed_orders(peaks), "fit": two_term_fit(peaks)}
    print(table(title, case) + "\n", flush=True)
    return case


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="element counts 1-8, steps 2, 1 ms")
    args = ap.parse_args()
    steps = (2e-3, 1e-3) if args.quick else (4e-3, 2e-3, 1e-3, 5e-4)
    counts = {"spin_up_beam": (1, 2, 4, 8) if args.quick else (1, 2, 4, 8, 16, 32),
              "two_link_flexible": (1, 2, 4, 8) if args.quick else (1, 2, 4, 8, 16)}
    results = {"machine": platform.node(), "python": platform.python_version(), "cases": {}}
    peak_radau(meshed("spin_up_beam", 1), 1e-2, "tip_in_hub")     # warm-up: load the kernels
    results["cases"]["spin_up_linear"] = run_case(
        f"spin_up_beam at Omega = {LINEAR_OMEGA} rad/s (linear regime)", "spin_up_beam",
        counts["spin_up_beam"][:5], (), omega=LINEAR_OMEGA)
    for name in CASES:
        results["cases"][name] = run_case(name, name, counts[name], steps)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / ("convergence_quick.json" if args.quick else "convergence.json")
    path.write_text(json.dumps(results, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
