"""Trapezoidal velocity profile (paper Fig. 5) and the straight-line tip path."""
import numpy as np
import pytest

from flexarm_model import TrajectoryError
from flexarm_model.trajectory import StraightLine, TrapezoidalProfile


@pytest.mark.parametrize("T, ta", [(2.0, 0.5), (1.0, 0.5), (3.0, 0.01)])
def test_profile_kinematics(T, ta):
    """s runs 0 -> 1 at rest at both ends; s_dot and s_dd are the derivatives of s.

    Reference: the trapezoid of Fig. 5, v_max = 1/(T - ta) so that the area under
    s_dot is 1; central differences of s and s_dot away from the corners.
    """
    prof = TrapezoidalProfile(T, ta)
    assert prof(0.0)[:2] == (0.0, 0.0)
    assert prof(T) == (1.0, 0.0, prof(T)[2])
    assert prof(T)[1] == 0.0
    assert prof(-1.0) == (0.0, 0.0, 0.0) and prof(T + 1.0) == (1.0, 0.0, 0.0)
    assert prof(T / 2)[1] == pytest.approx(1.0 / (T - ta), rel=1e-14)
    t = np.linspace(0, T, 300001)
    s, sd, sdd = prof(t)
    assert np.all(np.diff(s) >= 0) and np.all(sd >= 0)
    # integral of s_dot is 1 (trapezoid rule exact up to the corners)
    assert np.trapezoid(sd, t) == pytest.approx(1.0, abs=1e-6)
    h = 1e-6
    for tk in np.linspace(0.013, T - 0.013, 37):
        if min(abs(tk - ta), abs(tk - (T - ta))) < 1e-3:
            continue
        sp, sdp, _ = prof(tk + h)
        sm, sdm, _ = prof(tk - h)
        s0, sd0, sdd0 = prof(tk)
        assert (sp - sm) / (2 * h) == pytest.approx(sd0, rel=1e-7, abs=1e-9)
        assert (sdp - sdm) / (2 * h) == pytest.approx(sdd0, rel=1e-7, abs=1e-6)
    # continuity of s and s_dot at the corners
    for tc in (ta, T - ta):
        a, b = prof(tc - 1e-12), prof(tc + 1e-12)
        assert a[0] == pytest.approx(b[0], abs=1e-10) and a[1] == pytest.approx(b[1], abs=1e-9)


def test_straight_line_follows_profile():
    """p = A + s (B - A), p_dot = s_dot (B - A), p_dd = s_dd (B - A)."""
    prof = TrapezoidalProfile(1.5, 0.4)
    A, B = np.array([1.0, 0.2, 0.5]), np.array([0.3, -0.8, 1.1])
    path = StraightLine(A, B, prof)
    for t in (0.0, 0.2, 0.75, 1.3, 1.5):
        s, sd, sdd = prof(t)
        p, pd, pdd = path(t)
        np.testing.assert_allclose(p, A + s * (B - A), rtol=0, atol=1e-15)
        np.testing.assert_allclose(pd, sd * (B - A), rtol=0, atol=1e-15)
        np.testing.assert_allclose(pdd, sdd * (B - A), rtol=0, atol=1e-15)
    np.testing.assert_allclose(path(1.5)[0], B, atol=1e-15)


@pytest.mark.parametrize("T, ta, match", [
    (0.0, 0.1, "duration must be > 0"),
    (-1.0, 0.1, "duration must be > 0"),
    (float("nan"), 0.1, "duration must be > 0"),
    (1.0, 0.0, "t_acc must be > 0"),
    (1.0, 0.6, "longer than half the duration"),
])
def test_profile_bad_input(T, ta, match):
    """Zero duration and an acceleration time over half the duration are clear errors."""
    with pytest.raises(TrajectoryError, match=match):
        TrapezoidalProfile(T, ta)


def test_line_bad_points():
    prof = TrapezoidalProfile(1.0, 0.2)
    with pytest.raises(TrajectoryError, match="2 or 3 coordinates"):
        StraightLine((0, 0, 0), (1, 1), prof)
    with pytest.raises(TrajectoryError, match="finite"):
        StraightLine((0, np.inf), (1, 1), prof)
