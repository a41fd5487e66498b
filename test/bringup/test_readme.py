"""The README's examples and tables against the code (examples double as tests)."""
import re

import numpy as np

from flexarm_control.core import build_schedule
from flexarm_model.defaults import SETTINGS
from flexarm_model.export import save_mat
from flexarm_model.models import load_model
from flexarm_model.timebase import period_ns
from flexarm_model.plan_table import plan_table

from e2e_util import FLEX2, REPO

README = (REPO / "README.md").read_text()


def _block(after, lang):
    i = README.index(after)
    m = re.compile(rf"```{lang}\n(.*?)```", re.S).search(README, i)
    return m.group(1)


def test_python_control_recipe_runs_on_a_saved_schedule(tmp_path):
    """The README's python-control snippet, on a .mat written by export.save_mat (what
    flexarm run writes); the closed PD loop of the snippet is stable in continuous time."""
    mech = load_model(FLEX2)
    table = plan_table(mech, mech.task, period_ns(500.0))
    sch = build_schedule(mech, table, 13, 0.8)
    mat = tmp_path / "linear_models.mat"
    save_mat(str(mat), sch)
    code = _block("python-control:", "python").replace("results/<run>/linear_models.mat",
                                                       str(mat))
    ns = {}
    exec(compile(code, "README.md", "exec"), ns)
    sys_i, closed = ns["sys_i"], ns["closed"]
    assert sys_i.nstates == 2 * mech.n_q and sys_i.ninputs == mech.n_m
    assert list(sys_i.input_labels) == [f"u_{n}" for n in mech.input_names]
    assert np.max(np.real(closed.poles())) < 0


def test_parameter_table_matches_the_nodes():
    """Every parameter in the README's table is declared by the node it names, and every
    declared parameter is in the table."""
    declared = {}
    for node, path in (("planner", "flexarm_planner/flexarm_planner/node.py"),
                       ("sim", "flexarm_sim/flexarm_sim/node.py"),
                       ("controller", "flexarm_control/flexarm_control/node.py")):
        src = (REPO / "src" / path).read_text()
        declared[node] = set(re.findall(r'declare\(self,\s*"(\w+)"', src))
        if "self.declare_model()" in src:   # flexarm_ros.node.FlexarmNode.declare_model: "model"
            declared[node].add("model")
    # the sim's marker parameters are declared by flexarm_sim.markers.MarkerStream
    src = (REPO / "src" / "flexarm_sim/flexarm_sim/markers.py").read_text()
    declared["sim"] |= set(re.findall(r'declare\(node,\s*"(\w+)"', src))
    section = README[README.index("### Parameters"):README.index("## Your own arm")]
    listed = {k: set() for k in declared}
    for row in re.findall(r"^\| ([a-z, ]+) \| ((?:`\w+`(?:, )?)+) \|", section, re.M):
        nodes = [n.strip() for n in row[0].split(",")]
        if nodes == ["all"]:
            nodes = list(declared)
        for n in nodes:
            listed[n] |= set(re.findall(r"`(\w+)`", row[1]))
    assert listed == declared


def _readme_defaults():
    """(nodes, parameter) -> the default column of the README's parameter table."""
    section = README[README.index("### Parameters"):README.index("## Your own arm")]
    out = {}
    for nodes, names, default in re.findall(
            r"^\| ([a-z, ]+) \| ((?:`\w+`(?:, )?)+) \| [^|]* \| ([^|]*) \|", section, re.M):
        for name in re.findall(r"`(\w+)`", names):
            out[name] = default.strip().strip("`")
    return out


def test_parameter_table_defaults_are_the_settings_table():
    """The README's defaults of the loop settings are flexarm_model.defaults' (the one source
    the nodes declare with)."""
    listed = _readme_defaults()
    shown = [s for s in SETTINGS.values() if s.name in listed]
    assert {s.name for s in shown} >= {"rate_hz", "n_points", "beta", "tail_s", "du_timeout_s",
                                       "watchdog_s", "integrator", "marker_rate_hz",
                                       "deflection_scale"}
    for s in shown:
        got = listed[s.name]
        if isinstance(s.default, str):
            assert got == s.default, s.name
        else:
            assert float(got) == s.default, (s.name, got, s.default)
