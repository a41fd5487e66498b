"""Where the compiled kernels are cached: once per machine and source, not per install.

numba keys its cache on the source file's directory (``__pycache__`` beside it, or a
sub-directory of NUMBA_CACHE_DIR named after the path), so every venv and colcon install
space compiled :mod:`flexarm_model.kernels` again (70-115 s). :func:`register` adds a numba
cache locator that serves every module of the ``kernels`` subpackage (every ``*.py`` file
in its directory): their cache directory is
``$XDG_CACHE_HOME/flexarm/numba/kernels-<sha256 of all the subpackage's sources, numba and
Python version>`` (default ``~/.cache``), the same for every copy of the same sources.

numba alone checks a cached function against its *own* source file only, so an edit in a
callee's module would leave its callers in other modules with a stale compiled copy of
it. Keying the directory (and the source stamp numba checks) on all the sources together
means that any edit in the subpackage starts from an empty directory: every caller is
recompiled. A new module needs nothing here: every ``*.py`` file of the subpackage's
directory is hashed and served.

The locator steps aside when the user has chosen a cache (NUMBA_CACHE_DIR or
NUMBA_CACHE_LOCATOR_CLASSES set) or the directory cannot be written; nothing in the
process environment is changed.

:func:`compile_lock` serializes the first compile between processes (two nodes starting
together compile once: the second waits and loads the first's cache) and tells the user on
stderr that the kernels are being compiled and roughly how long it takes.

Every version's kernels take 25-50 MB, in a directory of their own beside the others
(``kernels-<hash>``). So that upgrades do not fill the disk, a compile removes the
directories of other versions unused for :data:`PRUNE_AFTER_S` (:func:`prune`; the last use
is when a process last opened the directory's lock, :func:`last_used`), and ``flexarm cache``
lists them (``--prune`` removes every other version's directory at once). A directory that a
running process uses is never removed: every process that imports the kernels (and every
:func:`compile_lock`) holds a shared lock on its directory's ``.users`` file until it exits
(:func:`_mark_in_use`).
"""
import contextlib
import fcntl
import hashlib
import os
import shutil
import sys
import time

#: the directory of the compiled subpackage (every ``*.py`` file in it is a kernel module)
KERNELS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "kernels")
#: the kernel whose cache index file shows that the kernels a node loads are compiled
#: (module.function-; :data:`flexarm_model.warmup.MARKERS`, the ``'node'`` path)
_MARKER = "trbdf2.plant_trbdf2-"
#: the cache directory of another version (another source hash) that no process has used
#: for this long is removed when this version compiles (:func:`prune`): 30 days
PRUNE_AFTER_S = 30 * 86400.0
#: the name of every version's directory under ``flexarm/numba`` (then the hash)
_PREFIX = "kernels-"
#: cache directory -> the open ``.users`` file whose shared lock this process holds
_in_use = {}


def sources(directory=KERNELS_DIR):
    """The kernel modules: every ``*.py`` file of ``directory``, sorted by name."""
    return sorted(os.path.join(directory, f) for f in os.listdir(directory)
                  if f.endswith(".py"))


def source_hash(directory=KERNELS_DIR):
    """sha256 over the names and contents of all kernel modules (bytes)."""
    h = hashlib.sha256()
    for path in sources(directory):
        with open(path, "rb") as fh:
            data = fh.read()
        h.update(os.path.basename(path).encode() + b"\0" + str(len(data)).encode() + b"\0")
        h.update(data)
    return h.digest()


def cache_dir():
    """The shared cache directory of these kernel sources (None if the user chose a cache)."""
    import numba
    if os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        return None
    h = hashlib.sha256(source_hash())
    h.update(f"numba {numba.__version__} python {sys.version_info[:2]}".encode())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "flexarm", "numba", f"kernels-{h.hexdigest()[:16]}")


def register():
    """Put the flexarm locator first in numba's locator list (idempotent), and mark the
    directory used by this process (:func:`_mark_in_use`)."""
    from numba.core import caching
    impl = caching.CacheImpl
    if any(getattr(c, "_flexarm", False) for c in impl._locator_classes):
        return
    path = cache_dir()
    if path is None:
        return
    try:
        _mark_in_use(path)
    except OSError:   # a directory that cannot be written: numba caches nothing there either
        pass
    stamp = source_hash()

    class FlexarmKernelsLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """numba locator: a module of flexarm's kernels subpackage -> the shared cache
        directory of all the subpackage's sources."""

        _flexarm = True

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        def get_cache_path(self):
            return path

        def get_source_stamp(self):
            # all the sources, not only this function's file: a callee's edit shows
            return stamp

        @classmethod
        def from_function(cls, py_func, py_file):
            if os.path.dirname(os.path.abspath(py_file)) != KERNELS_DIR:
                return None
            return super().from_function(py_func, py_file)

    impl._locator_classes.insert(0, FlexarmKernelsLocator)


def is_compiled(kernels=None):
    """True when the shared cache holds the kernel ``kernels`` (the ``module.function-``
    prefix of its cache index file; default the TR-BDF2 stages every node loads): no compile
    ahead for the path it marks (:data:`flexarm_model.warmup.MARKERS`)."""
    marker = _MARKER if kernels is None else kernels
    path = cache_dir()
    if path is None or not os.path.isdir(path):
        return path is None
    return any(f.startswith(marker) and f.endswith(".nbi") for f in os.listdir(path))


def last_used(path):
    """When a process last used the cache directory ``path`` (s since the epoch): the time
    its lock file was last opened (:func:`compile_lock` opens it at every load of a path),
    else the directory's own modification time."""
    lock = os.path.join(path, ".lock")
    return os.path.getmtime(lock) if os.path.exists(lock) else os.path.getmtime(path)


def size_bytes(path):
    """The bytes of the files under ``path``."""
    total = 0
    for root, _dirs, files in os.walk(path):
        for f in files:
            try:
                total += os.lstat(os.path.join(root, f)).st_size
            except OSError:
                pass
    return total


def other_caches(path=None):
    """The cache directories of other versions beside ``path`` (default :func:`cache_dir`),
    sorted by name: a list of ``(directory, bytes, last_used)``. Empty when the user chose
    a cache."""
    path = cache_dir() if path is None else path
    if path is None:
        return []
    base = os.path.dirname(path)
    if not os.path.isdir(base):
        return []
    out = []
    for name in sorted(os.listdir(base)):
        d = os.path.join(base, name)
        if name.startswith(_PREFIX) and d != path and os.path.isdir(d):
            try:
                out.append((d, size_bytes(d), last_used(d)))
            except OSError:    # removed meanwhile by another process
                pass
    return out


def prune(older_than_s=PRUNE_AFTER_S, path=None, now=None):
    """Remove the cache directories of other versions (:func:`other_caches`) unused for
    ``older_than_s`` seconds (0: all of them). A directory that a running process uses
    (a shared lock on its ``.users``, :func:`_mark_in_use`) or compiles into (its
    ``.lock``) is kept.

    Returns
    -------
    removed : list of (directory, bytes)
    kept_in_use : list of directory
        old enough, but locked by a running process
    """
    now = time.time() if now is None else now
    removed, in_use = [], []
    for d, nbytes, used in other_caches(path):
        if now - used < older_than_s:
            continue
        fds = []
        try:
            for name in (".users", ".lock"):
                # no O_TRUNC: the lock's time (the last use) stays
                fds.append(os.open(os.path.join(d, name), os.O_RDWR | os.O_CREAT))
                fcntl.flock(fds[-1], fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            in_use.append(d)
        except OSError:
            pass
        else:
            shutil.rmtree(d, ignore_errors=True)
            if not os.path.exists(d):
                removed.append((d, nbytes))
        finally:
            for fd in fds:
                os.close(fd)
    return removed, in_use


def _mark_in_use(path):
    """Hold a shared lock on ``path``'s ``.users`` file until this process exits (once per
    directory): :func:`prune` in another version's process then keeps the directory, also
    for the kernels this process loads later. If such a prune removed the directory while
    this waited for the lock, the directory is made again and the lock taken on the new
    file."""
    if path in _in_use:
        return
    users = os.path.join(path, ".users")
    for _ in range(3):
        os.makedirs(path, exist_ok=True)
        fh = open(users, "a")
        fcntl.flock(fh, fcntl.LOCK_SH)   # waits only while a prune holds it
        try:
            same = os.stat(users).st_ino == os.fstat(fh.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            _in_use[path] = fh
            return
        fh.close()


def _mb(nbytes):
    return f"{nbytes / 1e6:.0f} MB"


@contextlib.contextmanager
def compile_lock(stream=None, kernels=None):
    """Hold an exclusive lock on the shared cache while the kernels are first compiled.

    When the kernels of the path (``kernels``, the marker of :func:`is_compiled`) are in the
    cache, nothing is locked: the process loads them, whoever compiles another path
    meanwhile. Otherwise a second process waits here (and says so on ``stream``, stderr:
    only a compile holds the lock) and then loads the kernels the first compiled. The holder of the lock says
    that it compiles, and about how long: of processes starting together, only one says
    it. The paths are compiled lazily (:mod:`flexarm_model.warmup`), each under this lock
    at its first use.
    """
    stream = sys.stderr if stream is None else stream
    path = cache_dir()
    if path is None:
        yield
        return
    try:
        os.makedirs(path, exist_ok=True)
        _mark_in_use(path)
        fh = open(os.path.join(path, ".lock"), "w")
    except OSError:
        yield
        return
    with fh:   # opened for writing: its time is this use (:func:`last_used`)
        if is_compiled(kernels):
            # loading only: no lock, so that a start never waits for another process's
            # compile of another path, nor says so between a command's own messages
            yield
            return
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"flexarm: waiting for another flexarm process that compiles the numba "
                  f"kernels (cached in {path})", file=stream, flush=True)
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            if not is_compiled(kernels):
                print(f"flexarm: compiling the numba kernels once for this version (about 1-3 "
                      f"minutes; cached in {path}; another flexarm process starting now waits "
                      f"for it)", file=stream, flush=True)
                _prune_old(path, stream)
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _prune_old(path, stream):
    """At a compile: remove other versions' caches unused for :data:`PRUNE_AFTER_S` and say
    so in one line. A failure here never stops the compile."""
    try:
        removed, _ = prune(PRUNE_AFTER_S, path)
    except OSError as exc:
        print(f"flexarm: could not remove old kernel caches beside {path}: {exc}",
              file=stream, flush=True)
        return
    if removed:
        print(f"flexarm: removed the kernel caches of {len(removed)} other flexarm "
              f"version(s) unused for {PRUNE_AFTER_S / 86400:.0f} days "
              f"({_mb(sum(b for _, b in removed))}; `flexarm cache` lists the rest)",
              file=stream, flush=True)
