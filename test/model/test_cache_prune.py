"""The kernel caches of other flexarm versions: listed by ``flexarm cache``, removed when
unused for 30 days (at a compile) or at once (``flexarm cache --prune``), never while a
process uses or compiles into one.

Every version compiles into a directory of its own (``kernels-<hash>``, 25-50 MB), so
without this an upgrade would leave the old one behind for good.
"""
import fcntl
import io
import json
import os
import time

import pytest

from flexarm_model import numba_cache
from flexarm_model.cli import main

DAY = 86400.0


@pytest.fixture
def caches(tmp_path, monkeypatch):
    """A private cache base (XDG_CACHE_HOME) holding this version's directory and four of
    other versions, 1000 bytes each: 'old' (unused for 40 days), 'recent' (1 day), 'held'
    (40 days, its compile lock held by an open file here, as a compiling process would) and
    'used' (40 days, its ``.users`` shared-locked, as a running process that loaded those
    kernels holds it), and a directory that is not a kernel cache (40 days old)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("NUMBA_CACHE_LOCATOR_CLASSES", raising=False)
    path = numba_cache.cache_dir()
    base = os.path.dirname(path)
    os.makedirs(path)
    now = time.time()
    made = {}
    for name, age in (("old", 40), ("recent", 1), ("held", 40), ("used", 40), ("notes", 40)):
        d = os.path.join(base, name if name == "notes" else f"kernels-{name}")
        os.makedirs(d)
        with open(os.path.join(d, "k.nbc"), "wb") as fh:
            fh.write(b"x" * 1000)
        lock = os.path.join(d, ".lock")
        open(lock, "w").close()
        for f in (lock, d):
            os.utime(f, (now - age * DAY, now - age * DAY))
        made[name] = d
    fh = open(os.path.join(made["held"], ".lock"))
    fcntl.flock(fh, fcntl.LOCK_EX)
    users = open(os.path.join(made["used"], ".users"), "a")
    fcntl.flock(users, fcntl.LOCK_SH)
    yield path, made
    fh.close()
    users.close()


def test_prune_removes_unused_caches_of_other_versions_only(caches):
    path, d = caches
    removed, in_use = numba_cache.prune()
    assert removed == [(d["old"], 1000)]
    assert in_use == [d["held"], d["used"]]
    assert not os.path.exists(d["old"])
    for name in ("recent", "held", "used", "notes"):
        assert os.path.isdir(d[name]), name
    assert os.path.isdir(path)
    # all of them at once: still not this version's, not one in use, not a foreign directory
    removed, in_use = numba_cache.prune(0.0)
    assert removed == [(d["recent"], 1000)] and in_use == [d["held"], d["used"]]
    for name in ("held", "used", "notes"):
        assert os.path.isdir(d[name]), name
    assert os.path.isdir(path)


def test_a_process_that_takes_the_lock_keeps_its_directory_from_other_versions(caches):
    """compile_lock (every node start, every flexarm command) marks its directory used for
    the rest of the process: another version's prune, which sees it as another version's
    directory, keeps it however old it looks."""
    path, d = caches
    with numba_cache.compile_lock(io.StringIO(), kernels="nothing.compiled_yet-"):
        pass
    os.utime(os.path.join(path, ".lock"), (0, 0))   # as if unused since 1970
    other = os.path.join(os.path.dirname(path), "kernels-anotherversion")
    removed, in_use = numba_cache.prune(0.0, path=other)
    assert path in in_use and path not in [r for r, _ in removed]
    assert os.path.isdir(path)


def test_a_compile_removes_old_caches_and_says_so(caches):
    path, d = caches
    out = io.StringIO()
    with numba_cache.compile_lock(out, kernels="nothing.compiled_yet-"):
        pass
    said = out.getvalue()
    assert "compiling the numba kernels" in said
    assert "removed the kernel caches of 1 other flexarm version(s) unused for 30 days" in said
    assert not os.path.exists(d["old"]) and os.path.isdir(d["recent"])


def test_a_load_of_compiled_kernels_removes_nothing(caches):
    """Only a compile (a minute's work anyway) prunes; a start that loads does not."""
    path, d = caches
    open(os.path.join(path, "trbdf2.plant_trbdf2-1.py311.nbi"), "w").close()
    out = io.StringIO()
    with numba_cache.compile_lock(out):
        pass
    assert out.getvalue() == ""
    assert os.path.isdir(d["old"])


def test_flexarm_cache_lists_and_prunes(caches, capsys):
    path, d = caches
    assert main(["cache", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["cache_dir"] == path
    assert info["compiled"] == {"node": False, "radau": False, "banded": False}
    assert [(o["dir"], o["bytes"]) for o in info["others"]] == [
        (d["held"], 1000), (d["old"], 1000), (d["recent"], 1000), (d["used"], 1000)]
    assert main(["cache", "--prune"]) == 0
    text = capsys.readouterr().out
    assert "removed 2 cache(s) of other versions" in text
    for name in ("held", "used"):
        assert f"kept {d[name]}: a running flexarm process uses it" in text
    assert not os.path.exists(d["old"]) and not os.path.exists(d["recent"])
    assert os.path.isdir(path)


def test_flexarm_cache_leaves_a_cache_the_user_chose_alone(caches, monkeypatch, capsys):
    path, d = caches
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(path))
    assert main(["cache", "--prune"]) == 0
    assert "flexarm does not manage it" in capsys.readouterr().out
    assert os.path.isdir(d["old"]) and os.path.isdir(d["recent"])
