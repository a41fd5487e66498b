"""``flexarm simulate MODEL --t-end T``: time simulation of the nonlinear model (eq. 13).

Initial state: the static equilibrium (default), or with ``--from-rigid`` the
undeformed reference configuration (eps = 0, at rest) released under gravity.
Actuators are locked by default (kinematic inputs prescribed constant,
``Dynamics(M, prescribed={name: Hold(e0)})``); with
``--drive force`` they are force driven with u held constant (the static
holding forces from equilibrium, zero from ``--from-rigid``).

Reports the final time, final output (tip) position, the largest tip
deflection (distance from the tip of the rigid mechanism with the same
actuator coordinates), solver statistics, wall time and the real-time factor
(simulated seconds per wall-clock second).
"""
import time

import numpy as np

from .common import (add_model_argument, add_json_argument, load, print_json, fmt_vec, named,
                     positive as _positive)
from .static import add_actuator_argument, parse_actuators

METHODS = ("Radau", "BDF", "LSODA", "RK45", "DOP853", "RK23")


def register(subparsers):
    p = subparsers.add_parser("simulate", help="simulate the nonlinear model in time",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    add_model_argument(p)
    p.add_argument("--t-end", type=_positive, required=True, metavar="T",
                   help="final time (s)")
    p.add_argument("--from-rigid", action="store_true",
                   help="start from the undeformed configuration at rest instead of the "
                        "static equilibrium")
    p.add_argument("--drive", choices=("locked", "force"), default="locked",
                   help="actuators locked at their initial value (default) or force driven")
    add_actuator_argument(p)
    p.add_argument("--method", choices=METHODS, default="Radau", help="solve_ivp method")
    p.add_argument("--rtol", type=_positive, default=1e-5, help="relative tolerance (1e-5)")
    p.add_argument("--atol", type=_positive, default=1e-8, help="absolute tolerance (1e-8)")
    p.add_argument("--samples", type=int, default=201,
                   help="output samples for deflection and --out (default 201)")
    p.add_argument("--out", metavar="FILE.npz", help="save t, q, q_dot, names and outputs")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args):
    from ..dynamics import Dynamics, Hold, simulate
    from ..kinematics import Kinematics
    from ..statics import static_equilibrium
    from . import CommandError
    if args.samples < 2:
        raise CommandError(f"--samples must be >= 2, got {args.samples}")
    mech = load(args)
    e_m = parse_actuators(mech, args.e)
    n_m, n_q = mech.n_m, mech.n_q
    if args.from_rigid:
        q0 = np.zeros(n_q)
        q0[:n_m] = e_m
        u = np.zeros(n_m)
        start = "rigid"
    else:
        st = static_equilibrium(mech, e_m=e_m)
        q0, u = st.q, st.u
        start = "static equilibrium"
    if args.drive == "locked":
        prescribed = {name: Hold(q0[i]) for i, name in enumerate(mech.input_names)}
        u = None
    else:
        prescribed = {}
    if n_q - len(prescribed) == 0:
        raise CommandError(f"model {mech.name!r} has no dynamic degrees of freedom with the "
                           f"actuators locked; use --drive force")
    dyn = Dynamics(mech, prescribed=prescribed)
    state0 = np.concatenate((q0, np.zeros(n_q)))
    t_eval = np.linspace(0.0, args.t_end, args.samples)
    wall0 = time.perf_counter()
    res = simulate(dyn, args.t_end, state0, u=u, method=args.method, rtol=args.rtol,
                   atol=args.atol, t_eval=t_eval)
    wall = time.perf_counter() - wall0
    if not res.success:
        from ..errors import ConvergenceError
        raise ConvergenceError(f"integration failed at t = {res.t[-1]:.6g} s: {res.message}")
    # output positions along the run, and of the rigid mechanism (eps = 0) for the deflection
    kin, kin_rigid = Kinematics(mech), Kinematics(mech)
    outs = {k: np.empty((len(res.t), mech.dim)) for k in mech.outputs}
    defl = {k: np.empty(len(res.t)) for k in mech.outputs}
    for j, q in enumerate(res.q):
        x = kin.solve(q, second=False).x
        qr = np.zeros(n_q)
        qr[:n_m] = q[:n_m]
        xr = kin_rigid.solve(qr, second=False).x
        for k in mech.outputs:
            outs[k][j] = mech.output_position(x, k)
            defl[k][j] = np.linalg.norm(outs[k][j] - mech.output_position(xr, k))
    tip = "tip" if "tip" in outs else (next(iter(outs)) if outs else None)
    payload = {
        "model": mech.name,
        "start": start,
        "drive": args.drive,
        "method": args.method,
        "rtol": args.rtol,
        "atol": args.atol,
        "t_final": float(res.t[-1]),
        "q_final": named(mech.q_names, res.q[-1]),
        "outputs_final": {k: v[-1].tolist() for k, v in outs.items()},
        "tip_final": outs[tip][-1].tolist() if tip else None,
        "max_tip_deflection": float(defl[tip].max()) if tip else None,
        "nfev": int(res.nfev),
        "wall_time_s": wall,
        "real_time_factor": float(res.t[-1]) / wall if wall > 0 else None,
    }
    if args.out:
        np.savez(args.out, t=res.t, q=res.q, q_dot=res.q_dot, q_names=np.array(mech.q_names),
                 **{f"output_{k}": v for k, v in outs.items()},
                 **{f"deflection_{k}": v for k, v in defl.items()})
        payload["out"] = args.out
    if args.json:
        print_json(payload)
        return 0
    print(f"simulated {mech.name!r} from {start}, actuators {args.drive}, {args.method} "
          f"(rtol {args.rtol:g}, atol {args.atol:g})")
    print(f"  final time:          {payload['t_final']:.6g} s")
    if tip:
        print(f"  final {tip} position: {fmt_vec(payload['tip_final'])}")
        print(f"  max {tip} deflection: {payload['max_tip_deflection']:.6g} m")
    print(f"  function evaluations: {payload['nfev']}")
    print(f"  wall time:           {wall:.3f} s (real-time factor {payload['real_time_factor']:.3g})")
    if args.out:
        print(f"  saved: {args.out}")
    return 0

