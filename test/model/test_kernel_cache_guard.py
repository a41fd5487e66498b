"""The cache guard of the compiled subpackage (flexarm_model.numba_cache): the shared cache
directory is keyed on all of flexarm_model/kernels/*.py, so an edit in a callee's module
recompiles its callers in other modules (numba alone checks only a function's own file and
would serve the caller's stale compiled copy of the callee), and a new module in the
subpackage is served without any change to the guard.

Real compiles in fresh processes on a copy of the package and an empty cache."""
import json
import os
import shutil
import subprocess
import sys

import pytest

import flexarm_model

# evaluate_values (kernels/assembly.py) of one planar truss from (0, 0) to (3, 4), reference
# length 1: the value comes from truss2_values in kernels/element_kernels.py (generated)
_PROBE = """
import json
import numpy as np
from flexarm_model import kernels, numba_cache
assert kernels.__file__.startswith({root!r}), kernels.__file__
types = np.array([kernels.TRUSS])
cols = np.zeros((1, 14), dtype=np.int64)
cols[0, :4] = [0, 1, 2, 3]
par = np.zeros((1, 4))
par[0, 0] = 1.0
out = np.empty(1)
kernels.evaluate_values(np.array([0.0, 0.0, 3.0, 4.0]), 2, types, cols, np.array([4]),
                        np.array([0]), np.array([1]), par, np.zeros((1, 6, 3, 4, 4)), out)
st = kernels.evaluate_values.stats
res = {{"value": float(out[0]), "hits": sum(st.cache_hits.values()),
        "misses": sum(st.cache_misses.values()), "dir": numba_cache.cache_dir()}}
if {new_module!r}:
    from flexarm_model.kernels import zz_probe
    res["probe"] = float(zz_probe.twice(2.0))
    res["probe_dir"] = zz_probe.twice._cache._impl.locator.get_cache_path()
    res["probe_misses"] = sum(zz_probe.twice.stats.cache_misses.values())
print(json.dumps(res))
"""

_NEW_MODULE = '''"""A probe module added to the subpackage."""
from numba import njit

from .codes import _opts


@njit(**_opts)
def twice(v):
    return 2.0 * v
'''


def _run(root, cache, new_module=False):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env.update(XDG_CACHE_HOME=str(cache), PYTHONPATH=str(root))
    p = subprocess.run([sys.executable, "-c", _PROBE.format(root=str(root), new_module=new_module)],
                       env=env, capture_output=True, text=True, timeout=850)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_an_edit_in_a_callee_module_recompiles_its_callers(tmp_path):
    src = os.path.dirname(flexarm_model.__file__)
    root = tmp_path / "pkg"
    shutil.copytree(src, root / "flexarm_model",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    cache = tmp_path / "cache"

    first = _run(root, cache)
    assert first["value"] == pytest.approx(4.0)          # |(3, 4)| - 1
    assert first["misses"] == 1 and first["hits"] == 0   # compiled on the empty cache
    again = _run(root, cache)
    assert again["value"] == pytest.approx(4.0)
    assert again["misses"] == 0 and again["hits"] == 1   # the cache serves an unchanged source
    assert again["dir"] == first["dir"]

    # edit the callee only (element_kernels.py); the caller (assembly.py) is untouched
    callee = root / "flexarm_model" / "kernels" / "element_kernels.py"
    text = callee.read_text()
    old = ("sq0 = math.sqrt((-xe_0 + xe_2)**2 + (-xe_1 + xe_3)**2)\n"
           "    out[r0 + 0] = -par_0 + sq0\n")
    assert text.count(old) == 1, "the truss value formula moved: update this test's edit"
    callee.write_text(text.replace(old, old.replace("-par_0 + sq0", "-2.0 * par_0 + sq0")))
    edited = _run(root, cache)
    assert edited["dir"] != first["dir"]                 # a new cache directory ...
    assert edited["misses"] == 1 and edited["hits"] == 0  # ... where the caller recompiles
    assert edited["value"] == pytest.approx(3.0)         # with the callee's new formula

    # a module added to the subpackage: served by the guard and part of its key
    (root / "flexarm_model" / "kernels" / "zz_probe.py").write_text(_NEW_MODULE)
    added = _run(root, cache, new_module=True)
    assert added["dir"] not in (first["dir"], edited["dir"])
    assert added["probe"] == 4.0
    assert added["probe_dir"] == added["dir"] and added["probe_misses"] == 1
    assert added["misses"] == 1 and added["value"] == pytest.approx(3.0)
    assert any(f.startswith("zz_probe.twice-") and f.endswith(".nbi")
               for f in os.listdir(added["dir"]))
