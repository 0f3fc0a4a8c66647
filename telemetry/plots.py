"""Flight-log plots as PNG files (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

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


# ----- thesis-style figures (the validation report, `airship-gs validate`) -----------------------
# Each time panel: (y label, [(column, desired?)]); actual values solid, setpoints dotted, as in
# the thesis' figures (e.g. Fig 3-22: actual yaw solid, desired yaw dotted).
THESIS_PANELS: dict[str, tuple[str, list[tuple[str, bool]]]] = {
    "height": ("Height (m)", [("height_m", False), ("height_d_m", True)]),
    "yaw": ("Yaw (deg)", [("yaw_deg", False), ("yaw_d_deg", True)]),
    "pitch": ("Pitch (deg)", [("pitch_deg", False), ("pitch_d_deg", True)]),
    "roll": ("Roll (deg)", [("roll_deg", False), ("roll_d_deg", True)]),
    "u": ("Forward speed u (m/s)", [("u_mps", False), ("u_d_mps", True)]),
    "r": ("Yaw rate r (deg/s)", [("r_dps", False), ("yaw_rate_d_dps", True)]),
    "vd": ("Downward velocity (m/s)", [("vd_mps", False)]),
    "mz": ("Thruster M_z (N m)", [("mz_thrust_nm", False)]),
    "thrust": ("Thrust (N)", [(f"thrust{i}_n", False) for i in range(1, 5)]),
}


def unwrapped_deg(angle_deg: np.ndarray) -> np.ndarray:
    """An angle in degrees made continuous across +-180 (NaN gaps kept), for plotting yaw."""
    out = np.array(angle_deg, dtype=float)
    known = np.isfinite(out)
    out[known] = np.degrees(np.unwrap(np.radians(out[known])))
    return out


def _time_panel(ax, runs: Mapping[str, Mapping[str, np.ndarray]], panel: str) -> None:
    label, series = THESIS_PANELS[panel]
    for k, (run, log) in enumerate(runs.items()):
        for j, (column, desired) in enumerate(series):
            y = unwrapped_deg(log[column]) if panel == "yaw" else log[column]
            if not np.any(np.isfinite(y)):
                continue
            if panel == "thrust":  # one colour per thruster, one line style per run
                name, color, style = column.removesuffix("_n"), f"C{j}", ("-", "--", "-.")[k % 3]
            else:  # one colour per run, setpoints dotted
                name, color, style = ("desired" if desired else "actual"), f"C{k}", ":" if desired else "-"
            ax.plot(log["t_s"], y, style, color=color, lw=1,
                    label=f"{run}: {name}" if len(runs) > 1 else name)
    ax.set(ylabel=label)
    ax.grid(True)
    ax.legend(loc="best", fontsize="x-small")


def _ne_panel(ax, runs: Mapping[str, Mapping[str, np.ndarray]], waypoints) -> None:
    if waypoints is not None and len(waypoints):
        w = np.asarray(waypoints, dtype=float)
        ax.plot(w[:, 1], w[:, 0], "k--o", lw=1, ms=4, label="waylines")
        for i, (n, e) in enumerate(w[:-1, :2]):
            ax.annotate(f"WP{i + 1}", (e, n), textcoords="offset points", xytext=(4, 4), fontsize=8)
    for k, (run, log) in enumerate(runs.items()):
        ax.plot(log["east_m"], log["north_m"], color=f"C{k}", lw=1.2, label=run)
    ax.set(xlabel="East (m)", ylabel="North (m)", title="Trajectory, NE frame")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    ax.legend(loc="best", fontsize="small")


def thesis_figure(runs: Mapping[str, Mapping[str, np.ndarray]], panels: Sequence[str], title: str,
                  path: Path | str, waypoints: np.ndarray | Sequence[Sequence[float]] | None = None
                  ) -> None:
    """One PNG in the style of the thesis' figures: the NE trajectory with the waylines (panel
    "ne", left) and time histories (keys of THESIS_PANELS) of one or several runs overlaid."""
    unknown = [p for p in panels if p != "ne" and p not in THESIS_PANELS]
    if unknown:
        raise ValueError(f"panels: unknown {unknown[0]!r} (expected ne or one of {', '.join(THESIS_PANELS)})")
    series = [p for p in panels if p != "ne"]
    with_ne = "ne" in panels
    fig = plt.figure(figsize=(13 if with_ne else 9, max(2.2 * len(series), 5)), layout="constrained")
    fig.suptitle(title)
    grid = fig.add_gridspec(max(len(series), 1), 2 if with_ne else 1)
    if with_ne:
        _ne_panel(fig.add_subplot(grid[:, 0]), runs, waypoints)
    axes = [fig.add_subplot(grid[i, 1 if with_ne else 0]) for i in range(len(series))]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    for ax, panel in zip(axes, series):
        _time_panel(ax, runs, panel)
    if axes:
        axes[-1].set(xlabel="t (s)")
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
