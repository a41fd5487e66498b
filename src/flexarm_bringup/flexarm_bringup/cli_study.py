"""``flexarm study [MODEL] [options]``: comparisons of the task, one table row each.

Rigid versus flexible plant, scheduled versus fixed gains, with and without
the feed-forward u0, 1, 5, 13 and 25 linearizations, beta 0.7, 0.8 and 0.9.
The cases run in-process (the same planner, simulator and controller cores
as the ROS nodes, lock-step in one loop, no ROS), which keeps the study to a
couple of minutes; the study is one sweep (flexarm sweep, docs/sweep.md) on
Dask, whose Parquet results also land in DIR/sweep/. Writes study.json and
study.md into the output directory and prints the table. The runner lives in flexarm_bringup and is imported
only when the command runs.
"""
import argparse

from .cli_options import add_task_arguments
from .cli_sweep import _workers as _positive_int


def register(subparsers):
    p = subparsers.add_parser("study", help="comparison runs of the task (in-process closed "
                                            "loop): study.json, study.md",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_task_arguments(p, "results/study-<date-time>")
    p.add_argument("--cases", nargs="+", metavar="KEY",
                   help="run only these cases (keys: baseline-equal ones reuse one run), e.g. "
                        "plant_rigid gains_fixed ff_off n1 n5 n25 beta07 beta09")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, metavar="N",
                       help="Dask worker processes of the local cluster (default: the cores)")
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="run the rows on the Dask cluster of this scheduler")
    p.set_defaults(func=run)


def run(args):
    from flexarm_model.cli import CommandError
    try:
        from . import study as study
    except ImportError as exc:
        raise CommandError(f"flexarm study needs the flexarm node packages (flexarm_bringup, "
                           f"flexarm_sim, flexarm_control, flexarm_planner): {exc}") from None
    return study.main_from_args(args)
