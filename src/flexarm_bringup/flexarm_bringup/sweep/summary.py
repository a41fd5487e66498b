"""The markdown summary and the plots of a sweep (from its merged results table).

``summary.md``: the sweep's rows (swept settings and the main figures of merit,
failed rows with their error). ``plots/<path>.png``: for each numeric swept
setting, each main metric against it, one point per row, the baseline value
of the setting marked by a vertical line.
"""
import math
from pathlib import Path

#: The closed loop's figures of merit in the table and the plots (run_metrics names), titled.
MAIN_METRICS = (
    ("max_tip_error_m", "max tip error (m)"),
    ("max_tracking_error_m", "tracking error (m)"),
    ("settling_time_s", "settling time (s)"),
    ("residual_vibration_m", "residual vibration (m)"),
    ("final_actuator_error", "final actuator error"),
)

#: The simulate job's: the tip deflection, then the peak |.| of every output component.
SIMULATE_METRICS = (("max_tip_deflection", "max tip deflection (m)"),)


def main_metrics(spec, rows):
    """(column, title) of the figures of merit of ``spec``'s job present in ``rows``."""
    if spec.job != "simulate":
        return [(k, t) for k, t in MAIN_METRICS if any(_number(r.get(k)) for r in rows)]
    peaks = sorted({k for r in rows for k in r
                    if k.startswith("extrema.") and k.endswith(".max_abs")})
    named = list(SIMULATE_METRICS)
    for k in peaks:
        name, _, comp = k[len("extrema."):-len(".max_abs")].rpartition(".")
        named.append((k, f"peak abs {name}[{comp}]"))
    return [(k, t) for k, t in named if any(_number(r.get(k)) for r in rows)]


def _fmt(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown(spec, rows):
    swept = spec.swept
    metrics = main_metrics(spec, rows)
    n_fail = sum(r["status"] != "ok" for r in rows)
    lines = [f"# flexarm sweep: {spec.name}", ""]
    if spec.description:
        lines += [str(spec.description).strip(), ""]
    lines += [f"Model {spec.model}, job {spec.job}; {len(rows)} of {len(spec.rows)} rows "
              f"finished, {n_fail} failed. Fixed settings: "
              + (", ".join(f"{k} = {v}" for k, v in spec.base.items()) or "none") + ".", "",
              "Baseline: " + (", ".join(f"{k} = {v}" for k, v in spec.baseline.items())
                              or "none") + ".", ""]
    head = ["row", "key"] + swept + [t for _, t in metrics] + ["status"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for r in rows:
        cells = [str(r["row_index"]), r["key"]] + [_fmt(r.get(p)) for p in swept] + \
                [_fmt(r.get(k)) for k, _ in metrics] + \
                [r["status"] if r["status"] == "ok" else f"error: {r['error']}"]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def plot(spec, rows, out):
    """One PNG per numeric swept setting; returns the paths written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if r["status"] == "ok"]
    metrics = main_metrics(spec, ok)
    paths = []
    for p in spec.swept:
        pts = [r for r in ok if _number(r.get(p))]
        if not pts or not metrics:
            continue
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.0),
                                 squeeze=False)
        base = spec.baseline.get(p)
        for ax, (k, title) in zip(axes[0], metrics):
            xy = [(r[p], r[k]) for r in pts if _number(r.get(k))]
            if xy:
                ax.plot([a for a, _ in xy], [b for _, b in xy], "o", ms=4)
            if _number(base):
                ax.axvline(base, color="k", ls="--", lw=0.8, label="baseline")
            ax.set_xlabel(p, fontsize=8)
            ax.set_title(title, fontsize=9)
            ax.tick_params(labelsize=7)
        if _number(base):
            axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        path = out / (p.replace("/", "_").replace("[", "_").replace("]", "") + ".png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


def write_summary(spec, table, out_dir):
    """summary.md and plots/ of the merged results ``table`` (pyarrow) into ``out_dir``."""
    rows = table.to_pylist()
    out = Path(out_dir)
    md = out / "summary.md"
    tmp = md.with_suffix(".md.tmp")
    tmp.write_text(markdown(spec, rows))
    tmp.replace(md)
    plot(spec, rows, out / "plots")
    return md
