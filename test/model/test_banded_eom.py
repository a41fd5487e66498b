"""The banded evaluation of eq. 13 (flexarm_model.sparse, kernels.banded_eom): the same
accelerations as the dense reduced path on every built-in model and on meshed cantilevers,
with and without locked actuators, along a path (chord iterations and the banded
predictor), and its automatic choice for large models only."""
import numpy as np
import pytest

from flexarm_model import Dynamics
from flexarm_model.dynamics import Hold
from flexarm_model.models import builtin_names, load_model

EPS = np.finfo(float).eps


def cantilever(n, gravity=True):
    """The clamped planar cantilever of issue 13 (the built-in cantilever_release: L = 1 m,
    EI = 100 N m^2, EA = 1e7 N, rhoA = 1 kg/m), meshed into n beam elements."""
    return load_model("cantilever_release", overrides={
        "elements.beam.elements": n, "gravity": [0.0, -9.81] if gravity else [0.0, 0.0]})


def states(M, k, seed=0):
    rng = np.random.default_rng(seed)
    return [np.concatenate((1e-4 * rng.standard_normal(M.n_q), 1e-2 * rng.standard_normal(M.n_q)))
            for _ in range(k)]


def assert_same(dense, banded, y, u=None):
    """Banded == dense to round-off: the difference within 50 eps cond(Mbar) of the size of
    q_dd (both solve the same equations; the bound is the one of any backward-stable solve),
    and the banded q_dd satisfies eq. 13 with a backward error of round-off."""
    n = dense.n_q
    f1 = dense.rhs(0.0, y, u)
    f2 = banded.rhs(0.0, y, u)
    assert np.array_equal(f1[:n], f2[:n])
    q, qd = y[:n].copy(), y[n:].copy()
    dense.apply_prescribed(0.0, q, qd)
    T = dense.terms(q, qd)
    d = dense.idx_d
    if d.size == 0:
        assert np.array_equal(f1, f2)
        return
    Mdd = T.Mbar[np.ix_(d, d)]
    cond = np.linalg.cond(Mdd)
    a1, a2 = f1[n:], f2[n:]
    scale = np.linalg.norm(a1)
    assert np.linalg.norm(a1 - a2) <= 50 * EPS * cond * scale + 1e-300, (
        f"banded differs by {np.linalg.norm(a1 - a2) / scale:.3g} (cond {cond:.3g})")
    h = T.h.copy()
    if u is not None:
        h[:dense.n_m] += u
    r = (T.Mbar @ a2 - h)[d]   # (locked: Hold, q_dd = 0 there)
    bound = 1e-12 * (np.linalg.norm(Mdd, 2) * np.linalg.norm(a2) + np.linalg.norm(h))
    assert np.linalg.norm(r) <= bound


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_model_gives_the_dense_accelerations(name):
    M = load_model(name)
    dense, banded = Dynamics(M, structure="dense"), Dynamics(M, structure="banded")
    assert dense.banded is None and banded.banded is not None
    u = np.linspace(0.5, -0.5, M.n_m) if M.n_m else None
    for y in states(M, 3):
        assert_same(dense, banded, y, u)


@pytest.mark.parametrize("name", [n for n in builtin_names() if load_model(n).n_m])
def test_locked_actuators_give_the_dense_accelerations(name):
    """A locked actuator is a constraint row of the augmented system (its reaction the
    multiplier)."""
    M = load_model(name)
    hold = {M.input_names[0]: Hold(0.1)}
    dense = Dynamics(M, prescribed=hold, structure="dense")
    banded = Dynamics(M, prescribed=hold, structure="banded")
    u = np.full(M.n_m, 0.3)
    for y in states(M, 2, seed=1):
        assert_same(dense, banded, y, u)


@pytest.mark.parametrize("n", [1, 4, 16, 64])
def test_meshed_cantilever_gives_the_dense_accelerations(n):
    M = cantilever(n)
    dense, banded = Dynamics(M, structure="dense"), Dynamics(M, structure="banded")
    for y in states(M, 2, seed=n):
        assert_same(dense, banded, y)
    s = banded.banded.structure
    # a chain: bandwidths independent of the number of elements
    assert s.kg <= 6 and s.kla + s.kua <= 8


def test_a_path_of_evaluations_uses_the_banded_predictor_and_stays_on_the_dense_results():
    """Along a path the banded KIN starts from x + A^-1 [0; dq] with chord iterations;
    a dense call in between (Dynamics.terms) re-seeds it."""
    M = load_model("paper_manipulator")
    dense, banded = Dynamics(M, structure="dense"), Dynamics(M, structure="banded")
    rng = np.random.default_rng(3)
    y = np.concatenate((0.02 * rng.standard_normal(M.n_q) * np.r_[np.ones(M.n_m), 1e-3 * np.ones(M.n_eps)],
                        0.1 * rng.standard_normal(M.n_q)))
    for k in range(12):
        y = y + 0.01 * np.r_[y[M.n_q:], rng.standard_normal(M.n_q)]
        if k == 6:
            banded.terms(y[:M.n_q].copy(), y[M.n_q:].copy())
        assert_same(dense, banded, y, np.linspace(1.0, -1.0, M.n_m))
    # a far jump (1 rad): continuation steps, the same answer
    M = load_model("double_pendulum")
    dense, banded = Dynamics(M, structure="dense"), Dynamics(M, structure="banded")
    y = states(M, 1)[0]
    assert_same(dense, banded, y)
    y[0] += 1.0
    assert_same(dense, banded, y)


def test_automatic_choice_is_banded_for_a_long_chain_and_dense_for_the_paper_arm():
    assert Dynamics(cantilever(64)).banded is not None
    assert Dynamics(load_model("paper_manipulator")).banded is None
    assert Dynamics(cantilever(64), structure="dense").banded is None
    assert Dynamics(cantilever(64), backend="python").banded is None
    with pytest.raises(ValueError, match="structure must be 'auto', 'dense' or 'banded', got 'lu'"):
        Dynamics(cantilever(2), structure="lu")



# ---------------------------------------------------------------- the compiled Radau on the banded path
def tip_path(M, res, dyn, node="tip", axis=1):
    i = M.nodes[node].index[axis]
    return np.array([dyn.kin.solve(q.copy(), positions_only=True).x[i] for q in res.q])


def test_banded_radau_follows_the_dense_radau_on_a_meshed_cantilever():
    """Same tolerances, same trajectory within them: the banded Newton matrices (mass,
    elastic stiffness and damping in nodal coordinates) change the Newton iteration, not the
    solution."""
    from flexarm_model.simulation import simulate
    M = cantilever(8)   # 24 coordinates (16 elements: the same agreement, 9x the CPU time)
    y0 = np.zeros(2 * M.n_q)
    te = np.linspace(0.0, 0.1, 11)
    out = {}
    for st in ("dense", "banded"):
        dyn = Dynamics(M, structure=st)
        res = simulate(dyn, 0.1, y0, rtol=1e-8, atol=1e-10, t_eval=te)
        assert res.success
        assert res.stats["integrator"] == "compiled Radau" + (" (banded)" if st == "banded" else "")
        out[st] = tip_path(M, res, dyn)
    # the tip falls under gravity by ~1e-4 m in 0.1 s
    assert out["dense"][-1] < -1e-5
    assert np.max(np.abs(out["banded"] - out["dense"])) <= 1e-5 * np.max(np.abs(out["dense"]))


def test_banded_radau_with_a_locked_actuator_and_a_force_follows_the_dense_radau():
    from flexarm_model.simulation import simulate
    M = load_model("paper_manipulator")
    hold = {M.input_names[0]: Hold(0.0)}
    te = np.linspace(0.0, 0.05, 6)
    y0 = np.zeros(2 * M.n_q)
    u = np.linspace(20.0, -20.0, M.n_m)
    qs = {}
    for st in ("dense", "banded"):
        dyn = Dynamics(M, prescribed=hold, structure=st)
        res = simulate(dyn, 0.05, y0, u=u, rtol=1e-8, atol=1e-10, t_eval=te)
        assert res.success
        qs[st] = res.q
    assert np.array_equal(qs["banded"][:, 0], np.zeros(6))   # the locked actuator stays put
    scale = np.max(np.abs(qs["dense"]), axis=0) + 1e-6
    assert np.max(np.abs(qs["banded"] - qs["dense"]) / scale) <= 1e-5


def test_simulate_chooses_the_banded_radau_for_a_long_chain():
    from flexarm_model.simulation import simulate
    M = cantilever(64)
    dyn = Dynamics(M)
    res = simulate(dyn, 0.002, np.zeros(2 * M.n_q), rtol=1e-6, atol=1e-8)
    assert res.success and res.stats["integrator"] == "compiled Radau (banded)"
    # and the banded predictor carries on after it (a right-hand side at the final state)
    y = np.r_[res.q[-1], res.q_dot[-1]]
    assert_same(Dynamics(M, structure="dense"), dyn, y)
