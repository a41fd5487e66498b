"""Lock-step real-time factor of ``flexarm run`` per controller type (pd, lqr, lqg, servo).

Runs the paper task through the three nodes (run_task, the bag recorder included) REPEAT
times per controller and writes bench/out/bench_controllers.json with the median
real-time factor (simulated / wall time of the loop) and the median CPU time of the process
over each run (time.process_time; the machine is shared). ``servo`` runs on
paper_manipulator_pure (the PD in the drives, its plant on the Python TR-BDF2 stages), the
others on paper_manipulator.

It also times the in-process loop (flexarm_bringup.closed_loop, no ROS; CPU time of the
loop only) for the PD on paper_manipulator (compiled TR-BDF2 stages) and the servo mode on
the same plant and on paper_manipulator_pure (Python stages with the law inside), which
isolates what the Python-path plant costs.

    python bench/bench_controllers.py [REPEAT]
"""
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from flexarm_bringup.closed_loop import LoopSetup
from flexarm_bringup.run import RunOptions, run_task
from flexarm_control.designs import settings_for
from flexarm_model.models import load_model
from flexarm_sim.node import task_disturbance

MODEL = {"servo": "paper_manipulator_pure"}


def in_process(repeat):
    out = {}
    for key, model, ctrl in (("pd", "paper_manipulator", "pd"),
                             ("servo_with_drives", "paper_manipulator", "servo"),
                             ("servo_pure", "paper_manipulator_pure", "servo")):
        mech = load_model(model)
        cpu = []
        for _ in range(repeat):
            setup = LoopSetup(mech, mech.task, disturbance=task_disturbance(mech),
                              settings=settings_for(mech, ctrl))
            c0 = time.process_time()
            hist = setup.run()
            cpu.append(time.process_time() - c0)
        sim_s = hist.t_ns[-1] / 1e9
        out[key] = {"model": model, "controller": ctrl, "cpu_s": cpu,
                    "median_cpu_s": statistics.median(cpu),
                    "cpu_per_step_ms": 1e3 * statistics.median(cpu) / (len(hist.t_ns) - 1),
                    "simulated_s": sim_s, "rtf_cpu": sim_s / statistics.median(cpu)}
        print(key, out[key])
    return out


def main(repeat=3, controllers=("pd", "lqr", "lqg", "servo")):
    # as the CLI and the nodes do: an idle OpenBLAS worker spins for a while after a
    # LAPACK call, and its spin is this process's CPU time (docs/benchmarks.md)
    from flexarm_model.threads import single_threaded_blas
    single_threaded_blas()
    out = {"repeat": repeat, "mode": "lockstep", "runs": {}}
    for c in controllers:
        rtf, cpu = [], []
        model = MODEL.get(c, "paper_manipulator")
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as d:
                c0 = time.process_time()
                res = run_task(RunOptions(model=model, controller=c, out=Path(d) / "run"),
                               progress=None)
                cpu.append(time.process_time() - c0)
                s = res.summary
                assert s["state"] == "done", s.get("reason")
                rtf.append(s["real_time_factor"])
        out["runs"][c] = {"model": model, "real_time_factor": rtf,
                          "median_real_time_factor": statistics.median(rtf),
                          "cpu_s": cpu, "median_cpu_s": statistics.median(cpu)}
        print(c, out["runs"][c])
    base = out["runs"]["pd"]["median_real_time_factor"]
    out["rtf_ratio_to_pd"] = {c: r["median_real_time_factor"] / base for c, r in out["runs"].items()}
    out["in_process"] = in_process(repeat)
    p = Path(__file__).resolve().parent / "out"
    p.mkdir(exist_ok=True)
    (p / "bench_controllers.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out["rtf_ratio_to_pd"]))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
