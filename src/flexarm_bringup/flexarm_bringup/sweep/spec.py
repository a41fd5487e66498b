"""Sweep specifications: a YAML file (docs/sweep.md) expanded into rows, all checked first.

A spec names a model, fixed settings (``base``), and the rows: explicit
``cases``, a ``grid`` (every combination) and/or a seeded ``random`` sample;
when more than one is given the rows are their product (each case with each
grid point with each sample). A setting is addressed by a path:

* model-file fields (:mod:`flexarm_model.overrides`): ``masses.end_effector.mass``,
  ``elements.forearm.section.EIy``, ``gravity[2]``, ``nodes.T.position[0]``, ...;
* task fields: ``task.duration``, ``task.t_acc``, ``task.A``, ``task.B``,
  ``task.initial_disturbance`` (or ``task.initial_disturbance.e2``);
* the controller: ``controller.gains`` (scheduled, fixed), ``controller.n_points``,
  ``controller.beta``, ``controller.bandwidth_ratio``, ``controller.feedforward``;
* the plant and the loop: ``plant`` (flexible, rigid), ``loop.rate_hz``,
  ``loop.tail_s``, ``loop.integrator`` (trbdf2, rk4), ``loop.substeps``,
  ``loop.force_limit`` (N or N m: one number or one per actuator);
* the figures of merit: ``metrics.band_m``, ``metrics.window_s``, ``metrics.track_from_s``.

:func:`load_spec` checks everything before a row runs: the spec's own
structure, every path, every value's type and range, and every distinct
model variant is built once (the model builder's checks); the first problem
raises :class:`SpecError` with a one-line message naming the spec file and
the entry.
"""
import hashlib
import itertools
import json
import math
import os
from pathlib import Path

import numpy as np

from flexarm_model import defaults
from flexarm_model.errors import ModelError, TrajectoryError
from flexarm_model.modelfile import TOP_KEYS, build, parse_file
from flexarm_model.models import builtin_names, builtin_path
from flexarm_model.overrides import apply_overrides, parse_path
from flexarm_model.response import ATOL, DRIVE_MODES, METHODS, NEWTON_TOL, RATE_SCALE, RTOL

SPEC_KEYS = ("name", "description", "model", "job", "base", "cases", "grid", "random",
             "baseline")
CASE_KEYS = ("key", "group", "label", "set")
RANDOM_KEYS = ("seed", "n", "params")
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")
JOBS = ("closed_loop", "simulate")
#: model-file top-level fields that a sweep may override (``task`` is handled apart)
MODEL_ROOTS = tuple(k for k in TOP_KEYS if k != "task")


class SpecError(ValueError):
    """A sweep specification is malformed (one-line message naming file and entry)."""


def _real(lo=None, hi=None, lo_open=False):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return f"expected a finite number, got {_show(v)}"
        if lo is not None and (v <= lo if lo_open else v < lo):
            return f"must be {'>' if lo_open else '>='} {lo:g}, got {v!r}"
        if hi is not None and v > hi:
            return f"must be <= {hi:g}, got {v!r}"
        return None
    return check


def _integer(lo):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, int) and not (
                isinstance(v, float) and v.is_integer()):
            return f"expected an integer, got {_show(v)}"
        if v < lo:
            return f"must be >= {lo}, got {v!r}"
        return None
    return check


def _one_of(*choices):
    def check(v):
        if v not in choices or isinstance(v, bool):
            return f"expected one of {', '.join(map(str, choices))}, got {_show(v)}"
        return None
    return check


def _boolean(v):
    return None if isinstance(v, bool) else f"expected true or false, got {_show(v)}"


def _force_limit(v):
    if v is None:
        return None
    vals = list(v.values()) if isinstance(v, dict) else v if isinstance(v, list) else [v]
    for x in vals:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not x > 0:
            return f"expected a positive number (N or N m) or a list or mapping of them, " \
                   f"got {_show(v)}"
    return None


#: Settings that are not model-file fields: path -> (default, check)
SETTINGS = {
    "plant": ("flexible", _one_of("flexible", "rigid")),
    "controller.gains": ("scheduled", _one_of("scheduled", "fixed")),
    "controller.n_points": (defaults.N_POINTS, _integer(1)),
    "controller.beta": (defaults.BETA, _real(0.0, lo_open=True)),
    "controller.bandwidth_ratio": (defaults.BANDWIDTH_RATIO, _real(0.0, lo_open=True)),
    "controller.feedforward": (True, _boolean),
    "loop.rate_hz": (defaults.RATE_HZ, _real(0.0, lo_open=True)),
    "loop.tail_s": (defaults.TAIL_S, _real(0.0)),
    "loop.integrator": (defaults.INTEGRATOR, _one_of("trbdf2", "rk4")),
    "loop.substeps": (None, lambda v: None if v is None else _integer(1)(v)),
    "loop.force_limit": (None, _force_limit),
    "metrics.band_m": (1e-3, _real(0.0, lo_open=True)),
    "metrics.window_s": (0.5, _real(0.0, lo_open=True)),
    "metrics.track_from_s": (0.5, _real(0.0)),
}
#: Settings of the ``simulate`` job (``flexarm simulate``'s options): path -> (default, check)
SIMULATE_SETTINGS = {
    "simulate.t_end": (1.0, _real(0.0, lo_open=True)),
    "simulate.from_rigid": (False, _boolean),
    "simulate.drive": ("locked", _one_of(*DRIVE_MODES)),
    "simulate.method": ("Radau", _one_of(*METHODS)),
    "simulate.rtol": (RTOL, _real(0.0, lo_open=True)),
    "simulate.atol": (ATOL, _real(0.0, lo_open=True)),
    "simulate.rate_scale": (RATE_SCALE, _real(0.0, lo_open=True)),
    "simulate.newton_tol": (NEWTON_TOL, lambda v: _real(0.0, lo_open=True)(v) or (
        None if v < 1 else f"must be < 1, got {v!r}")),
    "simulate.samples": (201, _integer(2)),
}
#: The settings each job takes besides model-file fields (and the closed loop's task fields)
JOB_SETTINGS = {"closed_loop": SETTINGS, "simulate": SIMULATE_SETTINGS}
#: Task fields a sweep may set (the planner's task, docs/model-files.md)
TASK_FIELDS = ("A", "B", "duration", "t_acc", "initial_disturbance")


def _show(v):
    return f"{type(v).__name__} {v!r}" if not isinstance(v, str) else f"string {v!r}"


def canonical(obj):
    """Canonical JSON text of plain data (sorted keys): row identity and cache keys."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_jsonable_scalar)


def _jsonable_scalar(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not plain data: {x!r}")


def digest(obj):
    return hashlib.sha256(canonical(obj).encode()).hexdigest()[:16]


class Row:
    """One row of a sweep: its index, key, labels and the settings it sets (path -> value)."""

    def __init__(self, index, key, params, group="", label=""):
        self.index, self.key, self.params = int(index), str(key), dict(params)
        self.group, self.label = group, label

    def to_dict(self):
        return {"index": self.index, "key": self.key, "group": self.group,
                "label": self.label, "params": self.params}


class Spec:
    """A checked sweep: the model, fixed settings and rows (built by :func:`load_spec`).

    Attributes
    ----------
    name, source : str
    model : str
        Built-in name or the path of the model file.
    model_data : dict
        The parsed model file (sent to the workers, which need not have the file).
    base : dict
        Settings every row shares (path -> value).
    rows : list of Row
    swept : list of str
        Paths that vary between rows, in spec order.
    baseline : dict
        The baseline value of every swept path (marked in the plots).
    """

    def __init__(self, name, source, model, model_data, job, base, rows, swept, baseline,
                 description=""):
        self.name, self.source, self.model, self.model_data = name, source, model, model_data
        self.job, self.base, self.rows, self.swept = job, base, rows, swept
        self.baseline, self.description = baseline, description

    def settings(self, row):
        """The full settings of ``row``: base, then the row's own (path -> value)."""
        s = dict(self.base)
        s.update(row.params)
        return s

    def identity(self):
        """Plain data that identifies the sweep's work (for --resume)."""
        return {"model": digest(self.model_data), "job": self.job, "base": self.base,
                "rows": [r.to_dict() for r in self.rows]}


# ---------------------------------------------------------------------------- checks
def split_settings(settings):
    """(model overrides, task overrides, other settings) of a settings mapping."""
    model, task, other = {}, {}, {}
    for path, v in settings.items():
        root = parse_path(path)[0]
        if root == "task":
            task[path] = v
        elif root in MODEL_ROOTS:
            model[path] = v
        else:
            other[path] = v
    return model, task, other


def check_setting(path, value, fail, n_m=None, input_names=(), job="closed_loop"):
    """Check one non-model setting of ``job``; ``fail(message)`` raises."""
    try:
        keys = parse_path(path)
    except ModelError as exc:
        fail(str(exc))
    root = keys[0]
    settings = JOB_SETTINGS[job]
    other = next((j for j, t in JOB_SETTINGS.items() if j != job and path in t), None)
    if other is not None or (root == "task" and job != "closed_loop"):
        fail(f"setting {path!r} belongs to job {other or 'closed_loop'}, not to this spec's "
             f"job {job}; valid: {', '.join(settings)}, <model-file path>")
    if root == "task":
        field = keys[1] if len(keys) > 1 else None
        if field not in TASK_FIELDS:
            fail(f"unknown task field {'.'.join(map(str, keys[1:])) or '(none)'!r}; valid: "
                 f"{', '.join('task.' + f for f in TASK_FIELDS)}")
        sub = keys[2:]
        if field in ("duration", "t_acc"):
            if sub:
                fail(f"task.{field} is a number (s), it has no fields")
            msg = _real(0.0, lo_open=True)(value)
        elif field in ("A", "B"):
            if len(sub) > 1 or sub and not isinstance(sub[0], int):
                fail(f"task.{field} is a point: task.{field} or task.{field}[i]")
            if sub:
                msg = _real()(value)
            elif not isinstance(value, list) or any(_real()(x) for x in value):
                msg = f"expected a list of numbers (m), got {_show(value)}"
            else:
                msg = None
        else:   # initial_disturbance
            if sub:
                if len(sub) != 1 or sub[0] not in input_names:
                    fail(f"task.initial_disturbance.<actuator>: actuators "
                         f"{', '.join(input_names)}, got {'.'.join(map(str, sub))!r}")
                msg = _real()(value)
            elif isinstance(value, dict):
                bad = [k for k in value if k not in input_names]
                msg = (f"unknown actuator(s) {', '.join(map(str, bad))}; valid: "
                       f"{', '.join(input_names)}" if bad else
                       next((m for m in map(_real(), value.values()) if m), None))
            else:
                msg = f"expected a mapping actuator -> m or rad, got {_show(value)}"
        if msg:
            fail(f"{msg}")
        return
    if path not in settings:
        extra = ["task.<field>"] if job == "closed_loop" else []
        valid = ", ".join(list(settings) + extra + ["<model-file path>"])
        fail(f"unknown setting {path!r}; valid: {valid}")
    msg = settings[path][1](value)
    if msg is None and path == "loop.force_limit" and value is not None and n_m is not None:
        if isinstance(value, list) and len(value) != n_m:
            msg = f"expected {n_m} limits (actuators {', '.join(input_names)}), got {len(value)}"
        if isinstance(value, dict):
            bad = [k for k in value if k not in input_names]
            if bad:
                msg = f"unknown actuator(s) {', '.join(bad)}; valid: {', '.join(input_names)}"
    if msg:
        fail(msg)


def _load_yaml(path):
    """The spec file's mapping, read as model files are (YAML 1.2 floats, no duplicate keys)."""
    try:
        return parse_file(path, kind="sweep spec")
    except ModelError as exc:
        raise SpecError(str(exc)) from None


def resolve_model(model, spec_dir):
    """Path of the model file of ``model`` (a built-in name, or a path relative to the spec)."""
    if not isinstance(model, str) or not model:
        return None
    p = Path(model)
    if not p.is_absolute() and spec_dir is not None:
        cand = Path(spec_dir) / p
        if cand.is_file():
            return str(cand)
    if p.is_file():
        return str(p)
    if model in builtin_names():
        return builtin_path(model)
    return None


def load_spec(path_or_data, source=None, overrides=None):
    """Read and check a sweep spec (a YAML path, or a mapping already parsed).

    Parameters
    ----------
    path_or_data : str, os.PathLike or dict
    source : str, optional
        Name in messages (default the path, or ``<spec>``).
    overrides : dict, optional
        Spec keys to replace after reading (e.g. ``{"model": ...}``).

    Returns
    -------
    Spec

    Raises
    ------
    SpecError
        Anything wrong, before any row runs (one line: file, entry, problem).
    """
    if isinstance(path_or_data, dict):
        data, src, spec_dir = path_or_data, source or "<spec>", None
    else:
        p = os.fspath(path_or_data)
        if not os.path.isfile(p):
            raise SpecError(f"no such sweep spec: {p}")
        data, src, spec_dir = _load_yaml(p), source or p, os.path.dirname(os.path.abspath(p))
    if not isinstance(data, dict):
        raise SpecError(f"{src}: expected a mapping of {', '.join(SPEC_KEYS)}, got "
                        f"{type(data).__name__}")
    data = dict(data)
    data.update(overrides or {})
    return _Checker(data, src, spec_dir).spec()


class _Checker:
    def __init__(self, data, source, spec_dir):
        self.data, self.source, self.spec_dir = data, source, spec_dir

    def fail(self, entry, message):
        raise SpecError(f"{self.source}: {entry + ': ' if entry else ''}{message}")

    def mapping(self, value, entry, keys=None):
        if not isinstance(value, dict):
            self.fail(entry, f"expected a mapping, got {_show(value)}")
        for k in value:
            if keys is not None and k not in keys:
                self.fail(f"{entry}.{k}" if entry else str(k),
                          f"unknown field; valid: {', '.join(keys)}")
        return value

    def spec(self):
        d = self.mapping(self.data, None, SPEC_KEYS)
        name = d.get("name") or (Path(self.source).stem if self.source != "<spec>" else "sweep")
        model = d.get("model", "paper_manipulator")
        model_path = resolve_model(model, self.spec_dir)
        if model_path is None:
            self.fail("model", f"{model!r} is neither a built-in model "
                               f"({', '.join(builtin_names())}) nor a model file")
        try:
            model_data = parse_file(model_path)
            mech = build(model_data, model_path)
        except ModelError as exc:
            self.fail("model", str(exc).replace("\n", " "))
        self.model_path, self.model_data, self.mech = model_path, model_data, mech
        job = d.get("job", "closed_loop")
        if job not in JOBS:
            self.fail("job", f"unknown job {job!r}; valid: {', '.join(JOBS)}")
        self.job = job
        base = self.mapping(d.get("base") or {}, "base")
        for path, v in base.items():
            self.check("base", path, v)
        cases = self.cases(d.get("cases"))
        grid = self.grid(d.get("grid"))
        random = self.random(d.get("random"))
        if cases is None and grid is None and random is None:
            self.fail(None, "no rows: give 'cases', 'grid' and/or 'random'")
        rows, swept = self.expand(cases, grid, random)
        self.check_models(base, rows)
        baseline = self.baseline(d.get("baseline") or {}, base, swept)
        return Spec(str(name), self.source, model, model_data, job, dict(base), rows, swept,
                    baseline, description=d.get("description", ""))

    # -- one setting ------------------------------------------------------------
    def check(self, entry, path, value):
        where = f"{entry}: {path!r}" if entry else repr(path)

        def fail(msg):
            self.fail(None, f"{where}: {msg}")
        try:
            root = parse_path(path)[0]
        except ModelError as exc:
            fail(str(exc))
        if root in MODEL_ROOTS:
            try:
                apply_overrides(self.model_data, {path: value}, self.model_path)
            except ModelError as exc:
                fail(str(exc))
            return
        check_setting(path, value, fail, self.mech.n_m, self.mech.input_names, self.job)

    # -- the row sources --------------------------------------------------------
    def cases(self, cases):
        if cases is None:
            return None
        if not isinstance(cases, list) or not cases:
            self.fail("cases", "expected a non-empty list of cases")
        out, keys = [], set()
        for i, c in enumerate(cases):
            entry = f"cases[{i}]"
            self.mapping(c, entry, CASE_KEYS)
            settings = self.mapping(c.get("set") or {}, f"{entry}.set")
            for path, v in settings.items():
                self.check(f"{entry}.set", path, v)
            key = str(c.get("key", f"case{i}"))
            if key in keys:
                self.fail(f"{entry}.key", f"duplicate case key {key!r}")
            keys.add(key)
            out.append((key, str(c.get("group", "")), str(c.get("label", key)), dict(settings)))
        return out

    def grid(self, grid):
        if grid is None:
            return None
        self.mapping(grid, "grid")
        if not grid:
            self.fail("grid", "empty grid: give at least one path with a list of values")
        for path, values in grid.items():
            if not isinstance(values, list) or not values:
                self.fail(f"grid: {path!r}", f"expected a non-empty list of values, got "
                                            f"{_show(values)}")
            for v in values:
                self.check("grid", path, v)
        return grid

    def random(self, rnd):
        if rnd is None:
            return None
        self.mapping(rnd, "random", RANDOM_KEYS)
        if rnd.get("seed") is None:
            self.fail("random", "a random sample needs a 'seed' (an integer), so that the "
                                "rows can be made again")
        seed = rnd["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            self.fail("random.seed", f"expected an integer >= 0, got {_show(seed)}")
        n = rnd.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            self.fail("random.n", f"expected the number of samples, an integer >= 1, got "
                                  f"{_show(n)}")
        params = self.mapping(rnd.get("params") or {}, "random.params")
        if not params:
            self.fail("random.params", "no parameters to sample")
        for path, dist in params.items():
            entry = f"random.params: {path!r}"
            if not isinstance(dist, dict) or len(dist) != 1 or \
                    next(iter(dist)) not in DISTRIBUTIONS:
                self.fail(entry, f"expected one of {{uniform: [low, high]}}, {{loguniform: "
                                 f"[low, high]}}, {{integers: [low, high]}}, {{choice: "
                                 f"[values]}}, got {dist!r}")
            kind, arg = next(iter(dist.items()))
            if kind == "choice":
                if not isinstance(arg, list) or not arg:
                    self.fail(entry, "choice needs a non-empty list of values")
                for v in arg:
                    self.check("random", path, v)
                continue
            if not isinstance(arg, list) or len(arg) != 2 or \
                    any(_real()(x) for x in arg) or not arg[0] < arg[1]:
                self.fail(entry, f"{kind} needs [low, high] with low < high, got {arg!r}")
            if kind == "loguniform" and arg[0] <= 0:
                self.fail(entry, f"loguniform needs low > 0, got {arg[0]!r}")
            if kind == "integers" and any(_integer(-2**62)(x) for x in arg):
                self.fail(entry, f"integers needs integer bounds, got {arg!r}")
            for v in arg:
                self.check("random", path, int(v) if kind == "integers" else float(v))
        return int(seed), n, params

    def expand(self, cases, grid, random):
        case_rows = cases or [(None, "", "", {})]
        grid_rows = [{}]
        swept = []
        for key, _, _, s in cases or []:
            swept += [p for p in s if p not in swept]
        if grid:
            swept += [p for p in grid if p not in swept]
            grid_rows = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]
        sample_rows = [{}]
        if random:
            seed, n, params = random
            swept += [p for p in params if p not in swept]
            rng = np.random.default_rng(seed)
            sample_rows = [{} for _ in range(n)]
            for path, dist in params.items():   # one stream per parameter, in spec order
                kind, arg = next(iter(dist.items()))
                if kind == "uniform":
                    vals = rng.uniform(arg[0], arg[1], n).tolist()
                elif kind == "loguniform":
                    vals = np.exp(rng.uniform(np.log(arg[0]), np.log(arg[1]), n)).tolist()
                elif kind == "integers":
                    vals = rng.integers(int(arg[0]), int(arg[1]), n, endpoint=True).tolist()
                else:
                    vals = [arg[int(i)] for i in rng.integers(0, len(arg), n)]
                for r, v in zip(sample_rows, vals):
                    r[path] = v
        rows = []
        for (ckey, group, label, cset), g, smp in itertools.product(case_rows, grid_rows,
                                                                     sample_rows):
            params = {**cset, **g, **smp}
            i = len(rows)
            key = ckey if ckey is not None and len(grid_rows) == 1 and len(sample_rows) == 1 \
                else (f"{ckey}-{i:05d}" if ckey is not None else f"row{i:05d}")
            rows.append(Row(i, key, params, group, label or key))
        return rows, swept

    def check_models(self, base, rows):
        """Build every distinct model variant once (the model builder checks the values)."""
        seen = set()
        for r in rows:
            model_ov, _, _ = split_settings({**base, **r.params})
            k = canonical(model_ov)
            if k in seen or not model_ov:
                continue
            seen.add(k)
            try:
                build(apply_overrides(self.model_data, model_ov, self.model_path),
                      self.model_path)
            except (ModelError, TrajectoryError) as exc:
                self.fail(f"row {r.key!r}", str(exc))

    def baseline(self, given, base, swept):
        self.mapping(given, "baseline")
        out = {}
        for path in swept:
            if path in given:
                out[path] = given[path]
            elif path in base:
                out[path] = base[path]
            elif path in JOB_SETTINGS[self.job]:
                out[path] = JOB_SETTINGS[self.job][path][0]
            else:
                out[path] = model_value(self.model_data, path)
        return out


def model_value(data, path):
    """The value at ``path`` in parsed model/task data, or None where it is not given."""
    node = data
    for key in parse_path(path):
        if isinstance(key, int):
            node = node[key] if isinstance(node, list) and key < len(node) else None
        elif isinstance(node, list):
            node = next((e for e in node if isinstance(e, dict) and e.get("name") == key), None)
        elif isinstance(node, dict):
            node = node.get(key)
        else:
            node = None
        if node is None:
            return None
    return node
