"""Run a checked sweep on Dask distributed and store the rows as they finish.

By default an embedded :class:`dask.distributed.LocalCluster` on this machine
(worker processes, one thread each: the loop is pure Python and numba, one
row per core); with ``scheduler='tcp://HOST:8786'`` the rows go to an
existing cluster (``dask scheduler`` / ``dask worker``, docs/sweep.md). Each
row is one task of :func:`flexarm_bringup.sweep.job.run_row`; its record comes
back to this process, which writes its Parquet part at once
(:class:`~flexarm_bringup.sweep.store.Store`), so the output directory may be
on this machine only. A worker that dies mid-row loses nothing: the scheduler
runs the row again on another worker (Dask's ``allowed-failures``), and the
row is written once, when its one result arrives. A row that fails records
its error; the sweep goes on.
"""
import contextlib
import logging
import os
import re
import sys
import threading
import time

from .job import run_row
from .spec import digest
from .store import Store


class SchedulerError(ValueError):
    """The Dask scheduler address is malformed or cannot be reached (one-line message)."""


_ADDRESS = re.compile(r"^(tcp|tls|ucx|inproc)://[^\s/:]+(:\d{1,5})?$")


def open_client(scheduler=None, workers=None, dashboard=":8787", timeout_s=10.0):
    """A Dask client: on a new LocalCluster (default) or on the scheduler at ``scheduler``.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running ``dask scheduler``.
    workers : int, optional
        Worker processes of the LocalCluster (default: the machine's cores).
    dashboard : str or None
        Dashboard address of the LocalCluster (``:0`` a free port, None none).
    timeout_s : float
        How long to try to reach ``scheduler`` (s).

    Returns
    -------
    (Client, LocalCluster or None)

    Raises
    ------
    SchedulerError
        A malformed address or a scheduler that cannot be reached in ``timeout_s``.
    """
    from dask.distributed import Client, LocalCluster
    if scheduler is not None:
        if not isinstance(scheduler, str) or not _ADDRESS.match(scheduler):
            raise SchedulerError(f"scheduler address must look like tcp://HOST:8786, got "
                                 f"{scheduler!r}")
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError) as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise SchedulerError(f"cannot reach the Dask scheduler at {scheduler} "
                                 f"(within {timeout_s:g} s): {msg}") from None
        return client, None
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    n = int(workers or os.cpu_count() or 1)
    import copy
    import dask
    with dask.config.set(WORKER_CONFIG):
        # the whole configuration given to each nanny: a worker it restarts (after a
        # crash, or Client.restart) would otherwise start with Dask's defaults
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard, silence_logs=logging.ERROR,
                               config=copy.deepcopy(dask.config.config))
    return Client(cluster), cluster


#: Dask settings of the embedded LocalCluster's workers (their nannies pass them on).
#: A row is pure Python and numba on the worker's one task thread, so every wake-up of
#: the worker's event-loop thread takes the GIL and CPU from it. By default the worker
#: samples the task's stack every 10 ms (statistical profiler), ticks its event loop
#: every 20 ms, polls its memory every 100 ms and its system figures every 500 ms;
#: measured on the paper task's rows, the event-loop thread then took 4 % of a row's
#: CPU, and 1 % with these values (bench/bench_sweep.py). They only coarsen the
#: dashboard's figures and the blocked-event-loop warnings; the memory limits still act
#: within a second. A cluster started with ``dask worker`` uses its own configuration
#: (docs/sweep.md shows the same settings for it).
WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
}


class _Bar:
    """Rows done / running / failed and the time left (tqdm), or nothing."""

    def __init__(self, total, done, enabled):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            tty = sys.stderr.isatty()
            self.bar = tqdm(total=total, initial=done, unit="row", desc="sweep",
                            dynamic_ncols=True, file=sys.stderr, smoothing=0.1,
                            mininterval=0.2 if tty else 10.0)

    def update(self, n_new, running, failed):
        if self.bar is not None:
            self.bar.set_postfix_str(f"running {running}, failed {failed}", refresh=False)
            self.bar.update(n_new)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _running(client, keys, nthreads):
    """Rows being run: per worker, its tasks of ours up to its thread count."""
    try:
        proc = client.processing()
    except Exception:   # noqa: BLE001 (a progress figure only)
        return 0
    return sum(min(sum(1 for k in ks if k in keys), nthreads.get(w, 1))
               for w, ks in proc.items())


def warm_workers(client, spec, row):
    """Load the kernels and the model on every worker (:func:`~flexarm_bringup.sweep.job.warm_up`).

    First on one worker per host, which compiles the kernels into the host's shared
    cache if they are not there yet; then on the other workers together, which load
    them from that cache. So no two workers of a host compile side by side, and no row
    carries a worker's start-up in its time.

    Returns
    -------
    dict
        ``{worker address: warm_up's record}``.
    """
    from .job import warm_up
    by_host = {}
    workers = list(client.scheduler_info()["workers"].items())
    for addr, w in workers:
        by_host.setdefault(w.get("host"), addr)
    args = (warm_up, spec.job, spec.model_data, spec.settings(row), str(spec.source))
    first = list(by_host.values())
    out = client.run(*args, workers=first)
    rest = [addr for addr, _ in workers if addr not in out]
    if rest:
        out.update(client.run(*args, workers=rest))
    return out


def _lost_and_rerun(client, keys):
    """How many of ``keys`` the scheduler had to run again because their worker died."""
    def count(dask_scheduler, keys):
        return sum(dask_scheduler.tasks[k].suspicious for k in keys
                   if k in dask_scheduler.tasks)
    try:
        return int(client.run_on_scheduler(count, keys=list(keys)))
    except Exception:   # noqa: BLE001 (a note of the run only)
        return None


def run_sweep(spec, out_dir, workers=None, scheduler=None, resume=False, progress=None,
              client=None, dashboard=":8787", on_record=None, say=print, summary=True):
    """Run ``spec`` (:func:`~flexarm_bringup.sweep.spec.load_spec`) into ``out_dir``.

    Parameters
    ----------
    spec : Spec
    out_dir : str or Path
    workers, scheduler, dashboard :
        Where to run (:func:`open_client`); ignored when ``client`` is given.
    resume : bool
        Continue the sweep in ``out_dir``: rows already there with status 'ok' are
        not run again (failed ones are).
    progress : bool or None
        The terminal progress bar (None: when stderr is a terminal).
    client : dask.distributed.Client, optional
        Use this client (and leave it open).
    on_record : callable(record, flat_row, client), optional
        Called in this process after each row is written (the record of
        :func:`~flexarm_bringup.sweep.job.run_row` and its Parquet columns).
    say : callable or None
        Messages (the dashboard address, the summary line).
    summary : bool
        Write summary.md and the plots at the end.

    Returns
    -------
    dict
        ``n_rows``, ``ran`` (rows run now), ``skipped`` (finished before), ``failed``,
        ``lost_and_rerun`` (rows restarted after a worker died), ``wall_s``, ``out``.
    """
    say = say or (lambda s: None)
    store = Store(out_dir)
    store.check(spec, resume)              # before a cluster starts: nothing to undo
    own = client is None
    cluster = None
    if own:
        client, cluster = open_client(scheduler, workers, dashboard)
    try:
        finished = store.open(spec, resume)
    except BaseException:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
        raise
    todo = [r for r in spec.rows if finished.get(r.index) != "ok"]
    skipped = len(spec.rows) - len(todo)
    t0 = time.monotonic()
    ran = failed = 0
    lost = None
    futures, rows_by_key = {}, {}
    try:
        if own:
            say(f"sweep {spec.name!r}: {len(spec.rows)} rows ({skipped} done before, "
                f"{len(todo)} to run) on {len(client.scheduler_info()['workers'])} Dask "
                f"worker(s) at {client.scheduler.address}; dashboard: "
                f"{client.dashboard_link or 'none'}")
        if todo:
            warm_workers(client, spec, todo[0])
        nthreads = {a: w.get("nthreads", 1)
                    for a, w in client.scheduler_info()["workers"].items()}
        tag = digest(spec.identity())
        model_data, source = spec.model_data, str(spec.source)
        for r in todo:
            key = f"flexarm-row-{tag}-{r.index:05d}"
            f = client.submit(run_row, spec.job, model_data, r.to_dict(), spec.settings(r),
                              source, key=key, pure=False)
            futures[f.key] = f
            rows_by_key[f.key] = r.to_dict()
        keys = set(futures)
        bar = _Bar(len(spec.rows), skipped,
                   sys.stderr.isatty() if progress is None else progress)
        from dask.distributed import wait
        pending = list(futures.values())
        try:
            with _sigint_request() as stop:
                while pending:
                    if stop is not None and stop.requested:
                        raise KeyboardInterrupt
                    try:
                        done, not_done = wait(pending, timeout=0.5,
                                              return_when="FIRST_COMPLETED")
                    except TimeoutError:
                        bar.update(0, _running(client, keys, nthreads), failed)
                        continue
                    pending = list(not_done)
                    for f in done:
                        rec = _record(f, rows_by_key[f.key])
                        flat = store.write_row(rec, spec.swept)
                        ran += 1
                        failed += rec["status"] != "ok"
                        if on_record is not None:
                            on_record(rec, flat, client)
                    bar.update(len(done), _running(client, keys, nthreads), failed)
            lost = _lost_and_rerun(client, keys)
        finally:
            bar.close()
            for f in pending:
                f.cancel()
    finally:
        table = store.merge()
        wall = time.monotonic() - t0
        try:
            from .summary import write_summary
            if table is not None and summary:
                write_summary(spec, table, store.dir)
        finally:
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    res = {"n_rows": len(spec.rows), "ran": ran, "skipped": skipped, "failed": failed,
           "lost_and_rerun": lost, "wall_s": wall, "out": str(store.dir),
           "results": str(store.results)}
    say(f"sweep {spec.name!r}: {ran} rows run ({failed} failed), {skipped} done before, "
        f"in {wall:.1f} s: {store.results}")
    return res


@contextlib.contextmanager
def _sigint_request():
    """While inside, Ctrl-C (SIGINT) only records a request (:class:`..stop.StopSignals`),
    which the sweep's loop turns into KeyboardInterrupt between two waits. Python's default
    handler raises KeyboardInterrupt wherever the main thread is, and inside a finalizer
    (a Dask future's ``__del__``, say) the exception is ignored: the sweep then lost the
    Ctrl-C and ran every row. Yields None (default handling) outside the main thread,
    where no handler can be set."""
    if threading.current_thread() is not threading.main_thread():
        yield None
        return
    from ..stop import StopSignals
    with StopSignals(names=("SIGINT",)) as stop:
        yield stop


def _record(future, row):
    """The row record of a finished future (an error record if the task itself failed)."""
    if future.status == "finished":
        return future.result()
    exc = future.exception()
    msg = " ".join(str(exc).split())
    return {"row": row, "status": "error", "error": f"{type(exc).__name__}: {msg}"[:500],
            "metrics": None}
