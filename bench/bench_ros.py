#!/usr/bin/env python3
"""Benchmarks of the ROS 2 node suite (issue 4), written to bench/out/ros.json.

For each model (default: ``paper_manipulator`` and the small test model
``test/support/models/flex2.yaml``) and a 500 Hz control rate:

1. ``in_process``: the closed loop of the three cores without ROS
   (:func:`flexarm_bringup.closed_loop.run_closed_loop`): the plant's own cost.
2. ``lockstep_<config>``: planner, controller and sim in one process on one
   executor, lock-step; configs ``single`` (plain nodes, SingleThreadedExecutor),
   ``single_lean`` (lean nodes, SingleThreadedExecutor, ``--executor single``),
   ``events_lean`` (lean nodes, rclpy's EventsExecutor: ``run_task``'s default)
   and ``events_lean_bag`` (the same plus a BagRecorder of every topic: all that
   ``flexarm run`` runs; the bag goes to a temporary directory and the run waits
   until it holds every published message, ``bag_complete``). Real-time factor =
   simulated time / wall time of the stepping (target: >= 2).
   ``ros_overhead_ms_per_step`` = wall per step minus the in-process wall per step.
   All configs use the nodes as they are (serialized fast path of
   ``flexarm_ros.cdr`` on).
3. ``realtime_<config>`` (lean configs): the same nodes, the sim in real-time
   mode (wall-clock timer at the control rate). Deadline misses = steps whose du had not
   arrived when the step began, as a fraction of the timer ticks (target: < 1 %);
   also the timer overruns (a step that began more than 1.5 periods after the
   previous one) and the achieved real-time factor.

Every figure is the median over ``--repeats`` runs (all runs are in the JSON).
Each run gets fresh nodes (planner, controller, sim, and the recorder for
``_bag``) on a fresh context and ROS domain, and starts once every endpoint of
the loop is matched (``flexarm_bringup.run.loop_matched``), as ``flexarm run``
does. (Reusing one context for many runs, a new sim each time, made Fast DDS
deliver the first messages of a run late or not at all after 5-7 runs: lock-step
then stopped at t = 0 after ``du_timeout_s``, real time missed its first 100
steps.) The task is the model's own (``--duration``, ``--t-acc`` shorten it)
with a ``--tail`` of settling time. The machine is shared: the load average is
recorded.

Usage: ``.venv/bin/python bench/bench_ros.py [--models paper_manipulator,...]
[--repeats 3] [--quick]`` from the repo root with ``scripts/env.sh`` sourced.
"""
import argparse
import itertools
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
FLEX2 = str(ROOT / "test" / "ros" / "models" / "flex2.yaml")
TARGET_RTF = 2.0
TARGET_MISS = 0.01


def median(xs):
    return float(np.median(xs)) if xs else None


class Rig:
    """Planner and controller nodes on one context/executor; :meth:`run_sim` adds a sim
    (and a recorder) and runs it; one run per rig (see the module docstring)."""

    def __init__(self, model, executor, lean, rate_hz, duration, t_acc, domain_id,
                 record=False):
        import rclpy
        from rclpy.parameter import Parameter
        from flexarm_bringup.run import make_executor
        from flexarm_control.node import ControllerNode
        from flexarm_planner.node import PlannerNode
        self.rclpy, self.Parameter = rclpy, Parameter
        self.model, self.rate_hz, self.lean, self.record = model, rate_hz, lean, record
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.ex = make_executor(executor, self.ctx)
        P = self.params
        plan = P(rate_hz=rate_hz)
        if duration:
            plan += P(duration=duration, t_acc=t_acc)
        t0 = time.monotonic()
        self.planner = PlannerNode(context=self.ctx, parameter_overrides=plan, lean=lean)
        self.controller = ControllerNode(context=self.ctx, parameter_overrides=P(), lean=lean)
        for n in (self.planner, self.controller):
            self.ex.add_node(n)
        self._spin_until(lambda: self.controller.ready, 600)
        self.setup_s = time.monotonic() - t0

    def params(self, **kw):
        P = self.Parameter
        return [P("model", value=self.model)] + [P(k, value=v) for k, v in kw.items()]

    def _spin_until(self, pred, timeout):
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise RuntimeError("benchmark rig: timed out")
            self.ex.spin_once(timeout_sec=0.05)

    def run_sim(self, mode, tail_s):
        import tempfile
        from flexarm_bringup.recorder import BagRecorder
        from flexarm_bringup.run import _published, loop_matched, spin_until_finished, topic_list
        from flexarm_sim.node import SimNode
        sim = SimNode(context=self.ctx, parameter_overrides=self.params(
            mode=mode, rate_hz=self.rate_hz, tail_s=tail_s, autostart=False), lean=self.lean)
        self.ex.add_node(sim)
        rec = tmp = None
        counts0 = {n: dict(n.counts) for n in (self.planner, self.controller)}
        try:
            if self.record:
                tmp = tempfile.TemporaryDirectory(prefix="bench_ros_bag_")
                rec = BagRecorder(f"{tmp.name}/bag", topic_list(), context=self.ctx,
                                  lean=self.lean)
                self.ex.add_node(rec)
            self._spin_until(lambda: sim.core is not None and sim.controller_present()
                             and (rec is None or rec.matched())
                             and loop_matched(self.planner, self.controller, sim), 60)
            sim.start()
            spin_until_finished(self.ex, sim)            # as flexarm run does
            s = sim.summary()
            if s["state"] != "done":      # e.g. a real-time loop gone unstable from misses
                print(f"bench_ros: {mode} run ended in {s['state']}: {s['reason']}",
                      file=sys.stderr)
            if rec is not None:           # as flexarm run does: wait for the whole bag
                def missing():
                    pub = _published(self.planner, self.controller, sim)
                    for node in (self.planner, self.controller):   # this run's messages only
                        for name, n in counts0[node].items():
                            pub[f"/flexarm/{name}"] -= n
                    pub["/flexarm/trajectory"] = 0     # latched, published before this run
                    return {t: n - rec.counts[t] for t, n in pub.items() if rec.counts[t] < n}
                deadline = time.monotonic() + 10
                while missing() and time.monotonic() < deadline:
                    self.ex.spin_once(timeout_sec=0.05)
                s["bag_complete"] = not missing()
            return s
        finally:
            if rec is not None:
                rec.close()
                self.ex.remove_node(rec)
                rec.destroy_node()
                tmp.cleanup()
            self.ex.remove_node(sim)
            sim.destroy_node()

    def close(self):
        for n in (self.planner, self.controller):
            self.ex.remove_node(n)
            n.destroy_node()
        self.ex.shutdown()
        self.rclpy.try_shutdown(context=self.ctx)


def bench_in_process(rig, tail_s, repeats):
    from flexarm_bringup.closed_loop import LoopSetup
    from flexarm_sim.node import task_disturbance
    mech = rig.controller.mech
    out = []
    for k in range(repeats + 1):            # the first run warms up (JIT, caches): not kept
        setup = LoopSetup(mech, rig.planner.task, rate_hz=rig.rate_hz, tail_s=tail_s,
                          disturbance=task_disturbance(mech), table=rig.planner.table,
                          schedule=rig.controller.schedule)
        t0 = time.perf_counter()
        hist = setup.run()
        wall = time.perf_counter() - t0
        steps = len(hist.t_ns) - 1
        if k:
            out.append({"steps": steps, "wall_s": wall, "ms_per_step": wall / steps * 1e3,
                        "rtf": hist.t_ns[-1] / 1e9 / wall})
    return out


#: (name, executor, lean nodes, also real time?, with a bag recorder?)
CONFIGS = (("single", "single", False, False, False),      # plain nodes, SingleThreadedExecutor
           ("single_lean", "single", True, True, False),   # --executor single
           ("events_lean", "events", True, True, False),   # run_task's default executor
           ("events_lean_bag", "events", True, True, True))  # all that flexarm run runs


def bench_model(model, args, domain):
    res = {"model": model, "rate_hz": args.rate}
    runs = {}
    for name, executor, lean, realtime, record in CONFIGS:
        for mode in ("lockstep", "realtime") if realtime else ("lockstep",):
            for _ in range(args.repeats):
                rig = Rig(model, executor, lean, args.rate, args.duration, args.t_acc,
                          next(domain), record=record)
                try:
                    res.setdefault("setup_s", rig.setup_s)
                    res["plan_end_s"] = rig.planner.table.end_ns / 1e9
                    res["tail_s"] = args.tail
                    if "in_process" not in runs:
                        runs["in_process"] = bench_in_process(rig, args.tail, args.repeats)
                    runs.setdefault(f"{mode}_{name}", []).append(rig.run_sim(mode, args.tail))
                finally:
                    rig.close()
    ip = median([r["ms_per_step"] for r in runs["in_process"]])
    res["in_process"] = {"ms_per_step": ip,
                         "rtf": median([r["rtf"] for r in runs["in_process"]])}
    for name, _, _, realtime, record in CONFIGS:
        rs = runs[f"lockstep_{name}"]
        ms = median([r["wall_s"] / r["steps"] * 1e3 for r in rs])
        rtf = median([r["rtf"] for r in rs])
        res[f"lockstep_{name}"] = {"rtf": rtf, "ms_per_step": ms,
                                   "ros_overhead_ms_per_step": ms - ip,
                                   "steps": rs[0]["steps"], "target_rtf": TARGET_RTF,
                                   "meets_target": rtf >= TARGET_RTF}
        if record:
            res[f"lockstep_{name}"]["bag_complete"] = all(r["bag_complete"] for r in rs)
        if realtime:
            res[f"realtime_{name}"] = realtime_figures(runs[f"realtime_{name}"])
            if record:
                res[f"realtime_{name}"]["bag_complete"] = all(
                    r["bag_complete"] for r in runs[f"realtime_{name}"])
    res["runs"] = {k: [{kk: vv for kk, vv in r.items() if kk not in ("reason", "published")}
                       for r in v] for k, v in runs.items()}
    return res


def realtime_figures(rs):
    miss = [r["missed"] / max(r["ticks"], 1) for r in rs]
    return {"miss_fraction": median(miss),
            "overrun_fraction": median([r["overruns"] / max(r["ticks"], 1) for r in rs]),
            "late": median([r["late"] for r in rs]),
            "rtf": median([r["rtf"] for r in rs]), "steps": rs[0]["steps"],
            "completed": sum(r["state"] == "done" for r in rs),
            "target_miss_fraction": TARGET_MISS,
            "meets_target": median(miss) < TARGET_MISS}


def main(argv=None):
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default=f"paper_manipulator,{FLEX2}",
                    help="comma-separated model names or YAML paths")
    ap.add_argument("--rate", type=float, default=500.0, help="control rate (Hz)")
    ap.add_argument("--duration", type=float, default=None,
                    help="motion time of the task (s; default: the model's)")
    ap.add_argument("--t-acc", type=float, default=None)
    ap.add_argument("--tail", type=float, default=0.2, help="settling tail simulated (s)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 repeat, tail 0.05 s")
    ap.add_argument("--out", default=str(OUT / "ros.json"))
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.tail = 1, 0.05
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {"benchmark": "ros", "python": sys.version.split()[0],
               "machine": platform.machine(), "cpus": os.cpu_count(),
               "load_average_start": list(os.getloadavg()),
               "repeats": args.repeats, "models": []}
    domain = (150 + (os.getpid() + k) % 50 for k in itertools.count())   # one per rig
    for model in args.models.split(","):
        a = argparse.Namespace(**vars(args))
        if a.duration is not None and a.t_acc is None:
            a.t_acc = a.duration / 4
        print(f"bench_ros: {model} ...", file=sys.stderr, flush=True)
        results["models"].append(bench_model(model, a, domain))
    results["load_average_end"] = list(os.getloadavg())
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    for m in results["models"]:
        line = [f"{Path(m['model']).stem}: in-process {m['in_process']['ms_per_step']:.3g} ms/step "
                f"(RTF {m['in_process']['rtf']:.3g})"]
        for name, _, _, realtime, _ in CONFIGS:
            ls = m[f"lockstep_{name}"]
            line.append(f"lock-step {name}: RTF {ls['rtf']:.3g} "
                        f"(+{ls['ros_overhead_ms_per_step']:.3g} ms/step)")
            if realtime:
                line.append(f"real-time {name}: misses "
                            f"{100 * m[f'realtime_{name}']['miss_fraction']:.3g} %")
        print("; ".join(line))
    print(f"bench_ros: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
