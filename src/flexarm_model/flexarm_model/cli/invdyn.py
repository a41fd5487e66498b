"""``flexarm invdyn MODEL [--json]``: rigid-link inverse dynamics along the model's task.

Plans the straight tip line A -> B with the trapezoidal profile (paper
Fig. 5), solving the actuator coordinates from the tip path (inverse
kinematics with eps = 0) and the actuator forces u0 from eq. 13 (INVDYN).
Reports the peak |u0| per actuator (N or N m) with its time and sign, the
actuator coordinates and the nominal tip y0 at the start and the end.
"""
import numpy as np

from .common import (add_model_argument, add_json_argument, load, print_json, fmt_vec, named,
                     require_finite)


def register(subparsers):
    p = subparsers.add_parser("invdyn", help="feed-forward u0 along the model's task",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    add_model_argument(p)
    p.add_argument("--dt", type=float, default=0.002,
                   help="sampling interval (s, 0.002; at most the task's t_acc)")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args):
    from . import CommandError
    from ..invdyn import plan_task
    mech = load(args)
    if not getattr(mech, "task", None):
        raise CommandError(f"model {mech.name!r} has no task (tip, A, B, duration, t_acc) to "
                           f"plan")
    if not (np.isfinite(args.dt) and args.dt > 0):
        raise CommandError(f"--dt must be > 0 s, got {args.dt}")
    plan = plan_task(mech, dt=args.dt)
    require_finite("INVDYN", u0=plan.u0, e=plan.e, y0=plan.y0)
    k = np.argmax(np.abs(plan.u0), axis=0)
    peaks = {n: {"abs_max": float(abs(plan.u0[k[i], i])), "value": float(plan.u0[k[i], i]),
                 "t": float(plan.t[k[i]])} for i, n in enumerate(plan.actuator_names)}
    payload = {
        "model": mech.name,
        "samples": len(plan.t),
        "duration": plan.duration,
        "u0_peak": peaks,
        "e_start": named(plan.actuator_names, plan.e[0]),
        "e_end": named(plan.actuator_names, plan.e[-1]),
        "y0_start": plan.y0[0],
        "y0_end": plan.y0[-1],
        "u0_start": named(plan.actuator_names, plan.u0[0]),
        "u0_end": named(plan.actuator_names, plan.u0[-1]),
    }
    if args.json:
        print_json(payload)
        return 0
    print(f"INVDYN of {mech.name!r}: {len(plan.t)} samples over {plan.duration:g} s")
    w = max(len(n) for n in plan.actuator_names)
    print("  peak |u0| per actuator (N or N m):")
    for n, p in peaks.items():
        print(f"    {n:<{w}}  {p['abs_max']:12.6g}  at t = {p['t']:.4f} s ({p['value']:+.6g})")
    print(f"  y0 start: {fmt_vec(plan.y0[0])}")
    print(f"  y0 end:   {fmt_vec(plan.y0[-1])}")
    return 0
