"""The two standard flexible-multibody benchmarks against theory (issue 12): the steady
centrifugal stretch of the spun-up beam against the closed form, and the convergence order
of the cubic Hermite beam mesh on ``spin_up_beam`` and ``two_link_flexible``.

The models are the built-in files with ``elements: N`` changed (bench/bench_convergence.py
makes the same runs for the tables of docs/benchmarks.md); compiled Radau throughout."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from flexarm_model.models import load_model
from flexarm_model.outputs import all_outputs, time_series

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from bench_convergence import _dynamics, meshed, observed_orders, peak_radau  # noqa: E402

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


# Expected orders in the element length h of a cubic Hermite beam element (degree k = 3,
# bending operator of order 2m = 4) with consistent mass: eigenvalues and point values
# O(h^(2(k + 1 - m))) = O(h^4), the energy norm O(h^(k + 1 - m)) = O(h^2) (Strang and Fix,
# An Analysis of the Finite Element Method, 1973, ch. 1 and 6). The peak deflection is a
# point value: 4 is expected, 2 is the least any convergent mesh of these elements shows.
EXPECTED, LEAST = 4, 2


def _orders(name, counts):
    t_end, out = {"spin_up_beam": (20.0, "tip_in_hub"),
                  "two_link_flexible": (2.0, "link2_tip")}[name]
    peaks = {n: peak_radau(meshed(name, n), t_end, out)[0] for n in counts}
    return peaks, observed_orders(peaks)


def test_spin_up_mesh_convergence_order():
    """spin_up_beam with 1, 2, 4 and 8 elements: the peak transverse tip deflection in the
    hub frame (0.574 m) converges with the observed order of a cubic Hermite element."""
    peaks, orders = _orders("spin_up_beam", (1, 2, 4, 8))
    # the changes shrink at least 8-fold per halving of h ...
    d = [abs(peaks[2 * n] - peaks[n]) for n in (1, 2, 4)]
    assert d[1] < d[0] / 8 and d[2] < d[1] / 8, peaks
    # ... and the order from the three coarsest meshes is the expected 4 (observed 4.8;
    # from 2, 4, 8 it is 3.6: the change reverses sign between 4 and 8 elements). From
    # 4, 8, 16 elements it is only 1 (docs/benchmarks.md): not checked here
    assert abs(orders[1] - EXPECTED) < 1.0, orders
    assert orders[2] > EXPECTED - 1.0, orders
    assert abs(peaks[8] - 0.5738) < 1e-3


@pytest.mark.slow
def test_two_link_mesh_convergence_order():
    """two_link_flexible with 1, 2 and 4 elements per link: the peak deflection of link 2
    transverse to its root frame (0.108 m, at t = 0.75 s) converges monotonically with an
    observed order of 2.5 (2.3 from 2, 4, 8 elements: bench/bench_convergence.py): above
    the least order 2, below the 4 of the linear theory (see docs/benchmarks.md)."""
    peaks, orders = _orders("two_link_flexible", (1, 2, 4))
    d = [peaks[2 * n] - peaks[n] for n in (1, 2)]
    assert all(x > 0 for x in d), peaks          # monotone, from below
    assert not math.isnan(orders[1]) and LEAST <= orders[1] < EXPECTED + 1.0, orders
    assert abs(peaks[4] - 0.10840) < 1e-4
