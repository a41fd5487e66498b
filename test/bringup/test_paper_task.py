"""The paper's task end to end, in-process (the cores the ROS nodes wrap; bit-for-bit the
lock-step ROS loop, test/bringup/test_closed_loop.py): the closed loop converges.

Task (paper_manipulator.yaml, docs/paper-arm.md): straight tip line A -> B in 2 s with a
trapezoidal profile, initial disturbances de2 = -0.01 m, de3 = -0.005 rad, 13
linearizations, PD gains of eq. 20-23 with beta = 0.8, feed-forward u0, 500 Hz, 1 s tail.

Requirements (issue 5, docs/results.md): the tip error caused by the initial disturbance
decays within the documented settling time (tip within 1 mm of its quasi-static target for
good within 0.25 s); the final actuator-coordinate error is below 1e-4; the tip ends
within 1 mm of the static-deflection position that STATIC predicts at B; the vibration at
B decays (RMS over the last 0.5 s at least 10x below the first 0.5 s after the motion).
"""
from pathlib import Path

import numpy as np
import pytest

from flexarm_bringup.closed_loop import LoopSetup
from flexarm_bringup.report import (RunData, disturbance_tip_deviation, run_metrics,
                                    schedule_loop_radii, static_target)
from flexarm_model.models import builtin_path, load_model

#: Documented bound on the settling time of the paper's task (docs/results.md, README).
SETTLING_BOUND_S = 0.25


@pytest.fixture(scope="module")
def paper():
    mech = load_model("paper_manipulator")
    d = mech.task["initial_disturbance"]
    dist = [d[n] for n in mech.input_names]
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=1.0, disturbance=dist,
                      n_points=13, beta=0.8)
    hist = setup.run()
    data = RunData.from_history(hist, setup.table)
    y_s = static_target(mech, data.t, data.e0)
    m = run_metrics(data, mech, setup.table.end_ns / 1e9, band_m=1e-3, window_s=0.5, y_s=y_s)
    return mech, setup, data, y_s, m, dist


def test_the_disturbance_is_felt_and_decays_within_the_settling_time(paper):
    mech, setup, data, y_s, m, _ = paper
    err_s = np.linalg.norm(data.p - y_s, axis=1)
    assert err_s[0] > 0.01            # the initial disturbance moves the tip by centimetres
    assert m["settling_time_s"] is not None
    assert m["settling_time_s"] < SETTLING_BOUND_S
    after = data.t >= m["settling_time_s"]
    assert np.all(err_s[after] <= 1e-3)


def test_final_actuator_error_below_1e4(paper):
    _, _, data, _, m, _ = paper
    assert m["final_actuator_error"] < 1e-4
    assert np.abs(data.e[-1] - data.e0[-1]).max() == m["final_actuator_error"]


def test_tip_ends_within_1mm_of_the_static_deflection_position_at_B(paper):
    """STATIC at e(B) (actuators at the planned end, flexible DOFs in equilibrium under
    gravity) predicts the tip; the tip ends within 1 mm of it. The rigid nominal y0(B) is
    off by the static sag, which must be visible (> 0.1 mm) for the test to mean anything."""
    mech, setup, data, y_s, m, _ = paper
    assert np.linalg.norm(data.p[-1] - y_s[-1]) < 1e-3
    assert m["final_static_tip_error_m"] < 1e-3
    assert m["static_sag_B_m"] > 1e-4
    assert np.allclose(setup.table.e[-1], data.e0[-1])


def test_vibration_at_B_decays(paper):
    _, _, data, _, m, _ = paper
    assert m["vibration_tail_start_m"] > 0
    assert m["residual_vibration_m"] < 0.1 * m["vibration_tail_start_m"]
    # the flexible rates die out as well
    tail = data.t >= data.t[-1] - 0.5
    first = (data.t > m["motion_end_s"]) & (data.t <= m["motion_end_s"] + 0.5)
    assert np.abs(data.eps_dot[tail]).max() < 0.1 * np.abs(data.eps_dot[first]).max()


def test_sampled_loop_is_stable_at_every_linearization_point(paper):
    """The spectral radius of the ZOH-sampled collocated PD loop (linear models of eq. 15,
    exact discretization) is below 1 at each of the 13 points: the design is stable."""
    _, setup, _, _, _, _ = paper
    rho = schedule_loop_radii(setup.schedule, 0.002)
    assert rho.shape == (13,)
    assert np.all(rho < 1.0)


def test_without_drive_inertia_the_sampled_loop_is_unstable(tmp_path):
    """The reason for paper_manipulator's drive inertias: with pure force sources (the
    paper's actuators) the same eq. 20-23 gains sampled at 500 Hz are unstable (spectral
    radius > 1), although the continuous-time loop is stable (all eigenvalues of A - B K in
    the left half plane)."""
    from flexarm_control.core import build_schedule
    from flexarm_model.timebase import period_ns
    from flexarm_model.plan_table import plan_table
    src = Path(builtin_path("paper_manipulator")).read_text()
    p = tmp_path / "no_drives.yaml"
    p.write_text(src.replace(", drive_inertia: 600.0", "").replace(", drive_inertia: 60.0", ""))
    mech = load_model(p)
    assert not any(e.name.endswith(".drive") for e in mech.elements)
    table = plan_table(mech, mech.task, period_ns(500.0))
    sch = build_schedule(mech, table, 1, 0.8)
    rho = schedule_loop_radii(sch, 0.002)
    assert rho[0] > 1.5
    lm = sch.models[0]
    A, B = lm.matrices(True)
    K = np.zeros((mech.n_m, 2 * mech.n_q))
    K[:, :mech.n_m], K[:, mech.n_q:mech.n_q + mech.n_m] = sch.Kp[0], sch.Kv[0]
    assert np.linalg.eigvals(A - B @ K).real.max() < 0


def test_disturbance_tip_deviation_is_reported(paper):
    """Our reconstruction's tip deviation for the paper's disturbance, beside the paper's
    (-0.098, -0.0022, -0.033) m. Kinematic identity used as the check: the base hinge turns
    the whole arm about the z axis through the origin, so the full deviation is the in-plane
    one (de3 = 0) rotated by de3: p_A + d = Rz(de3) (p_A + d_plane)."""
    mech, setup, _, _, _, dist = paper
    dev = np.array(disturbance_tip_deviation(mech, setup.table.e[0], dist)["rigid_m"])
    i3 = mech.input_names.index("e3")
    plane = np.array(dist, float)
    plane[i3] = 0.0
    d_plane = np.array(disturbance_tip_deviation(mech, setup.table.e[0], plane)["rigid_m"])
    c, s = np.cos(dist[i3]), np.sin(dist[i3])
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    p_A = np.array(mech.task["A"], float)
    np.testing.assert_allclose(p_A + dev, Rz @ (p_A + d_plane), atol=1e-9)
    assert abs(d_plane[1]) < 1e-12 and np.linalg.norm(d_plane) > 0.01
