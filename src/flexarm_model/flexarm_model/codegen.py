"""Generate :mod:`flexarm_model.kernels.element_kernels` from the elements' own functions.

Every element type's deformation function e = D(x) and mass coordinates w = W(x) are
written once, in its class in :mod:`flexarm_model.elements` (with the jet algebra of
:mod:`flexarm_model.jets`). This module evaluates those same methods symbolically
(:mod:`flexarm_model.elements.symbolic`), and prints, with common subexpressions eliminated
(sympy's ``cse``), the compiled passes the kernels need per element type:

``<name>_values``     e = D(x) (KIN's chord residuals)
``<name>_jacobian``   e and D_x (KIN's Newton matrix, DF)
``<name>_curvature``  ((D^2 e) a) a (KIN's convective term, paper eq. 8)
``<name>_all``        w, D_x w and ((D^2 w) a) a of a mass element together (eq. 13)

and the dispatch of a table's type codes to them, from the one table :data:`DEFORMATIONS`,
:data:`MASSES` below. The generated module is committed (the kernel cache is keyed on the
subpackage's sources); regenerate it after editing an element's functions with::

    python -m flexarm_model.codegen            # rewrite kernels/element_kernels.py
    python -m flexarm_model.codegen --check    # exit 1 if the committed file is stale

test/model/test_codegen.py checks that regenerating reproduces the committed file exactly.
Needs sympy (requirements-dev.txt): generation is a development step, the package itself
does not import sympy.
"""
import argparse
import os
import re
import sys

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from .elements import (EulerNormalization, NodeInertia, PlanarBeam, PlanarHinge, PointMass,
                       SpatialBeam, SpatialHinge, Truss)
from .elements.symbolic import SymbolicCoordinates, symbolic_element

#: deformation element types: (name of the generated functions, element class, dim);
#: the type code is the class's own (:meth:`~flexarm_model.elements.Element.kernel_layout`).
#: A subclass that keeps its parent's deformation function (SliderTruss, SpringDamper, the
#: flexible hinges) keeps its code too and needs no entry.
DEFORMATIONS = (
    ("truss2", Truss, 2, {}),
    ("truss3", Truss, 3, {}),
    ("planar_beam", PlanarBeam, 2, {}),
    ("spatial_beam", SpatialBeam, 3, {}),
    ("planar_hinge", PlanarHinge, 2, {}),
    ("spatial_hinge", SpatialHinge, 3, {}),
    ("euler_norm", EulerNormalization, 3, {}),
)

#: mass element types: as :data:`DEFORMATIONS`, the last entry the attributes that choose the
#: variant (a beam with or without rotary inertia). A drive inertia's mass coordinates are
#: its actuator's deformations (code DRIVE_BASE + t): dispatched to the deformation passes.
MASSES = (
    ("point_mass2", PointMass, 2, {}),
    ("point_mass3", PointMass, 3, {}),
    ("node_inertia2", NodeInertia, 2, {}),
    ("node_inertia3", NodeInertia, 3, {}),
    ("beam_mass2", PlanarBeam, 2, {"_rotary": None}),
    ("beam_mass_rotary2", PlanarBeam, 2, {"_rotary": True}),
    ("beam_mass3", SpatialBeam, 3, {"_rotary": None}),
    ("beam_mass_rotary3", SpatialBeam, 3, {"_rotary": True}),
)

TARGET = os.path.join(os.path.dirname(__file__), "kernels", "element_kernels.py")


class _Printer(PythonCodePrinter):
    """Python source numba compiles: math functions, exact float literals."""

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Rational(self, expr):
        if expr.q == 1:
            return str(expr.p)
        return repr(expr.p / expr.q)

    def _print_Symbol(self, expr):
        return expr.name


_PRINT = _Printer({"standard": "python3"})


def _load(sym):
    """The source line that loads an input symbol from the kernel's arguments."""
    n = sym.name
    if n.startswith("xe_"):
        return f"{n} = xe[{n[3:]}]"
    if n.startswith("ad_"):
        return f"{n} = ad[{n[3:]}]"
    if n.startswith("par_"):
        return f"{n} = par[k, {n[4:]}]"
    if n.startswith("Q"):
        r, i, c = n[1:].split("_")
        return f"{n} = Q[{r}, {i}, {c}]"
    raise ValueError(f"codegen: no source for the input symbol {n}")


#: the director primitive (kernels/directors.py) each pass calls: name, arguments
_DIRECTOR = {"values": ("director_values", "xe, {o}, bases, k, {b}, Q, {r}"),
             "jacobian": ("director_gradient", "xe, {o}, bases, k, {b}, Q, {r}"),
             "rates": ("director_rates", "xe, ad, {o}, bases, k, {b}, Q, {r}")}


def _body(outputs, tape, directors=(), kind="values", zero_rows=0, n_x=0):
    """Lines computing ``target = expr`` for every (target, expr) in ``outputs``; first the
    calls of the director primitive for the directors they use (``directors``: (o, b) of
    director r, ``kind``: which primitive; ``zero_rows``: the rows of g, n_x columns, to zero
    first when the outputs include the gradient g)."""
    defs = tape.defs
    needed, stack = set(), [s for _, e in outputs for s in sp.sympify(e).free_symbols]
    while stack:
        s = stack.pop()
        if s in defs and s not in needed:
            needed.add(s)
            stack.extend(defs[s].free_symbols)
    tape_syms = [s for s in defs if s in needed]
    exprs = [defs[s] for s in tape_syms] + [sp.sympify(e) for _, e in outputs]
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("w"), order="none")
    assign = [(s, e) for s, e in repl] + list(zip(tape_syms, red[:len(tape_syms)]))
    # order the intermediates so that each follows what it uses
    pending = dict(assign)
    done, lines = set(), []

    def emit(s):
        if s in done:
            return
        done.add(s)
        for dep in sorted(pending[s].free_symbols, key=lambda x: x.name):
            if dep in pending:
                emit(dep)
        lines.append(f"{s.name} = {_PRINT.doprint(pending[s])}")

    for s, _ in assign:
        emit(s)
    outs = []
    for (target, _), e in zip(outputs, red[len(tape_syms):]):
        if e.is_Number:
            if e == 0 and target.startswith("g["):
                continue   # the gradient block is zeroed first (zero_rows)
            outs.append(f"{target} = {float(e)!r}")
        else:
            outs.append(f"{target} = {_PRINT.doprint(e)}")
    used = set()
    for e in list(pending.values()) + list(red[len(tape_syms):]):
        used |= {s for s in sp.sympify(e).free_symbols if s not in pending}
    loads = [_load(s) for s in sorted(used, key=lambda s: (s.name[0], len(s.name), s.name))]
    fname, args = _DIRECTOR[kind]
    calls = [f"{fname}({args.format(o=o, b=b, r=r)})" for r, (o, b) in enumerate(directors)
             if any(s.name.startswith(f"Q{r}_") for s in used)]
    if zero_rows:
        # one loop instead of a statement per structural zero: numba's compile time grows
        # faster than linearly with a function's statements
        calls = [f"for i in range({zero_rows}):", f"    for j in range({n_x}):",
                 "        g[i, j] = 0.0"] + calls
    return calls + loads + lines + outs


def _passes(name, el, jet, xs, mass=False):
    """The generated functions of one element type, as source text: the three passes of a
    deformation element, the ``_all`` pass of a mass element (all that eq. 13 uses)."""
    m, n_x = len(jet.v), el.n_x
    doc = f"{type(el).__name__} (dim {el.dim})"
    out = []

    def fn(suffix, args, what, outputs):
        kind = {"values": "values", "jacobian": "jacobian"}.get(suffix, "rates")
        grads = suffix in ("jacobian", "all")
        lines = _body(outputs, jet.tape, xs.directors, kind, m if grads else 0, n_x)
        out.append(f"\n\n@kernel\ndef {name}_{suffix}({args}):\n"
                   f'    """{what} of the {doc}: {m} rows, {n_x} coordinates (generated)."""\n'
                   + "".join(f"    {ln}\n" for ln in lines))

    grad = [(f"g[{i}, {j}]", jet.g[i][j]) for i in range(m) for j in range(n_x)]
    if mass:
        calls, rows = _mass_primitives(jet, xs)
        if calls:
            # every row a position or a scaled director: primitive calls only
            zero = [f"for i in range({m}):", f"    for j in range({n_x}):", "        g[i, j] = 0.0"]
            out.append(f"\n\n@kernel\ndef {name}_all(xe, ad, par, bases, k, v, r0, g, s, Q):\n"
                       f'    """Mass coordinates, gradient and second rate of the {doc}: {m} rows, '
                       f'{n_x} coordinates (generated)."""\n'
                       + "".join(f"    {ln}\n" for ln in zero + calls))
            return out
        fn("all", "xe, ad, par, bases, k, v, r0, g, s, Q", "Mass coordinates, gradient and second rate",
           [(f"v[r0 + {i}]", jet.v[i]) for i in range(m)] + grad
           + [(f"s[r0 + {i}]", jet.c[i]) for i in range(m)])
        return out
    fn("values", "xe, par, bases, k, out, r0, Q", "Values e",
       [(f"out[r0 + {i}]", jet.v[i]) for i in range(m)])
    fn("jacobian", "xe, par, bases, k, out, r0, g, Q", "Values e and gradient g",
       [(f"out[r0 + {i}]", jet.v[i]) for i in range(m)] + grad)
    fn("curvature", "xe, ad, par, bases, k, out, r0, Q", "Second rate ((D^2 e) a) a",
       [(f"out[r0 + {i}]", jet.c[i]) for i in range(m)])
    return out


def _mass_primitives(jet, xs):
    """Calls of kernels/directors.py's mass_point / mass_director writing every row of a mass
    element whose rows are all positions or constant multiples of spatial directors (each a
    few statements instead of one per entry); ([], None) if some row is neither."""
    o, calls, i, m = jet.origin, [], 0, len(jet.v)
    while i < m:
        if o[i] is None:
            return [], None
        if o[i][0] == "coord" and o[i][2] == 1:
            j = i
            while j < m and o[j] is not None and o[j][0] == "coord" and o[j][2] == 1 \
                    and o[j][1] == o[i][1] + (j - i):
                j += 1
            calls.append(f"mass_point(xe, ad, {o[i][1]}, {j - i}, v, r0 + {i}, g, {i}, s)")
            i = j
            continue
        if o[i][0] == "dir" and i + 2 < m and all(
                o[i + c] is not None and o[i + c][0] == "dir" and o[i + c][1] == o[i][1]
                and o[i + c][2] == c and o[i + c][3] == o[i][3] for c in range(3)):
            off, b = xs.directors[o[i][1]]
            sc = o[i][3]
            scale = repr(float(sc)) if sc.is_Number else re.sub(r"\bpar_(\d+)\b", r"par[k, \1]",
                                                                _PRINT.doprint(sc))
            calls.append(f"mass_director(xe, ad, {off}, bases, k, {b}, {scale}, v, r0 + {i}, g, {i}, s)")
            i += 3
            continue
        return [], None
    return calls, m


def _symbolic(cls, dim, structure, mass):
    el, code, _, _ = symbolic_element(cls, dim, mass=mass, **structure)
    xs = SymbolicCoordinates(el.n_x)
    jet = el.mass_coordinates(xs, True) if mass else el.deformations(xs, True)
    return el, code, jet, xs


def _dispatch(fname, args, call_args, entries, drive=None):
    """An if chain over (type code, dim) calling the generated functions of ``entries``."""
    lines = [f"\n\n@kernel(inline=True)\ndef {fname}(t, dim, {args}):\n"]
    by_code = {}
    for code, dim, name in entries:
        by_code.setdefault(code, []).append((dim, name))
    first = True
    for code, variants in by_code.items():
        lines.append(f"    {'if' if first else 'elif'} t == {code}:\n")
        first = False
        if len(variants) == 1:
            lines.append(f"        {variants[0][1]}({call_args})\n")
            continue
        for i, (dim, name) in enumerate(variants):
            head = "if" if i == 0 else ("elif" if i < len(variants) - 1 else "else")
            cond = f" dim == {dim}" if head != "else" else ""
            lines.append(f"        {head}{cond}:\n            {name}({call_args})\n")
    if drive:
        lines.append(f"    elif t >= DRIVE_BASE:\n        {drive}\n")
    return "".join(lines)


# a deformation element's values, gradient and second rate together (CompiledElements, a
# drive inertia's mass coordinates): off eq. 13's path, so the two passes instead of a third
_ELEMENT_ALL = '''

@kernel(inline=True)
def element_all(t, dim, xe, ad, par, bases, k, v, r0, g, s, Q):
    element_jacobian(t, dim, xe, par, bases, k, v, r0, g, Q)
    element_curvature(t, dim, xe, ad, par, bases, k, s, r0, Q)
'''


def generate():
    """The text of kernels/element_kernels.py."""
    funcs, d_entries, m_entries, codes = [], [], [], {"DRIVE_BASE"}
    n_rows, n_cols, n_dirs = 0, 0, 0
    for name, cls, dim, structure in DEFORMATIONS:
        el, code, jet, xs = _symbolic(cls, dim, structure, False)
        funcs += _passes(name, el, jet, xs)
        d_entries.append((code, dim, name))
        codes.add(code)
        n_rows, n_cols = max(n_rows, len(jet.v)), max(n_cols, el.n_x)
        n_dirs = max(n_dirs, len(xs.directors))
    for name, cls, dim, structure in MASSES:
        el, code, jet, xs = _symbolic(cls, dim, structure, True)
        funcs += _passes(name, el, jet, xs, mass=True)
        m_entries.append((code, dim, name))
        codes.add(code)
        n_rows, n_cols = max(n_rows, len(jet.v)), max(n_cols, el.n_x)
        n_dirs = max(n_dirs, len(xs.directors))
    disp = [
        _dispatch("element_values", "xe, par, bases, k, out, r0, Q",
                  "xe, par, bases, k, out, r0, Q", [(c, d, f"{n}_values") for c, d, n in d_entries]),
        _dispatch("element_jacobian", "xe, par, bases, k, out, r0, g, Q",
                  "xe, par, bases, k, out, r0, g, Q",
                  [(c, d, f"{n}_jacobian") for c, d, n in d_entries]),
        _dispatch("element_curvature", "xe, ad, par, bases, k, out, r0, Q",
                  "xe, ad, par, bases, k, out, r0, Q",
                  [(c, d, f"{n}_curvature") for c, d, n in d_entries]),
        _ELEMENT_ALL,
        _dispatch("mass_all", "xe, ad, par, bases, k, v, r0, g, s, Q",
                  "xe, ad, par, bases, k, v, r0, g, s, Q",
                  [(c, d, f"{n}_all") for c, d, n in m_entries],
                  drive="element_all(t - DRIVE_BASE, dim, xe, ad, par, bases, k, v, r0, g, s, Q)"),
    ]
    head = f'''"""The compiled passes of every element type, GENERATED by flexarm_model.codegen: do not edit.

Source: the deformation functions and mass coordinates of the element classes in
flexarm_model/elements (one source per element type). After editing one, regenerate with
``python -m flexarm_model.codegen``; test/model/test_codegen.py fails while this file is stale.

Per deformation element type ``<name>_values`` (e), ``<name>_jacobian`` (e and D_x, rows of g
over the element coordinates) and ``<name>_curvature`` (((D^2 e) a) a); per mass element type
``<name>_all`` (w, D_x w and ((D^2 w) a) a), indexing the tables directly (``par[k, i]``); the
spatial directors R(lam) b come from the primitive of :mod:`.directors` (scratch Q); the dispatchers
:func:`element_values`, :func:`element_jacobian`, :func:`element_curvature`,
:func:`element_all` and :func:`mass_all` pick them by type code and dimension.
"""
# ruff: noqa
import math

from .codes import {", ".join(sorted(codes))}, kernel
from .directors import (director_gradient, director_rates, director_values, mass_director,
                        mass_point)

#: the most rows, element coordinates and directors of any element type: the scratch sizes,
#: g (MAX_ROWS, MAX_COORDS) and Q (MAX_DIRECTORS, 3, 7)
MAX_ROWS, MAX_COORDS, MAX_DIRECTORS = {n_rows}, {n_cols}, {n_dirs}
'''
    return head + "".join(funcs) + "".join(disp)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m flexarm_model.codegen", description=__doc__.split("\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if the committed file differs")
    args = p.parse_args(argv)
    text = generate()
    if args.check:
        with open(TARGET) as f:
            same = f.read() == text
        print(f"{TARGET}: {'up to date' if same else 'STALE: run python -m flexarm_model.codegen'}")
        return 0 if same else 1
    with open(TARGET, "w") as f:
        f.write(text)
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
