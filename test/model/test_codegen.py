"""The generated element kernels (flexarm_model.codegen -> kernels/element_kernels.py).

* Regenerating from the element classes reproduces the committed module exactly (an edit
  of an element's deformation function without regenerating fails here).
* Independent of the generator: the compiled passes of every element type in the
  generator's table, called one element at a time, against central differences of the
  compiled values (the gradient; the second rate ((D^2 e) a) a against the second
  difference of e along a), the ``_all`` pass against the separate passes, and the
  compiled deformations invariant under rigid motion (docs/formulation.md, "Elements").
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model.elements import (EulerNormalization, NodeInertia, PlanarBeam, PlanarHinge,
                                    PointMass, SpatialBeam, SpatialHinge, Truss)

from modelkit import (TOL_FD, central_jacobian, perturb, quat_matrix, random_quaternion,
                      random_reference, rigid_motion)

sympy = pytest.importorskip("sympy", reason="the generator needs sympy (requirements-dev.txt)")


def test_regenerating_reproduces_the_committed_module():
    from flexarm_model import codegen
    with open(codegen.TARGET) as f:
        committed = f.read()
    assert codegen.generate() == committed, (
        "kernels/element_kernels.py is stale: run python -m flexarm_model.codegen")


def test_the_table_covers_every_code_the_elements_use():
    """Every element type of the generator's table has its own code in kernels.codes, and
    each (code, dim) is generated once."""
    from flexarm_model import codegen, kernels
    from flexarm_model.elements.symbolic import symbolic_element
    for table, mass in ((codegen.DEFORMATIONS, False), (codegen.MASSES, True)):
        seen = set()
        for name, cls, dim, structure in table:
            _, code, _, _ = symbolic_element(cls, dim, mass=mass, **structure)
            assert isinstance(getattr(kernels, code), int)
            assert (code, dim) not in seen, (name, code, dim)
            seen.add((code, dim))


def _inertia(rng):
    R = quat_matrix(random_quaternion(rng))
    return R @ np.diag([0.3, 0.4, 0.5]) @ R.T


def _beam3(rng, rotary):
    el = SpatialBeam("b3", ("p", "fp", "q", "fq"), orientation=rng.normal(size=3))
    el.set_section(EA=1.0, rhoA=2.5, **(dict(rhoIy=0.01, rhoIz=0.02) if rotary else {}))
    return el


def _beam2(rng, rotary):
    el = PlanarBeam("b2", ("p", "fp", "q", "fq"), 2)
    el.set_section(EA=1.0, rhoA=2.5, **(dict(rhoI=0.01) if rotary else {}))
    return el


DEFORMING = [
    ("truss2", lambda rng: Truss("t", ("p", "q"), 2), 2),
    ("truss3", lambda rng: Truss("t", ("p", "q"), 3), 3),
    ("planar_beam", lambda rng: _beam2(rng, False), 2),
    ("spatial_beam", lambda rng: _beam3(rng, False), 3),
    ("planar_hinge", lambda rng: PlanarHinge("h", ("a", "b"), 2), 2),
    ("spatial_hinge", lambda rng: SpatialHinge("h", ("a", "b"), axis=rng.normal(size=3)), 3),
    ("euler_norm", lambda rng: EulerNormalization("n", ("f",), 3), 3),
]

MASSIVE = [
    ("point_mass2", lambda rng: PointMass("m", ("p",), 2, m=1.7), 2),
    ("point_mass3", lambda rng: PointMass("m", ("p",), 3, m=1.7), 3),
    ("node_inertia2", lambda rng: NodeInertia("J", ("f",), 2, J=0.3), 2),
    ("node_inertia3", lambda rng: NodeInertia("J", ("f",), 3, J=_inertia(rng)), 3),
    ("beam_mass2", lambda rng: _beam2(rng, False), 2),
    ("beam_mass_rotary2", lambda rng: _beam2(rng, True), 2),
    ("beam_mass3", lambda rng: _beam3(rng, False), 3),
    ("beam_mass_rotary3", lambda rng: _beam3(rng, True), 3),
]


class _One:
    """A one-element table of the compiled kernels (as compiled.CompiledElements builds it)."""

    def __init__(self, el, mass):
        from flexarm_model.compiled import MAX_BASES, MAX_COLS, MAX_PAR
        t, par, bases = el.mass_kernel_data() if mass else el.kernel_data()
        self.n = el.n_x
        self.m = (el.mass_matrix.shape[0] if mass else el.n_def)
        self.types = np.array([t], dtype=np.int64)
        self.cols = np.zeros((1, MAX_COLS), dtype=np.int64)
        self.cols[0, :self.n] = np.arange(self.n)
        self.ncols = np.array([self.n], dtype=np.int64)
        self.rows = np.array([0], dtype=np.int64)
        self.nrows = np.array([self.m], dtype=np.int64)
        self.par = np.zeros((1, MAX_PAR))
        self.par[0, :len(par)] = par
        self.bases = np.zeros((1, MAX_BASES, 3, 4, 4))
        for b, B in enumerate(bases):
            self.bases[0, b] = B
        self.dim, self.mass = el.dim, mass

    def tab(self):
        return (self.types, self.cols, self.ncols, self.rows, self.nrows, self.par, self.bases)

    def all(self, x, a):
        from flexarm_model import kernels
        v, D, s = np.empty(self.m), np.zeros((self.m, self.n)), np.empty(self.m)
        kernels.evaluate_all(x, a, self.dim, *self.tab(), self.mass, v, D, s)
        return v, D, s

    def values(self, x):
        from flexarm_model import kernels
        if self.mass:
            return self.all(x, np.zeros(self.n))[0]
        v = np.empty(self.m)
        kernels.evaluate_values(x, self.dim, *self.tab(), v)
        return v

    def jacobian(self, x):
        from flexarm_model import kernels
        v, D = np.empty(self.m), np.zeros((self.m, self.n))
        kernels.evaluate_jacobian(x, self.dim, *self.tab(), v, D)
        return v, D

    def curvature(self, x, a):
        from flexarm_model import kernels
        s = np.empty(self.m)
        kernels.evaluate_curvature(x, a, self.dim, *self.tab(), s)
        return s


def _second_difference(f, x, a, h=1e-4):
    """(f(x + h a) - 2 f(x) + f(x - h a)) / h^2 = ((D^2 f) a) a + O(h^2)."""
    return (f(x + h * a) - 2.0 * f(x) + f(x - h * a)) / (h * h)


def _check_derivatives(one, xe, a):
    v, D, s = one.all(xe, a)
    D_fd = central_jacobian(one.values, xe)
    assert_allclose(D, D_fd, rtol=0, atol=TOL_FD * max(1.0, np.abs(D).max()))
    s_fd = _second_difference(one.values, xe, a)
    assert_allclose(s, s_fd, rtol=0, atol=1e-5 * max(1.0, np.abs(s).max()))
    return v, D, s


@pytest.mark.parametrize("factory,dim", [c[1:] for c in DEFORMING], ids=[c[0] for c in DEFORMING])
def test_compiled_deformations_against_differences_and_rigid_motion(factory, dim, rng):
    for _ in range(3):
        el = factory(rng)
        xe0 = random_reference(el.slots, dim, rng)
        el.initialize(xe0)
        one = _One(el, mass=False)
        xe = perturb(xe0, el.slots, dim, rng, 0.2, normalize=not isinstance(el, EulerNormalization))
        a = rng.normal(size=el.n_x)
        v, D, s = _check_derivatives(one, xe, a)
        # the separate passes give what the _all pass gives
        assert_allclose(one.values(xe), v, rtol=1e-13, atol=1e-14)
        vj, Dj = one.jacobian(xe)
        assert_allclose(vj, v, rtol=1e-13, atol=1e-14)
        assert_allclose(Dj, D, rtol=1e-13, atol=1e-14)
        assert_allclose(one.curvature(xe, a), s, rtol=1e-12, atol=1e-13)
        # rigid motion leaves the compiled deformations unchanged (not for the normalization,
        # which measures |lam| itself)
        if isinstance(el, EulerNormalization):
            continue
        assert np.abs(v).max() > 1e-3, "the sample is not deformed: the test would be vacuous"
        rot, t = (random_quaternion(rng) if dim == 3 else rng.uniform(-np.pi, np.pi)), rng.normal(size=dim)
        assert_allclose(one.values(rigid_motion(xe, el.slots, dim, rot, t)), v, rtol=0, atol=1e-12)
        assert_allclose(one.values(rigid_motion(xe0, el.slots, dim, rot, t)), 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in MASSIVE], ids=[c[0] for c in MASSIVE])
def test_compiled_mass_coordinates_against_differences(factory, dim, rng):
    for _ in range(3):
        el = factory(rng)
        xe0 = random_reference(el.slots, dim, rng)
        el.initialize(xe0)
        one = _One(el, mass=True)
        xe = perturb(xe0, el.slots, dim, rng, 0.2)
        _check_derivatives(one, xe, rng.normal(size=el.n_x))
