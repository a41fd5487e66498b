"""The two standard flexible-multibody benchmarks against theory (issue 12): the steady
centrifugal stretch of the spun-up beam against the closed form, and the convergence order
of the cubic Hermite beam mesh on ``spin_up_beam`` and ``two_link_flexible``.

The models are the built-in files with ``elements: N`` changed (bench/bench_convergence.py
makes the same runs for the tables of docs/benchmarks.md); compiled Radau throughout, the
peak refined between the samples (bench_convergence.peak)."""
import sys
from pathlib import Path

import numpy as np
import pytest

from flexarm_model.models import load_model
from flexarm_model.outputs import all_outputs, time_series

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from bench_convergence import (LINEAR_OMEGA, _dynamics, meshed, observed_orders,  # noqa: E402
                               peak_radau, two_term_fit)

from flexarm_model.simulation import simulate  # noqa: E402


def test_spun_up_beam_stretches_as_the_closed_form():
    """After the spin-up (t > Ts = 15 s, Omega = 6 rad/s) the extensible beam turns at a
    steady rate and its tip is pushed out by the centrifugal load.

    A uniform bar turning about one end at Omega carries the axial force
    N(x) = rhoA Omega^2 (L^2 - x^2) / 2 (the centripetal force on the part beyond x), so its
    tip moves out by u(L) = int_0^L N / EA dx = rhoA Omega^2 L^3 / (3 EA) (linear
    elasticity of a rotating bar; the geometric stiffening of Kane, Ryan and Banerjee
    1987 and Simo and Vu-Quoc 1986 is this axial force). Here 1.2 * 36 * 1000 / (3 * 2.8e7)
    = 0.514 mm. The simulated elongation (the tip's axial coordinate in the hub frame minus
    L, averaged over 15-20 s to remove the small axial vibration left by the spin-up) must
    agree within 1 %; without the elongation (inextensible beam) it would be 0.
    """
    mech = load_model("spin_up_beam")
    rhoA, EA, L, omega = 1.2, 2.8e7, 10.0, 6.0
    closed = rhoA * omega ** 2 * L ** 3 / (3 * EA)
    dyn, s0 = _dynamics(mech)
    n = mech.n_q
    atol = np.concatenate((np.full(n, 1e-10), np.full(n, 6e-9)))
    t_eval = np.linspace(15.0, 20.0, 2001)
    r = simulate(dyn, 20.0, s0, rtol=1e-7, atol=atol, t_eval=t_eval, newton_tol=0.1)
    assert r.success, r.message
    v, _ = time_series(mech, r.q, {"tip_in_hub": all_outputs(mech)["tip_in_hub"]})
    stretch = v["tip_in_hub"][:, 0] - L
    assert abs(stretch.mean() - closed) < 0.01 * closed, (stretch.mean(), closed)
    # the rate is steady: the hub angle is Omega (t - Ts/2) there
    angle = r.q[:, mech.q_names.index("theta")]
    np.testing.assert_allclose(angle, omega * (t_eval - 7.5), rtol=1e-9)


# Expected orders in the element length h of these elements (docs/benchmarks.md,
# Convergence). Bending: cubic Hermite interpolation (degree k = 3, operator of order
# 2m = 4) with consistent mass, so eigenvalues and point values converge as
# O(h^(2(k + 1 - m))) = O(h^4) (Strang and Fix, An Analysis of the Finite Element Method,
# 1973, ch. 1 and 6). The centrifugal (geometric) stiffening: one elongation, hence one
# axial force, per element, a piecewise constant approximation of the smoothly varying
# axial force in int N w'^2 dx, whose error is O(h^2). A rotating beam shows h^4 while the
# bending error dominates (coarse meshes, or slow rotation) and h^2 in the limit.
BENDING, AXIAL = 4, 2


def _peaks(name, counts, omega=None):
    t_end, out = {"spin_up_beam": (20.0, "tip_in_hub"),
                  "two_link_flexible": (2.0, "link2_tip")}[name]
    scale = 1.0 if omega is None else omega / 6.0
    peaks = {n: peak_radau(meshed(name, n, omega), t_end, out, scale=scale)[0]
             for n in counts}
    return peaks, observed_orders(peaks)


def test_spin_up_in_its_linear_regime_converges_with_the_bending_order_4():
    """The spin-up at Omega = 0.06 rad/s instead of 6: the deflection is 100 times smaller
    and the centrifugal stiffening (proportional to Omega^2) 10^4 times smaller, so the
    mesh error is the bending error of the cubic Hermite element alone: observed orders
    3.3 (1, 2, 4 elements) and 3.85 (2, 4, 8), 3.95 (4, 8, 16; bench/bench_convergence.py)."""
    peaks, orders = _peaks("spin_up_beam", (1, 2, 4, 8), omega=LINEAR_OMEGA)
    assert abs(orders[2] - BENDING) < 0.5, (orders, peaks)
    assert orders[1] > BENDING - 1.0, (orders, peaks)
    assert abs(peaks[8] - 6.2915e-3) < 1e-6, peaks


@pytest.mark.slow
def test_spin_up_mesh_convergence_has_the_bending_and_the_axial_force_terms():
    """spin_up_beam (Omega = 6 rad/s) with 4, 8, 16 and 32 elements: the peak transverse
    tip deflection in the hub frame (0.5738 m) converges as P_inf + a/N^4 + b/N^2: b/N^2
    the error of one axial force per element, a/N^4 the bending error (and the h^4 part of
    the axial one), here of opposite signs.
    From 4 to 8 to 16 elements the observed order is about 1 (the two terms cross over),
    from 8 to 16 to 32 it approaches 2 (1.84); the fit through 8, 16 and 32 elements
    predicts the peak with 4 elements within 5 % of its change from 4 to 8 (2.1 %; a
    single power of h through 16 and 32 elements misses it by far more: h^2 by 120 %, h^4
    by 3500 %)."""
    peaks, orders = _peaks("spin_up_beam", (4, 8, 16, 32))
    assert abs(orders[8] - AXIAL) < 0.4, (orders, peaks)
    fit = two_term_fit(peaks)
    assert fit["a"] < 0 < fit["b"], fit
    assert abs(fit["predicted"] - peaks[4]) < 0.05 * abs(peaks[4] - peaks[8]), (fit, peaks)
    assert abs(peaks[8] - 0.57382) < 1e-5, peaks


@pytest.mark.slow
def test_two_link_mesh_convergence_order():
    """two_link_flexible with 1, 2, 4 and 8 elements per link: the peak deflection of link 2
    transverse to its root frame (0.1084 m, at t = 0.75 s) converges monotonically from
    below with observed orders 2.5 (1, 2, 4) and 2.3 (2, 4, 8): the axial-force order 2
    (both links carry the centrifugal force of the 1 kg tip mass and their own mass while
    they turn) with a smaller bending part; 2.1 from 4, 8, 16 (bench/bench_convergence.py,
    docs/benchmarks.md)."""
    peaks, orders = _peaks("two_link_flexible", (1, 2, 4, 8))
    d = [peaks[2 * n] - peaks[n] for n in (1, 2, 4)]
    assert all(x > 0 for x in d), peaks          # monotone, from below
    assert AXIAL <= orders[1] < BENDING - 1.0, orders
    assert abs(orders[2] - AXIAL) < 0.5, orders
    assert orders[2] < orders[1], orders         # towards 2 as the mesh is refined
    assert abs(peaks[4] - 0.108405) < 2e-6, peaks
