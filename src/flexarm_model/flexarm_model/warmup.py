"""Load (at the first start: compile) the numba kernels before a node or a run needs them.

:func:`load_kernels` runs a short compiled run of a small built-in model through one
*path* of the kernels, under :func:`flexarm_model.numba_cache.compile_lock`, so that every
kernel of that path is compiled (first start on this machine) or loaded from the shared
cache (every later start, any venv or install space). Two processes that start together
compile once: the second waits for the first and then loads its cache.

The paths (:data:`PATHS`) are compiled lazily, each at its first use on the machine, not
all at every first start: a cold compile costs LLVM time for every kernel's whole callee
tree, and a node never runs the error-controlled RADAU5 (which is about half of all the
kernels' compile).

- ``'node'`` (the default; what every node loads first): the fixed-step TR-BDF2 stages of
  the compiled plant (:meth:`flexarm_model.dynamics.Dynamics.step`), with KIN, eq. 13 and
  the drive profiles inside them.
- ``'radau'``: the compiled RADAU5 (:func:`flexarm_model.simulation.simulate`; what
  ``flexarm simulate`` and the sweep's simulate job run; they warm it up on their own
  model under the same lock, :func:`flexarm_model.response.simulate_model`).
- ``'banded'``: the banded path of large models (:mod:`flexarm_model.sparse`): its
  TR-BDF2 step and RADAU5 with the positions norm, on a finely meshed cantilever.
- ``'all'``: all three.
"""
import numpy as np

#: the small model whose run loads a path (a flexible beam on a prescribed hinge)
MODEL = "spin_up_beam"

#: path -> the paths it consists of
PATHS = {"node": ("node",), "radau": ("radau",), "banded": ("banded",),
         "all": ("node", "radau", "banded")}

#: the model of the ``'banded'`` path and its element count (the banded structure is chosen
#: from 20 coordinates on)
BANDED_MODEL, BANDED_ELEMENTS = "cantilever_release", 12

#: path -> the kernel (``module.function-`` prefix of its cache index file) whose presence
#: in the shared cache shows that the path is compiled (:func:`flexarm_model.numba_cache.
#: is_compiled`)
MARKERS = {"node": "trbdf2.plant_trbdf2-", "radau": "radau5.radau5_plant-",
           "banded": "radau5.radau5_banded-"}


def load_kernels(stream=None, path="node"):
    """Compile or load the kernels of ``path`` (:data:`PATHS`) once in this process.

    Idempotent and cheap when loaded. ``stream`` (default stderr) gets the compile lock's
    messages (:func:`flexarm_model.numba_cache.compile_lock`).
    """
    if path not in PATHS:
        raise ValueError(f"load_kernels: path expected one of {', '.join(PATHS)}, got {path!r}")
    todo = [p for p in PATHS[path] if p not in _loaded]
    if not todo:
        return
    from .numba_cache import compile_lock
    from .dynamics import Dynamics
    from .models import load_model
    from .simulation import simulate
    for p in todo:
        with compile_lock(stream, kernels=MARKERS[p]):
            if p == "banded":
                mech = load_model(BANDED_MODEL,
                                  overrides={"elements.beam.elements": BANDED_ELEMENTS})
                dyn = Dynamics(mech)
                if dyn.banded is None:
                    raise RuntimeError(f"load_kernels: {BANDED_MODEL} with "
                                       f"{BANDED_ELEMENTS} elements is not on the banded path")
                s0 = np.zeros(2 * mech.n_q)
                dyn.step(s0, None, 1e-4, t=0.0)
                simulate(dyn, 1e-4, s0, rtol=1e-6, error_norm="positions")
            else:
                mech = load_model(MODEL)
                dyn = Dynamics(mech, prescribed={n: d.profile for n, d in mech.drives.items()})
                s0 = np.zeros(2 * mech.n_q)
                dyn.fix_prescribed(0.0, s0)
                if p == "node":
                    dyn.step(s0, None, 1e-4, t=0.0)
                else:
                    simulate(dyn, 1e-4, s0, rtol=1e-6)
        _loaded.add(p)


_loaded = set()
