"""``flexarm modes MODEL [--at-time T] [--json]``: natural frequencies from LINEAR.

For a model with a task the nominal point is the planned rigid-link
trajectory (INVDYN) at time T (default 0, the start A); for a model without
one it is the static equilibrium with the actuators at 0 (eq. 15 about
q0 = static, q0_dot = q0_dd = 0).

* constrained modes (eq. 18): actuators locked, stiffness K0 + K0N + G0;
* system modes: the full homogeneous eq. 15 with the actuators free
  (du = 0), with damping ratios; a free actuator without restoring force is a
  rigid-body mode at 0 Hz (damping ratio null in JSON).

Every mode of a small model is computed (dense eigensolvers). A model of more than
LARGE_N_Q (96) coordinates, such as a finely meshed beam, gets its lowest modes only
(--count, default 12) from shift-invert Lanczos and Arnoldi (docs/linear.md, Large models);
--count N asks for N lowest modes of any model. Loads marked `release: true` (they only
hold the initial state of a simulation) are not in the static equilibrium here.
"""
import numpy as np

from ..linear import LARGE_N_Q
from .common import add_model_argument, add_json_argument, load, print_json, named, require_finite


#: modes reported by default for a model of more than LARGE_N_Q coordinates
LARGE_COUNT = 12


def register(subparsers):
    p = subparsers.add_parser("modes", help="constrained and system natural frequencies",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    add_model_argument(p)
    p.add_argument("--at-time", type=float, default=None, metavar="T",
                   help="time on the model's task trajectory (s, default 0)")
    p.add_argument("--count", type=int, default=None, metavar="N",
                   help=f"report the N lowest modes (default: all; the lowest "
                        f"{LARGE_COUNT} for a model of more than {LARGE_N_Q} coordinates)")
    add_json_argument(p)
    p.set_defaults(func=run)


def plan_of(mech, dt=None):
    """The task plan of a model (coarse sampling: only exact re-evaluation is used)."""
    from ..invdyn import plan_task
    duration = float(mech.task["duration"]) if "duration" in mech.task else 1.0
    return plan_task(mech, dt=dt or min(0.01, duration / 100))


def nominal_point(mech, at_time):
    """(q0, q0_dot, q0_dd, description, time) for the modes and linearize commands."""
    from . import CommandError
    if getattr(mech, "task", None):
        plan = plan_of(mech)
        t = 0.0 if at_time is None else float(at_time)
        if not (np.isfinite(t) and 0.0 <= t <= plan.duration):
            raise CommandError(f"--at-time must lie in [0, {plan.duration:g}] s (the task), "
                               f"got {at_time}")
        q0, qd, qdd = plan.nominal(t)
        return q0, qd, qdd, f"task trajectory at t = {t:g} s", t
    if at_time is not None:
        raise CommandError(f"model {mech.name!r} has no task, so --at-time has no trajectory "
                           f"to refer to; omit it to use the static equilibrium")
    from ..statics import static_equilibrium
    st = static_equilibrium(mech, release_loads=False)
    z = np.zeros(mech.n_q)
    return st.q, z, z.copy(), "static equilibrium", None


def run(args):
    from ..linear import linearize
    from . import CommandError
    if args.count is not None and args.count < 1:
        raise CommandError(f"--count must be a positive integer, got {args.count}")
    mech = load(args)
    count = args.count
    if count is None and mech.n_q > LARGE_N_Q:
        count = LARGE_COUNT
    q0, qd, qdd, where, t = nominal_point(mech, args.at_time)
    lm = linearize(mech, q0, qd, qdd, t=t)
    fc, _ = lm.constrained_modes(count=count)
    fs, zs = lm.system_modes(count=count)
    ctrl, coupling = lm.controllability(count=count)
    require_finite("modes", constrained_frequencies=fc, system_frequencies=fs)
    payload = {
        "model": mech.name,
        "nominal": where,
        "time": t,
        "count": count,
        "constrained_hz": fc,
        "system_hz": fs,
        "system_damping_ratio": zs,
        "flexible_modes_controllable": ctrl,
        "min_modal_coupling": coupling,
        "q0": named(mech.q_names, q0),
    }
    if args.json:
        print_json(payload)
        return 0
    print(f"modes of {mech.name!r} about the {where}"
          + (f" (the {count} lowest)" if count is not None else ""))
    print("  constrained (actuators locked), Hz:")
    print("    " + (", ".join(f"{f:.6g}" for f in fc) or "none (no flexible DOFs)"))
    print("  system (actuators free), Hz [damping ratio]:")
    for f, z in zip(fs, zs):
        print(f"    {f:12.6g}  [{'-' if not np.isfinite(z) else f'{z:.4g}'}]")
    if mech.n_eps:
        print(f"  flexible modes controllable from the actuators: {'yes' if ctrl else 'NO'} "
              f"(smallest modal coupling {coupling:.3g})")
    return 0
