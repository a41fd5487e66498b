"""The in-process loop's periods in one compiled call (flexarm_model.kernels.pd_loop, what
``run_closed_loop`` does with a PDCore on its plan) equal the same periods through the cores
(``SimCore.measure``, ``PDCore.delta_u``, ``SimCore.advance``: what the ROS nodes do) bit
for bit, including the periods the compiled loop hands back to Python."""
import collections

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexarm_bringup.closed_loop import LoopSetup
from flexarm_model.kernels import pd_loop
from flexarm_model.models import load_model
from flexarm_sim.node import task_disturbance

from paths import FLEX2

FIELDS = ("t_ns", "q", "q_dot", "effort", "p_WT", "du", "u", "q_true", "q_dot_true", "p_true")
RATE = 500.0


@pytest.fixture
def codes(monkeypatch):
    """The return codes of every pd_loop_block call."""
    seen = collections.Counter()
    block = pd_loop.pd_loop_block

    def counted(*args):
        out = block(*args)
        seen[out[0]] += 1
        return out

    monkeypatch.setattr(pd_loop, "pd_loop_block", counted)
    return seen


def _runs(mech, tail, tweak=None, feedforward=True, **kw):
    """(setup, history) of the compiled loop and of the per-period loop, same plan."""
    base = LoopSetup(mech, mech.task, rate_hz=RATE, tail_s=tail, **kw)
    out = []
    for compiled in (True, False):
        s = LoopSetup(mech, mech.task, rate_hz=RATE, tail_s=tail, table=base.table,
                      schedule=base.schedule, **kw)
        if not compiled:
            s.sim.compiled_pd_ok = lambda: False
        if tweak is not None:
            tweak(s)
        out.append((s, s.run(feedforward=feedforward)))
    return out


def _assert_same(runs):
    (sa, ha), (sb, hb) = runs
    for k in FIELDS:
        assert_array_equal(getattr(ha, k), getattr(hb, k), err_msg=k)
    a, b = sa.sim, sb.sim
    assert_array_equal(a.state, b.state)
    assert_array_equal(a.u_applied, b.u_applied)
    assert (a.k, a.saturated_steps, a.split_steps) == (b.k, b.saturated_steps, b.split_steps)
    sta, stb = a.dyn._stepper("trbdf2"), b.dyn._stepper("trbdf2")
    assert (sta.n_rhs, sta.n_jacobians, sta._eta) == (stb.n_rhs, stb.n_jacobians, stb._eta)
    assert_array_equal(a.dyn.kin.x_last, b.dyn.kin.x_last)
    assert_array_equal(a._kin_out.x_last, b._kin_out.x_last)


def test_paper_task_equals_the_per_period_loop(codes):
    """The paper task with its disturbance: new iteration matrices (LOOP_STALE) and a
    compiled attempt that converged too slowly (LOOP_STEP_FAILED, the stepper goes on from
    it) are handed back to Python, and the run is the same bits."""
    mech = load_model("paper_manipulator")
    runs = _runs(mech, 0.2, disturbance=task_disturbance(mech))
    _assert_same(runs)
    assert codes[pd_loop.LOOP_DONE] == 1
    assert codes[pd_loop.LOOP_STALE] >= 1
    assert codes[pd_loop.LOOP_STEP_FAILED] >= 1
    assert runs[0][0].sim.compiled_pd_ok()


def test_force_limit_and_no_feedforward(codes):
    """Saturated steps (clipped to the force limit in the compiled loop) and du alone."""
    mech = load_model(FLEX2)
    runs = _runs(mech, 0.1, disturbance=[0.0, -0.005], force_limit=[40.0, 8.0])
    _assert_same(runs)
    assert runs[0][0].sim.saturated_steps > 10
    _assert_same(_runs(mech, 0.05, disturbance=[0.0, -0.005], feedforward=False))
    assert codes[pd_loop.LOOP_DONE] == 2


def test_measurements_with_kin_continuation(codes):
    """A measurement whose q is farther than max_jump from the plant's last KIN solution
    (here, after the first period, a max_jump of 1e-8, below the last Newton update of most
    steps) is made in Python (LOOP_MEASURE) with continuation steps."""
    mech = load_model(FLEX2)

    def tweak(s):
        sim, kout = s.sim, s.sim._kin_out

        class Tiny(type(kout)):
            @property
            def max_jump(self):
                return 1e-8 if sim.k else 0.25
        kout.__class__ = Tiny
    runs = _runs(mech, 0.05, tweak, disturbance=[0.0, -0.005])
    _assert_same(runs)
    assert codes[pd_loop.LOOP_MEASURE] > 10


def test_pd_feedback_is_eq_19():
    """du = -Kp (e - e0) - Kv (e_dot - e0_dot), against the matrix products."""
    rng = np.random.default_rng(3)
    Kp, Kv = rng.normal(size=(2, 3, 3)) * 1e4
    e, ed, e0, e0d = rng.normal(size=(4, 3))
    du = np.empty(3)
    pd_loop.pd_feedback(Kp, Kv, e, ed, e0, e0d, du)
    assert_allclose(du, -Kp @ (e - e0) - Kv @ (ed - e0d), rtol=1e-13, atol=1e-9)
