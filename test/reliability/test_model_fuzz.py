"""Fuzz of the model loader: mutated built-in models give the project's own errors only.

Each example takes one built-in model (flexarm_model/models/*.yaml), applies one to
three mutations (a number nudged, scaled by 10^k or replaced by an extreme or
non-finite number; any value replaced by a string, a list or a mapping; a key dropped,
renamed or duplicated; a list item dropped or duplicated), loads the text and, if it
loads, runs the cheap commands
with bounded work: ``info`` (summary), ``static`` (Newton, at most 50 iterations),
``modes`` about the static equilibrium (LINEAR and two eigenproblems) and, for a model
with a task, INVDYN sampled at a coarse interval (t_acc / 4).

Accepted outcomes: success with finite results, or ModelError, ConvergenceError
(SingularConfigurationError) or TrajectoryError with a one-line message (a load error
also names the file). Anything else (TypeError, IndexError, OverflowError,
LinAlgError, a non-finite result printed as one) fails the test.

Time bound per example, and why it cannot depend on machine speed: the work of an
example is bounded by the solvers' own iteration caps (KIN 25 Newton iterations and at
most 400 continuation steps, static 50, INVDYN t_acc / 4 sampling: a few dozen
samples for the built-in tasks), so the bound is on work. On top of that each example runs under a CPU-time
limit of EXAMPLE_CPU_S = 30 s (``setitimer(ITIMER_PROF)``: the process's own CPU time,
so other load on a shared machine does not count), which interrupts an example that
would hang and fails it with the model. The slowest of 14,000 examples measured took
under 2 s of CPU. Hypothesis' wall-clock ``deadline`` is off, since wall time on a
loaded machine says nothing about the code. The numba kernels are compiled or loaded
once before the first example.

Examples: ``FLEXARM_FUZZ_EXAMPLES`` (default 200, about 10 s); the default run is
derandomized (the same examples every time, so a verdict is reproducible); with the
variable set the examples are drawn at random, e.g.
``FLEXARM_FUZZ_EXAMPLES=5000 ./scripts/test.sh test/reliability/test_model_fuzz.py``.
"""
import contextlib
import copy
import math
import os
import re
import signal

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from flexarm_model.errors import ConvergenceError, ModelError, TrajectoryError
from flexarm_model.modelfile import load_string, parse_file
from flexarm_model.models import builtin_names, builtin_path

PROJECT_ERRORS = (ModelError, ConvergenceError, TrajectoryError)
EXAMPLES = int(os.environ.get("FLEXARM_FUZZ_EXAMPLES", "200"))
RANDOM = "FLEXARM_FUZZ_EXAMPLES" in os.environ
SOURCE = "fuzzed.yaml"
#: CPU-time limit of one example (s): a "must not hang" bound (module docstring).
EXAMPLE_CPU_S = 30.0


class ExampleTooLong(Exception):
    """An example used more than EXAMPLE_CPU_S of CPU time."""


@contextlib.contextmanager
def cpu_time_limit(seconds):
    """Raise ExampleTooLong in the block once the process has used ``seconds`` of CPU."""
    def expired(signum, frame):
        raise ExampleTooLong(f"example used more than {seconds:g} s of CPU time")
    old = signal.signal(signal.SIGPROF, expired)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old)


def _parsed(name):
    return parse_file(builtin_path(name))


MODELS = {name: _parsed(name) for name in builtin_names()}

#: Values that broke the loader or produced garbage once, and their relatives.
SPECIAL = [1e300, -1e300, 1e-300, -3.4e301, 1.0e200, 1e-11, 1e-6, 1e13, 1e16, 0, 0.0, -0.0,
           -1, -1.0, 2.0, 3.0, 10 ** 30, 10 ** 400, float("nan"), float("inf"), float("-inf"),
           True, False, None, "long", "", "1.0", "2", [], {}, [1.0], [[1.0]], {"a": 1.0},
           "planar_beam", "point", "frame", "input", "flexible", "released", "rigid"]


def _paths(node, prefix=()):
    """Every path (tuple of keys / indices) into a parsed model, the root excluded."""
    out = []
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for k, v in items:
        out.append(prefix + (k,))
        out.extend(_paths(v, prefix + (k,)))
    return out


def _parent(data, path):
    for k in path[:-1]:
        data = data[k]
    return data


values = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10 ** 6, max_value=10 ** 6),
    st.text(max_size=8),
    st.lists(st.floats(min_value=-10.0, max_value=10.0), max_size=4),
)


@st.composite
def mutated_model(draw):
    name = draw(st.sampled_from(sorted(MODELS)))
    data = copy.deepcopy(MODELS[name])
    dup_line = None
    rnd = draw(st.randoms(use_true_random=False))
    for _ in range(draw(st.sampled_from((1, 1, 1, 2, 3)))):
        paths = _paths(data)
        numeric = [p for p in paths if isinstance(_parent(data, p)[p[-1]], float)]
        if not paths:
            break
        # half of the mutations hit a float: those models often still load and drive the
        # solvers with extreme but accepted values. Paths are drawn uniformly (sampled_from
        # favours the first ones, 'name' and 'dim').
        on_number = bool(numeric) and draw(st.booleans())
        path = rnd.choice(numeric if on_number else paths)
        parent, key = _parent(data, path), path[-1]
        old = parent[key]
        if on_number:
            kind = draw(st.sampled_from(("nudge", "scale", "scale", "replace")))
        else:
            kind = draw(st.sampled_from(("scale", "replace", "replace", "wrap", "string", "drop",
                                         "rename", "duplicate_item", "duplicate_key")))
        if kind == "nudge":
            parent[key] = old * draw(st.floats(min_value=-3.0, max_value=3.0)) + draw(
                st.sampled_from((0.0, 1e-3, -0.1, 0.5)))
        elif kind == "replace":
            parent[key] = copy.deepcopy(draw(values))  # SPECIAL holds lists
        elif kind == "scale":
            if isinstance(old, (int, float)) and not isinstance(old, bool):
                k = draw(st.one_of(st.integers(min_value=-3, max_value=3),
                                   st.integers(min_value=-12, max_value=12),
                                   st.integers(min_value=-320, max_value=320)))
                parent[key] = float(old) * 10.0 ** (k // 2) * 10.0 ** (k - k // 2)  # may be inf
            else:
                parent[key] = copy.deepcopy(draw(values))  # SPECIAL holds lists
        elif kind == "wrap":
            parent[key] = [old]
        elif kind == "string":
            parent[key] = str(old)
        elif kind == "drop":
            del parent[key]
        elif kind == "rename" and isinstance(parent, dict):
            parent[str(key) + draw(st.sampled_from(("x", "_", "s")))] = parent.pop(key)
        elif kind == "duplicate_item" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(old))
        elif kind == "duplicate_key":
            dup_line = draw(st.integers(min_value=0, max_value=10 ** 6))
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    if dup_line is not None:
        keyed = [i for i, line in enumerate(text.splitlines()) if re.match(r"\s*[\w.]+:", line)]
        if keyed:
            lines = text.splitlines()
            i = keyed[dup_line % len(keyed)]
            lines.insert(i + 1, lines[i])
            text = "\n".join(lines) + "\n"
    return name, text


def _finite(what, **arrays):
    for k, a in arrays.items():
        a = np.asarray(a, dtype=float)
        assert np.all(np.isfinite(a)), f"{what}: {k} is not finite but was returned as a result"


def exercise(mech):
    """The cheap commands, with bounded work (module docstring); results must be finite."""
    from flexarm_model.invdyn import plan_task
    from flexarm_model.linear import linearize
    from flexarm_model.statics import static_equilibrium
    info = mech.summary()
    assert math.isfinite(info["total_mass_kg"])
    st_ = static_equilibrium(mech)
    _finite("static", q=st_.q, u=st_.u, x=st_.x)
    if mech.n_q:
        z = np.zeros(mech.n_q)
        lm = linearize(mech, st_.q, z, z)
        fc, _ = lm.constrained_modes()
        fs, _ = lm.system_modes()
        _finite("modes", constrained=fc, system=fs)
    task = mech.task
    if task and all(k in task for k in ("tip", "A", "B", "duration", "t_acc")):
        plan = plan_task(mech, dt=float(task["t_acc"]) / 4)
        _finite("invdyn", u0=plan.u0, e=plan.e)


@pytest.fixture(scope="module", autouse=True)
def warm_kernels():
    """Compile or load the numba kernels before the first timed example."""
    from flexarm_model.models import load_model
    for name in ("pendulum", "paper_manipulator"):
        exercise(load_model(name))


@settings(max_examples=EXAMPLES, deadline=None, derandomize=not RANDOM, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.filter_too_much], print_blob=True)
@given(mutated_model())
def test_mutated_builtin_models_give_project_errors_only(model):
    name, text = model
    with cpu_time_limit(EXAMPLE_CPU_S):
        try:
            mech = load_string(text, source=SOURCE)
        except ModelError as exc:
            msg = str(exc)
            assert "\n" not in msg, f"{name}: multi-line error: {msg!r}"
            assert msg.startswith(SOURCE + ":"), f"{name}: error does not name the file: {msg!r}"
            return
        try:
            exercise(mech)
        except PROJECT_ERRORS as exc:
            assert "\n" not in str(exc), f"{name}: multi-line error: {str(exc)!r}"
