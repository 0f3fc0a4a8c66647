"""Flight-log plots as PNG files (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def flight_overview(log: Mapping[str, np.ndarray], title: str, path: Path | str,
                    waypoints: np.ndarray | None = None) -> None:
    """One page: NE trajectory (with waylines), height, attitude against setpoints, thrusts."""
    t = log["t_s"]
    fig = plt.figure(figsize=(12, 8), layout="constrained")
    fig.suptitle(title)
    grid = fig.add_gridspec(3, 2)
    ne = fig.add_subplot(grid[:, 0])
    ne.plot(log["east_m"], log["north_m"], label="airship")
    if waypoints is not None and len(waypoints):
        ne.plot(waypoints[:, 1], waypoints[:, 0], "k--o", lw=1, ms=4, label="waylines")
    ne.set(xlabel="East (m)", ylabel="North (m)", title="Trajectory, top view")
    ne.set_aspect("equal", adjustable="datalim")
    ne.legend(loc="best")
    ne.grid(True)
    panels = [
        ("Height (m)", [("height_m", "h"), ("height_d_m", "h_d")]),
        ("Attitude (deg)", [("roll_deg", "roll"), ("pitch_deg", "pitch"), ("yaw_deg", "yaw"),
                            ("yaw_d_deg", "yaw_d")]),
        ("Thrust (N)", [(f"thrust{i}_n", f"T{i}") for i in range(1, 5)]),
    ]
    for row, (label, series) in enumerate(panels):
        ax = fig.add_subplot(grid[row, 1])
        for column, name in series:
            ax.plot(t, log[column], label=name, lw=1)
        ax.set(ylabel=label)
        ax.grid(True)
        ax.legend(loc="upper right", fontsize="small", ncols=len(series))
    ax.set(xlabel="t (s)")
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
