"""KIN must not silently change the assembly branch.

The beam deformations (l - l0, l0 n_p . e_l, -l0 n_q . e_l) do not tell the
chord direction e_l from -e_l: a rigid link turned through 180 degrees
relative to its end frames satisfies D(x) = (0, q) as well. KIN predicts from
its last solution (first-order Taylor), so a large jump in q can make Newton
converge to that mirrored assembly. the formulation (docs/formulation.md, KIN) asks to "report
non-convergence and singular configurations as errors that name the
configuration, never as silent garbage."
"""
import numpy as np
import pytest
from flexarm_model import ConvergenceError, Kinematics

from modelkit import pendulum_chain


def test_small_steps_follow_the_physical_branch():
    """Continuation in 0.1 rad steps over a full turn: the tip is always at
    L (cos phi, sin phi), phi = beta + q (planar rigid pendulum)."""
    M, p = pendulum_chain(1, False)
    kin = Kinematics(M)
    for q in np.linspace(0.0, 2 * np.pi, 64):
        x = kin.solve(np.array([q])).x
        phi = p.beta[0] + q
        np.testing.assert_allclose(M.output_position(x, "tip"), p.L[0] * np.array([np.cos(phi), np.sin(phi)]),
                                   rtol=0, atol=1e-10)


def test_large_jump_gives_physical_configuration_or_raises():
    """Jump from q = 2 rad to q = -2 rad in one call: KIN must either land on the
    physical configuration (tip at L (cos phi, sin phi)) or raise ConvergenceError."""
    M, p = pendulum_chain(1, False)
    kin = Kinematics(M)
    kin.solve(np.array([2.0]))
    try:
        x = kin.solve(np.array([-2.0])).x
    except ConvergenceError:
        return
    phi = p.beta[0] - 2.0
    np.testing.assert_allclose(M.output_position(x, "tip"), p.L[0] * np.array([np.cos(phi), np.sin(phi)]),
                               rtol=0, atol=1e-10)


def _tip_ok(M, p, x, q):
    phi = p.beta[0] + q
    return np.allclose(M.output_position(x, "tip"), p.L[0] * np.array([np.cos(phi), np.sin(phi)]),
                       rtol=0, atol=1e-10)


@pytest.mark.parametrize("q", [-2.9, 3.0])
def test_first_solve_far_from_reference_gives_physical_configuration_or_raises(q):
    """The first KIN solve of a fresh workspace at a q far from the reference
    (planar rigid pendulum, q = -2.9 or 3.0 rad): physical configuration or an error."""
    M, p = pendulum_chain(1, False)
    try:
        x = Kinematics(M).solve(np.array([q])).x
    except ConvergenceError:
        return
    assert _tip_ok(M, p, x, q), f"tip at {M.output_position(x, 'tip')}: mirrored assembly"


def test_static_equilibrium_at_far_actuator_position():
    """static_equilibrium(M, e_m) with e_m = 3 rad (rigid pendulum held by its
    hinge torque): the configuration is the physical one and the holding torque is
    the closed form u = m g L cos(phi) (phi = beta + e_m; the nodal inertia adds
    nothing at rest)."""
    from flexarm_model import static_equilibrium
    M, p = pendulum_chain(1, False)
    st = static_equilibrium(M, e_m=[3.0])
    assert _tip_ok(M, p, st.x, 3.0), f"tip at {M.output_position(st.x, 'tip')}: mirrored assembly"
    np.testing.assert_allclose(st.u, [p.m[0] * p.g * p.L[0] * np.cos(p.beta[0] + 3.0)], rtol=1e-10)
