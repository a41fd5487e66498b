#!/usr/bin/env python3
"""Cold start of the numba kernels (issue 12), written to bench/out/cold_start.json.

1. ``compile``: a fresh process on an empty shared cache (``XDG_CACHE_HOME`` pointed at a
   new temporary directory, the user override of flexarm_model.numba_cache) loads the
   kernels (flexarm_model.warmup.load_kernels, what every node and ``flexarm simulate``
   do first): the cold compile.
2. ``second_start``: another fresh process on the same cache, as a second venv or colcon
   install space of the same version starts (the cache directory is keyed by the source of
   the kernels subpackage, numba and Python, not by the install): a copy of the flexarm_model package
   in another temporary directory, first on PYTHONPATH (a second install of the same
   version at another path), loads the cached kernels and runs
   ``flexarm simulate spin_up_beam --t-end 1`` end to end; the child checks that it ran
   the copy and that numba compiled nothing (cache misses 0).

Wall and CPU time (the child's user + system time, resource.getrusage) of each, and the
compile's ``compile_profile`` (bench/compile_events.py: CPU time inside numba's compiles,
signatures compiled, the largest contributors); repeated
``--reps`` times with a new cache each (medians). Targets: compile at most 30 s, second
start under 5 s.

Usage: ``.venv/bin/python bench/bench_cold_start.py [--reps N]``
"""
import argparse
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
LOAD = ("import json, sys; sys.path.insert(0, sys.argv[1]); import compile_events; "
        "compile_events.install(); "
        "from flexarm_model.warmup import load_kernels; load_kernels(); "
        "print(json.dumps(compile_events.summary()))")
RUN = """
import sys
import flexarm_model
from flexarm_model.cli import main
from flexarm_model import kernels
from numba.core.registry import CPUDispatcher
assert flexarm_model.__file__.startswith(sys.argv[1]), flexarm_model.__file__
rc = main(['simulate', 'spin_up_beam', '--t-end', '1', '--json'])
d = [f for f in vars(kernels).values() if isinstance(f, CPUDispatcher)]
misses = sum(sum(f.stats.cache_misses.values()) for f in d)
assert misses == 0, f"the second install compiled {misses} kernels"
sys.exit(rc)
"""


def timed(code, env, *args):
    """(wall s, CPU s, stdout) of one ``python -c code args`` in ``env``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                       text=True)
    wall = time.perf_counter() - w0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"bench_cold_start: {code!r} failed: {p.stderr.strip()[-500:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, p.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=1, help="cold compiles to make (each 1-3 min)")
    args = ap.parse_args()
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    import flexarm_model
    load0 = os.getloadavg()[0]
    runs = []
    for _ in range(args.reps):
        with tempfile.TemporaryDirectory(prefix="flexarm-cold-") as cache:
            env = dict(base, XDG_CACHE_HOME=cache)
            cw, cc, out = timed(LOAD, env, str(ROOT / "bench"))
            profile = json.loads(out.strip().splitlines()[-1])
            print(f"compile: wall {cw:.1f} s, CPU {cc:.1f} s", flush=True)
            with tempfile.TemporaryDirectory(prefix="flexarm-second-") as site:
                pkg = Path(flexarm_model.__file__).parent
                shutil.copytree(pkg, Path(site) / pkg.name,
                                ignore=shutil.ignore_patterns("__pycache__"))
                env2 = dict(env, PYTHONPATH=os.pathsep.join(
                    [site] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]))
                sw, sc, _ = timed(RUN, env2, site)
            runs.append({"compile_wall_s": cw, "compile_cpu_s": cc,
                         "compile_numba_cpu_s": profile["total_cpu_s"],
                         "second_start_wall_s": sw, "second_start_cpu_s": sc})
            print(json.dumps(runs[-1]), flush=True)
            runs[-1]["compile_profile"] = profile
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "compile_profile"}
    results = {"machine": platform.node(), "python": platform.python_version(),
               "load_avg_1min_before": load0, "load_avg_1min_after": os.getloadavg()[0],
               "cpu_count": os.cpu_count(), "runs": runs, "median": med,
               "targets": {"compile_s": 30.0, "second_start_s": 5.0}}
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "cold_start.json"
    path.write_text(json.dumps(results, indent=2))
    print(json.dumps(results["median"], indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
