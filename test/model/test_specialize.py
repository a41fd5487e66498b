"""Each integrator written once (flexarm_model.kernels.codes.specialize): the banded RADAU5
and TR-BDF2 are the dense kernels' own code objects with their hooks bound to the banded
plant's kernels, with cache entries of their own.

That the specializations compute what the separate drivers did is shown by the tests of the
banded path (test_banded_trbdf2: equal to the dense TR-BDF2 to round-off;
test_cantilever_release and test_banded_eom: RADAU5 on the banded plant against the modal
reference and the dense path).
"""
import os

import pytest

from flexarm_model import kernels, numba_cache
from flexarm_model.kernels import banded_radau5, codes, radau5, trbdf2


@pytest.mark.parametrize("special, template", [
    (kernels.radau5_banded, kernels.radau5_plant),
    (kernels._banded_f, kernels._radau_f),
    (kernels._banded_initial_step, kernels._radau_initial_step),
    (kernels.banded_trbdf2, kernels.plant_trbdf2),
    (kernels.banded_newton_stage, kernels.plant_newton),
])
def test_the_banded_integrators_run_the_dense_source(special, template):
    assert special.py_func.__code__ is template.py_func.__code__
    assert special.py_func.__qualname__ != template.py_func.__qualname__


def test_the_hooks_are_the_banded_kernels():
    g = kernels.radau5_banded.py_func.__globals__
    assert g["plant_rhs"] is kernels.banded_plant_rhs
    assert g["_newton_solve"] is kernels.banded_solve
    assert g["_error_norm"] is banded_radau5._positions_error_norm
    assert kernels.radau5_plant.py_func.__globals__["plant_rhs"] is kernels.plant_rhs
    g = kernels.banded_trbdf2.py_func.__globals__
    assert g["plant_newton"] is kernels.banded_newton_stage
    assert g["_apply"] is kernels.banded_apply
    assert g["Plant"] is kernels.BandedPlant
    assert kernels.plant_trbdf2.py_func.__globals__["_apply"] is trbdf2._apply
    # the template's module is untouched
    assert radau5.plant_rhs is kernels.plant_rhs and trbdf2.Plant is kernels.Plant


def test_a_hook_the_template_does_not_use_is_refused():
    with pytest.raises(ValueError, match=r"does not use the name\(s\) plant_rsh"):
        codes.specialize(kernels.radau5_plant, "typo", plant_rsh=kernels.banded_plant_rhs)


def test_inline_kernels_stay_inline():
    assert kernels.banded_newton_stage.targetoptions.get("inline") == "always"
    assert kernels.radau5_banded.targetoptions.get("inline") != "always"


def test_each_specialization_has_its_own_cache_entries():
    """After the session's warm-up (test/conftest.py compiles every path) the shared cache
    holds index files of the template and of its specialization, apart."""
    path = numba_cache.cache_dir()
    if path is None:
        pytest.skip("the user chose numba's cache (NUMBA_CACHE_DIR)")
    names = os.listdir(path)
    for prefix in ("radau5.radau5_plant-", "radau5.radau5_banded-", "trbdf2.plant_trbdf2-",
                   "trbdf2.banded_trbdf2-"):
        assert any(f.startswith(prefix) and f.endswith(".nbi") for f in names), prefix


def test_the_python_stages_are_the_compiled_steps_source():
    """TRBDF2's stages for a Python right-hand side run plant_trbdf2's own code (and
    plant_newton's) as Python, with fun(t, y) as the right-hand side."""
    from flexarm_model import integrators
    stages = integrators._python_stages()
    assert stages.__code__ is kernels.plant_trbdf2.py_func.__code__
    assert stages.__globals__["plant_newton"].__code__ is kernels.plant_newton.py_func.__code__
    assert stages.__globals__["plant_rhs"] is integrators._python_rhs
    with pytest.raises(ValueError, match="does not use the name"):
        codes.python_twin(kernels.plant_trbdf2, "typo", plant_rsh=integrators._python_rhs)


@pytest.mark.parametrize("where", [0, 3, 5])
def test_newton_verdict_never_hides_a_nan(where):
    """A NaN anywhere in the Newton update is a failed iteration (PLANT_SLOW), also when a
    finite entry follows it (the running maximum once let the next entry replace it)."""
    import numpy as np
    dy = np.full(6, 1e-12)
    dy[where] = np.nan
    code, nrm, _ = kernels.newton_verdict(dy, np.ones(6), 1e-8, 1e-6, 0, np.inf, 1.0)
    assert code == kernels.PLANT_SLOW and np.isnan(nrm)
    code, _, _ = kernels.newton_verdict(np.full(6, 1e-12), np.ones(6), 1e-8, 1e-6, 0, np.inf,
                                        1.0)
    assert code == 0
