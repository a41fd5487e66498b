"""One compile per machine for any model: the structures the compiled kernels are passed have
the same numba types on every built-in model, on the dense and on the banded path.

numba compiles a kernel once per signature, and an array's layout (C, F or A) is part of
it. A field that is C-ordered for one model and Fortran-ordered for another (np.argwhere of
two or more entries is) compiles the whole callee tree of every kernel again at that model's
first run: about a minute on this machine, with the warm-up (flexarm_model.warmup) done.
"""
import numba
import numpy as np
import pytest

from flexarm_model import Dynamics
from flexarm_model.dynamics import CompiledPlant
from flexarm_model.models import builtin_names, load_model

MODELS = builtin_names()


def _not_c_ordered(value, path, out):
    if isinstance(value, np.ndarray):
        if not value.flags.c_contiguous:
            out.append(f"{path} {value.shape} strides {value.strides}")
    elif isinstance(value, tuple):
        for i, v in enumerate(value):
            _not_c_ordered(v, f"{path}[{i}]", out)
    return out


def _kernel_arguments(name, structure):
    """What the TR-BDF2 and RADAU5 kernels of ``structure`` are passed for model ``name``:
    the plant's constants and its KIN workspace."""
    dyn = Dynamics(load_model(name), structure=structure)
    if structure == "dense":
        plant = CompiledPlant(dyn)
        return plant.constants, plant.workspace()
    banded = dyn.banded
    n = dyn.n_q
    banded.accelerations(np.zeros(n), np.zeros(n), np.zeros(dyn.mech.n_m),
                         np.zeros(len(dyn.idx_p)))
    return banded.consts, (banded.x_last, banded.q_last, dyn.kin.e_last, banded.AB,
                           banded.apiv)


@pytest.mark.parametrize("structure", ["dense", "banded"])
def test_every_array_passed_to_the_kernels_is_c_ordered(structure):
    bad = {}
    for name in MODELS:
        found = _not_c_ordered(_kernel_arguments(name, structure), "args", [])
        if found:
            bad[name] = found
    assert not bad, f"{structure}: arrays not in C order (a new kernel signature): {bad}"


@pytest.mark.parametrize("structure", ["dense", "banded"])
def test_every_built_in_model_gives_the_kernels_one_signature(structure):
    types = {}
    for name in MODELS:
        types.setdefault(str(numba.typeof(_kernel_arguments(name, structure))), []).append(name)
    assert len(types) == 1, (f"{structure}: {len(types)} argument types, so as many compiles: "
                             f"{list(types.values())}")


def test_a_dense_model_builds_no_banded_constants(monkeypatch):
    """A model of 20 coordinates or more is asked whether the banded path pays
    (flexarm_model.sparse.use_sparse); when it does not, the banded constants, whose mass
    pattern runs (and on an empty cache compiles) the banded mass_blocks, are never built.
    A long chain on the banded path builds them at its first right-hand side."""
    from flexarm_model import sparse
    built = []
    original = sparse._mass_pattern
    monkeypatch.setattr(sparse, "_mass_pattern",
                        lambda *a, **k: built.append(1) or original(*a, **k))
    M = load_model("spin_up_beam")
    assert M.n_q >= 20
    dyn = Dynamics(M, prescribed={n: d.profile for n, d in M.drives.items()})
    dyn.step(np.zeros(2 * M.n_q), None, 1e-4, t=0.0)
    assert dyn.banded is None and built == []
    M = load_model("cantilever_release", overrides={"elements.beam.elements": 64})
    dyn = Dynamics(M)
    assert dyn.banded is not None and built == []
    dyn.rhs(0.0, np.zeros(2 * M.n_q))
    assert built == [1]
