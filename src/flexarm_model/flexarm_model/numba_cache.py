"""Where the compiled kernels are cached: once per machine and source, not per install.

numba keys its cache on the source file's directory (``__pycache__`` beside it, or a
sub-directory of NUMBA_CACHE_DIR named after the path), so every venv and colcon install
space compiled :mod:`flexarm_model.kernels` again (70-115 s). :func:`register` adds a numba
cache locator that serves only ``kernels.py`` and ``sparse_kernels.py``: its cache directory is
``$XDG_CACHE_HOME/flexarm/numba/kernels-<sha256 of both files, numba and Python version>``
(default ``~/.cache``), the same for every copy of the same source, and numba's own
source stamp (a content hash) keeps it valid across copies. It steps aside when the user
has chosen a cache (NUMBA_CACHE_DIR or NUMBA_CACHE_LOCATOR_CLASSES set) or the directory
cannot be written; nothing in the process environment is changed.

:func:`compile_lock` serializes the first compile between processes (two nodes starting
together compile once: the second waits and loads the first's cache) and tells the user on
stderr that the kernels are being compiled and roughly how long it takes.
"""
import contextlib
import fcntl
import hashlib
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_KERNELS = os.path.join(_HERE, "kernels.py")
#: the files the locator serves; the cache directory is keyed on all of them, since a cached
#: function of sparse_kernels.py inlines kernels.py functions (numba's own stamp is per file)
_SOURCES = (_KERNELS, os.path.join(_HERE, "sparse_kernels.py"))
#: a kernel whose cache file shows that the integrators were compiled
_MARKER = "kernels.radau5_plant-"


def cache_dir():
    """The shared cache directory of this kernels.py (None if the user chose a cache)."""
    import numba
    if os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        return None
    h = hashlib.sha256()
    for src in _SOURCES:
        with open(src, "rb") as fh:
            h.update(fh.read())
    h.update(f"numba {numba.__version__} python {sys.version_info[:2]}".encode())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "flexarm", "numba", f"kernels-{h.hexdigest()[:16]}")


def register():
    """Put the flexarm locator first in numba's locator list (idempotent)."""
    from numba.core import caching
    impl = caching.CacheImpl
    if any(getattr(c, "_flexarm", False) for c in impl._locator_classes):
        return
    path = cache_dir()
    if path is None:
        return

    class FlexarmKernelsLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """numba locator: flexarm's kernels.py and sparse_kernels.py -> the shared per-source
        cache directory."""

        _flexarm = True

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        def get_cache_path(self):
            return path

        @classmethod
        def from_function(cls, py_func, py_file):
            if os.path.abspath(py_file) not in _SOURCES:
                return None
            return super().from_function(py_func, py_file)

    impl._locator_classes.insert(0, FlexarmKernelsLocator)


def is_compiled():
    """True when the shared cache holds the compiled integrators (no compile ahead)."""
    path = cache_dir()
    if path is None or not os.path.isdir(path):
        return path is None
    return any(f.startswith(_MARKER) and f.endswith(".nbi") for f in os.listdir(path))


@contextlib.contextmanager
def compile_lock(stream=None):
    """Hold an exclusive lock on the shared cache while the kernels are first loaded.

    A second process waits here (and says so on ``stream``, stderr) and then loads the
    kernels the first compiled. The holder of the lock says that it compiles, and about how
    long, when the cache is empty: of processes starting together, only one says it.
    """
    stream = sys.stderr if stream is None else stream
    path = cache_dir()
    if path is None:
        yield
        return
    try:
        os.makedirs(path, exist_ok=True)
        fh = open(os.path.join(path, ".lock"), "w")
    except OSError:
        yield
        return
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"flexarm: waiting for another flexarm process that compiles the numba "
                  f"kernels (cached in {path})", file=stream, flush=True)
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            if not is_compiled():
                print(f"flexarm: compiling the numba kernels once for this version (about 1-3 "
                      f"minutes; cached in {path}; another flexarm process starting now waits "
                      f"for it)", file=stream, flush=True)
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
