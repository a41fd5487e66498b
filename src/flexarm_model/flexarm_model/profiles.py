"""Drive profiles: time functions for the actuators, as prescribed motion or as force.

A :class:`Profile` is a kind and its parameters (docs/model-files.md, Drives):

==============  =====================================================  ==================
kind            parameters (defaults)                                  motion
==============  =====================================================  ==================
constant        value                                                  e = value
ramp            to, duration, from (0), t0 (0)                         linear
cycloidal       to, duration, from (0), t0 (0)                         s - sin(2 pi s)/2pi
spin_up         omega, ts, from (0), t0 (0)                            Kane et al. 1987
trapezoidal     to, duration, t_acc, from (0), t0 (0)                  trapezoidal rate
table           file (CSV of t, value; >= 3 rows, times increasing)    C2 spline
plan            (none: the task's own plan of this actuator)           planner samples
==============  =====================================================  ==================

Every profile is evaluated by one compiled function, :func:`flexarm_model.kernels.
profile_eval` (kind code, parameter row, shared knot table): calling a Profile from Python
and the compiled integrators' stages give the same numbers. A profile is callable,
``p(t) -> (value, rate, acceleration)``, so it is a valid prescribed input of
:class:`flexarm_model.dynamics.Dynamics`.

Parameters are checked here and every problem is a one-line
:class:`~flexarm_model.errors.ModelError` naming where it came from (file and entry, or the
command-line option), the field, what was expected and what was given.
"""
import csv
import math
import os

import numpy as np

from . import kernels
from .errors import ModelError

#: kind -> (code, required parameters, optional parameters with defaults)
KINDS = {
    "constant": (kernels.PROFILE_CONST, ("value",), {}),
    "ramp": (kernels.PROFILE_RAMP, ("to", "duration"), {"from": 0.0, "t0": 0.0}),
    "cycloidal": (kernels.PROFILE_CYCLOIDAL, ("to", "duration"), {"from": 0.0, "t0": 0.0}),
    "spin_up": (kernels.PROFILE_SPIN_UP, ("omega", "ts"), {"from": 0.0, "t0": 0.0}),
    "trapezoidal": (kernels.PROFILE_TRAPEZOIDAL, ("to", "duration", "t_acc"),
                    {"from": 0.0, "t0": 0.0}),
    "table": (kernels.PROFILE_TABLE, ("file",), {}),
    "plan": (kernels.PROFILE_TABLE, (), {}),
}
#: parameter order of each kind's row (kernels.profile_eval)
_ROW = {
    "constant": ("value",),
    "ramp": ("from", "to", "t0", "duration"),
    "cycloidal": ("from", "to", "t0", "duration"),
    "spin_up": ("omega", "ts", "from", "t0"),
    "trapezoidal": ("from", "to", "t0", "duration", "t_acc"),
}
_POSITIVE = ("duration", "ts", "t_acc")
MODES = ("motion", "force")


class Profile:
    """One drive profile: a kind code, a parameter row and its knots (tables only).

    Build with :func:`make_profile` (checked parameters). Calling it gives
    ``(value, rate, acceleration)`` at a time t (s) (m or rad for a motion, N or N m for
    a force, and their first two time derivatives).

    Attributes
    ----------
    kind : str
    params : dict
        The parameters as given (and defaults).
    code : int
        kernels.PROFILE_* code.
    par : ndarray (kernels.PROFILE_NPAR,)
    knots : ndarray (k, 4)
        (t, value, rate, acceleration) rows; empty for the closed-form kinds.
    """

    __slots__ = ("kind", "params", "code", "par", "knots")

    def __init__(self, kind, params, code, par, knots):
        self.kind, self.params, self.code, self.par, self.knots = kind, params, code, par, knots

    def __call__(self, t):
        e, ed, edd = kernels.profile_eval(self.code, self.par, self.knots, float(t))
        return float(e), float(ed), float(edd)

    def sample(self, t):
        """Arrays (value, rate, acceleration) at the times t (s)."""
        t = np.asarray(t, float).ravel()
        out = np.array([self(tk) for tk in t]).reshape(-1, 3)
        return out[:, 0], out[:, 1], out[:, 2]

    def __repr__(self):
        shown = {k: v for k, v in self.params.items() if not isinstance(v, np.ndarray)}
        return f"Profile({self.kind!r}, {shown})"


def constant(value):
    """The constant profile (a locked actuator, or a held force)."""
    return make_profile("constant", {"value": float(value)})


def make_profile(kind, params, where="profile", base_dir=None, plan_samples=None):
    """Check ``params`` for ``kind`` and build the :class:`Profile`.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    params : dict
        Parameter name -> value (numbers; ``file`` a path for 'table').
    where : str
        Prefix of error messages: the file and entry, or the command-line option.
    base_dir : str, optional
        Directory that a relative table ``file`` is relative to (the model file's).
    plan_samples : callable, optional
        For kind 'plan': returns (t, e, e_dot, e_dd) samples of this actuator.

    Raises
    ------
    ModelError
        Unknown kind, unknown, missing or non-finite parameter, a bad table.
    """
    if kind not in KINDS:
        raise ModelError(f"{where}: unknown profile kind {kind!r}; expected one of "
                         f"{', '.join(KINDS)}")
    code, required, optional = KINDS[kind]
    valid = required + tuple(optional)
    for k in params:
        if k not in valid:
            raise ModelError(f"{where}: unknown parameter {k!r} of a {kind} profile; expected "
                             f"{', '.join(valid) or 'no parameters'}")
    for k in required:
        if k not in params or params[k] is None:
            raise ModelError(f"{where}: field {k!r}: missing parameter of a {kind} profile "
                             f"(expected {', '.join(required)})")
    p = dict(optional)
    p.update(params)
    if kind == "table":
        knots = table_knots(p["file"], f"{where}: field 'file'", base_dir)
        return _table(kind, p, knots)
    if kind == "plan":
        if plan_samples is None:
            raise ModelError(f"{where}: a plan profile needs the model's task (the 'task:' "
                             f"section), got none")
        t, e, ed, edd = plan_samples()
        knots = np.ascontiguousarray(np.column_stack((t, e, ed, edd)), dtype=float)
        return _table(kind, p, knots)
    for k in valid:
        p[k] = _number(p[k], f"{where}: field {k!r}", positive=k in _POSITIVE)
    if kind == "trapezoidal" and p["t_acc"] > 0.5 * p["duration"] * (1 + 1e-12):
        raise ModelError(f"{where}: field 't_acc': expected at most duration/2 = "
                         f"{0.5 * p['duration']:g} s, got {p['t_acc']:g} s")
    par = np.zeros(kernels.PROFILE_NPAR)
    for i, k in enumerate(_ROW[kind]):
        par[i] = p[k]
    if kind == "trapezoidal":
        par[4] = min(p["t_acc"], 0.5 * p["duration"])
    return Profile(kind, p, code, par, np.zeros((0, 4)))


def _table(kind, p, knots):
    par = np.zeros(kernels.PROFILE_NPAR)
    par[1] = knots.shape[0]
    return Profile(kind, p, kernels.PROFILE_TABLE, par, knots)


def _number(v, where, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        if isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                raise ModelError(f"{where}: expected a number, got {v!r}") from None
        else:
            raise ModelError(f"{where}: expected a number, got {type(v).__name__} {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ModelError(f"{where}: expected a finite number, got {v}")
    if positive and not v > 0:
        raise ModelError(f"{where}: expected a positive number, got {v:g}")
    return v


def table_knots(path, where, base_dir=None):
    """Knots (t, value, rate, acceleration) of a CSV table of (t, value) rows.

    The rates and accelerations at the rows are those of the not-a-knot cubic spline
    through the rows, so the quintic Hermite segments of :func:`kernels.profile_eval`
    reproduce the spline (value, rate and acceleration continuous). A first row that is
    not numeric is a header and skipped.

    Raises
    ------
    ModelError
        File missing, a row without two numbers, NaN or infinite values, times that do
        not increase, fewer than 3 rows.
    """
    from scipy.interpolate import CubicSpline
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise ModelError(f"{where}: expected a CSV file name, got {path!r}")
    full = os.fspath(path)
    if base_dir and not os.path.isabs(full):
        full = os.path.join(base_dir, full)
    try:
        with open(full, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise ModelError(f"{where}: cannot read {full!r}: {exc.strerror}") from None
    data = []
    for i, r in enumerate(rows):
        if len(r) < 2:
            raise ModelError(f"{where}: {full}: row {i + 1}: expected two columns (t, value), "
                             f"got {len(r)}")
        try:
            data.append((float(r[0]), float(r[1])))
        except ValueError:
            if i == 0:
                continue   # header
            raise ModelError(f"{where}: {full}: row {i + 1}: expected numbers (t, value), "
                             f"got {r[:2]}") from None
    arr = np.array(data, dtype=float).reshape(-1, 2)
    if arr.shape[0] < 3:
        raise ModelError(f"{where}: {full}: expected at least 3 rows (t, value), got "
                         f"{arr.shape[0]}")
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        raise ModelError(f"{where}: {full}: data row {bad[0] + 1}: expected finite numbers, "
                         f"got {arr[bad[0]].tolist()}")
    dt = np.diff(arr[:, 0])
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise ModelError(f"{where}: {full}: data row {k + 2}: expected times that increase, "
                         f"got t = {arr[k + 1, 0]:g} s after t = {arr[k, 0]:g} s")
    sp = CubicSpline(arr[:, 0], arr[:, 1])
    return np.ascontiguousarray(np.column_stack(
        (arr[:, 0], arr[:, 1], sp(arr[:, 0], 1), sp(arr[:, 0], 2))))


# ---------------------------------------------------------------------- drives
class Drive:
    """A profile on one actuator: ``mode`` 'motion' (prescribed e) or 'force' (u added)."""

    __slots__ = ("actuator", "mode", "profile")

    def __init__(self, actuator, mode, profile):
        self.actuator, self.mode, self.profile = actuator, mode, profile

    def __repr__(self):
        return f"Drive({self.actuator!r}, {self.mode}, {self.profile!r})"


def resolve_actuator(mech, key, where):
    """The actuator (input) name for ``key``: an actuator name, or an element with one input."""
    if key in mech.input_names:
        return key
    names = [mech.def_name[k] for k in mech.idx_m
             if _element_of(mech, k) == key]
    if len(names) == 1:
        return names[0]
    if any(key == el.name for el in mech.elements):
        raise ModelError(f"{where}: expected an actuator (a deformation with role input), got "
                         f"{key!r}, an element with {len(names)} actuators; actuators: "
                         f"{', '.join(mech.input_names) or 'none'}")
    raise ModelError(f"{where}: expected an actuator (a deformation with role input), got "
                     f"{key!r}; actuators: {', '.join(mech.input_names) or 'none'}")


def _element_of(mech, k):
    for n, sl in enumerate(mech.def_slices):
        if sl.start <= k < sl.stop:
            return mech.elements[n].name
    return None


def plan_sampler(mech, actuator, plan_task, where="plan profile"):
    """Callable returning the task plan's samples (t, e, e_dot, e_dd) of one actuator.

    ``plan_task(mech)`` is the planner (:func:`flexarm_model.invdyn.plan_task`, passed in:
    this module sits below the dynamics and must not import it).
    """
    def samples():
        plan = _plan_cache(mech, plan_task, where)
        i = mech.input_names.index(actuator)
        return plan.t, plan.e[:, i], plan.e_dot[:, i], plan.e_dd[:, i]
    return samples


def _plan_cache(mech, plan_task, where):
    plan = mech.__dict__.get("_drive_plan")
    if plan is None:
        from .errors import TrajectoryError
        try:
            plan = plan_task(mech)
        except TrajectoryError as exc:
            raise ModelError(f"{where}: the task's plan failed: {exc}") from None
        mech.__dict__["_drive_plan"] = plan
    return plan


def parse_drives(mech, spec, where, base_dir=None, plan_task=None):
    """Drives from a model file's ``drives:`` mapping (actuator -> {motion|force: kind, ...}).

    Returns
    -------
    dict
        Actuator name -> :class:`Drive`.
    """
    if not isinstance(spec, dict):
        raise ModelError(f"{where}: field 'drives': expected a mapping actuator -> profile, got "
                         f"{type(spec).__name__}")
    out = {}
    for key, val in spec.items():
        ent = f"{where}: drives {key!r}"
        name = resolve_actuator(mech, key, ent)
        if name in out:
            raise ModelError(f"{ent}: actuator {name!r} has two drives")
        if not isinstance(val, dict):
            raise ModelError(f"{ent}: expected a mapping {{motion: KIND, ...}} or "
                             f"{{force: KIND, ...}}, got {val!r}")
        modes = [m for m in MODES if m in val]
        if len(modes) != 1:
            raise ModelError(f"{ent}: expected exactly one of 'motion' or 'force' (the profile "
                             f"kind), got {', '.join(modes) or 'neither'}")
        mode = modes[0]
        kind = val[mode]
        params = {k: v for k, v in val.items() if k != mode}
        prof = make_profile(kind, params, ent, base_dir=base_dir,
                            plan_samples=plan_sampler(mech, name, plan_task, ent)
                            if plan_task else None)
        out[name] = Drive(name, mode, prof)
    return out


def parse_cli_drive(mech, text, option="--drive", mode="motion", plan_task=None):
    """A drive from ``NAME=KIND[:KEY=VALUE,...]`` (e.g. ``hub=spin_up:omega=6,ts=15``)."""
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise ModelError(f"{option} {text!r}: expected NAME=KIND[:KEY=VALUE,...], e.g. "
                         f"theta=spin_up:omega=6,ts=15")
    kind, _, plist = rest.partition(":")
    where = f"{option} {text!r}"
    actuator = resolve_actuator(mech, name, where)
    params = {}
    for item in filter(None, plist.split(",")):
        k, s, v = item.partition("=")
        if not s or not k:
            raise ModelError(f"{where}: parameter {item!r}: expected KEY=VALUE")
        params[k.strip()] = v.strip() if k.strip() == "file" else _number(
            v, f"{where}: field {k.strip()!r}")
    prof = make_profile(kind, params, where, base_dir=os.getcwd(),
                        plan_samples=plan_sampler(mech, actuator, plan_task, where)
                        if plan_task else None)
    return Drive(actuator, mode, prof)


def profile_table(profiles):
    """Compiled table of a list of profiles: (kinds (n,), par (n, NPAR), knots (k, 4)).

    The knot rows of every table profile are concatenated; each table profile's row
    points at its first knot.
    """
    n = len(profiles)
    kinds = np.zeros(n, dtype=np.int64)
    par = np.zeros((n, kernels.PROFILE_NPAR))
    knots = [np.zeros((0, 4))]
    k0 = 0
    for i, p in enumerate(profiles):
        kinds[i] = p.code
        par[i] = p.par
        if p.code == kernels.PROFILE_TABLE:
            par[i, 0] = k0
            knots.append(p.knots)
            k0 += p.knots.shape[0]
    kn = np.ascontiguousarray(np.concatenate(knots)) if k0 else np.zeros((1, 4))
    return kinds, par, kn
