"""Figures of merit of a closed-loop run and what a run writes (the names of
:mod:`.metrics`, :mod:`.stability` and :mod:`.outputs`, in one namespace)."""
from .metrics import (PAPER_TIP_DEVIATION_M, RunData, disturbance_tip_deviation,  # noqa: F401
                      rms, run_metrics, settling_time, static_target, static_tip)
from .outputs import LOOP_RADIUS_LABELS, jsonable, summary_rows, write_run_outputs  # noqa: F401
from .stability import sampled_loop_radius, schedule_loop_radii, zoh  # noqa: F401
