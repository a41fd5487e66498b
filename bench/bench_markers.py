#!/usr/bin/env python3
"""Cost of the sim's markers (issue 16), written to bench/out/markers.json.

1. ``lockstep``: the loop of ``flexarm run`` (planner, controller, sim and the bag
   recorder of every topic in one process, lock-step, EventsExecutor, lean nodes, as
   run_task builds them) on the paper arm with the markers on (30 Hz of simulated time,
   recorded) and off, in alternating pairs so that a change of the machine's load hits
   both alike. Real-time factor = simulated time / wall time of the stepping (the sim's
   own figure) and ``cpu_rtf`` = simulated time / CPU time of this process over the
   stepping (everything runs in it; robust to other load on a shared machine); the drop
   is ``1 - median(on) / median(off)`` (target: <= 10 %). ``marker_cpu_share``: the sim
   thread's CPU time (time.thread_time) in the marker stream (KIN, shapes, encoding,
   publishing) over the process's CPU time of the stepping, the drop the markers cause
   in the sim itself, measured in the run and robust to other load. The animation and the other
   outputs come after the loop and do not change these factors.
2. ``per_marker_us``: CPU time (time.process_time) of one marker message in the sim:
   KIN of the deformed and the nominal arm, their shape arrays
   (:meth:`flexarm_model.shapes.ArmShape.arrays`, ``fill``) and the bytes
   (:class:`flexarm_sim.markers.ArmFrameEncoder`, ``encode``); and the general path
   (ArmGeometry, :func:`~flexarm_sim.markers.arm_specs`, ``MarkerEncoder``) for
   comparison; medians of ``--samples`` batches.

The machine is shared: the load average is recorded. Usage:
``.venv/bin/python bench/bench_markers.py [--pairs 4] [--duration 1.0]`` from the repo root
with ``scripts/env.sh`` sourced.
"""
import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"


def per_marker_us(samples=7, batch=200):
    """CPU time (us) of one marker message: the sim's path (KIN of the deformed and the
    nominal arm, ``ArmFrameEncoder.fill`` and ``.encode``) and, for comparison, the general
    path (``ArmShape.shape``/``nominal``, ``arm_specs``, ``MarkerEncoder.encode``)."""
    from flexarm_model.models import load_model
    from flexarm_model.shapes import ArmShape
    from flexarm_sim.markers import ArmFrameEncoder, MarkerEncoder, arm_specs
    mech = load_model("paper_manipulator")
    shape, enc = ArmShape(mech), MarkerEncoder()
    fast = ArmFrameEncoder(shape, "world", (0.0, 0.0, 1.3))
    rng = np.random.default_rng(0)
    q = np.zeros(mech.n_q)
    q[mech.n_m:] = 1e-3 * rng.standard_normal(mech.n_eps)
    tip = np.zeros((60, 3))
    text = "t = 1.000 s   deflection x1"
    parts = {"kin": [], "fill": [], "encode": [], "general_shapes": [], "general_specs": [],
             "general_encode": []}
    fast.fill(*(shape.coordinates(q)[0], shape.coordinates(q[:mech.n_m], nominal=True)[0]))
    fast.encode(tip, text, 1)                 # the template (not counted)
    for _ in range(samples):
        t0 = time.process_time()
        for _ in range(batch):
            x, xn = shape.coordinates(q)[0], shape.coordinates(q[:mech.n_m], nominal=True)[0]
        t1 = time.process_time()
        for _ in range(batch):
            fast.fill(x, xn)
        t2 = time.process_time()
        for _ in range(batch):
            data = fast.encode(tip, text, 1)
        t3 = time.process_time()
        for _ in range(batch):
            g, nom = shape.shape(q, 1.0), shape.nominal(q[:mech.n_m])
        t4 = time.process_time()
        for _ in range(batch):
            specs = arm_specs(g, nom, tip, text, (0.0, 0.0, 1.3))
        t5 = time.process_time()
        for _ in range(batch):
            enc.encode(specs, 1)
        t6 = time.process_time()
        for k, v in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
            parts[k].append(v / batch * 1e6)
    out = {k: float(np.median(v)) for k, v in parts.items()}
    out["total"] = out["kin"] + out["fill"] + out["encode"]
    out["general_total"] = out["general_shapes"] + out["general_specs"] + out["general_encode"]
    out["bytes"] = len(data)
    out["same_bytes"] = data == enc.encode(specs, 1)
    return out


def one_run(markers, args, domain):
    """One lock-step run as ``flexarm run`` steps it (lean nodes, EventsExecutor, the bag
    recorder of every topic), the sim's markers on or off; wall and CPU time of the stepping."""
    import rclpy
    from rclpy.parameter import Parameter as P

    from flexarm_bringup.recorder import BagRecorder
    from flexarm_bringup.run import loop_matched, make_executor, spin_until_finished, topic_list
    from flexarm_control.node import ControllerNode
    from flexarm_planner.node import PlannerNode
    from flexarm_sim.node import SimNode
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = make_executor("events", ctx)
    model = [P("model", value="paper_manipulator")]
    nodes = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            rec = BagRecorder(f"{tmp}/bag", topic_list(markers=markers), context=ctx, lean=True)
            planner = PlannerNode(context=ctx, lean=True, parameter_overrides=model + [
                P("duration", value=args.duration), P("t_acc", value=args.duration / 4)])
            ctrl = ControllerNode(context=ctx, lean=True, parameter_overrides=model + [
                P("n_points", value=3)])
            sim = SimNode(context=ctx, lean=True, parameter_overrides=model + [
                P("tail_s", value=args.tail), P("autostart", value=False),
                P("publish_markers", value=markers)])
            nodes = [rec, planner, ctrl, sim]
            for n in nodes:
                ex.add_node(n)
            deadline = time.monotonic() + 600
            while not (ctrl.ready and sim.core is not None and sim.controller_present()
                       and rec.matched() and loop_matched(planner, ctrl, sim)):
                if time.monotonic() > deadline:
                    raise RuntimeError("nodes not ready")
                ex.spin_once(timeout_sec=0.05)
            c0, w0 = time.process_time(), time.perf_counter()
            sim.start()
            spin_until_finished(ex, sim)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            s = sim.summary()
            if s["state"] != "done":
                raise RuntimeError(f"run failed: {s['reason']}")
            return {"markers": markers, "rtf": s["rtf"], "cpu_rtf": s["t_s"] / cpu,
                    "wall_s": wall, "cpu_s": cpu, "steps": s["steps"],
                    "marker_messages": sim.counts.get("markers"),
                    "marker_cpu_s": sim.markers.cpu_s if markers else 0.0,
                    "marker_cpu_share": sim.markers.cpu_s / cpu if markers else 0.0,
                    "recorded_markers": rec.counts.get("/flexarm/markers"),
                    "load_avg": os.getloadavg()[0]}
        finally:
            for n in nodes:
                n.close() if isinstance(n, BagRecorder) else None
                ex.remove_node(n)
                n.destroy_node()
            ex.shutdown()
            rclpy.try_shutdown(context=ctx)


def main(argv=None):
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=1.0, help="motion time (s)")
    ap.add_argument("--tail", type=float, default=0.2)
    ap.add_argument("--out", default=str(OUT / "markers.json"))
    args = ap.parse_args(argv)
    runs = []
    base = 150 + os.getpid() % 40
    one_run(True, args, base)            # warm-up (numba caches, imports); not counted
    for k in range(args.pairs):
        order = (True, False) if k % 2 == 0 else (False, True)
        for j, m in enumerate(order):
            runs.append(one_run(m, args, base + 1 + (2 * k + j) % 40))
            print(json.dumps(runs[-1]), flush=True)
    on = [r["rtf"] for r in runs if r["markers"]]
    off = [r["rtf"] for r in runs if not r["markers"]]
    con = [r["cpu_rtf"] for r in runs if r["markers"]]
    coff = [r["cpu_rtf"] for r in runs if not r["markers"]]
    res = {"machine": platform.node(), "cpus": os.cpu_count(),
           "load_avg_start_end": [runs[0]["load_avg"], runs[-1]["load_avg"]],
           "task": {"model": "paper_manipulator", "duration_s": args.duration,
                    "tail_s": args.tail, "rate_hz": 500.0, "marker_rate_hz": 30.0},
           "lockstep": {"rtf_median_markers_on": float(np.median(on)),
                        "rtf_median_markers_off": float(np.median(off)),
                        "rtf_drop": float(1 - np.median(on) / np.median(off)),
                        "cpu_rtf_median_markers_on": float(np.median(con)),
                        "cpu_rtf_median_markers_off": float(np.median(coff)),
                        "cpu_rtf_drop": float(1 - np.median(con) / np.median(coff)),
                        "marker_cpu_share_median": float(np.median(
                            [r["marker_cpu_share"] for r in runs if r["markers"]])),
                        "marker_cpu_us_per_message_median": float(np.median(
                            [1e6 * r["marker_cpu_s"] / r["marker_messages"]
                             for r in runs if r["markers"]])),
                        "target_max_drop": 0.10, "runs": runs},
           "per_marker_us": per_marker_us()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps({k: v for k, v in res["lockstep"].items() if k != "runs"}, indent=1))
    print(json.dumps(res["per_marker_us"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
