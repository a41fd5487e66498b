"""The Jacobian of the compiled RADAU5 (kernels._radau_jacobian) against plain differences.

J = [[0, P], [J_q, J_v]] of the plant's state derivative f(t, [q, q_dot]): the kernel
sets the top half, differences J_q forward and takes J_v = d q_dd / d q_dot from
kernels.plant_rate_jacobian without a right-hand side (the accelerations are quadratic in
q_dot for fixed q). The reference is a plain central difference of the plant's right-hand
side (CompiledPlant.f, a full KIN solve and eq. 13 per evaluation) over all 2 n_q
components. A difference in q_dot does not move KIN (same q, the same solution), and a
central difference of a quadratic is exact for any step, so J_v must agree to rounding
(the reference's step in q_dot is max(|q_dot_j|, 1), which keeps the rounding of f,
|f| up to 1e6 here, small); J_q to the forward difference's error.
"""
import numpy as np
import pytest

from flexarm_model import Dynamics, kernels
from flexarm_model.dynamics import CompiledPlant, Hold
from flexarm_model.models import load_model


def _two_link():
    """The built-in two-link arm, both joints prescribed (cycloidal), mid-motion."""
    mech = load_model("two_link_flexible")
    pres = {n: d.profile for n, d in mech.drives.items() if d.mode == "motion"}
    return mech, Dynamics(mech, prescribed=pres), 0.4


def _paper():
    """The built-in paper arm (spatial, damped): e1 locked, e2 and e3 force driven."""
    mech = load_model("paper_manipulator")
    return mech, Dynamics(mech, prescribed={"e1": Hold(0.0)}), 0.0


def _state(mech, dyn, t, seed):
    """A state with deflections and rates of a moving arm (q_dot large enough that the
    convective terms matter), prescribed entries set to their profiles at t."""
    rng = np.random.default_rng(seed)
    n = mech.n_q
    y = np.zeros(2 * n)
    y[mech.n_m:n] = 1e-3 * rng.standard_normal(n - mech.n_m)
    y[n:] = rng.standard_normal(n)
    y[n + mech.n_m:] *= 0.1
    dyn.fix_prescribed(t, y)
    return y


def _kernel_jacobian(dyn, t, y):
    n = y.shape[0]
    dyn.kin.solve(y[:n // 2].copy(), second=False)
    plant = CompiledPlant(dyn)
    ws = plant.workspace()
    st, f0 = kernels.plant_rhs(t, y, plant.u, ws, plant.constants)
    assert st == 0
    frozen = np.zeros(n, dtype=np.bool_)
    frozen[dyn.idx_p] = True
    frozen[n // 2 + dyn.idx_p] = True
    J = np.full((n, n), np.nan)
    st, nfev = kernels._radau_jacobian(t, y, f0, np.array([t]), y.copy(), plant.u, frozen, J,
                                       ws, plant.constants)
    assert st == 0
    return J, nfev, frozen, plant


def _plain_jacobian(plant, t, y, frozen):
    """Central differences of CompiledPlant.f over every free component."""
    n = y.shape[0]
    J = np.zeros((n, n))
    for j in range(n):
        if frozen[j]:
            continue
        d = (1e-5 if j < n // 2 else 1.0) * max(abs(y[j]), 1.0)
        yp, ym = y.copy(), y.copy()
        yp[j] += d
        ym[j] -= d
        sp, fp = plant.f(t, yp)
        sm, fm = plant.f(t, ym)
        assert sp == 0 and sm == 0
        J[:, j] = (fp - fm) / (2 * d)
    J[frozen] = 0.0
    return J


@pytest.mark.parametrize("build", [_two_link, _paper], ids=["two_link_flexible", "paper_manipulator"])
def test_radau_jacobian_equals_plain_differences(build):
    """Top half exactly [0, P]; J_v within 1e-8 of the block's largest entry (rounding);
    J_q within 1e-5 (differences); only n_q - locked right-hand sides, not 2 (n_q - locked)."""
    mech, dyn, t = build()
    n = mech.n_q
    y = _state(mech, dyn, t, seed=1)
    J, nfev, frozen, plant = _kernel_jacobian(dyn, t, y)
    ref = _plain_jacobian(plant, t, y, frozen)
    free_q = ~frozen[:n]
    assert np.array_equal(J[:n, :n], np.zeros((n, n)))
    assert np.array_equal(J[:n, n:], np.diag(free_q.astype(float)))
    Jv, Rv = J[n:, n:], ref[n:, n:]
    Jq, Rq = J[n:, :n], ref[n:, :n]
    assert np.abs(Rv).max() > 1e-2 and np.abs(Rq).max() > 1.0   # neither block is trivial
    err_v = np.abs(Jv - Rv).max() / np.abs(Rv).max()
    err_q = np.abs(Jq - Rq).max() / np.abs(Rq).max()
    assert err_v < 1e-8, err_v
    assert err_q < 1e-5, err_q
    assert np.all(J[frozen] == 0.0) and np.all(J[:, frozen] == 0.0)
    assert nfev == int(free_q.sum())


def test_rate_jacobian_includes_the_damping():
    """At rest (q_dot = 0) the convective terms have zero derivative, so on the damped
    paper arm J_v = -Mbar_dd^-1 C exactly (eq. 13: h contains -C eps_dot)."""
    mech, dyn, t = _paper()
    n = mech.n_q
    y = np.zeros(2 * n)
    y[mech.n_m:n] = 1e-3
    dyn.kin.solve(y[:n].copy(), second=False)
    plant = CompiledPlant(dyn)
    ws = plant.workspace()
    st, _ = kernels.plant_rhs(t, y, plant.u, ws, plant.constants)
    assert st == 0
    Jv = np.full((n, n), np.nan)
    assert kernels.plant_rate_jacobian(t, y, ws, plant.constants, Jv)
    d = dyn.idx_d
    T = dyn.terms(y[:n], y[n:])
    C = np.zeros((n, n))
    C[mech.n_m:, mech.n_m:] = mech.C_eps
    expect = -np.linalg.solve(T.Mbar[np.ix_(d, d)], C[np.ix_(d, d)])
    assert np.abs(expect).max() > 1.0
    assert np.allclose(Jv[np.ix_(d, d)], expect, rtol=0, atol=1e-9 * np.abs(expect).max())
    assert np.all(Jv[dyn.idx_p] == 0.0) and np.all(Jv[:, dyn.idx_p] == 0.0)


def test_rate_jacobian_refuses_a_workspace_at_another_configuration():
    """The rate Jacobian uses the KIN solution in the workspace: one at another q is
    refused (the caller then differences plant_rhs) rather than silently used."""
    mech, dyn, t = _two_link()
    n = mech.n_q
    y = _state(mech, dyn, t, seed=2)
    dyn.kin.solve(y[:n].copy(), second=False)
    plant = CompiledPlant(dyn)
    ws = plant.workspace()
    assert kernels.plant_rhs(t, y, plant.u, ws, plant.constants)[0] == 0
    y2 = y.copy()
    y2[n - 1] += 1e-6
    Jv = np.zeros((n, n))
    assert not kernels.plant_rate_jacobian(t, y2, ws, plant.constants, Jv)
    assert kernels.plant_rate_jacobian(t, y, ws, plant.constants, Jv)
