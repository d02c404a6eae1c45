"""A sweep's summary figures: the camera error's distribution, and the error against each varied parameter.

This module owns :func:`write_sweep_figures`, which draws from the records (never from a rerun):

- ``error_cdf.png``: the empirical CDFs of the camera position error (its maximum, and its maximum after the
  transient) over the completed runs, with the 50/95/99 % percentiles marked;
- ``error_vs_<field>.png``: the error after the transient against each varied parameter, one panel per entry of a
  vector parameter; stopped and failed runs are marked along the top.
"""

import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .spec import SweepSpec

PERCENTILES = (50.0, 95.0, 99.0)
ERROR_METRICS = ("camera_position_error_max_m", "camera_position_error_max_after_transient_m")


def _numeric(values: list) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values])


def _file_stem(field: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", field)


def write_sweep_figures(spec: SweepSpec, records: dict[int, dict], folder: Path) -> list[Path]:
    """Draws the figures of the module into ``folder`` (replacing earlier ones); returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    ordered = [records[run] for run in sorted(records)]
    completed = [r for r in ordered if r["status"] == "completed"]
    written = []
    figure, axes = plt.subplots(figsize=(7, 4.5))
    for name, style in zip(ERROR_METRICS, ("-", "--")):
        errors = np.sort(_numeric([r["metrics"].get(name) for r in completed]))
        errors = errors[np.isfinite(errors)]
        if errors.size == 0:
            continue
        fraction = np.arange(1, errors.size + 1) / errors.size
        line, = axes.step(errors, fraction, style, where="post", label=name)
        for percentile in PERCENTILES:
            value = np.percentile(errors, percentile)
            axes.plot(value, percentile / 100.0, "o", color=line.get_color(), markersize=4)
            axes.annotate(f"{percentile:g} %: {value:.2e} m", (value, percentile / 100.0), fontsize=7,
                          xytext=(4, -10), textcoords="offset points")
    if any(True for _ in axes.get_lines()):
        axes.set_xscale("log")
    axes.set_xlabel("camera position error (m)")
    axes.set_ylabel("fraction of completed runs")
    stopped = sum(r["status"] != "completed" for r in ordered)
    axes.set_title(f"{spec.name}: {len(completed)} completed runs ({stopped} stopped or failed)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=8, loc="lower right")
    figure.tight_layout()
    path = folder / "error_cdf.png"
    figure.savefig(path, dpi=110)
    plt.close(figure)
    written.append(path)

    metric = ERROR_METRICS[1]
    for parameter in spec.parameters:
        field = parameter.field
        values = [r["values"].get(field) for r in ordered]
        vector = isinstance(values[0], list) and parameter.distribution != "choice"
        entries = len(values[0]) if vector else 1
        figure, panels = plt.subplots(1, entries, figsize=(4.5 * entries, 4), squeeze=False)
        errors = _numeric([r["metrics"].get(metric) for r in ordered])
        ok = np.array([r["status"] == "completed" for r in ordered])
        for entry in range(entries):
            axes = panels[0, entry]
            if parameter.distribution == "choice":
                labels = [str(choice) for choice in parameter.arguments]
                x = np.array([labels.index(str(v)) for v in values], dtype=float)
                axes.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
            else:
                x = _numeric([v[entry] if vector else v for v in values])
            axes.semilogy(x[ok], errors[ok], ".", markersize=4, label="completed")
            if (~ok).any():
                top = np.nanmax(errors[ok]) if ok.any() and np.isfinite(errors[ok]).any() else 1.0
                axes.semilogy(x[~ok], np.full((~ok).sum(), top * 2.0), "rx", label="stopped or failed")
            axes.set_xlabel(f"{field}[{entry}]" if vector else field, fontsize=8)
            axes.set_ylabel(metric.replace("_", " ") + "", fontsize=8)
            axes.grid(True, which="both", alpha=0.3)
            axes.legend(fontsize=7)
        figure.suptitle(f"{spec.name}: camera error against {field}", fontsize=9)
        figure.tight_layout()
        path = folder / f"error_vs_{_file_stem(field)}.png"
        figure.savefig(path, dpi=110)
        plt.close(figure)
        written.append(path)
    return written
