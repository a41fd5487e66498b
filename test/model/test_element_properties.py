"""Properties every element must have, checked over every element class.

* Rigid-motion invariance (docs/formulation.md, "Elements"): deformations use
  only lengths and dot products of element-fixed unit vectors with the chord,
  so a rigid motion of all nodes (positions p -> Q p + t, Euler parameters
  lam -> q (x) lam with R(q) = Q, planar angles phi -> phi + alpha) leaves
  e = D(x) unchanged; e = 0 in the reference configuration.
* The analytic first and second derivatives (De, jet.H) equal central finite
  differences of e and De; the same for mass coordinates w = W(x).
* Mass elements: constant M_w symmetric positive semidefinite, kinetic energy
  w_dot^T M_w w_dot / 2 invariant under rigid motion, and equal to the textbook
  expressions (m |v|^2 / 2, omega^T J omega / 2, rhoA l0 |v|^2 / 2 for a
  translating beam).
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model.elements import (EulerNormalization, NodeInertia, PlanarBeam, PlanarHinge,
                                    PointMass, SliderTruss, SpatialBeam, SpatialHinge, Truss)
from flexarm_model.rotations import angular_velocity_matrix

from modelkit import (TOL_FD, central_jacobian, perturb, quat_matrix, random_quaternion,
                      random_reference, rigid_motion, rigid_velocity)

N_SAMPLES = 5
#: invariance and reference-configuration tolerance (the Must show: 1e-12)
TOL_INV = 1e-12


def _beam3(rng):
    el = SpatialBeam("b3", ("p", "fp", "q", "fq"), orientation=rng.normal(size=3))
    el.set_section(EA=1.0, GJ=1.0, EIy=1.0, EIz=1.0, rhoA=2.5)
    return el


def _beam2(rng):
    el = PlanarBeam("b2", ("p", "fp", "q", "fq"), 2)
    el.set_section(EA=1.0, EI=1.0, rhoA=2.5)
    return el


# (id, factory(rng) -> element, dim); deformation elements
DEFORMING = [
    ("truss2", lambda rng: Truss("t", ("p", "q"), 2), 2),
    ("truss3", lambda rng: Truss("t", ("p", "q"), 3), 3),
    ("slider2", lambda rng: SliderTruss("s", ("p", "q"), 2), 2),
    ("slider3", lambda rng: SliderTruss("s", ("p", "q"), 3), 3),
    ("planar_beam", _beam2, 2),
    ("spatial_beam", _beam3, 3),
    ("planar_hinge", lambda rng: PlanarHinge("h", ("a", "b"), 2), 2),
    ("spatial_hinge", lambda rng: SpatialHinge("h", ("a", "b"), axis=rng.normal(size=3)), 3),
    ("euler_norm", lambda rng: EulerNormalization("n", ("f",), 3), 3),
]

# mass elements (mass coordinates w = W(x))
MASSIVE = [
    ("point_mass2", lambda rng: PointMass("m", ("p",), 2, m=1.7), 2),
    ("point_mass3", lambda rng: PointMass("m", ("p",), 3, m=1.7), 3),
    ("node_inertia2", lambda rng: NodeInertia("J", ("f",), 2, J=0.3), 2),
    ("node_inertia3", lambda rng: NodeInertia("J", ("f",), 3, J=_random_inertia(rng)), 3),
    ("planar_beam", _beam2, 2),
    ("spatial_beam", _beam3, 3),
]


def _random_inertia(rng):
    """A physical inertia tensor: R diag(J1, J2, J3) R^T with the triangle inequalities."""
    m, a = 2.0, rng.uniform(0.2, 1.0, size=3)   # solid box of mass m and sides a
    Jd = m / 12 * np.array([a[1]**2 + a[2]**2, a[0]**2 + a[2]**2, a[0]**2 + a[1]**2])
    R = quat_matrix(random_quaternion(rng))
    return R @ np.diag(Jd) @ R.T


def _setup(factory, dim, rng):
    el = factory(rng)
    xe0 = random_reference(el.slots, dim, rng)
    el.initialize(xe0)
    return el, xe0


def _rigid(dim, rng):
    rot = random_quaternion(rng) if dim == 3 else rng.uniform(-np.pi, np.pi)
    return rot, rng.normal(size=dim)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in DEFORMING], ids=[c[0] for c in DEFORMING])
def test_deformations_zero_in_reference_configuration(factory, dim, rng):
    """e = D(x0) = 0 for a random reference geometry (random frame orientations)."""
    for _ in range(N_SAMPLES):
        el, xe0 = _setup(factory, dim, rng)
        assert_allclose(el.deformations(xe0, False).v, 0.0, rtol=0, atol=TOL_INV)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in DEFORMING], ids=[c[0] for c in DEFORMING])
def test_deformations_invariant_under_rigid_motion(factory, dim, rng):
    """D(rigid motion of x) = D(x) at random deformed configurations, to 1e-12 (issue 2).

    The reference configuration moved rigidly also has e = 0.
    """
    for _ in range(N_SAMPLES):
        el, xe0 = _setup(factory, dim, rng)
        # the normalization element measures |lam| itself: keep the perturbed norm
        xe = perturb(xe0, el.slots, dim, rng, 0.2,
                     normalize=not isinstance(el, EulerNormalization))
        e = el.deformations(xe, False).v
        assert np.abs(e).max() > 1e-3, "the sample is not deformed: the test would be vacuous"
        rot, t = _rigid(dim, rng)
        e_moved = el.deformations(rigid_motion(xe, el.slots, dim, rot, t), False).v
        assert_allclose(e_moved, e, rtol=0, atol=TOL_INV)
        e_ref = el.deformations(rigid_motion(xe0, el.slots, dim, rot, t), False).v
        assert_allclose(e_ref, 0.0, rtol=0, atol=TOL_INV)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in DEFORMING], ids=[c[0] for c in DEFORMING])
def test_deformation_derivatives_match_finite_differences(factory, dim, rng):
    """De and the Hessians jet.H against central differences of e and De.

    Central differences with step H_FD: error |f'''| h^2/6 + eps |f|/h ~ 1e-10;
    tolerance TOL_FD = 1e-7 (relative to max(1, |derivative|)). Spatial Euler
    parameters are not renormalized: D is differentiated in all of R^4, as the
    Newton iteration of KIN needs it. The Hessians must be symmetric.
    """
    for _ in range(N_SAMPLES):
        el, xe0 = _setup(factory, dim, rng)
        xe = perturb(xe0, el.slots, dim, rng, 0.2)
        jet = el.deformations(xe, True)
        De_fd = central_jacobian(lambda y: el.deformations(y, False).v, xe)
        H_fd = central_jacobian(lambda y: el.deformations(y, False).g, xe)
        assert_allclose(jet.g, De_fd, rtol=0, atol=TOL_FD * max(1.0, np.abs(jet.g).max()))
        assert_allclose(jet.H, H_fd, rtol=0, atol=TOL_FD * max(1.0, np.abs(jet.H).max()))
        assert_allclose(jet.H, np.swapaxes(jet.H, 1, 2), rtol=0, atol=1e-12 * max(1.0, np.abs(jet.H).max()))
        # the first-derivative-only evaluation agrees with the second-order one
        jet1 = el.deformations(xe, False)
        assert jet1.H is None
        assert_allclose(jet1.v, jet.v, rtol=0, atol=1e-14)
        assert_allclose(jet1.g, jet.g, rtol=0, atol=1e-13)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in MASSIVE], ids=[c[0] for c in MASSIVE])
def test_mass_coordinate_derivatives_match_finite_differences(factory, dim, rng):
    """W_x and the Hessians of w = W(x) against central differences (tolerance as for De)."""
    for _ in range(N_SAMPLES):
        el, xe0 = _setup(factory, dim, rng)
        xe = perturb(xe0, el.slots, dim, rng, 0.2)
        jet = el.mass_coordinates(xe, True)
        Dw_fd = central_jacobian(lambda y: el.mass_coordinates(y, False).v, xe)
        H_fd = central_jacobian(lambda y: el.mass_coordinates(y, False).g, xe)
        assert_allclose(jet.g, Dw_fd, rtol=0, atol=TOL_FD * max(1.0, np.abs(jet.g).max()))
        assert_allclose(jet.H, H_fd, rtol=0, atol=TOL_FD * max(1.0, np.abs(jet.H).max()))
        assert jet.v.shape == (el.mass_matrix.shape[0],)


@pytest.mark.parametrize("factory,dim", [c[1:] for c in MASSIVE], ids=[c[0] for c in MASSIVE])
def test_element_mass_matrix_symmetric_positive_semidefinite(factory, dim, rng):
    """M_w = M_w^T and eig(M_w) >= 0 (to 1e-12 of the largest eigenvalue)."""
    for _ in range(N_SAMPLES):
        el, _ = _setup(factory, dim, rng)
        Mw = el.mass_matrix
        assert_allclose(Mw, Mw.T, rtol=0, atol=1e-14 * np.abs(Mw).max())
        lam = np.linalg.eigvalsh(Mw)
        assert lam.max() > 0
        assert lam.min() >= -1e-12 * lam.max(), f"eigenvalues {lam}"


def _kinetic(el, xe, xe_dot):
    wd = el.mass_coordinates(xe, False).g @ xe_dot
    return 0.5 * wd @ el.mass_matrix @ wd


@pytest.mark.parametrize("factory,dim", [c[1:] for c in MASSIVE], ids=[c[0] for c in MASSIVE])
def test_kinetic_energy_invariant_under_rigid_motion(factory, dim, rng):
    """T(x, x_dot) = T(rigid motion of x, rotated x_dot) for a constant rigid motion.

    Velocities of points rotate with Q; Euler-parameter rates transform as
    lam_dot -> q (x) lam_dot; planar angle rates are unchanged.
    """
    for _ in range(N_SAMPLES):
        el, xe0 = _setup(factory, dim, rng)
        xe = perturb(xe0, el.slots, dim, rng, 0.2)
        xe_dot = rng.normal(size=xe.size)
        T = _kinetic(el, xe, xe_dot)
        assert T > 1e-8   # a moving sample
        rot, t = _rigid(dim, rng)
        T_moved = _kinetic(el, rigid_motion(xe, el.slots, dim, rot, t),
                           rigid_velocity(xe_dot, el.slots, dim, rot))
        assert_allclose(T_moved, T, rtol=1e-12)


def test_node_inertia_rotational_energy_equals_rigid_body_formula(rng):
    """Spatial NodeInertia: T = omega^T J(t) omega / 2 with omega = 2 E(lam) lam_dot.

    J is given in world axes at the reference configuration (orientation lam0);
    at orientation lam it is R_rel J R_rel^T with R_rel = R(lam) R(lam0)^T
    (rigid-body kinetic energy, e.g. Goldstein, Classical Mechanics, ch. 5).
    lam_dot is tangent to the unit sphere (lam . lam_dot = 0).
    """
    for _ in range(N_SAMPLES):
        J = _random_inertia(rng)
        el = NodeInertia("J", ("f",), 3, J=J)
        lam0 = random_quaternion(rng)
        el.initialize(lam0)
        lam = random_quaternion(rng)
        lam_dot = rng.normal(size=4)
        lam_dot -= (lam_dot @ lam) * lam
        omega = 2 * angular_velocity_matrix(lam) @ lam_dot
        R_rel = quat_matrix(lam) @ quat_matrix(lam0).T
        T_ref = 0.5 * omega @ (R_rel @ J @ R_rel.T) @ omega
        assert_allclose(_kinetic(el, lam, lam_dot), T_ref, rtol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_beam_consistent_mass_of_translation_and_rotation(dim, rng):
    """Consistent Hermite mass: a translating beam has T = rhoA l0 |v|^2 / 2; a rigid
    beam spinning about its end p with rate w has T = rhoA l0^3 w^2 / 6 (the
    cubic Hermite interpolation of a rigid rotation is exact for small motion;
    about p: J = rhoA l0^3 / 3). Planar case; the spatial beam spins about an axis
    perpendicular to its chord.
    """
    rhoA, l0 = 2.5, 1.3
    if dim == 2:
        el = PlanarBeam("b", ("p", "fp", "q", "fq"), 2)
        el.set_section(EA=1.0, EI=1.0, rhoA=rhoA)
        xe0 = np.array([0.2, -0.1, 0.0, 0.2 + l0, -0.1, 0.0])
    else:
        el = SpatialBeam("b", ("p", "fp", "q", "fq"))
        el.set_section(EA=1.0, GJ=1.0, EIy=1.0, EIz=1.0, rhoA=rhoA)
        I = np.array([1.0, 0, 0, 0])
        xe0 = np.concatenate(([0.2, -0.1, 0.3], I, [0.2 + l0, -0.1, 0.3], I))
    el.initialize(xe0)
    v = rng.normal(size=dim)
    vel = np.zeros(xe0.size)
    vel[:dim] = v
    vel[el.offsets[2]:el.offsets[2] + dim] = v
    assert_allclose(_kinetic(el, xe0, vel), 0.5 * rhoA * l0 * v @ v, rtol=1e-13)
    w = 0.7
    vel = np.zeros(xe0.size)
    if dim == 2:   # about the planar normal: q moves in +y, both angles turn at w
        vel[el.offsets[2] + 1] = w * l0
        vel[el.offsets[1]] = vel[el.offsets[3]] = w
    else:          # about world z: lam_dot = (0, 0, 0, w/2) at identity, q moves in +y
        vel[el.offsets[2] + 1] = w * l0
        vel[el.offsets[1] + 3] = vel[el.offsets[3] + 3] = w / 2
    assert_allclose(_kinetic(el, xe0, vel), rhoA * l0 ** 3 * w ** 2 / 6, rtol=1e-13)


def test_quaternion_tools_are_consistent_with_core(rng):
    """The test's Hamilton product composes scipy rotation matrices, and the core's
    R(lam) equals scipy's for unit lam: the rigid motions above are what they claim."""
    from flexarm_model.rotations import rotation_matrix
    from modelkit import quat_mul
    for _ in range(N_SAMPLES):
        a, b = random_quaternion(rng), random_quaternion(rng)
        assert_allclose(quat_matrix(quat_mul(a, b)), quat_matrix(a) @ quat_matrix(b), atol=1e-14)
        assert_allclose(rotation_matrix(a), quat_matrix(a), atol=1e-14)
