"""One source of defaults: the nodes, the CLI and the library functions take theirs from
flexarm_model.defaults (the README's table is checked in test_readme.py)."""
import argparse
import inspect

import pytest

from flexarm_model import defaults as D
from flexarm_model.defaults import SETTINGS

from e2e_util import FLEX2


def _parser(module):
    p = argparse.ArgumentParser()
    module.register(p.add_subparsers())
    return p


def _cli_defaults(module, name, *args):
    ns = _parser(module).parse_args([name, *args])
    return vars(ns)


def test_cli_defaults_are_the_settings():
    from flexarm_bringup import cli_run, cli_study
    from flexarm_model.cli import linearize
    run = _cli_defaults(cli_run, "run")
    assert (run["rate"], run["tail"], run["n_points"], run["beta"], run["du_timeout"],
            run["integrator"], run["marker_rate"], run["deflection_scale"],
            run["start_timeout"]) == (D.RATE_HZ, D.TAIL_S, D.N_POINTS, D.BETA, D.DU_TIMEOUT_S,
                                      D.INTEGRATOR, D.MARKER_RATE_HZ, D.DEFLECTION_SCALE,
                                      D.START_TIMEOUT_S)
    study = _cli_defaults(cli_study, "study")
    assert (study["rate"], study["tail"]) == (D.RATE_HZ, D.TAIL_S)
    lin = _cli_defaults(linearize, "linearize", str(FLEX2), "--out", "x.mat")
    assert lin["beta"] == D.BETA


def _kw(fun):
    return {k: p.default for k, p in inspect.signature(fun).parameters.items()
            if p.default is not inspect.Parameter.empty}


def test_library_defaults_are_the_settings():
    from flexarm_bringup.closed_loop import LoopSetup
    from flexarm_bringup.study import Case, Study, study_spec
    from flexarm_bringup.variants import fixed_gains_at
    from flexarm_control.core import build_controller, build_schedule
    from flexarm_model.schedule import assign_bandwidths, gain_schedule
    want = {"n_points": D.N_POINTS, "beta": D.BETA, "bandwidth_ratio": D.BANDWIDTH_RATIO,
            "rate_hz": D.RATE_HZ, "tail_s": D.TAIL_S, "integrator": D.INTEGRATOR}
    for fun in (gain_schedule, assign_bandwidths, build_schedule, build_controller,
                LoopSetup.__init__, Case.__init__, Study.__init__, study_spec, fixed_gains_at):
        kw = _kw(fun)
        for k in set(kw) & set(want):
            assert kw[k] == want[k], (fun.__qualname__, k)


def test_run_options_and_sweep_settings_are_the_settings():
    pytest.importorskip("rclpy")
    from flexarm_bringup.run import RunOptions
    from flexarm_bringup.sweep.spec import SETTINGS as SWEEP
    o = RunOptions()
    for name in ("rate_hz", "tail_s", "n_points", "beta", "du_timeout_s", "integrator",
                 "marker_rate_hz", "deflection_scale", "start_timeout_s"):
        assert getattr(o, name) == SETTINGS[name].default, name
    for key in ("controller.n_points", "controller.beta", "controller.bandwidth_ratio",
                "loop.rate_hz", "loop.tail_s", "loop.integrator"):
        assert SWEEP[key][0] == SETTINGS[key.split(".")[1]].default, key


def test_declare_args_leave_out_what_is_not_set():
    assert D.declare_args("rate_hz") == {"default": 500.0, "unit": "Hz", "low": 1.0,
                                         "high": 20000.0}
    assert D.declare_args("integrator") == {"default": "trbdf2"}
