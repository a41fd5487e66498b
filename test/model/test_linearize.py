"""LINEAR (eq. 15-18): modes against published references, matrices against finite differences."""
import numpy as np
import pytest
from scipy.linalg import expm

from flexarm_model import Dynamics, simulate, static_equilibrium
from flexarm_model.elements import HERMITE_MASS, bending_block
from flexarm_model.linear import linearize

from linear_models import hinge_chain, planar_cantilever, planar_two_link, rotating_beam

#: Euler-Bernoulli clamped-free beam, omega_n = lambda_n sqrt(EI/(rhoA L^4)),
#: lambda_n = (beta_n L)^2 with beta_1 L = 1.8751040687 (e.g. Blevins, Formulas for Natural
#: Frequency and Mode Shape, 1979, table 8-1).
LAMBDA_EB = (1.8751040687 ** 2, 4.6940911330 ** 2, 7.8547574382 ** 2)

#: Rotating cantilever, hub radius 0, first flapwise lambda at gamma = Omega sqrt(rhoA L^4/EI)
#: (Wright, Smith, Thresher and Wang, J. Appl. Mech. 49 (1982) 197-202; docs/references.md).
WRIGHT_1982 = {1: 3.6816, 2: 4.1373, 3: 4.7973, 4: 5.5850, 5: 6.4495, 10: 11.2023}

#: the finite differences below are central with step H: truncation ~ H^2, rounding ~ 1e-16 / H
H = 1e-6
TOL_FD = 1e-6


def central(f, x0, h=H):
    cols = []
    for k in range(len(x0)):
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        cols.append((f(xp) - f(xm)) / (2 * h))
    return np.stack(cols, axis=-1)


def rel_err(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


# ------------------------------------------------------------------ modes vs references
def cantilever_lambdas(n_el, EI=50.0, rhoA=0.8, L=1.0):
    mech = planar_cantilever(n_el, L=L, EI=EI, rhoA=rhoA)
    f, _ = linearize(mech, np.zeros(mech.n_q)).constrained_modes()
    return 2 * np.pi * f / np.sqrt(EI / (rhoA * L ** 4))


def test_cantilever_one_and_two_elements_hermite_values():
    """One consistent-mass Hermite element: lambda_1 = 3.5327 (0.48 % high); two: 3.5177 and
    22.2215 (docs/references.md quotes it rounded, 22.222; e.g. Petyt, Introduction to Finite
    Element Vibration Analysis, 2nd ed. 2010, ch. 3, cantilever with 1-4 beam elements)."""
    lam1 = cantilever_lambdas(1)
    assert lam1[0] == pytest.approx(3.5327, abs=5e-5)
    lam2 = cantilever_lambdas(2)
    assert lam2[0] == pytest.approx(3.5177, abs=5e-5)
    assert lam2[1] == pytest.approx(22.2215, abs=5e-5)


def test_cantilever_convergence_rate():
    """The frequency error of cubic Hermite elements with consistent mass falls as h^4
    (Strang and Fix, An Analysis of the Finite Element Method, 1973, sec. 6.3:
    eigenvalue error O(h^(2(k+1-m))) with k = 3, m = 2). The rate is asymptotic, so the slope is
    fitted where h is small against the mode's wavelength: 2, 4, 8 elements for the first mode,
    4, 8, 16 for the second."""
    lams = {n: cantilever_lambdas(n) for n in (1, 2, 4, 8, 16)}
    for mode, ns in ((0, (2, 4, 8)), (1, (4, 8, 16))):
        err = np.array([lams[n][mode] / LAMBDA_EB[mode] - 1 for n in ns])
        assert np.all(err > 0), "consistent mass gives upper bounds"
        slope = np.polyfit(np.log(1.0 / np.array(ns)), np.log(err), 1)[0]
        assert 3.6 < slope < 4.4, f"mode {mode + 1}: fitted slope {slope:.2f}"
    assert lams[8][0] == pytest.approx(LAMBDA_EB[0], rel=1e-5)


@pytest.mark.parametrize("gamma", sorted(WRIGHT_1982))
def test_rotating_cantilever_flapwise_and_chordwise(gamma):
    """Steady rotation about z at Omega = gamma sqrt(EI/(rhoA L^4)), hub locked (constrained modes):

    * flapwise (out of the rotation plane): first lambda within 0.5 % of Wright et al. (1982);
      centrifugal stiffening enters only through G0 (constraint forces of the rigid
      elongation, second-order elongation);
    * chordwise (in the plane): lambda_c^2 = lambda_f^2 - gamma^2 for hub radius 0
      (e.g. Hodges and Dowell, NASA TN D-7818, 1974; Yoo and Shin, J. Sound Vib. 212 (1998)
      807-828), the -Omega^2 softening being the D^3F term of K0N.
    """
    EI, rhoA, L, n_el = 10.0, 0.5, 1.0, 8
    scale = np.sqrt(EI / (rhoA * L ** 4))
    mech = rotating_beam(n_el, L=L, EI=EI, rhoA=rhoA)
    qd = np.zeros(mech.n_q)
    qd[0] = gamma * scale
    lm = linearize(mech, np.zeros(mech.n_q), qd, np.zeros(mech.n_q))
    f, V = lm.constrained_modes()
    lam = 2 * np.pi * f / scale
    flap_rows = [i for i, n in enumerate(mech.flexible_names) if "flap" in n]
    is_flap = np.linalg.norm(V[flap_rows], axis=0) > 0.99 * np.linalg.norm(V, axis=0)
    is_chord = np.linalg.norm(V[flap_rows], axis=0) < 0.01 * np.linalg.norm(V, axis=0)
    assert np.all(is_flap | is_chord), "flap and chord modes decouple"
    ref = WRIGHT_1982[gamma]
    assert lam[is_flap][0] == pytest.approx(ref, rel=5e-3)
    assert lam[is_chord][0] == pytest.approx(np.sqrt(ref ** 2 - gamma ** 2), rel=5e-3)
    # without the dynamic terms (eq. 17), no stiffening: the non-rotating value
    f0, _ = lm.constrained_modes(stiffness="structural")
    assert 2 * np.pi * f0[0] / scale == pytest.approx(LAMBDA_EB[0], rel=1e-4)


# ------------------------------------------------------------------ linear systems
def test_linear_system_returns_itself(rng):
    """An exactly linear system (hinges in series with node inertias, no forces) linearizes to
    its own equations at any nominal point: the constant mass matrix, C0 = 0 and a zero total
    stiffness K0 + K0N + G0 (the state matrix is that of a double integrator).

    The split of the zero stiffness into K0N and G0 is not zero term by term here: a node
    inertia's mass coordinates (its direction vectors) are nonlinear in the angle, so G0 and
    K0N carry equal and opposite parts; only their sum is coordinate independent."""
    J1, J2 = 0.3, 0.2
    mech = hinge_chain((J1, J2))
    M_ref = np.array([[J1 + J2, J2], [J2, J2]])
    for _ in range(3):
        q0, qd, qdd = rng.normal(size=(3, 2)) * 2
        lm = linearize(mech, q0, qd, qdd)
        np.testing.assert_allclose(lm.M0, M_ref, rtol=1e-13, atol=1e-14)
        for Z in (lm.C0, lm.K0, lm.stiffness()):
            np.testing.assert_allclose(Z, 0.0, atol=1e-8)
        np.testing.assert_array_equal(lm.B, np.eye(2))
        A, B = lm.matrices()
        np.testing.assert_allclose(A, np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 4))]]),
                                   atol=1e-8)
        np.testing.assert_allclose(B[2:], np.linalg.inv(M_ref), rtol=1e-12)


def test_one_beam_element_is_the_classical_hermite_element():
    """A clamped beam element at rest in its reference configuration: M0 and K0 are the
    consistent Hermite mass and the bending stiffness (EI/l^3) [[4,-2],[-2,4]] in the
    deformation coordinates (v = e2, l theta = e2 + e3), dynamic terms zero."""
    EI, rhoA, L = 50.0, 0.8, 1.3
    mech = planar_cantilever(1, L=L, EI=EI, rhoA=rhoA)
    lm = linearize(mech, np.zeros(2))
    Mh = rhoA * L * HERMITE_MASS[2:, 2:]           # (v_q, l theta_q) block of the clamped element
    T = np.array([[1.0, 0.0], [1.0, 1.0]])          # (v, l theta) = T (e2, e3)
    np.testing.assert_allclose(lm.M0, T.T @ Mh @ T, rtol=1e-12)
    np.testing.assert_allclose(lm.K0, bending_block(EI, L), rtol=1e-14)
    for Z in (lm.C0, lm.K0N, lm.G0):
        np.testing.assert_allclose(Z, 0.0, atol=1e-12)


# ------------------------------------------------------------------ finite differences
NOMINALS = {
    "two_link_flexible": lambda: planar_two_link(flexible=True, n_el=2, alpha=1e-3),
    "rotating_beam": lambda: rotating_beam(3),
}


@pytest.mark.parametrize("name", sorted(NOMINALS))
def test_matrices_against_finite_differences(name, rng):
    """dr/dq_dd = M0, dr/dq_dot = C0, dr/dq = K0 + K0N + G0 for the eq. 13 residual
    r = Mbar q_dd - h(q, q_dot), at a random nominal point with eps0 != 0, gravity and damping;
    and the state matrices A, B against central differences of the nonlinear rhs (u consistent
    with q_dd). Relative tolerance 1e-6 (separate Dynamics workspace for the differences)."""
    mech = NOMINALS[name]()
    n, m = mech.n_q, mech.n_m
    q0 = rng.normal(size=n) * 0.3
    q0[m:] *= 0.02
    qd = rng.normal(size=n)
    qd[m:] *= 0.1
    qdd = rng.normal(size=n)
    lm = linearize(mech, q0, qd, qdd)
    dyn = Dynamics(mech, kin_tol=1e-13)

    def r(q, v, a):
        T = dyn.terms(q, v)
        return T.Mbar @ a - T.h

    assert rel_err(lm.M0, central(lambda a: r(q0, qd, a), qdd)) < TOL_FD
    assert rel_err(lm.C0, central(lambda v: r(q0, v, qdd), qd)) < TOL_FD
    assert rel_err(lm.stiffness(), central(lambda q: r(q, qd, qdd), q0)) < TOL_FD
    np.testing.assert_allclose(lm.G0, lm.G0.T, atol=1e-12 * np.abs(lm.G0).max())
    np.testing.assert_allclose(lm.M0, lm.M0.T, atol=1e-12 * np.abs(lm.M0).max())
    # state space: consistent u0, then q_dd from DYN
    T = dyn.terms(q0, qd)
    u0 = (T.Mbar @ qdd - T.h)[:m]
    qdd_c = dyn.accelerations(0.0, q0.copy(), qd.copy(), u0)
    A, B = linearize(mech, q0, qd, qdd_c).matrices()
    st = np.concatenate((q0, qd))
    assert rel_err(A, central(lambda s: dyn.rhs(0.0, s, u0), st)) < TOL_FD
    assert rel_err(B, central(lambda u: dyn.rhs(0.0, st, u), u0, h=1e-3)) < TOL_FD


def test_state_space_named_signals():
    """python-control StateSpace with named states, inputs and the selected outputs."""
    mech = planar_two_link(flexible=True)
    lm = linearize(mech, np.zeros(mech.n_q))
    sys = lm.state_space(outputs=("actuators", "tip", "deflections"))
    assert sys.nstates == 2 * mech.n_q and sys.ninputs == 2
    assert sys.input_labels == ["u_e1", "u_e2"]
    assert sys.output_labels[:4] == ["e1", "e2", "tip_x", "tip_y"]
    assert sys.state_labels[0] == "e1" and sys.state_labels[mech.n_q] == "e1_dot"
    assert "link1_el1_bp" in sys.output_labels           # '.' replaced for python-control
    A, B = lm.matrices()
    np.testing.assert_array_equal(sys.A, A)
    # tip rows are DF_tip: at the stretched reference, a unit shoulder angle moves the tip by L1 + L2 in y
    C = sys.C
    assert C[3, 0] == pytest.approx(1.8, rel=1e-12)
    with pytest.raises(ValueError, match="unknown output 'elbow'"):
        lm.state_space(outputs=("elbow",))


# ------------------------------------------------------------------ nonlinear vs linear
def _compare(dyn, lm, nominal, dstate, u0, t_end, n_t=40):
    """Nonlinear response minus the nominal motion vs expm(A t) dstate, each state component
    within 1 % of its own peak. ``nominal(t)`` is the exact nominal state (static or steady)."""
    t = np.linspace(0.0, t_end, n_t)
    res = simulate(dyn, t_end, nominal(0.0) + dstate, u=u0, method="DOP853", rtol=1e-10,
                   atol=1e-13, t_eval=t)
    assert res.success
    dx_nl = np.hstack((res.q, res.q_dot)) - np.array([nominal(tk) for tk in t])
    A, _ = lm.matrices()
    dx_lin = np.array([expm(A * tk) @ dstate for tk in t])
    peak = np.abs(dx_lin).max(axis=0)
    err = np.abs(dx_nl - dx_lin).max(axis=0)
    assert np.all(err < 0.01 * peak), f"worst relative deviation {np.max(err / peak):.3g}"


def test_small_perturbation_hanging_arm():
    """Flexible two-link arm hanging under gravity at its static equilibrium (eps0 != 0, u0
    holding): a small perturbation simulated with the nonlinear model follows the linear model
    (G0 from gravity and the static sag) to 1 % over one period of the lowest system mode.
    (The deviation is second order: it scales with the perturbation, 2e-4 rad here.)"""
    mech = planar_two_link(flexible=True, EI=(10.0, 5.0), L1=0.4, L2=0.3, m_tip=0.5)
    st = static_equilibrium(mech, e_m=np.array([-np.pi / 2 + 0.2, 0.3]))
    assert np.abs(st.q[mech.n_m:]).max() > 1e-3, "the nominal has a real static sag"
    lm = linearize(mech, st.q, np.zeros(mech.n_q), np.zeros(mech.n_q))
    f_sys, _ = lm.system_modes()
    dq = np.zeros(2 * mech.n_q)
    dq[:2] = (2e-4, -3e-4)
    dq[mech.n_m] = 1e-6
    _compare(Dynamics(mech), lm, lambda t: st.state(), dq, st.u, 1.0 / f_sys[0])


def test_small_perturbation_spinning_beam():
    """Free hub spinning steadily (u = 0, no gravity): perturbations of the flexible coordinates
    follow the linear model (C0 Coriolis coupling to the hub, K0N, G0 stiffening) to 1 % over one
    period of the lowest nonzero system mode. The hub angle is cyclic, so the model at q0 = 0
    holds for all t, about the nominal q0(t) = (Omega t, 0)."""
    mech = rotating_beam(1, EI=10.0, rhoA=0.5, hub_J=0.02)
    Om = 3.0 * np.sqrt(10.0 / 0.5)
    qd = np.zeros(mech.n_q)
    qd[0] = Om
    lm = linearize(mech, np.zeros(mech.n_q), qd, np.zeros(mech.n_q))
    f_sys, _ = lm.system_modes()
    f_low = f_sys[f_sys > 0][0]
    dq = np.zeros(2 * mech.n_q)
    dq[1:mech.n_q] = 1e-6 * np.linspace(1.0, -0.5, mech.n_q - 1)

    def nominal(t):
        x = np.concatenate((np.zeros(mech.n_q), qd))
        x[0] = Om * t
        return x

    _compare(Dynamics(mech), lm, nominal, dq, np.zeros(1), 1.0 / f_low)


def test_system_modes_of_a_pendulum():
    """Rigid pendulum hanging down: one system mode at sqrt(m g l_c / I_O) / 2 pi, undamped.

    Reference: small oscillations of a physical pendulum."""
    from linear_models import planar_pendulum, G
    L, m, rhoA = 0.8, 2.0, 1.5
    mech = planar_pendulum(L=L, m_tip=m, rhoA=rhoA)
    lm = linearize(mech, np.array([-np.pi / 2]))
    f, zeta = lm.system_modes()
    I_O = m * L ** 2 + rhoA * L ** 3 / 3
    f_ref = np.sqrt((m * L + rhoA * L ** 2 / 2) * G / I_O) / (2 * np.pi)
    assert f == pytest.approx([f_ref], rel=1e-9)
    assert zeta == pytest.approx([0.0], abs=1e-9)
    assert lm.constrained_modes()[0].size == 0
