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


def _kernel_jacobian(dyn, t, y, with_mj=False):
    """The compiled Jacobian at (t, y): (J, nfev, frozen, plant), and Mbar [J_q, J_v]
    with ``with_mj``; every entry must be written (they start as NaN)."""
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
    MJ = np.full((n // 2, n), np.nan)
    st, nfev, have_mj = kernels._radau_jacobian(t, y, f0, np.array([t]), y.copy(), plant.u,
                                                frozen, J, MJ, ws, plant.constants)
    assert st == 0 and have_mj
    return (J, nfev, frozen, plant, MJ) if with_mj else (J, nfev, frozen, plant)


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
    ok, Mdd, L = kernels.plant_rate_jacobian(t, y, ws, plant.constants, Jv, True)
    assert ok
    d = dyn.idx_d
    T = dyn.terms(y[:n], y[n:])
    assert np.allclose(Mdd, T.Mbar[np.ix_(d, d)], rtol=1e-12, atol=0)
    assert np.allclose(L @ L.T, Mdd, rtol=1e-12, atol=1e-12 * np.abs(Mdd).max())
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
    assert not kernels.plant_rate_jacobian(t, y2, ws, plant.constants, Jv, True)[0]
    assert kernels.plant_rate_jacobian(t, y, ws, plant.constants, Jv, True)[0]


def _refresh(dyn, t, y, J0, MJ, frozen):
    """kernels._radau_refresh of J0 (with its MJ) at (t, y)."""
    n = y.shape[0]
    dyn.kin.solve(y[:n // 2].copy(), second=False)
    plant = CompiledPlant(dyn)
    ws = plant.workspace()
    assert kernels.plant_rhs(t, y, plant.u, ws, plant.constants)[0] == 0
    J = J0.copy()
    assert kernels._radau_refresh(t, y, frozen, J, MJ, ws, plant.constants)
    return J


def _jacobian_and_mj(dyn, t, y):
    J, nfev, frozen, plant, MJ = _kernel_jacobian(dyn, t, y, with_mj=True)
    return J, MJ, frozen


def test_refresh_carries_the_jacobian_to_a_new_configuration():
    """_radau_refresh at the Jacobian's own state gives it back (to rounding); on the
    two-link arm 0.1 s later in the motion (the joints turned by 0.3 rad each, the
    Jacobian changed by 38 % of its largest entry) the refreshed [J_q, J_v],
    Mbar(q)^-1 (Mbar [J_q, J_v])_old, is at least 4 times closer to the new Jacobian than
    the old one is (6.8 here): the change of J is mostly the change of Mbar."""
    mech, dyn, _ = _two_link()
    n = mech.n_q
    y0 = _state(mech, dyn, 0.4, seed=3)
    J0, MJ, frozen = _jacobian_and_mj(dyn, 0.4, y0)
    same = _refresh(dyn, 0.4, y0, J0, MJ, frozen)
    assert np.abs(same - J0).max() < 1e-9 * np.abs(J0).max()
    y1 = y0.copy()
    dyn.fix_prescribed(0.5, y1)
    assert np.all(np.abs(y1[:mech.n_m] - y0[:mech.n_m]) > 0.1)
    J1 = _jacobian_and_mj(dyn, 0.5, y1)[0]
    Jr = _refresh(dyn, 0.5, y1, J0, MJ, frozen)
    stale = np.abs(J0[n:] - J1[n:]).max()
    assert stale > 1e-3 * np.abs(J1[n:]).max()       # the Jacobian did change
    assert np.abs(Jr[n:] - J1[n:]).max() < stale / 4
    assert np.array_equal(Jr[:n], J0[:n])             # the top half [0, P] is kept


def test_refresh_changes_the_iterations_not_the_solution(monkeypatch):
    """The two-link arm (1 s, the whole motion) with and without refreshes
    (radau.THET_REFRESH >= 1: never), rtol 1e-5: the refreshes replace most Jacobians
    (1 instead of 19 here) and the results agree to the tolerance (both are converged
    collocation solutions)."""
    import flexarm_model.radau as radau
    mech, _, _ = _two_link()
    n = mech.n_q
    rtol = 1e-5
    atol = np.concatenate((np.full(n, 1e-8), np.full(n, 6e-7)))
    t_eval = np.linspace(0.0, 1.0, 11)
    runs = {}
    default = radau.THET_REFRESH
    for thr in (default, 1.0):
        monkeypatch.setattr(radau, "THET_REFRESH", thr)
        dyn = _two_link()[1]
        y0 = np.zeros(2 * n)
        dyn.fix_prescribed(0.0, y0)
        runs[thr] = radau.simulate_compiled(dyn, 1.0, y0, rtol=rtol, atol=atol, t_eval=t_eval)
    with_r, without = runs[default], runs[1.0]
    assert with_r.success and without.success
    assert without.stats["n_jac_refresh"] == 0 and with_r.stats["n_jac_refresh"] > 0
    assert with_r.stats["njev"] < without.stats["njev"]
    defl = np.abs(without.q[:, mech.n_m:]).max()
    assert defl > 1e-3
    assert np.abs(with_r.q - without.q).max() < 1e-4 * defl    # 1e-6 here
