"""Load (at the first start: compile) the numba kernels before a node or a run needs them.

:func:`load_kernels` runs a short compiled simulation of a small built-in model under
:func:`flexarm_model.numba_cache.compile_lock`: the error-controlled Radau plant and the
fixed-step TR-BDF2 stages, the kinematics and the inverse dynamics all go through the
kernels, so every kernel a node uses is compiled (first start on this machine) or loaded
from the shared cache (every later start, any venv or install space). Two processes that
start together compile once: the second waits for the first and then loads its cache.
"""
import numpy as np

#: the small model whose run loads every kernel (a flexible beam on a prescribed hinge)
MODEL = "spin_up_beam"


def load_kernels(stream=None):
    """Compile or load every kernel once in this process (idempotent, cheap when loaded)."""
    global _loaded
    if _loaded:
        return
    from .numba_cache import compile_lock
    with compile_lock(stream):
        from .dynamics import Dynamics
        from .models import load_model
        from .simulation import simulate
        mech = load_model(MODEL)
        dyn = Dynamics(mech, prescribed={n: d.profile for n, d in mech.drives.items()})
        s0 = np.zeros(2 * mech.n_q)
        dyn.fix_prescribed(0.0, s0)
        simulate(dyn, 1e-4, s0, rtol=1e-6)
        dyn.step(s0, None, 1e-4, t=0.0)
    _loaded = True


_loaded = False
