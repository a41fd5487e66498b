"""Gain schedule (paper eq. 19-23, midpoint rule) and the .mat / .npz export."""
import numpy as np
import pytest
import scipy.io

from flexarm_model import ModelError
from flexarm_model.export import save_mat, save_npz
from flexarm_model.invdyn import plan_actuators
from flexarm_model.linear import linearize
from flexarm_model.schedule import gain_schedule, linearization_times, schedule_bounds
from flexarm_model.trajectory import TrapezoidalProfile

from linear_models import planar_two_link, spatial_arm

PROFILE = TrapezoidalProfile(1.0, 0.3)
SWING = np.array([1.2, -0.6])   # base (rad), shoulder (rad)


def swing(t):
    s, sd, sdd = PROFILE(t)
    return s * SWING, sd * SWING, sdd * SWING


@pytest.fixture(scope="module")
def arm_schedule():
    mech = spatial_arm()
    plan = plan_actuators(mech, swing, 1.0, 0.01)
    return mech, plan, gain_schedule(mech, plan, n_points=5, beta=(0.7, 0.9))


def test_midpoint_rule():
    """t_i = (i - 1/2) T / n; model i holds on ((t_{i-1}+t_i)/2, (t_i+t_{i+1})/2), which with
    midpoints is the i-th of n equal intervals (paper sec. 4); n = 1 gives T/2."""
    assert linearization_times(2.0, 1) == pytest.approx([1.0])
    t = linearization_times(2.6, 13)
    np.testing.assert_allclose(t, (np.arange(13) + 0.5) * 0.2, rtol=1e-14)
    b = schedule_bounds(t, 2.6)
    np.testing.assert_allclose(b, np.arange(14) * 0.2, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(b[1:-1], 0.5 * (t[1:] + t[:-1]), rtol=1e-14)
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match=r"integer in \[1, 1000\]"):
            linearization_times(1.0, bad)
    with pytest.raises(ValueError, match="duration must be > 0"):
        linearization_times(0.0, 3)


def test_schedule_index_and_gains(arm_schedule):
    """index(t) follows the bounds (clamped outside [0, T]); Kp = M0ee Omega^2 and
    Kv = 2 M0ee beta Omega at each point (eq. 20-21)."""
    mech, plan, gs = arm_schedule
    assert gs.n == 5
    for i, ti in enumerate(gs.t_points):
        assert gs.index(ti) == i
        assert gs.model(ti) is gs.models[i]
    assert gs.index(-3.0) == 0 and gs.index(0.0) == 0 and gs.index(0.2) == 1
    assert gs.index(1.0) == 4 and gs.index(9.0) == 4
    for i in range(gs.n):
        M0ee = gs.models[i].M0[:2, :2]
        np.testing.assert_allclose(gs.M0ee[i], M0ee, rtol=1e-14)
        W = np.diag(gs.omega[i])
        np.testing.assert_allclose(gs.Kp[i], M0ee @ W @ W, rtol=1e-13)
        np.testing.assert_allclose(gs.Kv[i], 2 * M0ee @ np.diag(gs.beta) @ W, rtol=1e-13)
    Kp, Kv = gs.gains(0.5)
    np.testing.assert_array_equal(Kp, gs.Kp[2])
    np.testing.assert_array_equal(Kv, gs.Kv[2])


def test_rigid_servo_decouples(arm_schedule):
    """With rigid links, M0ee e_dd + Kv e_dot + Kp e = 0 becomes e_dd + 2 beta Omega e_dot +
    Omega^2 e = 0: every servo loop has natural frequency omega_i and damping ratio beta_i (the
    decoupling argument of the paper, sec. 6.2)."""
    mech, plan, gs = arm_schedule
    for i in range(gs.n):
        Minv = np.linalg.inv(gs.M0ee[i])
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ gs.Kp[i], -Minv @ gs.Kv[i]]])
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag > 0]
        wn, zeta = np.abs(lam), -lam.real / np.abs(lam)
        order = np.argsort(wn)
        ref = np.argsort(gs.omega[i])
        np.testing.assert_allclose(wn[order], gs.omega[i][ref], rtol=1e-10)
        np.testing.assert_allclose(zeta[order], gs.beta[ref], rtol=1e-10)


def test_bandwidth_follows_the_corresponding_plane(arm_schedule):
    """omega_i = 0.5 x the lowest constrained frequency of the motion the actuator drives (paper
    sec. 6.2): the shoulder gets the lowest in-plane (vertical) bending mode, the base the lowest
    out-of-plane (horizontal) one, here the higher of the two since EIz = 4 EIy."""
    mech, plan, gs = arm_schedule
    inplane = [i for i, n in enumerate(mech.flexible_names) if "inplane" in n]
    for i, lm in enumerate(gs.models):
        f, V = lm.constrained_modes()
        frac_in = np.linalg.norm(V[inplane], axis=0) / np.linalg.norm(V, axis=0)
        k_in = int(np.flatnonzero(frac_in > 0.99)[0])
        k_out = int(np.flatnonzero(frac_in < 0.01)[0])
        assert gs.assigned_mode[i].tolist() == [k_out, k_in]            # (base, shoulder)
        np.testing.assert_allclose(gs.omega[i], 0.5 * 2 * np.pi * f[[k_out, k_in]], rtol=1e-12)
        assert gs.lowest_constrained_hz[i] == pytest.approx(f[0], rel=1e-14)
        assert f[k_out] > 1.5 * f[k_in]
    assert gs.controllable.all()
    assert np.all(gs.min_modal_coupling > 1e-3)


def test_schedule_needs_flexible_modes_or_omega():
    mech = spatial_arm(flexible=False)
    plan = plan_actuators(mech, swing, 1.0, 0.05)
    with pytest.raises(ModelError, match="no flexible degrees of freedom"):
        gain_schedule(mech, plan, n_points=3)
    gs = gain_schedule(mech, plan, n_points=3, omega=(20.0, 30.0))
    np.testing.assert_allclose(gs.omega, [[20.0, 30.0]] * 3)
    with pytest.raises(ValueError, match="beta must be positive"):
        gain_schedule(mech, plan, n_points=3, omega=(20.0, 30.0), beta=0.0)


def test_export_mat_and_npz_round_trip(arm_schedule, tmp_path):
    """.mat (scipy.io.savemat) and .npz hold A, B, C, D stacked (n, ...), t, M0 ... G0 and the
    signal names; the arrays equal the models' own matrices."""
    mech, plan, gs = arm_schedule
    save_mat(tmp_path / "s.mat", gs)
    save_npz(tmp_path / "s.npz", gs)
    m = scipy.io.loadmat(tmp_path / "s.mat")
    z = np.load(tmp_path / "s.npz")
    n, nx = gs.n, 2 * mech.n_q
    for d in (m, z):
        assert d["A"].shape == (n, nx, nx) and d["B"].shape == (n, nx, 2)
        assert d["C"].shape == (n, 2 + 3, nx) and d["D"].shape == (n, 5, 2)
        for k in ("M0", "C0", "K0", "K0N", "G0"):
            assert d[k].shape == (n, mech.n_q, mech.n_q)
        np.testing.assert_allclose(np.ravel(d["t"]), gs.t_points, rtol=1e-15)
        np.testing.assert_allclose(np.ravel(d["bounds"]), gs.bounds, rtol=1e-15)
        np.testing.assert_allclose(d["Kp"], gs.Kp, rtol=1e-15)
        for i, lm in enumerate(gs.models):
            A, B = lm.matrices()
            np.testing.assert_allclose(d["A"][i], A, rtol=1e-15)
            np.testing.assert_allclose(d["B"][i], B, rtol=1e-15)
            np.testing.assert_allclose(d["G0"][i], lm.G0, rtol=1e-15)
            sys = lm.state_space(outputs=("actuators", "tip"))
            np.testing.assert_allclose(d["C"][i], sys.C, rtol=1e-15)
    names = lambda a: [str(np.ravel(x)[0]) if np.ndim(x) else str(x) for x in np.ravel(a)]  # noqa: E731
    for d in (m, z):
        assert names(d["input_names"]) == ["u_base", "u_shoulder"]
        assert names(d["output_names"]) == ["base", "shoulder", "tip_x", "tip_y", "tip_z"]
        assert names(d["state_names"])[:3] == ["base", "shoulder", "arm_inplane_p"]
        assert names(d["q_names"])[2] == "arm.inplane_p"


def test_export_list_of_models_and_simplified(tmp_path):
    """A list of LinearModel (no schedule keys); full=False writes eq. 17 (C0, K0N, G0 left out of A)."""
    mech = planar_two_link(flexible=True)
    q = np.zeros(mech.n_q)
    qd = np.zeros(mech.n_q)
    qd[:2] = (1.0, -2.0)
    models = [linearize(mech, q, qd, q), linearize(mech, q, 2 * qd, q)]
    d = save_mat(tmp_path / "m.mat", models, outputs=("actuators", "deflections"), full=False)
    m = scipy.io.loadmat(tmp_path / "m.mat")
    assert "Kp" not in m and m["A"].shape == (2, 12, 12)
    np.testing.assert_allclose(m["A"][1], models[1].matrices(full=False)[0], rtol=1e-15)
    assert not np.allclose(m["A"][1], models[1].matrices(full=True)[0])
    assert int(m["full"].ravel()[0]) == 0 and np.isnan(m["t"]).all()
    assert d["output_names"][2:] == ["link1_el1_bp", "link1_el1_bq", "link2_el1_bp",
                                     "link2_el1_bq"]
    with pytest.raises(ValueError, match="non-empty list"):
        save_mat(tmp_path / "x.mat", [])
