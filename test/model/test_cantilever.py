"""Cantilever of spatial beam elements: statics (small and large load) and vibration.

References
----------
* Euler-Bernoulli small deflection under a tip load P: tip deflection
  P L^3 / (3 EI), tip rotation P L^2 / (2 EI) (e.g. Timoshenko and Gere,
  Mechanics of Materials). Cubic Hermite elements reproduce this exactly, so the
  only deviations are the nonlinear terms (relative O(theta^2)) and the solver
  tolerances: we take P so that the tip rotation is 1e-5 rad.
* Large deflection (inextensible elastica) under a tip load with
  P L^2 / EI = 1: tip vertical deflection 0.30172 L, horizontal 0.05643 L
  (K. Mattiasson, "Numerical results from large deflection beam and frame
  problems analysed by means of elliptic integrals", Int. J. Numer. Meth. Eng.
  17, 145-153, 1981, Table 1). We also solve the elastica
  EI theta'' = -P cos theta, theta(0) = 0, theta'(L) = 0 by shooting.
* First bending mode: omega_1 = 3.5160 sqrt(EI / (rhoA L^4)) (Euler-Bernoulli;
  docs/references.md); with consistent Hermite mass one element gives 3.5327,
  two give 3.5177 and 22.222 (docs/references.md; the classical consistent-mass
  results, e.g. Cook, Malkus and Plesha, Concepts and Applications of Finite
  Element Analysis, ch. on dynamics).
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.linalg import eigh
from scipy.optimize import brentq

from flexarm_model import Dynamics, Kinematics, simulate, static_equilibrium
from flexarm_model.rotations import rotation_matrix

from modelkit import cantilever

ALL6 = ("elongation", "torsion", "bending_xz_p", "bending_xz_q", "bending_xy_p", "bending_xy_q")
L, EIy, EIz = 1.5, 2.0, 3.0   # m, N m^2


def _tip(M, x, n):
    """Tip position and tip slopes atan(e_x . e_z / e_x . e_x), atan(e_x . e_y / e_x . e_x)."""
    ex = rotation_matrix(x[M.nodes[f"f{n}"].index])[:, 0]
    return M.output_position(x, "tip"), np.arctan2(ex[2], ex[0]), np.arctan2(ex[1], ex[0])


@pytest.mark.parametrize("n_el", [1, 2, 4])
def test_small_tip_load_matches_euler_bernoulli(n_el):
    """Tip deflections and rotations in both bending planes within 1e-6 relative of
    P L^3/(3 EI) and P L^2/(2 EI); all six deformations of every element flexible
    (EA, GJ finite); load components with tip rotations 1e-5 and 0.7e-5 rad."""
    Pz = -2e-5 * EIy / L ** 2
    Py = 0.7 * 2e-5 * EIz / L ** 2
    M = cantilever(n_el, L, EIy, EIz, EA=1e4, GJ=1.0, load=(0.0, Py, Pz), flexible=ALL6)
    st = static_equilibrium(M)
    tip, slope_z, slope_y = _tip(M, st.x, n_el)
    assert_allclose(tip[2], Pz * L ** 3 / (3 * EIy), rtol=1e-6)
    assert_allclose(tip[1], Py * L ** 3 / (3 * EIz), rtol=1e-6)
    assert_allclose(slope_z, Pz * L ** 2 / (2 * EIy), rtol=1e-6)
    assert_allclose(slope_y, Py * L ** 2 / (2 * EIz), rtol=1e-6)
    # no axial force, no torque: the axial displacement is second order only
    assert abs(tip[0] - L) < 1e-9


def elastica(alpha):
    """Tip (horizontal shortening, vertical deflection, rotation) / (L, L, rad) of the
    inextensible cantilever under a tip dead load with alpha = P L^2 / EI (L = 1),
    by shooting on theta'(0) with theta'(1) = 0."""
    def rhs(s, y):
        th, k = y[0], y[1]
        return [k, -alpha * np.cos(th), np.cos(th), np.sin(th)]

    def end(k0):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], method="DOP853",
                         rtol=1e-13, atol=1e-14).y[:, -1]
    k0 = brentq(lambda k: end(k)[1], 0.1 * alpha, alpha, xtol=1e-15)
    th, _, x, z = end(k0)
    return np.array([1.0 - x, z, th])


def test_elastica_reference_agrees_with_mattiasson():
    """Our shooting solution reproduces Mattiasson's (1981) table for P L^2/EI = 1
    (5 digits published)."""
    u, v, _ = elastica(1.0)
    assert_allclose([u, v], [0.05643, 0.30172], atol=1e-5)


def test_large_tip_load_converges_to_elastica():
    """P L^2/EI = 1 (about 30 % tip deflection), inextensible (elongation rigid),
    2, 4, 8, 16 elements: the tip displacement error against the elastica
    decreases monotonically with a fitted rate of 2 (between 1.8 and 2.2: the
    element deformations are exact to second order in the element rotations),
    the successive differences shrink at the same rate, and 16 elements are
    within 1e-3 relative."""
    ref = elastica(1.0) * np.array([L, L, 1.0])
    P = EIy / L ** 2
    ns, sols = [2, 4, 8, 16], []
    for n in ns:
        M = cantilever(n, L, EIy, EIz, load=(0.0, 0.0, -P))
        st = static_equilibrium(M)
        tip, slope_z, _ = _tip(M, st.x, n)
        sols.append(np.array([L - tip[0], -tip[2], -slope_z]))
    sols = np.array(sols)
    err = np.abs(sols - ref).max(axis=1) / L
    assert np.all(np.diff(err) < 0), f"errors {err}"
    rate = -np.polyfit(np.log(ns), np.log(err), 1)[0]
    assert 1.8 < rate < 2.2, f"errors {err}, fitted rate {rate:.2f}"
    diffs = np.abs(np.diff(sols, axis=0)).max(axis=1)
    rate_d = -np.polyfit(np.log(ns[1:]), np.log(diffs), 1)[0]
    assert 1.8 < rate_d < 2.2, f"differences {diffs}, fitted rate {rate_d:.2f}"
    assert_allclose(sols[-1], ref, rtol=1e-3)


def _modes(n_el, rhoA=0.5):
    """Natural angular frequencies of the clamped beam about q = 0: eig(K_eps, Mbar)."""
    M = cantilever(n_el, L, EIy, EIz, rhoA=rhoA)
    Mbar = Dynamics(M).terms(np.zeros(M.n_q), np.zeros(M.n_q)).Mbar
    w2 = eigh(M.K_eps, Mbar, eigvals_only=True)
    return np.sqrt(w2) / np.sqrt(EIy / (rhoA * L ** 4))


def test_first_mode_frequency_from_eigenvalues():
    """Generalized eigenvalues of (K_eps, Mbar_eps-eps) at the reference
    configuration (x-z bending, consistent mass): 4 elements give the first mode
    within 1 % of 3.5160 sqrt(EI/(rhoA L^4)) and the second within 1 % of 22.0345;
    1 and 2 elements reproduce the classical consistent-mass values 3.5327 and
    3.5177, 22.222 (to their 5 printed digits)."""
    lam4 = _modes(4)
    assert_allclose(lam4[0], 3.5160, rtol=1e-2)
    assert_allclose(lam4[1], 22.0345, rtol=1e-2)
    assert_allclose(_modes(1)[0], 3.5327, rtol=3e-5)
    assert_allclose(_modes(2)[:2], [3.5177, 22.222], rtol=3e-5)


def test_free_vibration_period_after_release():
    """4 elements: static tip deflection 1e-3 L under a tip load, then the load is
    removed and the beam vibrates (simulate, Radau). The period measured from the
    zero crossings of the tip deflection over three periods is within 1 % of the
    Euler-Bernoulli 2 pi / omega_1 and within 0.5 % of the model's own
    eigenperiod (the static shape also excites higher modes, which shift single
    crossings). A light stiffness-proportional damping alpha = 3e-3 s damps the
    highest element modes (zeta = alpha omega / 2 up to 0.8) so that the
    integrator need not resolve them; it changes the first-mode period by
    zeta_1^2 / 2 ~ 1e-5."""
    rhoA, alpha = 0.5, 3e-3
    w1 = 3.5160 * np.sqrt(EIy / (rhoA * L ** 4))
    T1 = 2 * np.pi / w1
    P = 3 * EIy * 1e-3 * L / L ** 3
    st = static_equilibrium(cantilever(4, L, EIy, EIz, rhoA=rhoA, load=(0, 0, -P), damping=alpha))
    M = cantilever(4, L, EIy, EIz, rhoA=rhoA, damping=alpha)
    assert st.q.shape == (M.n_q,)
    t_eval = np.linspace(0.0, 3 * T1, 301)
    res = simulate(Dynamics(M), 3 * T1, st.state(), method="Radau", rtol=1e-6, atol=1e-9,
                   t_eval=t_eval)
    assert res.success, res.message
    kin = Kinematics(M)
    z = np.array([M.output_position(kin.solve(q).x, "tip")[2] for q in res.q])
    assert_allclose(z[0], -P * L ** 3 / (3 * EIy), rtol=1e-6)
    i = np.flatnonzero(np.sign(z[:-1]) != np.sign(z[1:]))
    tc = t_eval[i] - z[i] * (t_eval[i + 1] - t_eval[i]) / (z[i + 1] - z[i])
    assert len(tc) >= 5, f"only {len(tc)} zero crossings"
    period = (tc[-1] - tc[0]) / ((len(tc) - 1) / 2)
    assert_allclose(period, T1, rtol=1e-2)
    T1_model = 2 * np.pi / (_modes(4, rhoA)[0] * np.sqrt(EIy / (rhoA * L ** 4)))
    assert_allclose(period, T1_model, rtol=5e-3)
