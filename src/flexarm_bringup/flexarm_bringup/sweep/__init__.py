"""``flexarm sweep``: parameter grids and seeded random samples of the task on Dask.

:func:`~flexarm_bringup.sweep.spec.load_spec` reads and checks a spec,
:func:`~flexarm_bringup.sweep.execute.run_sweep` runs its rows (one Dask task
each) and writes them as Parquet as they finish (docs/sweep.md).
"""
from .spec import Spec, SpecError, load_spec
from .execute import SchedulerError, run_sweep
from .store import StoreError, read_results

__all__ = ["Spec", "SpecError", "load_spec", "SchedulerError", "run_sweep", "StoreError",
           "read_results"]
