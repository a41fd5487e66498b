"""``flexarm simulate MODEL --t-end T``: time simulation of the nonlinear model (eq. 13).

Initial state: the static equilibrium (default), or with ``--from-rigid`` the
undeformed reference configuration (eps = 0, at rest) released under gravity.
Actuators are locked by default (kinematic inputs prescribed constant,
``Dynamics(M, prescribed={name: Hold(e0)})``); with
``--drive force`` they are force driven with u held constant (the static
holding forces from equilibrium, zero from ``--from-rigid``).

Integrator: with --method Radau (default) the compiled RADAU5 (Radau IIA,
order 5, Hairer and Wanner, Solving ODEs II, sec. IV.8) runs the whole
integration in one compiled call wherever the model allows (locked or
force-driven actuators); --scipy, and the other methods, use
scipy.integrate.solve_ivp.

Default tolerances: rtol 1e-4 and atol 3e-8 m or rad on q; the rates q_dot
get atol * W with W = --rate-scale (60 1/s). A rate error W * atol in a
vibration at W rad/s (about 10 Hz, the paper arm's lowest flexible mode)
is a displacement error atol, so positions and rates are weighted alike for
the slowest vibration and the error test does not spend steps on rate errors
that are small as displacements (measured: about 10 % fewer right-hand sides
than one atol on all components, for the same tip error). With the Newton
tolerance 0.1 (a fraction of the error tolerance; 10-30 % fewer right-hand
sides than scipy's default min(0.03, sqrt(rtol)) for the same error), these
were the cheapest of a measured grid of settings that keep the tip of
`simulate paper_manipulator --from-rigid --t-end 2` within 2e-7 m of a tight
reference (scipy Radau, rtol 1e-10; bench/bench_model.py): 1.8e-7 m with about
2400 right-hand sides, against the target 1e-6 m; atol 4e-8 gives 2.6e-7 m
with 7 % fewer right-hand sides, 1e-7 gives 5.4e-7 m with 19 % fewer.

Reports the final time, final output (tip) position, the largest tip
deflection (distance from the tip of the rigid mechanism with the same
actuator coordinates), solver statistics, wall time and the real-time factor
(simulated seconds per wall-clock second), and in the JSON ``cpu_time_s``, the
process's CPU time of the same integration (what to compare on a shared machine). The wall
time is the integration's only: before it, the same integration over the first 1e-6 of the interval runs
on a separate workspace, which loads (or, on a first run, compiles) the numba
kernels.
"""
import os
import re

import numpy as np

from .common import (add_model_argument, add_json_argument, load, print_json, fmt_vec,
                     positive as _positive)
from .static import add_actuator_argument, parse_actuators
from ..profiles import KINDS as PROFILE_KINDS

from ..response import METHODS, RTOL, ATOL, RATE_SCALE, NEWTON_TOL  # noqa: F401 (docstring: why)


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
    p.add_argument("--drive", action="append", default=[], metavar="MODE|NAME=KIND[:K=V,...]",
                   help="'locked' (default): actuators without a profile locked at their "
                        "initial value, 'force': force driven; or NAME=KIND:K=V,... a "
                        "prescribed-motion profile of actuator NAME (e.g. "
                        "theta=spin_up:omega=6,ts=15; kinds: "
                        + ", ".join(PROFILE_KINDS) + "; docs/model-files.md, Drives); "
                        "repeatable, overrides the model file's drives")
    p.add_argument("--force", action="append", default=[], metavar="NAME=KIND[:K=V,...]",
                   help="a force profile (N or N m) on actuator NAME, added to its held "
                        "force; repeatable")
    add_actuator_argument(p)
    p.add_argument("--method", choices=METHODS, default="Radau",
                   help="integration method (default Radau: compiled where the model allows)")
    p.add_argument("--scipy", action="store_true",
                   help="use scipy's solve_ivp also where the compiled Radau applies")
    p.add_argument("--rtol", type=_positive, default=RTOL, help=f"relative tolerance ({RTOL:g})")
    p.add_argument("--atol", type=_positive, default=ATOL,
                   help=f"absolute tolerance on q, m or rad ({ATOL:g})")
    p.add_argument("--rate-scale", type=_positive, default=RATE_SCALE, metavar="W",
                   help=f"absolute tolerance on q_dot = W * atol, W in 1/s ({RATE_SCALE:g}; "
                        f"see above)")
    p.add_argument("--newton-tol", type=_positive, default=NEWTON_TOL, metavar="K",
                   help=f"compiled Radau: stop Newton when its estimated error is below K "
                        f"times the tolerance ({NEWTON_TOL:g})")
    p.add_argument("--error-norm", choices=("state", "positions"), default="state",
                   help="compiled Radau: measure the error on q and q_dot (state, default) or "
                        "on the node displacements it causes (positions: atol in m, "
                        "--rate-scale unused; for finely meshed links on the banded path, "
                        "whose step count then does not grow with the mesh)")
    p.add_argument("--samples", type=int, default=201,
                   help="output samples for deflection and --out (default 201)")
    p.add_argument("--out", metavar="FILE.npz",
                   help="save t, q, q_dot, names and outputs to FILE.npz (a NumPy archive; an "
                        "existing directory DIR gets DIR/<model>.npz; any other name is refused)")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args):
    from ..response import simulate_model
    from ..numba_cache import compile_lock
    from . import CommandError
    if args.samples < 2:
        raise CommandError(f"--samples must be >= 2, got {args.samples}")
    if not args.newton_tol < 1:
        raise CommandError(f"--newton-tol must be < 1, got {args.newton_tol:g}")
    mech = load(args)
    e_m = parse_actuators(mech, args.e)
    out = out_path(args.out, mech.name)
    mode, drives = _drives(mech, args)
    for name, d in drives.items():
        if d.mode == "motion" and any(x.partition("=")[0] == name for x in args.e):
            raise CommandError(f"--e {name}: actuator {name!r} has a motion profile "
                               f"({d.profile.kind}); its initial value is the profile's")
    # a first run compiles the kernels (and says so); others wait for it
    run = simulate_model(mech, args.t_end, from_rigid=args.from_rigid, drive_mode=mode,
                         drives=drives, e_m=e_m, method=args.method, use_scipy=args.scipy,
                         rtol=args.rtol, atol=args.atol, rate_scale=args.rate_scale,
                         newton_tol=args.newton_tol, samples=args.samples,
                         compile_lock=compile_lock, error_norm=args.error_norm)
    res, specs, series, defl = run.res, run.specs, run.series, run.deflection
    payload = run.summary
    outs = {k: series[k] for k in mech.outputs}
    tip = "tip" if "tip" in outs else (next(iter(outs)) if outs else None)
    wall, start = payload["wall_time_s"], payload["start"]
    if out:
        np.savez(out, t=res.t, q=res.q, q_dot=res.q_dot, q_names=np.array(mech.q_names),
                 **{f"output_{k}": v for k, v in series.items()},
                 **{f"deflection_{k}": v for k, v in defl.items()})
        payload["out"] = out
        if series:
            payload["plot"] = plot_outputs(out, res.t, series, specs, mech.name)
    if args.json:
        print_json(payload)
        return 0
    driven = "".join(f", {n} {d.mode} {d.profile.kind}" for n, d in drives.items())
    tols = (f"atol {args.atol:g} m on the node displacements" if args.error_norm == "positions"
            else f"atol {args.atol:g} on q, {args.atol * args.rate_scale:g} on q_dot")
    print(f"simulated {mech.name!r} from {start}, actuators {mode}{driven}, "
          f"{payload['integrator']} (rtol {args.rtol:g}, {tols})")
    print(f"  final time:          {payload['t_final']:.6g} s")
    if tip:
        print(f"  final {tip} position: {fmt_vec(payload['tip_final'])}")
        print(f"  max {tip} deflection: {payload['max_tip_deflection']:.6g} m")
    steps = res.stats.get("n_steps")
    print(f"  function evaluations: {payload['nfev']}"
          + (f" ({steps} steps, {res.stats['njev']} Jacobians)" if steps is not None else ""))
    print(f"  wall time:           {wall:.3f} s (real-time factor {payload['real_time_factor']:.3g})")
    for k, o in specs.items():
        if k in outs:
            continue
        ex = payload["extrema"][k]
        peak = ", ".join(f"{e['max_abs']:.6g} at {e['t_max_abs']:.4g} s" for e in ex.values())
        print(f"  output {k} ({o.kind}, {o.unit}): final {fmt_vec(series[k][-1], o.unit)}, "
              f"peak |.| {peak}")
    if out:
        print(f"  saved: {out}" + (f", plot {payload['plot']}" if series else ""))
    return 0


def _drives(mech, args):
    """('locked' or 'force', {actuator: Drive}): the model file's drives, then the options'."""
    from ..profiles import parse_cli_drive
    from ..invdyn import plan_task
    mode = "locked"
    drives = dict(mech.drives)
    for item in args.drive:
        if item in ("locked", "force"):
            mode = item
            continue
        d = parse_cli_drive(mech, item, "--drive", "motion", plan_task)
        drives[d.actuator] = d
    for item in args.force:
        d = parse_cli_drive(mech, item, "--force", "force", plan_task)
        drives[d.actuator] = d
    return mode, drives


def plot_outputs(npz_path, t, series, specs, title):
    """Plot every output's components against time into a PNG beside ``npz_path``."""
    import os
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    png = os.path.splitext(npz_path)[0] + ".png"
    n = len(series)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n + 0.6), sharex=True, squeeze=False)
    for ax, (k, v) in zip(axes[:, 0], series.items()):
        o = specs[k]
        for c in range(v.shape[1]):
            ax.plot(t, v[:, c], label=f"{k}[{c}]" if v.shape[1] > 1 else k)
        ax.set_ylabel(f"{k} ({o.unit})")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(f"{title}: outputs ({', '.join(specs[k].kind for k in series)})")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return png


def out_path(out, model_name):
    """The file ``--out`` names, checked before anything is computed.

    ``FILE.npz`` (its directory must exist) is written as given; an existing
    directory DIR gets ``DIR/<model>.npz``; any other name is refused, since
    NumPy would silently append ``.npz`` to it.
    """
    from . import CommandError
    if out is None:
        return None
    if os.path.isdir(out):
        stem = re.sub(r"[^A-Za-z0-9_.-]", "_", model_name) or "simulation"
        path = os.path.join(out, stem + ".npz")
        if os.path.isdir(path):
            raise CommandError(f"--out: {path!r} (the file for directory {out!r}) is a directory")
    elif out.lower().endswith(".npz") and not out.endswith(os.sep):
        path = out
    else:
        raise CommandError(f"--out: expected a FILE.npz or an existing directory, got {out!r} "
                           f"(the result is a NumPy .npz archive)")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise CommandError(f"--out: directory {os.path.dirname(path) or '.'!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise CommandError(f"--out: directory {os.path.dirname(path) or '.'!r} is not writable")
    return path
