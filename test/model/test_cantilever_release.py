"""The released cantilever (built-in ``cantilever_release``): STATIC under the tip load
F L^3 / (3 EI), and the tip after the release against Euler-Bernoulli modal superposition.

The modal reference is computed here from the closed form (mode shapes of the clamped-free
beam, beta_n L the roots of cos(beta L) cosh(beta L) = -1, the static deflection
w0(x) = F x^2 (3 L - x) / (6 EI) projected on 30 modes) and checked against the values the
model file quotes; the simulation must follow it within 1e-5 m at t = 0.5 s and 1 s.
"""
import time

import numpy as np
import pytest
from scipy.optimize import brentq

from flexarm_model import Dynamics, static_equilibrium
from flexarm_model.cli import main
from flexarm_model.models import load_model
from flexarm_model.simulation import simulate

L, EI, RHOA, F = 1.0, 100.0, 1.0, -1.0
QUOTED = {0.0: -3.333329e-3, 0.5: -8.897648e-4, 1.0: 2.588827e-3}   # the model file's


def beta_l(n_modes):
    """The roots beta_n L of cos(z) cosh(z) = -1 (as cos z + 1 / cosh z = 0)."""
    f = lambda z: np.cos(z) + 1.0 / np.cosh(z)  # noqa: E731
    return np.array([brentq(f, (n - 0.5) * np.pi - 1.4, (n - 0.5) * np.pi + 0.6)
                     for n in range(1, n_modes + 1)])


def mode_shape(z, xi):
    """phi(xi) = cosh - cos - sigma (sinh - sin) at xi = x / L, in a form that does not
    cancel for large z: cosh - sigma sinh = ((1 - sigma) e^{z xi} + (1 + sigma) e^{-z xi}) / 2."""
    den = np.sinh(z) + np.sin(z)
    sigma = (np.cosh(z) + np.cos(z)) / den
    one_minus = (np.sin(z) - np.cos(z) - np.exp(-z)) / den
    zx = z * xi
    return (0.5 * (one_minus * np.exp(zx) + (1 + sigma) * np.exp(-zx))
            - np.cos(zx) + sigma * np.sin(zx))


def modal_tip(t, n_modes=30):
    """Tip deflection v(L, t) (m) of the beam released at rest from the static shape."""
    z = beta_l(n_modes)
    xg, wg = np.polynomial.legendre.leggauss(400)
    xi = 0.5 * (xg + 1.0)
    wg = 0.5 * wg
    w0 = F * (xi * L) ** 2 * (3 * L - xi * L) / (6 * EI)
    omega = z ** 2 * np.sqrt(EI / (RHOA * L ** 4))
    v = np.zeros_like(np.atleast_1d(t), dtype=float)
    for zn, wn in zip(z, omega):
        phi = mode_shape(zn, xi)
        a = np.sum(wg * w0 * phi) / np.sum(wg * phi * phi)
        v += a * mode_shape(zn, 1.0) * np.cos(wn * np.atleast_1d(t))
    return v


def released(n):
    mech = load_model("cantilever_release", overrides={"elements.beam.elements": n})
    st = static_equilibrium(mech)
    return mech, st


def test_modal_reference_closed_form():
    z = beta_l(5)
    np.testing.assert_allclose(z, [1.875104, 4.694091, 7.854757, 10.995541, 14.137168],
                               atol=2e-6)
    ref = modal_tip(np.array(sorted(QUOTED)))
    # the quoted values have 7 digits
    np.testing.assert_allclose(ref, [QUOTED[t] for t in sorted(QUOTED)], rtol=0, atol=1e-9)
    # 30 modes converge: the series of the static shape gives back F L^3 / (3 EI)
    assert abs(modal_tip(0.0, 60)[0] - F * L ** 3 / (3 * EI)) < 1e-9


@pytest.mark.parametrize("n", [1, 8])
def test_static_tip_deflection(n):
    mech, st = released(n)
    assert mech.n_m == 0 and mech.n_eps == 3 * n
    tip = mech.output_position(st.x, "tip")
    # geometrically nonlinear STATIC: within 5e-8 m (1.5e-5 relative) of the linear closed
    # form at this load (F L^2 / EI = 0.01; measured 1.5e-8 m)
    assert abs(tip[1] - F * L ** 3 / (3 * EI)) < 5e-8
    assert abs(tip[0] - L) < 1e-5
    # the load is released: the equations of motion carry no load, the straight beam is
    # their equilibrium, and STATIC without the release loads finds it
    assert not np.any(mech.f_x) and np.any(mech.f_release)
    free = static_equilibrium(mech, release_loads=False)
    assert np.abs(free.q).max() == 0.0


def test_meshing_from_the_command_line(capsys):
    import json
    assert main(["info", "cantilever_release", "--set", "elements.beam.elements=12",
                 "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n_q"] == 36 and info["n_elements"] == 12
    assert main(["static", "cantilever_release", "--json"]) == 0
    tip = json.loads(capsys.readouterr().out)["tip"]
    assert abs(tip[1] - F * L ** 3 / (3 * EI)) < 5e-8


@pytest.mark.parametrize("item, message", [
    ("elements.beam.elements", "--set expects PATH=VALUE"),
    ("elements.beam.elements=0", "field 'elements': expected a positive integer"),
    ("elements.arm.elements=4", "no entry named 'arm' in 'elements'; valid: beam"),
    ("elements.beam.elements=[4", "--set elements.beam.elements: line 1"),
])
def test_set_errors_are_one_line(capsys, item, message):
    assert main(["info", "cantilever_release", "--set", item]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


def test_release_must_be_a_boolean():
    from flexarm_model.errors import ModelError
    with pytest.raises(ModelError, match=r"cantilever_release.yaml: loads\[0\]: field "
                                         r"'release': expected true or false, got an integer 1"):
        load_model("cantilever_release", overrides={"loads[0].release": 1})


def run_release(n, rtol, atol):
    """Tip y (m) at t = 0, 0.5, 1 s of the compiled Radau run (atol on q, 60 atol on the
    rates as ``flexarm simulate``), the modal reference there, and the CPU time (s)."""
    mech, st = released(n)
    dyn = Dynamics(mech)
    t = np.array([0.0, 0.5, 1.0])
    tol = np.concatenate((np.full(mech.n_q, atol), np.full(mech.n_q, 60.0 * atol)))
    t0 = time.process_time()
    res = simulate(dyn, 1.0, st.state(), rtol=rtol, atol=tol, t_eval=t, newton_tol=0.1)
    cpu = time.process_time() - t0
    assert res.success
    tip = np.array([mech.output_position(dyn.kin.solve(q, second=False).x, "tip")[1]
                    for q in res.q])
    return tip, modal_tip(t), cpu


def test_release_n8_follows_the_modal_reference():
    # measured: 3e-8 m at t = 0 (the nonlinear STATIC), 4.4e-6 m at 0.5 s (the mesh: 1.8e-7
    # with 16 elements), 1.4e-7 m at 1 s
    tip, ref, _ = run_release(8, 1e-4, 1e-7)
    assert abs(tip[0] - ref[0]) < 1e-7
    assert np.abs(tip[1:] - ref[1:]).max() < 1e-5


def run_release_positions(n, rtol, atol):
    """The compiled Radau on the banded path with the positions error norm (atol in m on
    the node displacements): tip y (m) at t = 0, 0.5, 1 s, the modal reference, the stats."""
    mech, st = released(n)
    dyn = Dynamics(mech, structure="banded")
    t = np.array([0.0, 0.5, 1.0])
    res = simulate(dyn, 1.0, st.state(), rtol=rtol, atol=atol, t_eval=t,
                   error_norm="positions")
    assert res.success
    tip = np.array([mech.output_position(dyn.kin.solve(q, second=False).x, "tip")[1]
                    for q in res.q])
    return tip, modal_tip(t), res.stats


@pytest.mark.parametrize("n", [8, 64])
def test_release_positions_norm_follows_the_modal_reference(n):
    # The state norm weights every mesh mode by its deformations (curvature-like), so RADAU5
    # resolved the undamped mesh modes of the initial static shape: 3732 steps at N = 64
    # (rtol 1e-3, bench tolerances), and a tip 6.2e-5 m off the reference at t = 1 s. The
    # positions norm weights them by the node displacements they make (mode n of the
    # cantilever: about (beta_1 / beta_n)^4 of the first), so modes 3 and up (tip
    # amplitudes 1.1e-5, 2.7e-6, ... m) are left to the method's damping and the step count
    # does not grow with the mesh. Measured at rtol 2e-4, atol 2e-7 m: 301 steps at N = 64
    # (310 at 256), tip 5.9e-6 m off at 0.5 s (mostly mode 3, damped), 3.5e-6 m at 1 s.
    tip, ref, stats = run_release_positions(n, 2e-4, 2e-7)
    assert abs(tip[0] - ref[0]) < 1e-7
    assert np.abs(tip[1:] - ref[1:]).max() < 1e-5
    # the step count is the fix (a count, not a time): the state norm needed 3732 at N = 64
    assert stats["n_steps"] < 600, stats


def test_positions_norm_errors_are_one_line():
    mech, st = released(4)
    dense = Dynamics(mech, structure="dense")
    with pytest.raises(ValueError, match=r"^error_norm='positions' needs the banded path"):
        simulate(dense, 0.01, st.state(), atol=1e-7, error_norm="positions")
    banded = Dynamics(mech, structure="banded")
    with pytest.raises(ValueError, match=r"^error_norm='positions' takes a scalar atol"):
        simulate(banded, 0.01, st.state(), atol=np.full(2 * mech.n_q, 1e-7),
                 error_norm="positions")
    with pytest.raises(ValueError, match=r"^error_norm must be 'state' or 'positions', got 'x'"):
        simulate(banded, 0.01, st.state(), error_norm="x")
    with pytest.raises(ValueError, match=r"applies to the compiled Radau integrator only"):
        simulate(banded, 0.01, st.state(), method="BDF", error_norm="positions")


def test_positions_norm_from_the_command_line(capsys):
    import json
    assert main(["simulate", "cantilever_release", "--set", "elements.beam.elements=24",
                 "--t-end", "1", "--error-norm", "positions", "--rtol", "2e-4",
                 "--atol", "2e-7", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["error_norm"] == "positions" and out["atol_rate"] is None
    assert out["integrator"] == "compiled Radau (banded)"
    # measured 3.8e-6 m at N = 64
    assert abs(out["outputs_final"]["tip"][1] - QUOTED[1.0]) < 1e-5
    # the default mesh (N = 8, 24 coordinates) takes the dense path: a one-line refusal
    assert main(["simulate", "cantilever_release", "--t-end", "0.1", "--error-norm",
                 "positions"]) == 2
    err = capsys.readouterr().err.strip()
    assert "error norm 'positions' needs the compiled Radau on the banded path" in err
    assert "\n" not in err and "Traceback" not in err
