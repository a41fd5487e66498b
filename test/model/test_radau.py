"""The compiled Radau IIA integrator (flexarm_model.radau, kernels.radau5_plant).

References: the method and its constants are those of RADAU5 (Hairer and Wanner,
Solving Ordinary Differential Equations II, 2nd ed. 1996, sec. IV.5 and IV.8):
Radau IIA with three stages is of order 5, its error estimate coefficients are
(-(13 + 7 sqrt 6), -13 + 7 sqrt 6, -1)/3 and the eigenvalues of A^-1 are
gamma = 3 + 3^(2/3) - 3^(1/3) and alpha +- i beta as in the RADAU5 code. The
pendulum reference is the closed-form solution of theta_dd = -(g/L) sin theta
released from rest, phi(t) = 2 arcsin(k sn(K(k) - w0 t, k)), k = sin(phi0/2),
w0 = sqrt(g/L) (Lawden, Elliptic Functions and Applications, 1989, sec. 5.2). The
paper arm is compared with scipy's Radau (scipy.integrate.solve_ivp) at tight
tolerances: both converge to the solution of the same equations.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import ellipj, ellipk

from flexarm_model import Dynamics, ModelError, simulate
from flexarm_model.dynamics import Hold
from flexarm_model.models import load_model
from flexarm_model.radau import simulate_compiled
from flexarm_model.radau import radau_iia_tableau

G, L_PEND, PHI0 = 9.81, 1.0, 1.0   # the built-in pendulum: L = 1 m, released at 1 rad from hanging


def pendulum_exact(t):
    """theta (rad) and theta_dot (rad/s) of the built-in pendulum (theta = phi - pi/2,
    phi from hanging) released from rest at phi = PHI0."""
    m = np.sin(PHI0 / 2) ** 2
    w0 = np.sqrt(G / L_PEND)
    sn, cn, dn, _ = ellipj(ellipk(m) - w0 * np.asarray(t, float), m)
    return 2 * np.arcsin(np.sqrt(m) * sn) - np.pi / 2, -2 * np.sqrt(m) * w0 * cn


PEND0 = np.array([PHI0 - np.pi / 2, 0.0])


def test_tableau_is_radau_iia_of_hairer_wanner():
    c, T, TI, P, E, gamma, alpha, beta = radau_iia_tableau()
    s6 = np.sqrt(6.0)
    assert_allclose(c, [(4 - s6) / 10, (4 + s6) / 10, 1.0], rtol=1e-15)
    # A from the collocation conditions a_ij = int_0^c_i l_j(s) ds (Lagrange basis on c)
    A = np.empty((3, 3))
    for j in range(3):
        lj = np.poly1d([1.0])
        for k in range(3):
            if k != j:
                lj = lj * np.poly1d([1.0, -c[k]]) / (c[j] - c[k])
        for i in range(3):
            A[i, j] = lj.integ()(c[i])
    Lam = np.array([[gamma, 0, 0], [0, alpha, -beta], [0, beta, alpha]])
    assert_allclose(T @ Lam @ TI, np.linalg.inv(A), atol=1e-12)
    assert_allclose(TI @ T, np.eye(3), atol=1e-13)
    # RADAU5: U1 = 30/(6 + 81^(1/3) - 9^(1/3)); ALPH, BETA scaled by 1/(ALPH^2 + BETA^2)
    a3, b3 = 81 ** (1 / 3), 9 ** (1 / 3)
    al, be = (12 - a3 + b3) / 60, (a3 + b3) * np.sqrt(3) / 60
    assert_allclose(gamma, 30 / (6 + a3 - b3), rtol=1e-14)
    assert_allclose(gamma, 3 + 3 ** (2 / 3) - 3 ** (1 / 3), rtol=1e-14)
    assert_allclose([alpha, beta], [al / (al ** 2 + be ** 2), be / (al ** 2 + be ** 2)], rtol=1e-13)
    assert_allclose(E, [-(13 + 7 * s6) / 3, (-13 + 7 * s6) / 3, -1 / 3], rtol=1e-13)
    # the dense output polynomial passes through the stages: sum_k P[i, k] c_j^(k+1) = delta_ij
    V = np.array([[cj ** (k + 1) for cj in c] for k in range(3)])
    assert_allclose(P @ V, np.eye(3), atol=1e-13)


def test_fixed_steps_converge_at_order_5_on_the_pendulum():
    """With max_step = first_step = h and a tolerance that accepts every step, halving h
    divides the error at t = 1 s against the closed form by 2^5 (fitted order 4.6-5.4):
    a wrong constant of the method would show as a lower order. The Newton iteration is
    converged far below the error (newton_tol tiny)."""
    hs = (0.05, 0.025, 0.0125)
    errs = []
    for h in hs:
        res = simulate_compiled(Dynamics(load_model("pendulum")), 1.0, PEND0, rtol=1e-3, atol=1e-3,
                                first_step=h, max_step=h, newton_tol=1e-9)
        assert res.success and res.stats["n_accepted"] == round(1.0 / h)
        assert res.stats["n_rejected"] == 0
        q, qd = pendulum_exact(1.0)
        errs.append(max(abs(res.q[-1, 0] - q), abs(res.q_dot[-1, 0] - qd)))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 4.6 < order < 5.4, f"errors {errs}, fitted order {order:.2f}"


def test_error_follows_the_tolerance_like_scipy_radau():
    """Adaptive steps, rtol = atol = tol, 3 s of large swings (+-1 rad) against the
    closed form at 31 dense-output times: the error falls with tol (by > 30x per 100x),
    stays below 30 tol, and is within 3x of scipy's Radau at the same tolerance (the
    same error norm), with comparable work."""
    t_eval = np.linspace(0.0, 3.0, 31)
    q_ex, _ = pendulum_exact(t_eval)
    errs = []
    for tol in (1e-6, 1e-8, 1e-10):
        res = simulate(Dynamics(load_model("pendulum")), 3.0, PEND0, rtol=tol, atol=tol,
                       t_eval=t_eval)
        assert res.success and res.stats["integrator"] == "compiled Radau"
        ref = simulate(Dynamics(load_model("pendulum")), 3.0, PEND0, rtol=tol, atol=tol,
                       t_eval=t_eval, compiled=False)
        assert ref.stats["integrator"] == "scipy Radau"
        err = np.abs(res.q[:, 0] - q_ex).max()
        err_scipy = np.abs(ref.q[:, 0] - q_ex).max()
        assert err < 30 * tol, f"tol {tol:g}: error {err:.3g}"
        assert err < 3 * err_scipy + 1e-11, f"tol {tol:g}: error {err:.3g}, scipy {err_scipy:.3g}"
        assert res.nfev < 2 * ref.nfev
        errs.append(err)
    assert errs[1] < errs[0] / 30 and errs[2] < errs[1] / 30, errs
    assert np.ptp(res.q[:, 0]) > 1.5   # a large, nonlinear swing


def _paper(locked=("e1", "e2", "e3"), e0=(0.0, 0.0, 0.0)):
    M = load_model("paper_manipulator")
    presc = {n: Hold(e0[M.input_names.index(n)]) for n in locked}
    return M, Dynamics(M, prescribed=presc)


def test_paper_arm_matches_scipy_radau_at_tight_tolerance():
    """The paper arm released from the rigid configuration (actuators locked), 0.1 s,
    rtol 1e-9: compiled and scipy Radau agree to 2e-10 m or rad in q (deflections are
    ~1e-3) and 2e-8 in q_dot (~5e-2), i.e. to the accumulated tolerance."""
    M, dyn = _paper()
    t_eval = np.linspace(0.0, 0.1, 11)
    y0 = np.zeros(2 * M.n_q)
    res = simulate(dyn, 0.1, y0, rtol=1e-9, atol=1e-11, t_eval=t_eval)
    ref = simulate(_paper()[1], 0.1, y0, rtol=1e-9, atol=1e-11, t_eval=t_eval, compiled=False)
    assert res.success and res.stats["integrator"] == "compiled Radau"
    assert np.abs(res.q).max() > 1e-4          # it moves
    assert_allclose(res.q, ref.q, rtol=0, atol=2e-10)
    assert_allclose(res.q_dot, ref.q_dot, rtol=0, atol=2e-8)


def test_dense_output_matches_integration_to_that_time():
    """y at an interior t_eval (collocation polynomial) equals an integration that ends
    there, to the tolerance; the first output is state0 and the last the final state."""
    M, dyn = _paper()
    y0 = np.zeros(2 * M.n_q)
    tk = 0.0317
    kw = dict(rtol=1e-7, atol=1e-10)
    dense = simulate(dyn, 0.05, y0, t_eval=[0.0, tk, 0.05], **kw)
    direct = simulate(_paper()[1], tk, y0, **kw)
    free = simulate(_paper()[1], 0.05, y0, **kw)
    assert dense.success and direct.success and free.success
    assert_allclose(dense.t, [0.0, tk, 0.05])
    assert np.array_equal(dense.q[0], y0[:M.n_q]) and np.array_equal(dense.q_dot[0], y0[M.n_q:])
    assert direct.t[-1] == tk
    scale_q = 1e-10 + 1e-7 * np.abs(direct.q[-1])
    assert np.all(np.abs(dense.q[1] - direct.q[-1]) < 50 * scale_q)
    assert_allclose(dense.q_dot[1], direct.q_dot[-1], rtol=1e-5, atol=1e-8)
    # the output at t_end is the integration's final state (same steps with or without t_eval)
    assert np.array_equal(dense.q[-1], free.q[-1])
    assert len(free.t) == free.stats["n_accepted"] + 1


def test_locked_actuators_stay_exactly_constant():
    """Locked actuators (Hold) keep their value bitwise and zero rate; the flexible
    coordinates move. Mixed: e1 locked, e2 and e3 force driven with the static holding
    forces (a constant u)."""
    from flexarm_model import static_equilibrium
    e0 = (0.02, -0.03, 0.01)
    M, dyn = _paper(e0=e0)
    q0 = np.zeros(M.n_q)
    q0[:3] = e0
    res = simulate(dyn, 0.2, np.concatenate((q0, np.zeros(M.n_q))), rtol=1e-5, atol=1e-8)
    assert res.success and res.stats["integrator"] == "compiled Radau"
    assert np.all(res.q[:, :3] == np.array(e0)) and np.all(res.q_dot[:, :3] == 0.0)
    assert np.ptp(res.q[:, 3:]) > 1e-4
    st = static_equilibrium(M, e_m=np.array(e0))
    M2, dyn2 = _paper(locked=("e1",), e0=e0)
    res2 = simulate(dyn2, 0.2, np.concatenate((q0, np.zeros(M.n_q))), u=st.u, rtol=1e-5,
                    atol=1e-8)
    assert res2.success and res2.stats["integrator"] == "compiled Radau"
    assert np.all(res2.q[:, 0] == e0[0]) and np.all(res2.q_dot[:, 0] == 0.0)
    assert np.ptp(res2.q[:, 1]) > 0   # force driven: e2 moves (the start is not static)


def test_plant_failure_raises_the_model_error():
    """A coordinate without mass: the compiled plant fails at once and simulate raises the
    same ModelError as Dynamics.rhs (naming the coordinate)."""
    from flexarm_model import Mechanism
    from flexarm_model.elements import SpatialBeam
    M = Mechanism(dim=3)
    M.add_point("a", (0, 0, 0), fixed=True)
    M.add_frame("fa", fixed=True)
    M.add_point("b", (1, 0, 0))
    M.add_frame("fb")
    b = M.add_element(SpatialBeam("beam", ("a", "fa", "b", "fb")),
                      roles={k: "flexible" for k in SpatialBeam.def_names[1:]})
    b.set_section(EA=1e6, GJ=1e3, EIy=1e3, EIz=1e3, rhoA=1.0)
    M.finalize()
    with pytest.raises(ModelError, match=r"'beam.torsion' carries no mass"):
        simulate(Dynamics(M), 0.1, np.zeros(2 * M.n_q))


@pytest.mark.parametrize("kwargs,exc,match", [
    (dict(t_end=0.0), ValueError, "t_end must be > t0"),
    (dict(t_end=1.0, t0=2.0), ValueError, "t_end must be > t0"),
    (dict(t_end=float("nan")), ValueError, "t_end must be finite"),
    (dict(state0=np.zeros(3)), ValueError, r"state0 has shape \(3,\), expected \(2,\)"),
    (dict(state0=np.array([np.nan, 0.0])), ValueError, "state0 is not finite"),
    (dict(rtol=0.0), ValueError, "rtol must be >="),
    (dict(rtol=np.array([1e-6, 1e-6])), ValueError, "rtol must be a scalar"),
    (dict(atol=-1.0), ValueError, "atol must be > 0"),
    (dict(atol=np.ones(3)), ValueError, r"atol has shape \(3,\)"),
    (dict(u=np.zeros(2)), ValueError, r"u has shape \(2,\), expected \(1,\)"),
    (dict(u=lambda t, y: np.zeros(1)), TypeError, "constant u only"),
    (dict(t_eval=[0.5, 0.2]), ValueError, "t_eval must be increasing"),
    (dict(t_eval=[0.0, 2.0]), ValueError, r"inside \[t0, t_end\]"),
    (dict(max_step=0.0), ValueError, "max_step must be > 0"),
    (dict(first_step=-1.0), ValueError, "first_step must be > 0"),
    (dict(newton_tol=2.0), ValueError, r"newton_tol must be in \(0, 1\)"),
])
def test_bad_input_is_rejected(kwargs, exc, match):
    args = dict(t_end=1.0, state0=PEND0)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        simulate_compiled(Dynamics(load_model("pendulum")), **args)


def test_where_the_compiled_integrator_applies():
    """simulate() picks it for Radau with a compiled plant and a constant u; otherwise
    scipy (a callable u, a prescribed input that is a plain callable, another method); a
    profile (flexarm_model.profiles) runs compiled; compiled=True
    where it cannot apply and newton_tol on the scipy path are errors."""
    M = load_model("pendulum")
    kw = dict(rtol=1e-6, atol=1e-8)
    assert simulate(Dynamics(M), 0.1, PEND0, **kw).stats["integrator"] == "compiled Radau"
    assert simulate(Dynamics(M), 0.1, PEND0, u=np.zeros(1), **kw).stats["integrator"] == "compiled Radau"
    r = simulate(Dynamics(M), 0.1, PEND0, u=lambda t, y: np.zeros(1), **kw)
    assert r.stats["integrator"] == "scipy Radau"
    assert simulate(Dynamics(M), 0.1, PEND0, method="BDF", **kw).stats["integrator"] == "scipy BDF"
    M2 = load_model("double_pendulum")
    y2 = np.array([-1.0, 0.2, 1.0, 0.0])
    moving = Dynamics(M2, prescribed={"theta1": lambda t: (-1.0 + t, 1.0, 0.0)})
    assert simulate(moving, 0.1, y2, **kw).stats["integrator"] == "scipy Radau"
    with pytest.raises(ValueError, match="prescribed inputs and forces that are Hold or profiles"):
        simulate(moving, 0.1, y2, compiled=True, **kw)
    from flexarm_model.profiles import make_profile
    ramp = Dynamics(M2, prescribed={"theta1": make_profile("ramp", {"from": -1.0, "to": 0.0,
                                                                    "duration": 1.0})})
    assert simulate(ramp, 0.1, y2, **kw).stats["integrator"] == "compiled Radau"
    held = Dynamics(M2, prescribed={"theta1": Hold(-1.0)})
    assert simulate(held, 0.1, y2, **kw).stats["integrator"] == "compiled Radau"
    with pytest.raises(ValueError, match="newton_tol applies to the compiled"):
        simulate(Dynamics(M), 0.1, PEND0, compiled=False, newton_tol=0.1, **kw)
    with pytest.raises(ValueError, match="compiled=True needs method='Radau'"):
        simulate(Dynamics(M), 0.1, PEND0, method="BDF", compiled=True, **kw)


def test_step_limit_returns_a_failed_result():
    """max_steps reached: success False with a message, the outputs reached so far."""
    res = simulate_compiled(Dynamics(load_model("pendulum")), 3.0, PEND0, rtol=1e-10,
                            atol=1e-10, max_steps=20, t_eval=np.linspace(0.0, 3.0, 7))
    assert not res.success and "max_steps = 20" in res.message
    assert res.stats["n_steps"] == 20
    assert 1 <= len(res.t) < 7 and res.t[0] == 0.0
