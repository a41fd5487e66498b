"""The time response of a model, as ``flexarm simulate`` computes it (also a sweep's job).

:func:`simulate_model` starts from the static equilibrium (or the undeformed
configuration at rest), drives the actuators (locked, force driven, or by the
profiles of :mod:`flexarm_model.profiles`), integrates the reduced equations
of motion (eq. 13) and evaluates every output of the model along the run
(:mod:`flexarm_model.outputs`). The command line (:mod:`flexarm_model.cli.simulate`)
parses its options into this call and prints or saves what it returns; the
``simulate`` job of ``flexarm sweep`` calls it per row, so that a row equals the
command line run with the same settings.
"""
import contextlib
import time

import numpy as np

from .errors import ModelError, require_finite

#: Integration methods: Radau (compiled where the model allows) and scipy's others.
METHODS = ("Radau", "BDF", "LSODA", "RK45", "DOP853", "RK23")
#: Default tolerances (rtol, atol on q in m or rad, W of atol on q_dot = W * atol in 1/s,
#: Newton stop as a fraction of the error tolerance; why: :mod:`flexarm_model.cli.simulate`).
RTOL, ATOL, RATE_SCALE, NEWTON_TOL = 1e-4, 3e-8, 60.0, 0.1
#: Actuators without a profile: locked at their initial value, or force driven.
DRIVE_MODES = ("locked", "force")


class Response:
    """A model's time response (:func:`simulate_model`).

    Attributes
    ----------
    res : SimulationResult
        The integration (:func:`flexarm_model.simulation.simulate`) at the samples.
    specs : dict
        Output name -> :class:`flexarm_model.outputs.OutputSpec`, every output of the model.
    series : dict
        Output name -> array (samples, components).
    deflection : dict
        Point output name -> its distance from the rigid-mechanism point (m), per sample.
    summary : dict
        Plain data: the settings, final values, extrema of every output with their
        times, solver statistics, wall time and real-time factor (``flexarm simulate
        --json`` prints it).
    """

    def __init__(self, res, specs, series, deflection, summary):
        self.res, self.specs, self.series = res, specs, series
        self.deflection, self.summary = deflection, summary


def _named(names, values):
    return {str(n): float(v) for n, v in zip(names, values)}


#: the kernel whose cache file shows that STATIC's kernels (KIN, the element passes and
#: eq. 13's terms; about a minute of compile) are compiled
#: (:func:`flexarm_model.numba_cache.is_compiled`)
STATIC_KERNELS = "eom.eom_terms-"


def _warm_up_kernels(dyn, compiled):
    """The kernel whose cache file shows that the run's path is compiled
    (:func:`flexarm_model.numba_cache.is_compiled`): the compiled RADAU5 of the dense or
    the banded plant, or the right-hand side that scipy's integrators call."""
    if not compiled:
        return "eom.rhs_accelerations-"
    return "radau5.radau5_banded-" if dyn.banded is not None else "radau5.radau5_plant-"


def simulate_model(mech, t_end, *, from_rigid=False, drive_mode="locked", drives=None,
                   e_m=None, method="Radau", use_scipy=False, rtol=RTOL, atol=ATOL,
                   rate_scale=RATE_SCALE, newton_tol=NEWTON_TOL, samples=201, warm_up=True,
                   compile_lock=None, error_norm="state"):
    """Simulate ``mech`` from t = 0 to ``t_end`` and evaluate its outputs.

    Parameters
    ----------
    mech : Mechanism
    t_end : float
        Final time (s), > 0.
    from_rigid : bool
        Start undeformed at rest (eps = 0, q_dot = 0) instead of the static equilibrium.
    drive_mode : {'locked', 'force'}
        Actuators without a profile: locked at their initial value (``Hold``) or force
        driven with the held force (the static holding force; zero ``from_rigid``).
    drives : dict, optional
        Actuator name -> :class:`flexarm_model.profiles.Drive`; default the model file's.
    e_m : array_like, optional
        Initial actuator coordinates (m or rad); default zeros. A
        motion profile sets its own actuator's initial value.
    method : str
        One of :data:`METHODS`; Radau runs compiled where the model allows.
    use_scipy : bool
        scipy's solve_ivp also where the compiled Radau applies.
    rtol, atol, rate_scale, newton_tol : float
        Tolerances (:data:`RTOL`, ...): atol on q, ``atol * rate_scale`` on q_dot.
    error_norm : {'state', 'positions'}
        'positions': the compiled Radau's error measured on the node displacements, atol
        in m, rate_scale unused (:func:`flexarm_model.radau.simulate_compiled`; the banded
        path only: finely meshed links).
    samples : int
        Output samples, evenly spaced, >= 2.
    warm_up : bool
        Integrate the first 1e-6 of the interval first (on a separate workspace), so that
        the reported wall time excludes loading (or compiling) the numba kernels.
    compile_lock : context manager factory, optional
        Held around the warm-up (:func:`flexarm_model.numba_cache.compile_lock`), called
        with ``kernels=``, the kernel that marks the warm-up's path compiled; and, unless
        ``from_rigid``, around the static equilibrium first (its kernels:
        :data:`STATIC_KERNELS`), so that a first compile there is announced too.

    Returns
    -------
    Response

    Raises
    ------
    ModelError
        A bad setting (one line naming it).
    ConvergenceError
        The integration failed.
    """
    from .dynamics import Dynamics, Hold
    from .sparse import AUTO_MIN_NQ
    from .errors import ConvergenceError
    from .outputs import all_outputs, extrema, time_series
    from .simulation import simulate
    from .statics import static_equilibrium
    if method not in METHODS:
        raise ModelError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if drive_mode not in DRIVE_MODES:
        raise ModelError(f"drive: expected one of {', '.join(DRIVE_MODES)}, got {drive_mode!r}")
    for name, v in (("t_end", t_end), ("rtol", rtol), ("atol", atol),
                    ("rate_scale", rate_scale), ("newton_tol", newton_tol)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) \
                or v <= 0:
            raise ModelError(f"{name}: expected a positive finite number, got {v!r}")
    if not newton_tol < 1:
        raise ModelError(f"newton_tol: must be < 1, got {newton_tol:g}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ModelError(f"samples: expected an integer >= 2, got {samples!r}")
    drives = dict(mech.drives if drives is None else drives)
    n_m, n_q = mech.n_m, mech.n_q
    e_m = np.zeros(mech.n_m) if e_m is None else np.array(e_m, dtype=float)
    for name, d in drives.items():
        if d.mode == "motion":
            e_m[mech.input_names.index(name)] = d.profile(0.0)[0]
    if from_rigid:
        q0 = np.zeros(n_q)
        q0[:n_m] = e_m
        u = np.zeros(n_m)
        start = "rigid"
    else:
        lock = (contextlib.nullcontext() if compile_lock is None or not warm_up
                else compile_lock(kernels=STATIC_KERNELS))
        with lock:
            st = static_equilibrium(mech, e_m=e_m)
        q0, u = st.q, st.u
        start = "static equilibrium"
    prescribed = {name: d.profile for name, d in drives.items() if d.mode == "motion"}
    forces = {name: d.profile for name, d in drives.items() if d.mode == "force"}
    if drive_mode == "locked":
        prescribed.update({name: Hold(q0[i]) for i, name in enumerate(mech.input_names)
                           if name not in prescribed and name not in forces})
    if len(prescribed) == n_m:
        u = None
    if n_q - len(prescribed) == 0:
        raise ModelError(f"model {mech.name!r} has no dynamic degrees of freedom with the "
                         f"actuators locked; drive them by force (--drive force)")
    dyn = Dynamics(mech, prescribed=prescribed, forces=forces)
    state0 = np.concatenate((q0, np.zeros(n_q)))
    t_eval = np.linspace(0.0, t_end, int(samples))
    atol_v = np.concatenate((np.full(n_q, atol), np.full(n_q, atol * rate_scale)))
    compiled = method == "Radau" and not use_scipy and dyn.compiled_plant_ok
    opts = dict(u=u, method=method, rtol=rtol, atol=atol_v, compiled=compiled,
                newton_tol=newton_tol if compiled else None)
    if error_norm not in ("state", "positions"):
        raise ModelError(f"error_norm: expected 'state' or 'positions', got {error_norm!r}")
    if error_norm == "positions":
        if not compiled or dyn.banded is None:
            raise ModelError(
                f"error norm 'positions' needs the compiled Radau on the banded path "
                f"(models of {AUTO_MIN_NQ} or more coordinates with narrow bands); "
                f"{mech.name!r} ({n_q} coordinates) runs "
                + ("the dense one" if compiled else "scipy's solve_ivp"))
        opts.update(atol=float(atol), error_norm="positions")
    warmup = 0.0
    if warm_up:
        wall0 = time.perf_counter()
        lock = contextlib.nullcontext() if compile_lock is None else compile_lock(
            kernels=_warm_up_kernels(dyn, compiled))
        with lock:
            simulate(Dynamics(mech, prescribed=prescribed, forces=forces), 1e-6 * t_end,
                     state0, **opts)
        warmup = time.perf_counter() - wall0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    res = simulate(dyn, t_end, state0, t_eval=t_eval, **opts)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    if not res.success:
        raise ConvergenceError(f"integration failed at t = {res.t[-1]:.6g} s: {res.message}")
    require_finite("simulation", q=res.q, q_dot=res.q_dot)
    specs = all_outputs(mech)
    series, defl = time_series(mech, res.q, specs)
    outs = {k: series[k] for k in mech.outputs}
    tip = "tip" if "tip" in outs else (next(iter(outs)) if outs else None)
    summary = {
        "model": mech.name,
        "start": start,
        "drive": drive_mode,
        "drives": {n: {"mode": d.mode, "kind": d.profile.kind,
                       "params": {k: v for k, v in d.profile.params.items()
                                  if not isinstance(v, np.ndarray)}}
                   for n, d in drives.items()},
        "method": method,
        "integrator": res.stats.get("integrator", method),
        "rtol": rtol,
        "atol": atol,
        "atol_rate": None if error_norm == "positions" else atol * rate_scale,
        "error_norm": error_norm,
        "newton_tol": newton_tol if compiled else None,
        "t_final": float(res.t[-1]),
        "q_final": _named(mech.q_names, res.q[-1]),
        "outputs_final": {k: v[-1].tolist() for k, v in outs.items()},
        "tip_final": outs[tip][-1].tolist() if tip else None,
        "max_tip_deflection": float(defl[tip].max()) if tip else None,
        "outputs": {k: {"kind": o.kind, "unit": o.unit, "final": series[k][-1].tolist()}
                    for k, o in specs.items()},
        "extrema": extrema(res.t, series),
        "nfev": int(res.nfev),
        "solver_stats": {k: v for k, v in res.stats.items() if k != "integrator"},
        "warmup_s": warmup,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "real_time_factor": float(res.t[-1]) / wall if wall > 0 else None,
    }
    return Response(res, specs, series, defl, summary)
