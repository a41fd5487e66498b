"""``flexarm modes MODEL [--at-time T] [--json]``: natural frequencies from LINEAR.

For a model with a task the nominal point is the planned rigid-link
trajectory (INVDYN) at time T (default 0, the start A); for a model without
one it is the static equilibrium with the actuators at 0 (eq. 15 about
q0 = static, q0_dot = q0_dd = 0).

* constrained modes (eq. 18): actuators locked, stiffness K0 + K0N + G0;
* system modes: the full homogeneous eq. 15 with the actuators free
  (du = 0), with damping ratios; a free actuator without restoring force is a
  rigid-body mode at 0 Hz (damping ratio null in JSON).
"""
import numpy as np

from .common import add_model_argument, add_json_argument, load, print_json, named, require_finite


def register(subparsers):
    p = subparsers.add_parser("modes", help="constrained and system natural frequencies",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    add_model_argument(p)
    p.add_argument("--at-time", type=float, default=None, metavar="T",
                   help="time on the model's task trajectory (s, default 0)")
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
    st = static_equilibrium(mech)
    z = np.zeros(mech.n_q)
    return st.q, z, z.copy(), "static equilibrium", None


def run(args):
    from ..linear import linearize
    mech = load(args)
    q0, qd, qdd, where, t = nominal_point(mech, args.at_time)
    lm = linearize(mech, q0, qd, qdd, t=t)
    fc, _ = lm.constrained_modes()
    fs, zs = lm.system_modes()
    ctrl, coupling = lm.controllability()
    require_finite("modes", constrained_frequencies=fc, system_frequencies=fs)
    payload = {
        "model": mech.name,
        "nominal": where,
        "time": t,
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
    print(f"modes of {mech.name!r} about the {where}")
    print("  constrained (actuators locked), Hz:")
    print("    " + (", ".join(f"{f:.6g}" for f in fc) or "none (no flexible DOFs)"))
    print("  system (actuators free), Hz [damping ratio]:")
    for f, z in zip(fs, zs):
        print(f"    {f:12.6g}  [{'-' if not np.isfinite(z) else f'{z:.4g}'}]")
    if mech.n_eps:
        print(f"  flexible modes controllable from the actuators: {'yes' if ctrl else 'NO'} "
              f"(smallest modal coupling {coupling:.3g})")
    return 0
