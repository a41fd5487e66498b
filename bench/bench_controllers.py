"""Lock-step real-time factor of ``flexarm run`` per controller type (pd, lqr, lqg).

Runs the paper task through the three nodes (run_task, the bag recorder included) REPEAT
times per controller and writes bench/out/bench_controllers.json with the median
real-time factor (simulated / wall time of the loop) and the median CPU time of the process
over each run (time.process_time; the machine is shared).

    python bench/bench_controllers.py [REPEAT]
"""
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from flexarm_bringup.run import RunOptions, run_task


def main(repeat=3, controllers=("pd", "lqr", "lqg")):
    out = {"repeat": repeat, "model": "paper_manipulator", "mode": "lockstep", "runs": {}}
    for c in controllers:
        rtf, cpu = [], []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as d:
                c0 = time.process_time()
                res = run_task(RunOptions(controller=c, out=Path(d) / "run"), progress=None)
                cpu.append(time.process_time() - c0)
                s = res.summary
                assert s["state"] == "done", s.get("reason")
                rtf.append(s["real_time_factor"])
        out["runs"][c] = {"real_time_factor": rtf, "median_real_time_factor": statistics.median(rtf),
                          "cpu_s": cpu, "median_cpu_s": statistics.median(cpu)}
        print(c, out["runs"][c])
    base = out["runs"]["pd"]["median_real_time_factor"]
    out["rtf_ratio_to_pd"] = {c: r["median_real_time_factor"] / base for c, r in out["runs"].items()}
    p = Path(__file__).resolve().parent / "out"
    p.mkdir(exist_ok=True)
    (p / "bench_controllers.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out["rtf_ratio_to_pd"]))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
