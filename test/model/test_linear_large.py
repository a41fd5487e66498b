"""LINEAR, modes and STATIC on large models (docs/linear.md, Large models).

* the contracted second-order terms (no D^2F array) give the same M0, C0, K0, K0N, G0 as
  the dense evaluation on every built-in model, on and off its task;
* the lowest modes by shift-invert (eigsh / eigs) are the dense solvers' lowest;
* STATIC's analytic tangent finds the equilibrium that the central differences find;
* a long, finely meshed cantilever has the Euler-Bernoulli frequencies.
"""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import static_equilibrium
from flexarm_model.cli import main
from flexarm_model.cli.modes import nominal_point
from flexarm_model.linear import LARGE_N_Q, linearize
from flexarm_model.models import builtin_names, load_model

BUILTIN = sorted(builtin_names())
#: Euler-Bernoulli clamped-free: the roots of cos(z) cosh(z) = -1
BETA_L = [1.875104069, 4.694091133, 7.854757438, 10.99554073, 14.13716839, 17.27875953,
          20.42035225, 23.56194490]


def nominal(mech):
    """(q0, q0_dot, q0_dd) as ``flexarm modes`` takes it; on a task, its middle."""
    if getattr(mech, "task", None):
        from flexarm_model.cli.modes import plan_of
        plan = plan_of(mech)
        return plan.nominal(0.5 * plan.duration)
    q0, qd, qdd, _, _ = nominal_point(mech, None)
    return q0, qd, qdd


@pytest.mark.parametrize("name", BUILTIN)
def test_contracted_second_order_terms_equal_the_dense_ones(name):
    mech = load_model(name)
    q0, qd, qdd = nominal(mech)
    a = linearize(mech, q0, qd, qdd, large=False)
    b = linearize(mech, q0, qd, qdd, large=True)
    scale = np.abs(a.M0).max() + np.abs(a.stiffness()).max()
    for key in ("M0", "C0", "K0", "K0N", "G0"):
        A, B = getattr(a, key), getattr(b, key)
        assert_allclose(B, A, rtol=0, atol=1e-10 * max(np.abs(A).max(), 1e-12 * scale),
                        err_msg=f"{name}: {key}")


def test_contracted_terms_carry_gravity_and_loads():
    """The terms compared above are not trivially zero: gravity (both models) and the
    task's rates and accelerations (paper manipulator, mid-task)."""
    for name in ("cantilever", "paper_manipulator"):
        mech = load_model(name)
        q0, qd, qdd = nominal(mech)
        lm = linearize(mech, q0, qd, qdd, large=True)
        assert np.abs(lm.G0).max() > 0
    assert np.any(qd) and np.any(qdd)
    assert np.abs(lm.K0N).max() > 0 and np.abs(lm.C0[:mech.n_m]).max() > 0


@pytest.mark.parametrize("name", [n for n in BUILTIN if load_model(n).n_q >= 6])
def test_lowest_modes_by_shift_invert_are_the_dense_lowest(name):
    mech = load_model(name)
    q0, qd, qdd = nominal(mech)
    lm = linearize(mech, q0, qd, qdd)
    k = min(4, mech.n_eps - 2)
    if k >= 1:
        f_all, V_all = lm.constrained_modes()
        f, V = lm.constrained_modes(count=k)
        assert f.shape == (k,) and V.shape == (mech.n_eps, k)
        assert_allclose(f, f_all[:k], rtol=1e-7)
        # mass-normalized, and the same shapes up to sign
        Mee = lm.M0[mech.n_m:, mech.n_m:]
        assert_allclose(np.einsum("ik,ij,jk->k", V, Mee, V), 1.0, rtol=1e-8)
        assert_allclose(np.abs(np.einsum("ik,ij,jk->k", V, Mee, V_all[:, :k])), 1.0,
                        rtol=1e-6)
    k = min(4, mech.n_q - 2)
    s_all, z_all = lm.system_modes()
    s, z = lm.system_modes(count=k)
    assert s.shape == (k,)
    assert_allclose(s, s_all[:k], rtol=1e-7, atol=1e-9 * s_all.max())
    assert_allclose(np.nan_to_num(z, nan=-1.0), np.nan_to_num(z_all[:k], nan=-1.0),
                    atol=1e-7)


@pytest.mark.parametrize("name", [n for n in BUILTIN if load_model(n).n_eps])
def test_static_analytic_tangent_finds_the_same_equilibrium(name):
    mech = load_model(name)
    a = static_equilibrium(mech, tangent="differences")
    b = static_equilibrium(mech, tangent="analytic")
    scale = max(np.abs(a.q[mech.n_m:]).max(), 1e-300)
    assert np.abs(b.q - a.q).max() <= 1e-8 * scale
    assert_allclose(b.u, a.u, rtol=1e-8, atol=1e-9 * max(np.abs(a.u).max(initial=0), 1.0))
    assert b.iterations <= a.iterations + 1


def long_cantilever(n, length=10.0):
    """The scaling cantilever stretched to ``length`` (EI = 100 N m^2, rhoA = 1 kg/m),
    n elements, without its release load."""
    return load_model("cantilever_release", overrides={
        "elements.beam.elements": n, "nodes.tip.position": [length, 0.0], "loads": []})


def test_long_cantilever_has_the_euler_bernoulli_frequencies():
    length, n = 10.0, 64
    mech = long_cantilever(n, length)
    assert mech.n_q == 3 * n > LARGE_N_Q
    lm = linearize(mech, np.zeros(mech.n_q))
    f, _ = lm.constrained_modes(count=len(BETA_L))
    omega = np.array(BETA_L) ** 2 * np.sqrt(100.0 / (1.0 * length ** 4))
    # the lowest axial mode, pi/2 sqrt(EA/rhoA)/L = 497 rad/s, lies far above these;
    # the cubic elements converge as h^4 (measured: 1.3e-5 for the 8th mode at n = 64)
    assert_allclose(2 * np.pi * f, omega, rtol=3e-5)
    assert_allclose(2 * np.pi * f[:3], omega[:3], rtol=2e-7)
    s, _ = lm.system_modes(count=len(BETA_L))          # no actuators, no damping: the same
    assert_allclose(s, f, rtol=1e-8)
    # half the elements: the error of the higher modes about 16 times larger
    coarse = long_cantilever(n // 2, length)
    fc, _ = linearize(coarse, np.zeros(coarse.n_q)).constrained_modes(count=len(BETA_L))
    err, err_c = (np.abs(2 * np.pi * x / omega - 1)[3:] for x in (f, fc))
    assert np.all(err_c > 10 * err) and np.all(err_c < 22 * err)


def test_modes_command_on_a_large_model(capsys):
    assert main(["modes", "cantilever_release", "--set", "elements.beam.elements=64",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["count"] == 12 and len(out["constrained_hz"]) == 12
    omega = np.array(BETA_L[:4]) ** 2 * np.sqrt(100.0)
    bending = [f for f in out["constrained_hz"]][:4]
    assert_allclose(2 * np.pi * np.array(bending), omega, rtol=1e-5)
    # a small model: every mode by default, --count gives the same lowest ones
    assert main(["modes", "cantilever_release", "--json"]) == 0
    full = json.loads(capsys.readouterr().out)
    assert full["count"] is None and len(full["constrained_hz"]) == 24
    assert main(["modes", "cantilever_release", "--count", "3", "--json"]) == 0
    small = json.loads(capsys.readouterr().out)
    assert_allclose(small["constrained_hz"], full["constrained_hz"][:3], rtol=1e-8)
    assert_allclose(small["system_hz"], full["system_hz"][:3], rtol=1e-8)
    assert main(["modes", "cantilever_release", "--count", "0"]) == 2
    assert "--count must be a positive integer" in capsys.readouterr().err
