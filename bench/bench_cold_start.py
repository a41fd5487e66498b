#!/usr/bin/env python3
"""Cold start of the numba kernels (issue 12), written to bench/out/cold_start.json.

A cold compile is one fresh process on an empty shared cache (``XDG_CACHE_HOME`` pointed at
a new temporary directory, the user override of flexarm_model.numba_cache). The kernels
compile lazily, one path at its first use (flexarm_model.warmup), so three are measured,
each on its own empty cache:

1. ``compile`` (the node start): ``load_kernels()``, what every node does first (the
   fixed-step TR-BDF2 plant with KIN, eq. 13 and the drive profiles).
2. ``simulate``: the first ``flexarm simulate paper_manipulator --from-rigid --t-end 2``
   end to end (the compiled RADAU5 of the dense plant, then the outputs' KIN).
3. ``all``: ``load_kernels(path='all')``, every path load_kernels knows (node, RADAU5 and the banded path).

``second_start`` (and ``second_start_node``): another fresh process on the cache of 2
(of 1), as a second venv or colcon install space of the same version starts (the cache
directory is keyed by the source of the kernels subpackage, numba and Python, not by the
install): a copy of the flexarm_model package in another temporary directory, first on
PYTHONPATH (a second install of the same version at another path), runs the same command;
the child checks that it ran the copy and that numba compiled nothing (cache misses 0).

Wall and CPU time (the child's user + system time, resource.getrusage) of each, and each
compile's profile (bench/compile_events.py: CPU time inside numba's compiles, signatures
compiled, the largest contributors); repeated ``--reps`` times with new caches (medians).
Targets: a compile at most 30 s, second start under 5 s.

Usage: ``.venv/bin/python bench/bench_cold_start.py [--reps N] [--what compile,simulate,all]``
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
#: the child's preamble: record numba's compiles (bench/compile_events.py)
PRE = ("import json, sys; sys.path.insert(0, sys.argv[1]); import compile_events; "
       "compile_events.install(); ")
#: the child's epilogue: the profile, and (second starts) that nothing was compiled
POST = """
import flexarm_model
from flexarm_model import kernels
from numba.core.registry import CPUDispatcher
assert flexarm_model.__file__.startswith(sys.argv[2]), flexarm_model.__file__
d = [f for f in vars(kernels).values() if isinstance(f, CPUDispatcher)]
misses = sum(sum(f.stats.cache_misses.values()) for f in d)
assert sys.argv[3] == 'cold' or misses == 0, f"the second install compiled {misses} kernels"
print(json.dumps(compile_events.summary()))
"""
#: what each measurement runs in its child
CODE = {
    "compile": "from flexarm_model.warmup import load_kernels; load_kernels()",
    "simulate": ("from flexarm_model.cli import main; rc = main(['simulate', "
                 "'paper_manipulator', '--from-rigid', '--t-end', '2', '--json']); "
                 "assert rc == 0, rc"),
    "all": "from flexarm_model.warmup import load_kernels; load_kernels(path='all')",
}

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
    ap.add_argument("--reps", type=int, default=1, help="rounds of cold compiles (each minutes)")
    ap.add_argument("--what", default="compile,simulate,all",
                    help="comma-separated cold compiles to measure: compile (node start), "
                         "simulate, all (default all three)")
    args = ap.parse_args()
    what = [w for w in args.what.split(",") if w]
    bad = [w for w in what if w not in CODE]
    if bad:
        raise SystemExit(f"bench_cold_start: --what: expected some of {', '.join(CODE)}, "
                         f"got {', '.join(bad)}")
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    import flexarm_model
    pkg = Path(flexarm_model.__file__).parent
    bench = str(ROOT / "bench")
    load0 = os.getloadavg()[0]
    runs = []
    for _ in range(args.reps):
        run = {}
        for w in what:
            key = "compile" if w == "compile" else f"{w}_compile"
            with tempfile.TemporaryDirectory(prefix="flexarm-cold-") as cache:
                env = dict(base, XDG_CACHE_HOME=cache)
                code = PRE + CODE[w] + POST
                cw, cc, out = timed(code, env, bench, str(pkg.parent), "cold")
                run[f"{key}_profile"] = json.loads(out.strip().splitlines()[-1])
                run[f"{key}_wall_s"], run[f"{key}_cpu_s"] = cw, cc
                run[f"{key}_numba_cpu_s"] = run[f"{key}_profile"]["total_cpu_s"]
                print(f"{key}: wall {cw:.1f} s, CPU {cc:.1f} s", flush=True)
                if w == "all":
                    continue
                second = "second_start" if w == "simulate" else "second_start_node"
                with tempfile.TemporaryDirectory(prefix="flexarm-second-") as site:
                    shutil.copytree(pkg, Path(site) / pkg.name,
                                    ignore=shutil.ignore_patterns("__pycache__"))
                    env2 = dict(env, PYTHONPATH=os.pathsep.join(
                        [site] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]))
                    sw, sc, _ = timed(code, env2, bench, site, "second")
                run[f"{second}_wall_s"], run[f"{second}_cpu_s"] = sw, sc
                print(f"{second}: wall {sw:.1f} s, CPU {sc:.1f} s", flush=True)
        runs.append(run)
        print(json.dumps({k: v for k, v in run.items() if not k.endswith("_profile")}),
              flush=True)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]
           if not k.endswith("_profile")}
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
