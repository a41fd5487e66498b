"""The metrics of report.py against closed forms (no simulation needed)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_bringup.report import (disturbance_tip_deviation, rms, sampled_loop_radius,
                                    settling_time, zoh)
from flexarm_model.linear import LinearModel
from flexarm_model.models import load_model


def test_settling_time_of_an_exponential_decay():
    """err = A exp(-t/tau) enters the band b for good at t_s = tau ln(A / b) (to one sample)."""
    A, tau, b, h = 0.05, 0.02, 1e-3, 1e-4
    t = np.arange(0, 0.5, h)
    ts = settling_time(t, A * np.exp(-t / tau), b)
    assert abs(ts - tau * np.log(A / b)) <= h


def test_settling_time_edge_cases():
    t = np.linspace(0, 1, 11)
    assert settling_time(t, np.zeros(11), 1e-3) == 0.0            # always inside
    assert settling_time(t, np.ones(11), 1e-3) is None            # ends outside
    err = np.zeros(11)
    err[4] = 1.0                                                  # leaves and comes back
    assert settling_time(t, err, 0.5) == pytest.approx(0.5)
    err[-1] = np.nan                                              # NaN counts as outside
    assert settling_time(t, err, 0.5) is None


def test_rms_of_a_sinusoid():
    """RMS of a sin(w t) over whole periods is a / sqrt(2); of a rotating vector, its radius."""
    t = np.linspace(0, 1, 10001)[:-1]
    a = 3e-4
    assert_allclose(rms(a * np.sin(2 * np.pi * 5 * t)), a / np.sqrt(2), rtol=1e-9)
    circ = a * np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t), 0 * t], axis=1)
    assert_allclose(rms(circ), a, rtol=1e-12)


def test_zoh_of_a_double_integrator():
    """m x_dd = u held over h: Ad = [[1, h], [0, 1]], Bd = [h^2 / (2 m), h / m]."""
    m, h = 3.0, 0.002
    Ad, Bd = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / m]]), h)
    assert_allclose(Ad, [[1, h], [0, 1]], atol=1e-15)
    assert_allclose(Bd, [[h * h / (2 * m)], [h / m]], rtol=1e-12)


def _mass_model(m):
    """A LinearModel of a single rigid mass m (one actuator coordinate, no flexibility)."""
    Z = np.zeros((1, 1))
    return LinearModel(np.array([[m]]), Z, Z, Z, Z, np.eye(1), np.zeros(1), np.zeros(1),
                       np.zeros(1), ["e"], ["e"], [], {}, True, 2)


@pytest.mark.parametrize("Kv_h_over_m", [0.5, 1.5, 2.5, 4.0])
def test_sampled_pd_on_a_mass_against_its_characteristic_polynomial(Kv_h_over_m):
    """PD on a mass, sampled with a ZOH: z^2 - (2 - a - b) z + (1 - b + a) = 0 with
    a = Kp h^2 / (2 m), b = Kv h / m (from Ad - Bd K of the double integrator). For small
    Kp the loop is unstable once b > 2: the reason the paper's gains need a drive inertia."""
    m, h = 2.0, 0.002
    Kv = Kv_h_over_m * m / h
    Kp = 0.01 * m / h ** 2
    a, b = Kp * h * h / (2 * m), Kv * h / m
    expect = np.abs(np.roots([1.0, -(2 - a - b), 1 - b + a])).max()
    rho = sampled_loop_radius(_mass_model(m), np.array([[Kp]]), np.array([[Kv]]), h)
    assert_allclose(rho, expect, rtol=1e-9)
    assert (rho < 1) == (Kv_h_over_m < 2)


def test_disturbance_tip_deviation_of_the_pendulum():
    """Rigid pendulum, L = 1 m, from theta0: dp = L (cos(theta0 + d) - cos theta0,
    sin(theta0 + d) - sin theta0) (pendulum.yaml; planar, z = 0)."""
    mech = load_model("pendulum")
    th0, d = 0.3, -0.05
    dev = disturbance_tip_deviation(mech, [th0], [d])
    assert_allclose(dev["rigid_m"], [np.cos(th0 + d) - np.cos(th0),
                                     np.sin(th0 + d) - np.sin(th0), 0.0], atol=1e-12)
    assert dev["paper_m"] == [-0.098, -0.0022, -0.033]


def test_static_target_equals_static_at_every_sample():
    """The interpolated quasi-static target equals STATIC solved directly at sample times
    between the STATIC points (to 1e-6 m, a thousandth of the 1 mm settling band), along
    the paper's task, where the tip moves up to 21 mm between those points."""
    from flexarm_bringup.report import static_target, static_tip
    from flexarm_model.timebase import period_ns
    from flexarm_model.plan_table import plan_table
    mech = load_model("paper_manipulator")
    table = plan_table(mech, mech.task, period_ns(500.0))
    y_s = static_target(mech, table.t, table.e)
    for i in range(6, len(table.t), 53):
        p, _ = static_tip(mech, table.e[i])
        assert np.linalg.norm(p - y_s[i]) < 1e-6, table.t[i]
