"""LQR/LQG designs (flexarm_control.designs): bad settings are one-line errors naming the
parameter; every design is stable at every schedule point or refused with the point."""
import numpy as np
import pytest

from flexarm_control import designs
from flexarm_control.core import build_controller
from flexarm_model.models import load_model
from flexarm_model.plan_table import plan_table
from flexarm_model.timebase import period_ns

from paths import FLEX2


@pytest.fixture(scope="module")
def flex2():
    mech = load_model(FLEX2)
    return mech, plan_table(mech, mech.task, period_ns(500.0))


@pytest.mark.parametrize("kw,match", [
    ({"controller": "pid"}, r"controller: unknown controller 'pid'; valid: pd, lqr, lqg"),
    ({"lqr_q": [1.0] * 5}, r"lqr_q: 5 entries, expected 8 \(the diagonal\) or 64"),
    ({"lqr_q": [1.0] * 7 + [-1.0]}, r"lqr_q: must be positive semidefinite"),
    ({"lqr_q": list(np.triu(np.ones((8, 8))).ravel())}, r"lqr_q: not symmetric"),
    ({"lqr_q": [1.0] * 7 + [float("nan")]}, r"lqr_q: entries must be finite"),
    ({"lqr_r": [1.0, 0.0]}, r"lqr_r: must be positive definite"),
    ({"lqr_tip": [1.0, 2.0, 3.0]}, r"lqr_tip: 3 entries, expected 2"),
    ({"controller": "lqg", "lqg_outputs": ["actuator_rates"]},
     r"lqg_outputs: lqg needs the actuator positions"),
    ({"controller": "lqg", "lqg_outputs": ["actuators", "deflections"]},
     r"lqg_outputs: unknown measurement 'deflections'"),
    ({"controller": "lqg", "lqg_sensor_noise": [1.0] * 3},
     r"lqg_sensor_noise: 3 entries, expected 4"),
    ({"controller": "lqg", "lqg_process_noise": [1.0, 1.0, -1.0, 1.0]},
     r"lqg_process_noise: must be positive semidefinite"),
])
def test_bad_settings_name_the_parameter(flex2, kw, match):
    mech, _ = flex2
    kw = dict(kw)
    c = kw.pop("controller", "lqr")
    with pytest.raises(designs.DesignError, match=match) as exc:
        designs.settings_for(mech, c, **kw)
    assert "\n" not in str(exc.value)


def test_no_stabilizing_solution_is_refused_with_the_point():
    """Q = 0 on every state: the LQR does nothing, and the paper arm's actuators are free
    (force sources on a drive inertia: double integrators, spectral radius >= 1): refused
    naming the point, before any run."""
    mech = load_model("paper_manipulator")
    task = dict(mech.task, duration=0.2, t_acc=0.05)
    A = list(task["A"])
    task["B"] = [A[0] - 0.02, A[1] + 0.02, A[2] + 0.02]
    table = plan_table(mech, task, period_ns(500.0))
    st = designs.settings_for(mech, "lqr", lqr_q=[0.0] * 24, lqr_tip=[0.0] * 3)
    with pytest.raises(designs.DesignError, match=r"lqr_q/lqr_r: .* at schedule point 0 "
                       r"\(t = [0-9.]+ s\)") as exc:
        build_controller(mech, table, st, n_points=1)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("controller", ["lqr", "lqg"])
def test_every_point_stable_and_radius_reported(flex2, controller):
    mech, table = flex2
    built = build_controller(mech, table, designs.settings_for(mech, controller), n_points=5)
    assert built.radius.shape == (5,)
    assert np.all(built.radius < 1.0) and np.all(built.radius > 0.5)
    assert built.design.K.shape == (5, mech.n_m, 2 * mech.n_q)
    if controller == "lqg":
        assert np.all(built.design.estimator_radius < 1.0)


def test_tip_weight_enters_through_the_output_matrix(flex2):
    """A tip weight changes K exactly as Q + C_tip^T W C_tip does."""
    mech, table = flex2
    base = designs.settings_for(mech, "lqr", lqr_tip=[0.0, 0.0])
    built0 = build_controller(mech, table, base, n_points=1)
    lm = built0.schedule.models[0]
    C, _ = lm.output_matrix(("tip",))
    W = np.diag([1e8, 1e8])
    Q = base.Q + C.T @ W @ C
    same = designs.settings_for(mech, "lqr", lqr_q=list(Q.ravel()), lqr_tip=[0.0, 0.0])
    built1 = build_controller(mech, table, same, n_points=1, schedule=built0.schedule)
    tipw = designs.settings_for(mech, "lqr", lqr_tip=[1e8, 1e8])
    built2 = build_controller(mech, table, tipw, n_points=1, schedule=built0.schedule)
    np.testing.assert_allclose(built2.design.K, built1.design.K, rtol=1e-6)
    assert not np.allclose(built2.design.K, built0.design.K, rtol=1e-3)
