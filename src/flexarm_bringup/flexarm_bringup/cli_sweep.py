"""``flexarm sweep SPEC.yaml --out DIR [--workers N | --scheduler tcp://HOST:8786] [--resume]``.

Runs the rows of a sweep spec (a grid and/or a seeded random sample over
model-file fields, task fields and controller settings; docs/sweep.md) on
Dask: an embedded LocalCluster on this machine's cores by default (worker
processes, one thread each), or the cluster of a running ``dask scheduler``.
Each row is the in-process closed loop of the task (the cores of the ROS
nodes, lock-step, ROS-free) and records its settings and figures of merit.
Rows are written to DIR/rows/ as they finish and merged into
DIR/results.parquet, with DIR/summary.md and DIR/plots/; an interrupted sweep
continues with --resume without running its finished rows again. The
runner lives in flexarm_bringup and is imported only when the command runs.
"""
import argparse


def _workers(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {n}")
    return n


def register(subparsers):
    p = subparsers.add_parser("sweep", help="parameter sweep of the task on Dask: "
                                            "results.parquet, summary.md, plots",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC.yaml", help="sweep specification (docs/sweep.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_workers, metavar="N",
                       help="worker processes of the local cluster (default: the cores)")
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="run on the Dask cluster of this scheduler")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in DIR (its finished rows are not run again)")
    p.add_argument("--model", metavar="MODEL",
                   help="use this model (built-in name or YAML path) instead of the spec's")
    p.add_argument("--dashboard", default=":8787", metavar="ADDR",
                   help="dashboard address of the local cluster (default :8787; ':0' any "
                        "free port)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args):
    from flexarm_model.cli import CommandError
    try:
        from .sweep import cli
    except ImportError as exc:
        raise CommandError(f"flexarm sweep needs the flexarm node packages (flexarm_bringup, "
                           f"flexarm_sim, flexarm_control, flexarm_planner) and dask: "
                           f"{exc}") from None
    return cli.main_from_args(args)
