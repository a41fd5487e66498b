"""BLAS threads of the programs built on flexarm_model (the CLI and the nodes).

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
