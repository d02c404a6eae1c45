"""The flight software's tick timing as a figure: ``fwemu serve`` 's ``tick_timing.png``.

This module owns :func:`plot_tick_timing`: each tick's read, compute and whole-tick time against the period,
and each tick's lateness, from :func:`~fwemu_drake.run.serve.serve`'s per-tick measurements.
"""

import numpy as np
from matplotlib.figure import Figure

TICK_TIMING_FILE = "tick_timing.png"
"""The figure's file in a served run's folder."""


def plot_tick_timing(timing: dict[str, np.ndarray], period_s: float, missed_deadlines: int) -> Figure:
    """The tick timing of a session: ``timing`` holds per-tick arrays (s) ``prepare_s`` (the law computed ahead,
    once the tick's state is there), ``read_s`` and ``compute_s`` (from the tick's time: the read, then the
    rest until the command is sent), ``busy_s`` (the whole tick, with the integration to the next and the next
    one's preparation) and ``lateness_s``; ``period_s`` the software's period (s)."""
    figure = Figure(figsize=(10, 6.5), constrained_layout=True)
    top, bottom = figure.subplots(2, 1, sharex=True)
    ticks = np.arange(len(timing["busy_s"])) * period_s
    for name, label, colour in (("busy_s", "whole tick", "tab:gray"),
                                ("prepare_s", "the law, ahead of the tick", "tab:purple"),
                                ("compute_s", "the tick, to the send", "tab:blue"),
                                ("read_s", "its read", "tab:green")):
        values = np.asarray(timing[name]) * 1e3
        if values.size == 0:
            continue
        top.plot(ticks[:len(values)], values, ".", ms=1.5, color=colour,
                 label=f"{label}: median {np.median(values):.2f}, p99 {np.percentile(values, 99):.2f}, "
                       f"max {values.max():.2f} ms")
    top.axhline(period_s * 1e3, color="tab:red", ls="--", label=f"period {period_s * 1e3:g} ms")
    top.set_ylabel("time per tick (ms)")
    top.legend(loc="upper right", fontsize=8)
    top.set_title(f"{len(ticks)} ticks at {1.0 / period_s:g} Hz: {missed_deadlines} missed deadlines")
    lateness = np.asarray(timing["lateness_s"]) * 1e3
    bottom.plot(ticks[:len(lateness)], lateness, ".", ms=1.5, color="tab:orange",
                label=f"lateness: median {np.median(lateness):.3f}, p99 {np.percentile(lateness, 99):.3f}, "
                      f"max {lateness.max():.3f} ms")
    bottom.set_ylabel("tick start after its time (ms)")
    bottom.set_xlabel("session time (s)")
    bottom.legend(loc="upper right", fontsize=8)
    return figure
