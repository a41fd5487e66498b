"""Sweep specs and model-file overrides: expansion, seeded sampling and bad input (no Dask)."""
import pytest

from flexarm_bringup.sweep.spec import SpecError, load_spec
from flexarm_bringup.study import model_data
from flexarm_model.errors import ModelError
from flexarm_model.overrides import apply_overrides, parse_path

from paths import FLEX2, REPO


def test_grid_is_the_product_in_spec_order():
    spec = load_spec({"model": FLEX2, "grid": {"masses.tip_mass.mass": [1.5, 2.0],
                                               "controller.beta": [0.7, 0.8, 0.9]}})
    assert [r.params for r in spec.rows] == [
        {"masses.tip_mass.mass": m, "controller.beta": b} for m in (1.5, 2.0)
        for b in (0.7, 0.8, 0.9)]
    assert spec.swept == ["masses.tip_mass.mass", "controller.beta"]
    assert spec.baseline == {"masses.tip_mass.mass": 2.0, "controller.beta": 0.8}


def test_random_sample_is_reproducible_and_within_bounds():
    d = {"model": FLEX2, "random": {"seed": 7, "n": 20, "params": {
        "elements.fore.section.EI": {"uniform": [800.0, 1200.0]},
        "controller.n_points": {"integers": [1, 5]},
        "plant": {"choice": ["flexible", "rigid"]}}}}
    a, b = load_spec(d), load_spec(d)
    assert [r.params for r in a.rows] == [r.params for r in b.rows]
    ei = [r.params["elements.fore.section.EI"] for r in a.rows]
    assert all(800.0 <= v <= 1200.0 for v in ei) and len(set(ei)) == 20
    assert {r.params["controller.n_points"] for r in a.rows} <= {1, 2, 3, 4, 5}
    other = load_spec({**d, "random": {**d["random"], "seed": 8}})
    assert [r.params for r in other.rows] != [r.params for r in a.rows]


def test_cases_times_grid():
    spec = load_spec({"model": FLEX2, "cases": [{"key": "flex"}, {"key": "rigid",
                                                                  "set": {"plant": "rigid"}}],
                      "grid": {"controller.beta": [0.7, 0.9]}})
    assert len(spec.rows) == 4
    assert spec.rows[3].params == {"plant": "rigid", "controller.beta": 0.9}
    assert len({r.key for r in spec.rows}) == 4


def test_overrides_unshare_yaml_aliases():
    """flex2's forearm is written as ``<<: *beam``: both beams share one parsed 'section'
    mapping; overriding the forearm's EI must leave the upper arm's alone."""
    data, path = model_data(FLEX2)
    out = apply_overrides(data, {"elements.fore.section.EI": 500.0}, path)
    sec = {e["name"]: e.get("section") for e in out["elements"]}
    assert sec["fore"]["EI"] == 500.0 and sec["upper"]["EI"] == 1000.0
    assert {e["name"]: e.get("section") for e in data["elements"]}["fore"]["EI"] == 1000.0


def test_parse_path():
    assert parse_path("nodes.T.position[1]") == ["nodes", "T", "position", 1]
    with pytest.raises(ModelError, match="malformed segment"):
        parse_path("masses..mass")


BAD = [
    ({"grid": {"masses.tip.mass": [1.0]}}, "no entry named 'tip' in 'masses'; valid: elbow_mass"),
    ({"grid": {"elements.fore.section.EIy": [1.0]}}, "field 'section.EIy': unknown field"),
    ({"grid": {"controller.gain": ["fixed"]}}, "unknown setting 'controller.gain'"),
    ({"grid": {"controller.beta": ["high"]}}, "expected a finite number, got string 'high'"),
    ({"grid": {"controller.n_points": [0]}}, "must be >= 1, got 0"),
    ({"grid": {"masses.tip_mass.mass": [-1.0]}}, "field 'mass': must be positive, got -1.0"),
    ({"grid": {"task.duration": [0.0]}}, "must be > 0"),
    ({"grid": {"task.speed": [1.0]}}, "unknown task field 'speed'"),
    ({"grid": {"loop.force_limit": [[1.0, 2.0, 3.0]]}}, "expected 2 limits"),
    ({"grid": {}}, "empty grid"),
    ({"grid": {"controller.beta": []}}, "expected a non-empty list of values"),
    ({"random": {"n": 4, "params": {"controller.beta": {"uniform": [0.7, 0.9]}}}},
     "a random sample needs a 'seed'"),
    ({"random": {"seed": 1, "n": 4, "params": {"controller.beta": {"uniform": [0.9, 0.7]}}}},
     "low < high"),
    ({"random": {"seed": 1, "n": 4, "params": {"controller.beta": {"uniform": [-1, 0.7]}}}},
     "must be > 0"),
    ({}, "no rows"),
    ({"grids": {}}, "unknown field; valid"),
    ({"model": "no_such_model", "grid": {"controller.beta": [0.8]}}, "neither a built-in"),
    ({"job": "simulat", "grid": {"controller.beta": [0.8]}},
     "unknown job 'simulat'; valid: closed_loop, simulate"),
    ({"grid": {"simulate.t_end": [1.0]}},
     "setting 'simulate.t_end' belongs to job simulate, not to this spec's job closed_loop"),
    ({"job": "simulate", "grid": {"controller.beta": [0.8]}},
     "setting 'controller.beta' belongs to job closed_loop, not to this spec's job simulate"),
    ({"job": "simulate", "grid": {"task.duration": [1.0]}},
     "setting 'task.duration' belongs to job closed_loop"),
    ({"job": "simulate", "grid": {"simulate.t_end": [0.0]}}, "must be > 0, got 0.0"),
    ({"job": "simulate", "grid": {"simulate.newton_tol": [1.5]}}, "must be < 1, got 1.5"),
    ({"job": "simulate", "grid": {"simulate.drive": ["free"]}},
     "expected one of locked, force, got string 'free'"),
    ({"job": "simulate", "grid": {"simulate.samples": [1]}}, "must be >= 2, got 1"),
    ({"job": "simulate", "grid": {"simulate.tend": [1.0]}},
     "unknown setting 'simulate.tend'; valid: simulate.t_end"),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_spec_is_one_line_error(extra, message):
    with pytest.raises(SpecError) as info:
        load_spec({"model": FLEX2, **extra}, source="spec.yaml")
    text = str(info.value)
    assert message in text and "\n" not in text and text.startswith("spec.yaml: ")


def test_every_example_spec_loads():
    """The specs in examples/ (the README's and docs/sweep.md's) pass every check."""
    specs = sorted((REPO / "examples").glob("*.yaml"))
    assert len(specs) >= 4
    for p in specs:
        spec = load_spec(p)
        assert spec.rows and spec.job in ("closed_loop", "simulate"), p
    assert load_spec(REPO / "examples" / "sweep_two_link.yaml").job == "simulate"
