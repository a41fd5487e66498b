"""Fixed-step integration (flexarm_model.integrators, Dynamics.step).

References: TR-BDF2 is second order and L-stable (Bank, Coughran, Fichtner,
Grosse, Rose and Smith 1985, IEEE Trans. CAD 4; Hosea and Shampine 1996,
Appl. Numer. Math. 20). The pendulum reference solution is a tight DOP853
run of the same equations; the pendulum's own dynamics are checked against
Lagrange's equations in test/model.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, Mechanism, simulate
from flexarm_model.elements import PlanarBeam, PointMass
from flexarm_model.integrators import RK4, TRBDF2, jacobian_fd, rk4_stable_step
from flexarm_model.models import load_model


def test_trbdf2_is_second_order_on_the_pendulum():
    """Halving dt divides the error by 4 (fitted order in [1.8, 2.2])."""
    M = load_model("pendulum")
    state0 = np.array([0.4, 0.0])
    t_end = 1.0
    ref = simulate(Dynamics(M), t_end, state0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=[t_end])
    y_ref = np.array([ref.q[-1, 0], ref.q_dot[-1, 0]])
    errs = []
    for dt in (0.02, 0.01, 0.005):
        dyn = Dynamics(M)
        y = state0.copy()
        for k in range(int(round(t_end / dt))):
            y = dyn.step(y, np.zeros(1), dt, t=k * dt)
        errs.append(np.abs(y - y_ref).max())
    order = np.polyfit(np.log([0.02, 0.01, 0.005]), np.log(errs), 1)[0]
    assert 1.8 < order < 2.2, f"errors {errs}, fitted order {order:.2f}"


def damped_cantilever(alpha):
    """Planar cantilever, 2 flexible elements, tip mass, stiffness-proportional damping alpha (s)."""
    M = Mechanism(dim=2, gravity=(0.0, -9.81), name="damped-cantilever")
    M.add_point("n0", (0.0, 0.0), fixed=True)
    M.add_frame("f0", 0.0, fixed=True)
    for i in (1, 2):
        M.add_point(f"n{i}", (0.5 * i, 0.0))
        M.add_frame(f"f{i}", 0.0)
    for i in (0, 1):
        b = M.add_element(PlanarBeam(f"b{i}", (f"n{i}", f"f{i}", f"n{i+1}", f"f{i+1}"), 2),
                          roles={"bending_p": "flexible", "bending_q": "flexible"})
        b.set_section(EA=1e8, EI=2e4, rhoA=3.0, rhoI=1e-4)
        b.set_damping(alpha)
    M.add_element(PointMass("tip", ("n2",), 2, 2.0))
    return M.finalize()


def test_trbdf2_is_stable_far_beyond_the_explicit_limit():
    """With dt 200x the RK4 stability limit, TR-BDF2 stays bounded and settles to
    the static equilibrium (L-stability damps the stiff modes), RK4 blows up."""
    M = damped_cantilever(alpha=2e-3)
    dyn = Dynamics(M)
    y0 = np.zeros(2 * M.n_q)
    f = lambda t, y: dyn.rhs(t, y)  # noqa: E731
    h_rk4 = rk4_stable_step(jacobian_fd(f, 0.0, y0, f(0.0, y0)))
    dt = 200 * h_rk4
    # long enough for the lowest mode (omega_1 ~ 170 rad/s, zeta_1 = alpha omega_1 / 2 ~ 0.17)
    # to decay by e^-20
    n = int(np.ceil(20 / (0.17 * 170) / dt))
    y = y0.copy()
    for k in range(n):
        y = dyn.step(y, None, dt, t=k * dt)
    from flexarm_model import static_equilibrium
    st = static_equilibrium(M)
    assert np.isfinite(y).all()
    assert_allclose(y[:M.n_q], st.q, rtol=1e-5, atol=1e-12)
    y = y0.copy()
    with np.errstate(all="ignore"):
        for k in range(40):
            y = Dynamics(M).step(y, None, dt, t=k * dt, method="rk4") if k == 0 else dyn.step(
                y, None, dt, t=k * dt, method="rk4")
            if not np.isfinite(y).all() or np.abs(y).max() > 1e3:
                break
    assert not np.isfinite(y).all() or np.abs(y).max() > 1e3


def test_step_is_deterministic_and_validates_input():
    M = load_model("pendulum")
    runs = []
    for _ in range(2):
        dyn = Dynamics(M)
        y = np.array([0.3, 0.1])
        for k in range(50):
            y = dyn.step(y, np.array([0.2]), 0.01, t=k * 0.01)
        runs.append(y)
    assert np.array_equal(runs[0], runs[1])
    dyn = Dynamics(M)
    with pytest.raises(ValueError, match="state has shape"):
        dyn.step(np.zeros(3), None, 0.01)
    with pytest.raises(ValueError, match="dt must be > 0"):
        dyn.step(np.zeros(2), None, 0.0)
    with pytest.raises(ValueError, match="u has shape"):
        dyn.step(np.zeros(2), np.zeros(2), 0.01)
    with pytest.raises(ValueError, match="unknown step method"):
        dyn.step(np.zeros(2), None, 0.01, method="euler")


def test_rk4_stable_step_matches_the_stability_interval():
    """For J = -lambda (real), RK4 is stable for h lambda <= 2.7853 (the real root of |R| = 1)."""
    h = rk4_stable_step(np.array([[-100.0]]), safety=1.0)
    assert_allclose(h * 100.0, 2.785293563, rtol=1e-6)
    assert isinstance(RK4().name, str) and TRBDF2().name == "trbdf2"


def test_compiled_stages_follow_the_python_iteration():
    """The compiled TR-BDF2 stages (Dynamics.use_compiled_stages) run the same iteration as
    the Python loop: same right-hand-side count, same states to rounding."""
    M = damped_cantilever(alpha=1e-3)
    runs = []
    for compiled in (True, False):
        dyn = Dynamics(M)
        dyn.use_compiled_stages = compiled
        y = np.zeros(2 * M.n_q)
        for k in range(100):
            y = dyn.step(y, None, 1e-3, t=k * 1e-3)
        runs.append((y, dyn._steppers["trbdf2"].n_rhs))
    assert runs[0][1] == runs[1][1]
    assert_allclose(runs[0][0], runs[1][0], rtol=1e-9, atol=1e-14)


def test_f0_carries_over_to_a_new_held_input():
    """A compiled TR-BDF2 step starts from the last step's end derivative (first same as
    last), carried over to the new held input by d q_dd / d u: the steps agree with steps
    that evaluate f0 afresh to far below the Newton tolerance, with one right-hand side
    less per step. Without the input map's correction they would differ by millimetres."""
    from flexarm_model import static_equilibrium
    mech = load_model("paper_manipulator")
    st = static_equilibrium(mech, e_m=np.array([0.1, 0.1, 0.1]))
    rng = np.random.default_rng(3)
    us = [st.u * (1.0 + 0.05 * rng.standard_normal(mech.n_m)) for _ in range(40)]
    runs = []
    for carry in (True, False):
        dyn = Dynamics(mech)
        y = st.state()
        for k, u in enumerate(us):
            if not carry:
                dyn._stepper("trbdf2")._fsal = None      # f0 evaluated at (t, y)
            y = dyn.step(y, u, 2e-3, t=k * 2e-3)
        runs.append((y, dyn._steppers["trbdf2"].n_rhs))
    (y_c, n_c), (y_f, n_f) = runs
    assert np.abs(y_f - st.state()).max() > 1e-3          # the input moved the arm
    assert_allclose(y_c, y_f, rtol=0, atol=1e-9)
    assert n_c <= n_f - 35
