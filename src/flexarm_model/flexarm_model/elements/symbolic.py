"""Symbolic evaluation of an element's own deformation function (the kernel generator's input).

An element's :meth:`~flexarm_model.elements.Element.deformations` and
:meth:`~flexarm_model.elements.Element.mass_coordinates` are written once, with the
primitives :meth:`~flexarm_model.elements.Element.point`,
:meth:`~flexarm_model.elements.Element.coordinates` and
:meth:`~flexarm_model.elements.Element.direction` and the jet algebra of
:class:`flexarm_model.jets.Jet`. Called with :class:`SymbolicCoordinates` instead of numbers
(and its kernel parameters replaced by symbols, :func:`symbolic_element`), the same source
returns a :class:`SymJet`: sympy expressions of the values v, the gradient g over the
element coordinates, and the first and second rates d, c along a direction a (x_dot), so
that c = ((D^2 e) a) a (paper eq. 8). :mod:`flexarm_model.codegen` prints them as the
compiled passes of :mod:`flexarm_model.kernels.element_kernels`.

Nonlinear functions (sqrt, 1/v, atan2, sin, cos) are bound to fresh symbols on a tape, so
that sympy never merges them into powers such as v**(-3/2) and the generated code keeps the
chain rule's structure (one sqrt, one division per chord).

Needs sympy (a development dependency: only the generator imports this module).
"""
import sympy as sp


class Tape:
    """Ordered definitions ``symbol = expression`` of the nonlinear intermediates."""

    def __init__(self):
        self.defs = {}

    def bind(self, expr, stem):
        s = sp.Symbol(f"{stem}{len(self.defs)}", real=True)
        self.defs[s] = expr
        return s


class SymJet:
    """m scalar functions with value v, rates d, c along a and gradient g (lists of exprs).

    The rules are those of :class:`flexarm_model.jets.Jet` restricted to one direction:
    a product has c = c_a b + a c_b + 2 d_a d_b, a composition f(u) has
    d = f' d_u, c = f' c_u + f'' d_u^2.
    """

    __slots__ = ("v", "d", "c", "g", "tape", "origin")

    def __init__(self, v, d, c, g, tape, origin=None):
        self.v, self.d, self.c, self.g, self.tape = list(v), list(d), list(c), g, tape
        # per row, when the row is a primitive times a constant: ("coord", j, scale) or
        # ("dir", r, i, scale) (director r's component i); None otherwise. The generator
        # writes such rows of a mass element by a primitive call (kernels/directors.py).
        self.origin = list(origin) if origin is not None else [None] * len(self.v)

    @property
    def n(self):
        return len(self.g[0])

    def _like(self, v, d, c, g):
        return SymJet(v, d, c, g, self.tape)

    def __getitem__(self, i):
        s = slice(i, i + 1) if isinstance(i, int) else i
        out = self._like(self.v[s], self.d[s], self.c[s], self.g[s])
        out.origin = self.origin[s]
        return out

    def __len__(self):
        return len(self.v)

    # -- algebra (same names and broadcasting as jets.Jet) -------------------------
    def __add__(self, o):
        if isinstance(o, SymJet):
            a, b = _broadcast(self, o)
            return self._like([x + y for x, y in zip(a.v, b.v)], [x + y for x, y in zip(a.d, b.d)],
                              [x + y for x, y in zip(a.c, b.c)],
                              [[x + y for x, y in zip(r, s)] for r, s in zip(a.g, b.g)])
        return self._like([x + o for x in self.v], self.d, self.c, self.g)

    __radd__ = __add__

    def __neg__(self):
        return self.scale(-1)

    def __sub__(self, o):
        if isinstance(o, SymJet):
            return self + (-o)
        return self + (-o)

    def scale(self, k):
        """Multiply by a constant (a number or a parameter symbol)."""
        out = self._like([k * x for x in self.v], [k * x for x in self.d], [k * x for x in self.c],
                         [[k * x for x in r] for r in self.g])
        out.origin = [None if o is None else o[:-1] + (o[-1] * k,) for o in self.origin]
        return out

    def __mul__(self, o):
        if not isinstance(o, SymJet):
            return self.scale(o)
        a, b = _broadcast(self, o)
        v, d, c, g = [], [], [], []
        for i in range(len(a.v)):
            av, bv, ad, bd = a.v[i], b.v[i], a.d[i], b.d[i]
            v.append(av * bv)
            d.append(ad * bv + av * bd)
            c.append(a.c[i] * bv + av * b.c[i] + 2 * ad * bd)
            g.append([ga * bv + gb * av for ga, gb in zip(a.g[i], b.g[i])])
        return self._like(v, d, c, g)

    __rmul__ = scale

    def dot(self, o):
        """Scalar jet of the dot product."""
        p = self * o
        return self._like([sp.Add(*p.v)], [sp.Add(*p.d)], [sp.Add(*p.c)],
                          [[sp.Add(*col) for col in zip(*p.g)]])

    def apply(self, f0, f1, f2):
        """Compose with a scalar function of value f0 and derivatives f1, f2 (lists)."""
        return self._like(f0, [a * b for a, b in zip(f1, self.d)],
                          [a * c + b * d * d for a, b, c, d in zip(f1, f2, self.c, self.d)],
                          [[a * x for x in r] for a, r in zip(f1, self.g)])

    def sqrt(self):
        s = [self.tape.bind(sp.sqrt(v), "sq") for v in self.v]
        return self.apply(s, [sp.Rational(1, 2) / x for x in s],
                          [sp.Rational(-1, 4) / (x * v) for x, v in zip(s, self.v)])

    def reciprocal(self):
        r = [self.tape.bind(1 / v, "rc") for v in self.v]
        return self.apply(r, [-x * x for x in r], [2 * x * x * x for x in r])

    def __truediv__(self, o):
        if isinstance(o, SymJet):
            return self * o.reciprocal()
        return self.scale(1 / o)

    def sin(self):
        s = [self.tape.bind(sp.sin(v), "sn") for v in self.v]
        c = [self.tape.bind(sp.cos(v), "cs") for v in self.v]
        return self.apply(s, c, [-x for x in s])

    def cos(self):
        s = [self.tape.bind(sp.sin(v), "sn") for v in self.v]
        c = [self.tape.bind(sp.cos(v), "cs") for v in self.v]
        return self.apply(c, [-x for x in s], [-x for x in c])

    def atan2(self, x):
        """atan2(self, x) of scalar jets (the rules of :func:`flexarm_model.jets.atan2`)."""
        y = self
        x0, y0 = x.v[0], y.v[0]
        r2 = self.tape.bind(x0 * x0 + y0 * y0, "rs")
        v = self.tape.bind(sp.atan2(y0, x0), "at")
        ax, ay = -y0 / r2, x0 / r2
        hxx, hyy, hxy = 2 * x0 * y0 / r2 ** 2, -2 * x0 * y0 / r2 ** 2, (y0 * y0 - x0 * x0) / r2 ** 2
        x1, y1 = x.d[0], y.d[0]
        d = ax * x1 + ay * y1
        c = ax * x.c[0] + ay * y.c[0] + hxx * x1 * x1 + hyy * y1 * y1 + 2 * hxy * x1 * y1
        g = [ax * gx + ay * gy for gx, gy in zip(x.g[0], y.g[0])]
        return self._like([v], [d], [c], [g])

    @staticmethod
    def concat(jets):
        t = jets[0].tape
        return SymJet([v for j in jets for v in j.v], [v for j in jets for v in j.d],
                      [v for j in jets for v in j.c], [r for j in jets for r in j.g], t,
                      [o for j in jets for o in j.origin])


def _broadcast(a, b):
    """A scalar jet (m = 1) broadcasts over a vector one, as in jets.Jet."""
    if len(a.v) == len(b.v):
        return a, b
    if len(a.v) == 1:
        a = a._like(a.v * len(b.v), a.d * len(b.v), a.c * len(b.v), a.g * len(b.v))
    elif len(b.v) == 1:
        b = b._like(b.v * len(a.v), b.d * len(a.v), b.c * len(a.v), b.g * len(a.v))
    else:
        raise ValueError(f"jets of {len(a.v)} and {len(b.v)} rows do not broadcast")
    return a, b


class SymbolicBasis:
    """Stands for ``bases[k, b]`` in an element's kernel parameters (a body vector's
    quadratic forms H, 3 x 4 x 4, spatial)."""

    def __init__(self, b):
        self.b = b


class SymbolicCoordinates:
    """The element coordinates xe (symbols ``xe_j``) and the direction a (``ad_j``)."""

    symbolic = True

    def __init__(self, n):
        self.n = n
        self.x = [sp.Symbol(f"xe_{j}", real=True) for j in range(n)]
        self.a = [sp.Symbol(f"ad_{j}", real=True) for j in range(n)]
        self.tape = Tape()
        self.directors = []   # (offset of lam in xe, basis index) of each director3

    def coordinates(self, start, size):
        """Jet of the coordinates xe[start:start+size] (linear)."""
        g = [[1 if j == start + i else 0 for j in range(self.n)] for i in range(size)]
        return SymJet(self.x[start:start + size], self.a[start:start + size], [0] * size, g,
                      self.tape, [("coord", start + i, sp.Integer(1)) for i in range(size)])

    def direction3(self, o, basis):
        """R(lam) b with lam = xe[o:o+4] (spatial): director r of the element, computed in
        the compiled code by a primitive (:mod:`flexarm_model.kernels.directors`: the
        quadratic forms lam^T H_i lam, their rates and the gradient 2 H lam) into row r of
        a scratch array Q (3 x 7: value, rate, second rate, gradient over lam); here the
        symbols ``Q{r}_{i}_{c}`` of those entries."""
        r = len(self.directors)
        self.directors.append((o, basis.b))

        def q(i, c):
            return sp.Symbol(f"Q{r}_{i}_{c}", real=True)

        g = []
        for i in range(3):
            row = [0] * self.n
            for j in range(4):
                row[o + j] = q(i, 3 + j)
            g.append(row)
        return SymJet([q(i, 0) for i in range(3)], [q(i, 1) for i in range(3)],
                      [q(i, 2) for i in range(3)], g, self.tape,
                      [("dir", r, i, sp.Integer(1)) for i in range(3)])

    def direction2(self, o, offset):
        """(cos(phi + offset), sin(phi + offset)) with phi = xe[o]."""
        phi, w = self.x[o] + offset, self.a[o]
        cs = self.tape.bind(sp.cos(phi), "cs")
        sn = self.tape.bind(sp.sin(phi), "sn")
        g = [[0] * self.n, [0] * self.n]
        g[0][o], g[1][o] = -sn, cs
        return SymJet([cs, sn], [-sn * w, cs * w], [-cs * w * w, -sn * w * w], g, self.tape)


def symbolic_element(cls, dim, mass=False, **structure):
    """An uninitialized ``cls`` element whose kernel parameters are symbols.

    ``structure`` sets the attributes that choose a variant before the layout is read (a
    beam's rotary inertia). Returns ``(element, code_name, n_par, n_bases)``: par[k, i]
    is the symbol ``par_i``, bases[k, b] a :class:`SymbolicBasis`.
    """
    from .base import Element, set_parameter, slot_size
    el = cls.__new__(cls)
    Element.__init__(el, "symbolic", tuple(f"n{i}" for i in range(len(cls.slots))), dim)
    for k, v in structure.items():
        setattr(el, k, v)
    code, par, bases = el.mass_kernel_layout() if mass else el.kernel_layout()
    for i, name in enumerate(par):
        set_parameter(el, name, sp.Symbol(f"par_{i}", real=True))
    for b, name in enumerate(bases):
        set_parameter(el, name, SymbolicBasis(b))
    assert el.n_x == sum(slot_size(s, dim) for s in cls.slots)
    return el, code, len(par), len(bases)
