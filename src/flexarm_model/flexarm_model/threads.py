"""Process set-up of the programs built on flexarm_model (the CLI and the nodes): BLAS
threads, and a stack dump on SIGUSR1 (:func:`dump_stacks_on_sigusr1`).

flexarm's matrices are small (tens of rows): a multithreaded BLAS only adds
contention there (measured about 10x slower on a loaded 2-core machine). The
library itself changes nothing at import; each program calls
:func:`single_threaded_blas` once at start-up, unless the user has chosen a
thread count with ``OPENBLAS_NUM_THREADS``/``OMP_NUM_THREADS``.
"""
import os

_USER_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas():
    """Limit the BLAS libraries loaded in this process to one thread.

    Returns
    -------
    bool
        True if the limit was applied; False if the user set a thread count in
        the environment (that choice is kept) or threadpoolctl is not installed.
    """
    if any(os.environ.get(v) for v in _USER_VARIABLES):
        return False
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: without it BLAS keeps its own default
        return False
    threadpool_limits(limits=1, user_api="blas")
    return True


def dump_stacks_on_sigusr1():
    """``kill -USR1 PID`` makes the process print the stacks of all its threads on stderr
    and go on (:func:`faulthandler.register`: written by the signal handler in C, so it
    works even while the main thread is stuck in compiled code). Every flexarm program and
    node calls it at start (docs/ros.md, "A run that hangs"). No-op (False) where the
    platform has no SIGUSR1 or stderr is not a file (``main()`` called under a capture)."""
    import faulthandler
    import io
    import signal
    import sys
    if not hasattr(signal, "SIGUSR1"):
        return False
    try:
        sys.stderr.fileno()
    except (AttributeError, ValueError, io.UnsupportedOperation):
        return False
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    return True
