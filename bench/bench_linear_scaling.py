#!/usr/bin/env python3
"""CPU time of ``flexarm modes`` and STATIC against the mesh (issue 13, item 3), written to
bench/out/linear_scaling.json.

The built-in ``cantilever_release`` meshed into N planar beam elements (3 N coordinates):

* ``build``: load and finalize the model (meshing, well-posedness checks);
* ``static``: STATIC under the release load (``flexarm static``; Newton with the analytic
  tangent above LARGE_N_Q coordinates);
* ``modes``: what ``flexarm modes`` computes after loading: the static equilibrium without
  the release load, LINEAR (contracted second-order terms above LARGE_N_Q), the lowest
  modes (12 above LARGE_N_Q, else all) constrained and of the system, controllability;
* ``dense_static``, ``dense_modes`` (N <= --dense-max): the same with the small-model path
  forced (central-difference tangent, the D^2F array, every mode by the dense solvers), the
  path every model took before.

Medians of CPU time (time.process_time, the machine is shared) over --reps runs after one
warm-up run (numba kernels loaded).

Usage: ``.venv/bin/python bench/bench_linear_scaling.py [--sizes 4,8,...] [--reps 3]``
"""
import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from flexarm_model import static_equilibrium
from flexarm_model.linear import LARGE_N_Q, linearize
from flexarm_model.models import load_model

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
LARGE_COUNT = 12


def cpu(fn, reps):
    """Median CPU time (s) of ``fn()`` over ``reps`` runs, and its last result."""
    times, out = [], None
    for _ in range(reps):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def modes(mech, dense):
    """The computation of ``flexarm modes`` on a model without a task."""
    st = static_equilibrium(mech, release_loads=False,
                            tangent="differences" if dense else None)
    lm = linearize(mech, st.q, large=False if dense else None)
    count = None if dense or mech.n_q <= LARGE_N_Q else LARGE_COUNT
    fc, _ = lm.constrained_modes(count=count)
    fs, _ = lm.system_modes(count=count)
    lm.controllability(count=count)
    return fc, fs


def main():
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="4,8,16,32,64,128,256",
                    help="element counts N, comma separated")
    ap.add_argument("--reps", type=int, default=3, help="timed runs per point (median)")
    ap.add_argument("--dense-max", type=int, default=32,
                    help="largest N also timed on the forced dense path")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    over = lambda n: {"elements.beam.elements": n}  # noqa: E731
    modes(load_model("cantilever_release"), False)          # warm-up: kernels loaded
    rows = []
    for n in sizes:
        t_build, mech = cpu(lambda: load_model("cantilever_release", overrides=over(n)),
                            args.reps)
        t_static, st = cpu(lambda: static_equilibrium(mech), args.reps)
        t_modes, (fc, fs) = cpu(lambda: modes(mech, False), args.reps)
        row = {"N": n, "n_q": mech.n_q, "build_s": t_build, "static_s": t_static,
               "modes_s": t_modes, "static_iterations": st.iterations,
               "tip_y_m": float(mech.output_position(st.x, "tip")[1]),
               "constrained_hz": [float(f) for f in fc[:6]],
               "system_hz": [float(f) for f in fs[:6]]}
        if n <= args.dense_max:
            row["dense_static_s"], _ = cpu(
                lambda: static_equilibrium(mech, tangent="differences"), 1)
            row["dense_modes_s"], (dfc, _) = cpu(lambda: modes(mech, True), 1)
            row["dense_constrained_hz"] = [float(f) for f in dfc[:6]]
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if not k.endswith("hz")}), flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    payload = {"bench": "linear_scaling", "model": "cantilever_release",
               "large_n_q": LARGE_N_Q, "reps": args.reps, "cpu": "time.process_time median",
               "python": platform.python_version(), "machine": platform.machine(),
               "numpy": np.__version__, "rows": rows}
    path = OUT / "linear_scaling.json"
    path.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
