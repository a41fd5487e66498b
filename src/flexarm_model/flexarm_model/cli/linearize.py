"""``flexarm linearize MODEL --out FILE.mat [--points N]``: piecewise-LTI models for MATLAB.

For a model with a task: INVDYN along the task, then LINEAR at N points by the
midpoint rule t_i = (i - 1/2) T / N (default N: the task's ``n_linearizations``,
else 13) with the PD gains of eq. 20-23 (beta 0.8, omega_i = 0.5 x the lowest
corresponding constrained frequency). For a model without a task: one model
about the static equilibrium.

The file holds A, B, C, D stacked with the point index first (n, ...), the
times t, M0, C0, K0, K0N, G0 and the signal names (see flexarm_model.export);
outputs are the actuator coordinates and the tip position. A name ending in
``.npz`` writes a NumPy archive instead.
"""
import os

import numpy as np

from ..defaults import BETA, N_POINTS
from ..limits import MAX_LINEARIZATIONS
from .common import (add_model_argument, add_json_argument, load, print_json, positive,
                     require_finite)


def register(subparsers):
    p = subparsers.add_parser("linearize", help="linearized state-space models (.mat / .npz)",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    add_model_argument(p)
    p.add_argument("--out", required=True, metavar="FILE.mat", help="output file (.mat or .npz)")
    p.add_argument("--points", type=int, default=None, metavar="N",
                   help=f"number of linearization points along the task (default {N_POINTS}, at most "
                        f"{MAX_LINEARIZATIONS})")
    p.add_argument("--beta", type=positive, default=BETA, help=f"servo damping ratio ({BETA:g})")
    p.add_argument("--simplified", action="store_true",
                   help="state matrices of eq. 17 (C0, K0N, G0 dropped) instead of eq. 15")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args):
    from . import CommandError
    from ..export import export_dict, save_mat, save_npz
    from ..linear import linearize
    from ..schedule import gain_schedule
    from .modes import nominal_point, plan_of
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".mat", ".npz"):
        raise CommandError(f"--out must end in .mat or .npz, got {args.out!r}")
    if args.points is not None and not 1 <= args.points <= MAX_LINEARIZATIONS:
        raise CommandError(f"--points: expected an integer in [1, {MAX_LINEARIZATIONS}], got "
                           f"{args.points}")
    mech = load(args)
    full = not args.simplified
    if getattr(mech, "task", None):
        n = args.points or int(mech.task.get("n_linearizations", N_POINTS))
        obj = gain_schedule(mech, plan_of(mech), n_points=n, beta=args.beta)
        t, f_low = obj.t_points, obj.lowest_constrained_hz
        where = f"task trajectory, {n} points"
    else:
        if args.points not in (None, 1):
            raise CommandError(f"model {mech.name!r} has no task: only one linearization "
                               f"(static equilibrium) is possible, got --points {args.points}")
        q0, qd, qdd, where, _ = nominal_point(mech, None)
        obj = linearize(mech, q0, qd, qdd)
        f = obj.constrained_modes()[0]
        t, f_low = np.array([np.nan]), np.array([f[0] if f.size else np.nan])
    d = export_dict(obj, full=full)
    require_finite("linearization", A=d["A"], B=d["B"], C=d["C"])
    saver = save_mat if ext == ".mat" else save_npz
    d = saver(args.out, obj, full=full)
    payload = {"model": mech.name, "nominal": where, "out": args.out, "t": t,
               "lowest_constrained_hz": f_low, "n_states": int(d["A"].shape[1]),
               "inputs": d["input_names"], "outputs": d["output_names"],
               "equations": "eq. 15 (full)" if full else "eq. 17 (simplified)"}
    if args.json:
        print_json(payload)
        return 0
    print(f"wrote {args.out}: {len(t)} linear model(s) of {mech.name!r} about the {where}, "
          f"{payload['n_states']} states, inputs {', '.join(d['input_names'])}")
    for tk, fk in zip(t, f_low):
        when = "static" if not np.isfinite(tk) else f"t = {tk:7.4f} s"
        print(f"  {when}: lowest constrained frequency {fk:.4g} Hz")
    return 0
