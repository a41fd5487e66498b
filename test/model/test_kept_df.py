"""The TR-BDF2 stages' right-hand side keeps the last KIN solution's DF over tiny moves.

A stage's later simplified Newton iterations move q by about 1e-9. While no coordinate has
moved by more than the stage's Newton atol (1e-8 m or rad by default) from the last
solution, :func:`flexarm_model.kernels.plant_rhs_map` with ``kept_df`` checks the predictor with one
values pass and evaluates eq. 13 with that solution's DF and factors of A, leaving the
workspace at that solution. Against a full evaluation at the same state, f may differ by
the change of DF over the move (first order in it), and nowhere else.
"""
import numpy as np
import pytest

from flexarm_model import kernels
from flexarm_model.dynamics import _NO_MAP, Dynamics
from flexarm_model.models import load_model

#: the TR-BDF2 stages' default Newton atol, what they pass as ``kept_df``
KEPT_DF_DQ = 1e-8


def _copy(v):
    """A deep copy of a workspace (tuples of arrays, the LU factors among them)."""
    if isinstance(v, tuple):
        return tuple(_copy(a) for a in v)
    return v.copy() if isinstance(v, np.ndarray) else v


@pytest.fixture(scope="module")
def plant():
    mech = load_model("paper_manipulator")
    cp = Dynamics(mech)._compiled_plant("trbdf2")
    n = mech.n_q
    rng = np.random.default_rng(7)
    y = np.concatenate([0.05 * rng.standard_normal(n), 0.3 * rng.standard_normal(n)])
    ws = cp.workspace()
    st, _ = kernels.plant_rhs_map(0.0, y, cp.u, ws, cp.constants, _NO_MAP, 0.0)
    assert st == 0
    direction = rng.standard_normal(n)
    return cp, y, ws, direction / np.max(np.abs(direction))


def _rhs(cp, y, ws, kept):
    ws = _copy(ws)
    st, f = kernels.plant_rhs_map(0.0, y, cp.u, ws, cp.constants, _NO_MAP, kept)
    assert st == 0
    return f, ws


def test_at_the_last_solution_the_kept_df_gives_the_full_evaluation_bit_for_bit(plant):
    cp, y, ws, _ = plant
    full, _ = _rhs(cp, y, ws, 0.0)
    kept, _ = _rhs(cp, y, ws, KEPT_DF_DQ)
    assert np.array_equal(full, kept)


@pytest.mark.parametrize("move", [1e-9, 0.9 * KEPT_DF_DQ])
def test_a_tiny_move_keeps_df_to_first_order_and_leaves_the_workspace(plant, move):
    cp, y, ws, d = plant
    n = d.shape[0]
    y2 = y.copy()
    y2[:n] += move * d
    full, ws_full = _rhs(cp, y2, ws, 0.0)
    kept, ws_kept = _rhs(cp, y2, ws, KEPT_DF_DQ)
    # the workspace: the full evaluation moves to the new solution, the kept one stays
    assert np.array_equal(ws_full[1], y2[:n])
    assert np.array_equal(ws_kept[1], ws[1]) and np.array_equal(ws_kept[2], ws[2])
    # f: the rates are the state's; the accelerations differ by about |dq| relative
    assert np.array_equal(kept[:n], full[:n])
    scale = np.max(np.abs(full[n:]))
    err = np.max(np.abs(kept[n:] - full[n:])) / scale
    assert err <= 10 * move, err   # measured 0.8 move
    # and not by more than the move itself makes: the kept f is closer to the full f at y2
    # than the full f at the old state is
    at_old, _ = _rhs(cp, y, ws, 0.0)
    assert err < np.max(np.abs(at_old[n:] - full[n:])) / scale


def test_a_move_beyond_the_limit_is_evaluated_in_full(plant):
    cp, y, ws, d = plant
    n = d.shape[0]
    y2 = y.copy()
    y2[:n] += 2 * KEPT_DF_DQ * d
    full, ws_full = _rhs(cp, y2, ws, 0.0)
    kept, ws_kept = _rhs(cp, y2, ws, KEPT_DF_DQ)
    assert np.array_equal(full, kept)
    assert np.array_equal(ws_kept[1], y2[:n]) and np.array_equal(ws_kept[2], ws_full[2])


def test_after_a_positions_only_solve_the_plant_solves_in_full():
    """A positions-only KIN solve moves the workspace's x_last and q_last but keeps an older
    DF (and factors that serve chord iterations only): the next right-hand side there must
    not keep that DF, whatever its move."""
    mech = load_model("paper_manipulator")
    dyn = Dynamics(mech)
    cp = dyn._compiled_plant("trbdf2")
    n = mech.n_q
    rng = np.random.default_rng(3)
    y_a = np.concatenate([0.05 * rng.standard_normal(n), 0.3 * rng.standard_normal(n)])
    st, _ = cp.f(0.0, y_a)
    assert st == 0
    y_b = y_a.copy()
    y_b[:n] += 0.02 * rng.standard_normal(n)
    dyn.kin.solve(y_b[:n].copy(), second=False, positions_only=True)
    assert np.array_equal(dyn.kin.q_last, y_b[:n])     # the move is zero from here
    ws = cp.workspace()
    full, _ = _rhs(cp, y_b, ws, 0.0)
    kept, _ = _rhs(cp, y_b, ws, KEPT_DF_DQ)
    assert np.array_equal(full, kept)
