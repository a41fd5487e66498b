"""Seeded sensor noise of the simulator (SimCore sensor_noise, sim node sensor_noise_std /
noise_seed): off by default, the same seed gives the same run, never the plant's state."""
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from flexarm_bringup.closed_loop import LoopSetup
from flexarm_control import designs
from flexarm_model.models import load_model
from flexarm_sim.core import SensorNoise, SimCore, initial_state

from e2e_util import FLEX2

STD = (1e-6, 1e-4, 1e-4)     # the LQG design's own assumption (designs.DEFAULT_*_NOISE)


def _run(noise=None, seed=0, controller="lqg"):
    mech = load_model(FLEX2)
    setup = LoopSetup(mech, mech.task, tail_s=0.05, disturbance=(0.0, -0.005),
                      settings=designs.settings_for(mech, controller),
                      sensor_noise_std=noise, noise_seed=seed)
    return setup.run()


def test_noise_is_off_by_default_and_zero_std_is_bit_for_bit_no_noise():
    base = _run()
    zero = _run(noise=(0.0, 0.0, 0.0), seed=7)
    for key in ("q", "q_dot", "p_WT", "u"):
        assert_array_equal(getattr(base, key), getattr(zero, key))
    assert_array_equal(base.q, base.q_true)
    assert_array_equal(base.p_WT, base.p_true)


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    a, b, c = _run(STD, 3), _run(STD, 3), _run(STD, 4)
    for key in ("q", "q_dot", "p_WT", "u", "q_true"):
        assert_array_equal(getattr(a, key), getattr(b, key))
    assert not np.array_equal(a.q, c.q) and not np.array_equal(a.q_true, c.q_true)
    # the noise is on what the sensors report, and the LQG loop reacts to it
    base = _run()
    assert not np.array_equal(a.u, base.u)
    assert np.abs(a.q - a.q_true).max() > 0


def test_noise_statistics_and_only_the_measurement():
    """The reported minus the plant's values have the given std per channel (2000 samples:
    within 10 %); the plant's state and the effort are untouched."""
    mech = load_model(FLEX2)
    st0, u0 = initial_state(mech, np.zeros(mech.n_m))
    sim = SimCore(mech, 2_000_000, st0, u0, sensor_noise=SensorNoise(STD, 11))
    ref = SimCore(mech, 2_000_000, st0, u0)
    dq, dv, dp = [], [], []
    for _ in range(2000):
        m, r = sim.measure(), ref.measure()
        assert_array_equal(m.truth[0], r.q)
        assert_array_equal(m.effort, r.effort)
        dq.append(m.q - r.q)
        dv.append(m.q_dot - r.q_dot)
        dp.append(m.p_WT - r.p_WT)
    assert_array_equal(sim.state, st0)
    for d, s in zip((dq, dv), STD[:2]):
        assert np.std(d) == pytest.approx(s, rel=0.1)
        assert abs(np.mean(d)) < 0.1 * s
    dp = np.array(dp)
    assert np.std(dp[:, :2]) == pytest.approx(STD[2], rel=0.1)
    assert_array_equal(dp[:, 2], 0.0)                  # planar model: z stays 0


@pytest.mark.parametrize("std,seed,match", [
    ((1e-3, 0.0), 0, "sensor_noise_std: 2 entries, expected 3"),
    ((1e-3, -1.0, 0.0), 0, "sensor_noise_std: entries must be finite and >= 0"),
    ((1e-3, float("nan"), 0.0), 0, "sensor_noise_std: entries must be finite"),
    ((1e-3, 0.0, 0.0), -1, "noise_seed: must be an integer >= 0"),
    ((1e-3, 0.0, 0.0), 1.5, "noise_seed: must be an integer >= 0")])
def test_bad_noise_settings_name_the_parameter(std, seed, match):
    with pytest.raises(ValueError, match=match):
        SensorNoise(std, seed)
