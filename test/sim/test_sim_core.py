"""The ROS-free core of the simulator (flexarm_sim.core): setting up and stepping the plant."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexarm_model.integrators import jacobian_fd
from flexarm_sim.core import SimCore, initial_state, stable_substeps, system_frequency_max



def test_system_frequency_bounds_the_constrained_ones(mech):
    """Freeing the actuators raises the frequencies (Rayleigh: a constraint lowers the top
    eigenvalue), so the RK4 substep sized from the free (system) modes is the safe one."""
    from flexarm_model import Dynamics
    from scipy.linalg import eigh
    dyn = Dynamics(mech)
    q = np.zeros(mech.n_q)
    T = dyn.terms(q.copy(), np.zeros(mech.n_q))
    ee = slice(mech.n_m, None)
    w_c = np.sqrt(eigh(mech.K_eps, T.Mbar[ee, ee], eigvals_only=True).max())
    w_s = system_frequency_max(dyn, q)
    assert w_s >= w_c * (1 - 1e-12)
    # the RK4 substep keeps h lambda inside RK4's stability region for every eigenvalue of
    # the linearized state equation, damping included
    n = stable_substeps(dyn, q, 0.002)
    y0 = np.zeros(2 * mech.n_q)
    f = lambda t, y: dyn.rhs(t, y)  # noqa: E731
    lam = np.linalg.eigvals(jacobian_fd(f, 0.0, y0, f(0.0, y0)))
    lam = lam[lam.real <= 1e-9 * np.abs(lam)]   # growing (physically unstable) motions excluded
    z = 0.002 / n * lam
    assert np.all(np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) <= 1 + 1e-9)


def test_initial_state_is_equilibrium_at_the_disturbed_start(mech, table):
    """At rest, actuators at e0(0) + de, flexible coordinates in static equilibrium:
    the accelerations vanish under the holding forces."""
    from flexarm_model import Dynamics
    de = np.array([0.0, -0.005])
    state0, u_hold = initial_state(mech, table.e[0], de)
    assert_array_equal(state0[:mech.n_m], table.e[0] + de)
    assert_array_equal(state0[mech.n_q:], 0.0)
    qdd = Dynamics(mech).rhs(0.0, state0, u_hold)[mech.n_q:]
    assert_allclose(qdd, 0.0, atol=1e-7)
    with pytest.raises(ValueError, match="disturbance has shape"):
        initial_state(mech, table.e[0], [0.0])


def test_sim_core_is_deterministic_and_clips_to_the_force_limit(mech, table):
    state0, u_hold = initial_state(mech, table.e[0])
    a = SimCore(mech, 2_000_000, state0, u_hold)
    b = SimCore(mech, 2_000_000, state0, u_hold, force_limit=[np.inf, 0.01])
    u = np.array([u_hold[0], 5.0])
    for _ in range(3):
        a.advance(u)
    c = SimCore(mech, 2_000_000, state0, u_hold)
    for _ in range(3):
        c.advance(u)
    assert_array_equal(a.state, c.state)                  # same calls, same bits
    assert a.t_ns == 6_000_000 and a.k == 3
    applied = b.advance(u)
    assert_array_equal(applied, [u_hold[0], 0.01])
    assert b.saturated_steps == 1
    m = b.measure()
    assert_array_equal(m.effort[:2], applied)
    assert_allclose(m.effort[2:], mech.K_eps @ m.q[2:])
    with pytest.raises(ValueError, match="force_limit entries must be > 0"):
        b.set_force_limit([1.0, -1.0])
    with pytest.raises(ValueError, match="u is not finite"):
        b.advance([np.nan, 0.0])
