"""What a run leaves and shows besides the bag: summary.json values (:func:`jsonable`), the
summary table rows and the files (``linear_models.mat``, plots) of :func:`write_run_outputs`."""
from flexarm_model.cli.common import to_jsonable as jsonable  # noqa: F401 - the one converter
from flexarm_model.timebase import NS_PER_S

from .metrics import RunData, disturbance_tip_deviation, run_metrics, static_target
from .stability import schedule_loop_radii


def summary_rows(s):
    """(label, value) rows of the figures this module adds to a run summary."""
    rows = []

    def num(key, label, unit="", fmt="{:.4g}"):
        v = s.get(key)
        if v is not None:
            rows.append((label, fmt.format(v) + (f" {unit}" if unit else "")))
    num("final_static_tip_error_m", "final tip error vs STATIC at B", "m")
    if "settling_time_s" in s:
        band = s.get("settling_band_m", 1e-3)
        v = s["settling_time_s"]
        rows.append((f"settling time ({band * 1e3:g} mm band)",
                     "not settled" if v is None else f"{v:.4g} s"))
    num("residual_vibration_m", "residual vibration at B (RMS)", "m")
    num("vibration_tail_start_m", "  same, first 0.5 s after the motion", "m")
    dev = s.get("disturbance_tip_deviation")
    if dev:
        r, p = dev["rigid_m"], dev["paper_m"]
        rows.append(("tip deviation of the disturbance",
                     f"({r[0]:+.4f}, {r[1]:+.4f}, {r[2]:+.4f}) m; paper "
                     f"({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) m"))
    radius, ctrl = s.get("loop_spectral_radius"), s.get("controller", "pd")
    if not radius:                   # a summary without the controller's own radii
        radius, ctrl = s.get("sampled_loop_radius"), "pd"
    if radius:
        label, unit = LOOP_RADIUS_LABELS.get(ctrl, (f"{ctrl} loop spectral radius", "per step"))
        rows.append((label, f"{min(radius):.4f} ... {max(radius):.4f} {unit}"))
    return rows


#: Summary-table label and unit of ``loop_spectral_radius`` per controller.
LOOP_RADIUS_LABELS = {
    "pd": ("sampled PD loop spectral radius", "per step"),
    "lqr": ("LQR loop spectral radius", "per step"),
    "lqg": ("LQG loop spectral radius (plant, regulator, filter)", "per step"),
    "servo": ("servo PD loop spectral radius (continuous)", "per period"),
}


# ---------------------------------------------------------------------- a run's outputs
def write_run_outputs(out_dir, bag_path, mech, table, schedule, rate_hz, band_m=1e-3,
                      window_s=0.5, say=None, namespace="flexarm"):
    """What ``flexarm run`` leaves besides the bag: metrics, .mat, plots.

    Reads the bag back (:meth:`RunData.from_bag`), computes :func:`run_metrics`,
    the disturbance tip deviation and the sampled-loop spectral radii, writes
    ``linear_models.mat`` (the gain schedule's linearized models,
    :func:`flexarm_model.export.save_mat`) and the PNG plots into ``out_dir``.

    Returns
    -------
    dict
        Entries for summary.json (``settling_time_s``, ``residual_vibration_m``,
        ..., ``plots``, ``linear_models``).
    """
    from pathlib import Path

    from flexarm_model.export import save_mat

    from .plots import write_plots
    say = say or (lambda s: None)
    out_dir = Path(out_dir)
    out = {}
    if schedule is not None:
        mat = out_dir / "linear_models.mat"
        save_mat(str(mat), schedule)
        out["linear_models"] = str(mat)
        out["sampled_loop_radius"] = schedule_loop_radii(schedule, 1.0 / float(rate_hz)).tolist()
    say("reading the bag back for the metrics and plots ...")
    data = RunData.from_bag(bag_path, namespace=namespace)
    motion_end_s = table.end_ns / NS_PER_S
    y_s = static_target(mech, data.t, data.e0)
    out.update(run_metrics(data, mech, motion_end_s, band_m, window_s, y_s=y_s))
    out["disturbance_tip_deviation"] = disturbance_tip_deviation(
        mech, table.e[0], data.e[0] - data.e0[0])
    paths = write_plots(out_dir, data, mech, schedule, y_s, band_m, motion_end_s)
    out["plots"] = {k: str(v) for k, v in paths.items()}
    say(f"wrote {len(paths)} plots and {out.get('linear_models', 'no .mat')}")
    return out
