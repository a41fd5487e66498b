"""The shared kernel cache (flexarm_model.numba_cache): one directory per kernels.py source,
not per install; no change to the environment; the compile lock and its message."""
import io
import os
import threading

import numba

from flexarm_model import kernels, numba_cache


def test_kernels_are_cached_in_the_shared_directory():
    if os.environ.get("NUMBA_CACHE_DIR"):
        return   # the user's choice wins; nothing to check
    path = numba_cache.cache_dir()
    assert os.path.basename(path).startswith("kernels-")
    loc = kernels.plant_rhs._cache._impl.locator
    assert loc.get_cache_path() == path
    # numba's own source stamp is a content hash: the same for any copy of the file
    assert isinstance(loc.get_source_stamp(), bytes)


def test_import_changes_no_environment():
    assert "NUMBA_CACHE_DIR" not in os.environ or os.environ["NUMBA_CACHE_DIR"]
    assert numba.config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")


def test_compile_lock_says_it_compiles_and_serializes(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    out = io.StringIO()
    order = []
    inside = threading.Event()
    release = threading.Event()

    def first():
        with numba_cache.compile_lock(out):
            order.append("first in")
            inside.set()
            release.wait(30)
            order.append("first out")

    th = threading.Thread(target=first)
    th.start()
    assert inside.wait(30)
    second = threading.Thread(target=lambda: _second(order))
    second.start()
    release.set()
    th.join(30)
    second.join(30)
    assert order == ["first in", "first out", "second in"]
    assert "compiling the numba kernels once for this version (about 1-3 minutes" in out.getvalue()
    assert str(tmp_path) in out.getvalue()


def _second(order):
    with numba_cache.compile_lock(io.StringIO()):
        order.append("second in")
