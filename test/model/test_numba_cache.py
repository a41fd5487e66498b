"""The shared kernel cache (flexarm_model.numba_cache): one directory per source of the
kernels subpackage, not per install; no change to the environment; the compile lock and its message."""
import contextlib
import io
import os
import shutil
import subprocess
import sys
import threading

import numba
import pytest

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


_LOAD = """
import sys
from numba.core.registry import CPUDispatcher
from flexarm_model import kernels
from flexarm_model.warmup import load_kernels
load_kernels()
d = [f for f in vars(kernels).values() if isinstance(f, CPUDispatcher)]
print("misses", sum(sum(f.stats.cache_misses.values()) for f in d),
      "hits", sum(sum(f.stats.cache_hits.values()) for f in d))
"""


#: a cold compile takes 1-3 min of CPU; on this shared 2-core machine at a load average of
#: 19 one took more than 1100 s of wall time. The bound only catches a hang (a lock never
#: released), so it is far above any compile.
HANG_S = 3600


def _cache_without(tmp_path, prefix):
    """The shared kernel cache of this session copied under ``tmp_path`` (as the cache of
    XDG_CACHE_HOME=tmp_path: the same sources give the same directory name), without the
    files of the kernel ``prefix`` (``module.function-``). pytest_sessionstart has compiled
    every path, so the copy lacks that one kernel. Nothing is copied when this session uses
    a cache of the user's (NUMBA_CACHE_DIR): the children then start from an empty cache."""
    src = numba_cache.cache_dir()
    if src is None:
        return
    dst = os.path.join(tmp_path, "flexarm", "numba", os.path.basename(src))
    os.makedirs(dst)
    for f in os.listdir(src):
        if not f.startswith(prefix) and f not in (".lock", ".users"):
            shutil.copy2(os.path.join(src, f), dst)


@pytest.mark.slow
@pytest.mark.timeout(HANG_S + 300)
def test_two_processes_starting_together_compile_once(tmp_path):
    """Two processes that load the kernels (what every node does first, flexarm_ros.node.
    run_node) start together on a shared cache that lacks the node path's marker, the
    TR-BDF2 stages (plant_trbdf2; the rest is a copy of this session's cache, so that only
    that kernel is compiled, not the whole path from nothing): exactly one compiles (numba
    cache misses, and the "compiling" message), the other waits for its lock and loads the
    cache (hits only). Holds whichever of them starts first or however slow the machine."""
    from flexarm_model.warmup import MARKERS
    _cache_without(tmp_path, MARKERS["node"])
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    assert not numba_cache_is_compiled(env)
    procs = [subprocess.Popen([sys.executable, "-c", _LOAD], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    try:
        outs = [p.communicate(timeout=HANG_S) for p in procs]
    finally:                 # a hang must not leave a compiling process behind
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert [p.returncode for p in procs] == [0, 0], outs
    counts = sorted((int(o.split()[1]), int(o.split()[3])) for o, _ in outs)
    assert counts[0][0] == 0 and counts[0][1] > 0, outs     # one only loaded
    assert counts[1][0] > 0, outs                           # the other compiled
    said = [e.count("flexarm: compiling the numba kernels") for _, e in outs]
    assert sorted(said) == [0, 1], outs
    assert numba_cache_is_compiled(env)


def numba_cache_is_compiled(env):
    code = "from flexarm_model import numba_cache; print(numba_cache.is_compiled())"
    return subprocess.run([sys.executable, "-c", code], env=env, text=True,
                          capture_output=True, timeout=120).stdout.strip() == "True"


def test_compile_lock_says_it_compiles_only_for_a_path_not_in_the_cache(tmp_path, monkeypatch):
    """The kernels compile lazily, one path at its first use (flexarm_model.warmup): the
    lock says "compiling" when the kernel marking its path has no cache index yet, and
    nothing for a path already compiled."""
    from flexarm_model.warmup import MARKERS
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    path = numba_cache.cache_dir()
    os.makedirs(path)
    # what numba writes for a compiled radau5_plant: <module>.<function>-<line>.pyXY.nbi
    open(os.path.join(path, MARKERS["radau"] + "311.py311.nbi"), "w").close()
    said = {}
    for name in ("radau", "node"):
        out = io.StringIO()
        with numba_cache.compile_lock(out, kernels=MARKERS[name]):
            pass
        said[name] = out.getvalue()
    assert said["radau"] == ""
    assert "flexarm: compiling the numba kernels" in said["node"]
    assert numba_cache.is_compiled(MARKERS["radau"]) and not numba_cache.is_compiled()


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    """An empty shared cache directory of these sources under a private XDG_CACHE_HOME."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    path = numba_cache.cache_dir()
    os.makedirs(path)
    return path


def _hold_lock(kernels, release):
    """A thread that holds the compile lock for the path marked ``kernels`` (not compiled)
    until ``release`` is set; returned once it holds it."""
    inside = threading.Event()

    def holder():
        with numba_cache.compile_lock(io.StringIO(), kernels=kernels):
            inside.set()
            release.wait(60)

    th = threading.Thread(target=holder)
    th.start()
    assert inside.wait(30)
    return th


def test_a_waiting_process_says_that_the_other_one_compiles(private_cache):
    """A process whose path is not compiled and finds the lock held says once that another
    process compiles, waits, and then compiles what is still missing itself."""
    from flexarm_model.warmup import MARKERS
    path = private_cache
    release, waiting = threading.Event(), _SignallingStream()
    th = _hold_lock(MARKERS["node"], release)
    second = threading.Thread(target=lambda: _wait_for_lock(waiting))
    second.start()
    assert waiting.written.wait(30)   # it found the lock held and said why it waits
    release.set()
    th.join(30)
    second.join(30)
    said = waiting.getvalue()
    assert said.count("flexarm: waiting for another flexarm process that compiles the numba "
                      "kernels") == 1, said
    # then it holds the lock itself, and compiles what is still missing
    assert "flexarm: compiling" in said
    assert str(path) in said


def test_a_start_with_its_path_compiled_does_not_wait_for_another_compile(private_cache):
    """While one process holds the lock compiling the RADAU5 path, a node start whose path
    is in the cache loads it at once and says nothing (its stderr is its own)."""
    from flexarm_model.warmup import MARKERS
    open(os.path.join(private_cache, MARKERS["node"] + "35.py311.nbi"), "w").close()
    release = threading.Event()
    th = _hold_lock(MARKERS["radau"], release)
    try:
        out = io.StringIO()
        second = threading.Thread(target=lambda: _wait_for_lock(out))
        second.start()
        second.join(30)
        assert not second.is_alive(), "the node start waited for the RADAU5 compile"
        assert out.getvalue() == ""
        assert th.is_alive()   # the compile still held the lock meanwhile
    finally:
        release.set()
        th.join(30)


class _SignallingStream(io.StringIO):
    """A text stream that sets ``written`` at its first write."""

    def __init__(self):
        super().__init__()
        self.written = threading.Event()

    def write(self, text):
        n = super().write(text)
        self.written.set()
        return n


def _wait_for_lock(stream):
    from flexarm_model.warmup import MARKERS
    with numba_cache.compile_lock(stream, kernels=MARKERS["node"]):
        pass


def test_load_kernels_refuses_an_unknown_path():
    from flexarm_model.warmup import load_kernels
    with pytest.raises(ValueError, match="path expected one of node, radau, banded, all, got 'rk4'"):
        load_kernels(path="rk4")


_NODE_PATH = """
from flexarm_model import kernels
from flexarm_model.warmup import load_kernels
load_kernels()
print(len(kernels.plant_trbdf2.signatures), len(kernels.radau5_plant.signatures))
"""


def test_a_node_start_loads_the_fixed_step_kernels_and_not_radau5():
    """What every node loads first (load_kernels()) is the TR-BDF2 path: RADAU5, which no
    node runs, is neither compiled nor loaded (it is about half of the kernels' cold
    compile). A fresh process on the shared cache (which it fills if cold)."""
    p = subprocess.run([sys.executable, "-c", _NODE_PATH], text=True, capture_output=True,
                       timeout=HANG_S)
    assert p.returncode == 0, p.stderr
    n_trbdf2, n_radau = map(int, p.stdout.split())
    assert n_trbdf2 >= 1 and n_radau == 0, p.stdout


def test_simulate_from_the_static_equilibrium_announces_its_compile(tmp_path, monkeypatch):
    """STATIC's kernels compile before the run's warm-up (about a minute on an empty cache):
    simulate_model holds the compile lock around the static equilibrium too, with its own
    marker, which a STATIC solve does write into the cache."""
    from flexarm_model.models import load_model
    from flexarm_model.response import STATIC_KERNELS, simulate_model
    from flexarm_model.statics import static_equilibrium
    static_equilibrium(load_model("pendulum"))
    assert numba_cache.is_compiled(STATIC_KERNELS)   # the marker is a kernel STATIC writes
    held = []

    @contextlib.contextmanager
    def lock(kernels=None):
        held.append(kernels)
        yield

    simulate_model(load_model("paper_manipulator"), 0.01, compile_lock=lock)
    assert held[0] == STATIC_KERNELS and len(held) == 2
    held.clear()
    simulate_model(load_model("paper_manipulator"), 0.01, from_rigid=True, compile_lock=lock)
    assert len(held) == 1 and held[0] != STATIC_KERNELS
