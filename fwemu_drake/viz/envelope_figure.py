"""The emulation envelope's figure (``envelope.png``), drawn from :func:`~fwemu_drake.run.envelope.compute_envelope`'s
data: the steady level turns the vehicle can emulate in speed and load factor, and the scenarios' paths."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

WIND_STYLES = ("-", "--", ":", "-.")
"""Line styles of the boundaries in successive winds."""


def _boundary_curve(boundary: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The speeds and load factors of a boundary (NaN where even wings-level flight is beyond reach)."""
    speeds = np.array([point["speed_m_s"] for point in boundary], dtype=float)
    loads = np.array([np.nan if point["load_factor"] is None else point["load_factor"] for point in boundary])
    return speeds, loads


def _draw_region(axes, envelope: dict) -> None:
    """The calm-air region, the boundaries in wind, the 10 % margin line and the aircraft's and body rate's lines."""
    speeds = np.array(envelope["speeds_m_s"], dtype=float)
    for k, wind in enumerate(envelope["winds"]):
        v, n = _boundary_curve(wind["boundary"])
        label = "calm air" if wind["wind_m_s"] == 0.0 else f"wind {wind['wind_m_s']:g} m/s (worst heading)"
        if k == 0:
            axes.fill_between(v, 1.0, n, where=np.isfinite(n), color="tab:green", alpha=0.25, lw=0)
        axes.plot(v, n, WIND_STYLES[k % len(WIND_STYLES)], color="tab:green", lw=1.8, label=label)
    margin = envelope["margin_line"]
    v, n = _boundary_curve(margin["boundary"])
    axes.plot(v, n, color="tab:olive", lw=1.0, label=f"{100 * margin['relative_margin']:g} % margin on every limit")
    axes.plot(speeds, envelope["stall"]["load_factor"], "--", color="0.45", lw=1.0,
              label=f"{envelope['aircraft']}'s lift at C_L {envelope['stall']['lift_coefficient']:g}")
    rate = envelope["body_rate_line"]
    axes.plot(speeds, rate["load_factor"], "-.", color="tab:purple", lw=1.0,
              label=f"body rate {rate['limit_deg_s']:g} deg/s (level turn)")


def write_envelope_figure(envelope: dict, path: Path) -> Path:
    """Draws ``envelope.png`` at ``path``: (a) the vehicle's region with the paths of the scenarios within its
    speeds, (b) every path against the region. Returns the path."""
    figure, (near, far) = plt.subplots(1, 2, figsize=(13.0, 5.2), constrained_layout=True)
    _draw_region(near, envelope)
    top_speed = max(envelope["speeds_m_s"])
    for path_data in envelope["paths"]:
        v, n = np.asarray(path_data["speed_m_s"]), np.asarray(path_data["load_factor"])
        if v.max() <= 1.2 * top_speed:
            near.plot(v, n, lw=1.2, label=path_data["scenario"])
        far.plot(v, n, lw=1.0, label=path_data["scenario"])
    top_load = np.nanmax(_boundary_curve(envelope["winds"][0]["boundary"])[1])
    near.set(xlim=(0.0, 1.1 * top_speed), ylim=(0.0, 1.3 * top_load), xlabel="camera speed (m/s)",
             ylabel="camera load factor n = |p̈ + g e3| / g",
             title=f"Steady level turns the {envelope['vehicle']} can emulate\n"
                   f"({envelope['aircraft']}'s turns, drag {envelope['drag_model']})")
    near.grid(alpha=0.3)
    near.legend(fontsize=7, loc="upper right")
    v, n = _boundary_curve(envelope["winds"][0]["boundary"])
    far.fill_between(v, 1.0, n, where=np.isfinite(n), color="tab:green", alpha=0.35, lw=0,
                     label=f"the {envelope['vehicle']}'s region (calm air)")
    far.set(xlabel="camera speed (m/s)", ylabel="camera load factor", title="The scenarios' paths")
    far.grid(alpha=0.3)
    far.legend(fontsize=6, loc="upper left", ncol=2)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return Path(path)
