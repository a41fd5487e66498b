"""``flexarm static MODEL [--json]``: static equilibrium under gravity and loads.

The actuator coordinates e^m are held at their reference values (0, the
geometry of the model file) unless given with ``--e NAME=VALUE``; Newton on
the flexible coordinates gives eps (docs/formulation.md, STATIC), and the actuator
forces u that hold the configuration (N or N m, dual to e^m, eq. 11-12).
"""
from .common import (add_model_argument, add_json_argument, load, print_json, named, fmt_vec,
                     require_finite)


def register(subparsers):
    p = subparsers.add_parser("static", help="static equilibrium under gravity",
                              description="Static equilibrium of a model with the actuators "
                                          "held: equilibrium q by name, holding forces u by "
                                          "actuator, output (tip) positions.")
    add_model_argument(p)
    add_actuator_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)


def add_actuator_argument(p):
    p.add_argument("--e", metavar="NAME=VALUE", action="append", default=[],
                   help="hold actuator NAME at VALUE (m or rad) instead of 0; repeatable")


def parse_actuators(mech, items):
    """Actuator vector e^m (n_m,) from ``NAME=VALUE`` strings (others 0)."""
    import numpy as np
    from .import CommandError
    e_m = np.zeros(mech.n_m)
    for item in items:
        name, sep, val = item.partition("=")
        if not sep:
            raise CommandError(f"--e expects NAME=VALUE, got {item!r}")
        if name not in mech.input_names:
            raise CommandError(f"--e: {name!r} is not an actuator; actuators: "
                               f"{', '.join(mech.input_names) or 'none'}")
        try:
            e_m[mech.input_names.index(name)] = float(val)
        except ValueError:
            raise CommandError(f"--e {name}: {val!r} is not a number") from None
    return e_m


def run(args):
    from ..statics import static_equilibrium
    mech = load(args)
    e_m = parse_actuators(mech, args.e)
    st = static_equilibrium(mech, e_m=e_m)
    require_finite("static equilibrium", q=st.q, u=st.u, x=st.x)
    outputs = {k: mech.output_position(st.x, k).tolist() for k in mech.outputs}
    payload = {
        "model": mech.name,
        "q": named(mech.q_names, st.q),
        "u": named(mech.input_names, st.u),
        "outputs": outputs,
        "tip": outputs.get("tip"),
        "iterations": st.iterations,
        "residual": st.residual,
    }
    if args.json:
        print_json(payload)
        return 0
    print(f"static equilibrium of {mech.name!r} ({st.iterations} Newton iterations, "
          f"residual {st.residual:.3g})")
    width = max([len(n) for n in mech.q_names] + [4])
    if mech.q_names:
        print("  q:")
        for n, v in payload["q"].items():
            print(f"    {n:<{width}}  {v: .9g}")
    if mech.input_names:
        print("  u (holding forces, N or N m):")
        for n, v in payload["u"].items():
            print(f"    {n:<{width}}  {v: .9g}")
    for k, p in outputs.items():
        print(f"  {k}: {fmt_vec(p)}")
    return 0
