"""Handler of ``flexarm sweep`` (arguments parsed by :mod:`flexarm_bringup.cli_sweep`)."""
from .execute import run_sweep
from .spec import load_spec


def main_from_args(args):
    spec = load_spec(args.spec, overrides={"model": args.model} if args.model else None)
    res = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, progress=False if args.no_progress else None,
                    dashboard=args.dashboard)
    print(f"summary: {res['out']}/summary.md, plots: {res['out']}/plots/")
    return 0 if res["failed"] == 0 else 1
