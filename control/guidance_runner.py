"""`GuidanceRunner`: the guidance (control.guidance.guidance_step) without the LLC, for a vehicle
that runs its own low-level controller but has no guidance of its own: the ground station steps
it on each live measurement and sends the setpoints it returns.

It is the same kernel the FlightController's waypoint mode steps (same config array, guidance
state and waypoints, `guidance_step` unchanged), so for the same measurements and time steps it
returns the very setpoints that mode hands its LLC. Pure: no clock, no I/O; the caller passes
each step's dt [s]. A step of less than MIN_STEP_S is not integrated: its time is carried into
the next step (live samples may arrive in bursts); one longer than MAX_DT_S is integrated as
MAX_DT_S, as the FlightController does (no setpoint jumps after a gap).

Events, as the FlightController's: {"type": "waypoint_reached", "index", "distance_m"} and
{"type": "mission_complete", "hover_at"}, drained by the caller (who adds the time).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from control.guidance import (
    GuidanceConfig,
    checked_waypoints,
    guidance_initial_state,
    guidance_reset,
    guidance_step,
)
from control.layout import (
    GS_DONE,
    GS_FRESH,
    GS_TARGET,
    GS_XT,
    GS_YT,
    GS_ZT,
    M_DOWN,
    M_EAST,
    M_NORTH,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    SETP_SIZE,
)

MIN_STEP_S = 1e-3
MAX_DT_S = 0.1
SETPOINT_INDEX = {"roll_rad": S_ROLL, "pitch_rad": S_PITCH, "yaw_rad": S_YAW, "u_mps": S_U,
                  "height_m": S_HEIGHT}


def progress_events(waypoints: np.ndarray, target_before: int, done_before: bool,
                    gstate: np.ndarray, meas: np.ndarray) -> list[tuple[str, dict[str, Any]]]:
    """The waypoint_reached / mission_complete events of one guidance step, as (type, fields):
    every target passed since `target_before`, and the last one when the mission got done."""
    target, done = int(gstate[GS_TARGET]), gstate[GS_DONE] != 0.0
    reached = list(range(target_before, target))
    if done and not done_before:
        reached.append(target)
    position = (meas[M_NORTH], meas[M_EAST], meas[M_DOWN])
    events = [("waypoint_reached", {"index": index, "distance_m": math.dist(position, waypoints[index])})
              for index in reached]
    if done and not done_before:
        events.append(("mission_complete", {"hover_at": waypoints[target].tolist()}))
    return events


class GuidanceRunner:
    """The guidance over `waypoints` ([N, E, D] m) with `config` (see the module docstring)."""

    def __init__(self, waypoints: Iterable[Iterable[float]], config: GuidanceConfig | None = None) -> None:
        self.waypoints = checked_waypoints(waypoints)
        self.config = config if config is not None else GuidanceConfig()
        self._gcfg = self.config.to_array()
        self._gstate = guidance_initial_state()
        self._setp = np.full(SETP_SIZE, math.nan)
        self._carry_s = 0.0
        self._events: list[dict[str, Any]] = []

    def set_config(self, config: GuidanceConfig) -> None:
        """New guidance settings from the next step on (the mission's progress is kept)."""
        self.config, self._gcfg = config, config.to_array()

    def restart(self) -> None:
        """Fly the mission again from wayline 0 -> 1, the setpoints starting from the measured state."""
        guidance_reset(self._gstate)
        self._carry_s = 0.0

    def resume(self) -> None:
        """Continue toward the current target, the setpoints starting again from the measured state
        at the next step (after a pause, e.g. a lost link)."""
        self._gstate[GS_FRESH] = 1.0
        self._carry_s = 0.0

    def step(self, meas: np.ndarray, dt: float) -> dict[str, float]:
        """One guidance step for measurement `meas` (float64[MEAS_SIZE], control.layout M_*) dt
        seconds after the previous one: the setpoints (SI: roll_rad, pitch_rad, yaw_rad (integrated,
        it may leave +-pi), u_mps, height_m)."""
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt: must be a finite number >= 0, got {dt!r}")
        self._carry_s += dt
        if self._carry_s < MIN_STEP_S and self._gstate[GS_FRESH] == 0.0:
            return self.setpoints()
        step_s, self._carry_s = min(max(self._carry_s, MIN_STEP_S), MAX_DT_S), 0.0
        target, done = self.target, self.done
        guidance_step(self._gcfg, self._gstate, self.waypoints, meas, step_s, self._setp)
        for kind, fields in progress_events(self.waypoints, target, done, self._gstate, meas):
            self._events.append({"type": kind, **fields})
        return self.setpoints()

    def setpoints(self) -> dict[str, float]:
        """The setpoints of the last step (NaN before the first)."""
        return {key: float(self._setp[index]) for key, index in SETPOINT_INDEX.items()}

    def drain_events(self) -> list[dict[str, Any]]:
        events, self._events = self._events, []
        return events

    @property
    def target(self) -> int:
        """Index of the target waypoint (the active wayline runs from target - 1)."""
        return int(self._gstate[GS_TARGET])

    @property
    def done(self) -> bool:
        """Past the last waypoint: hovering there."""
        return bool(self._gstate[GS_DONE] != 0.0)

    def track_errors(self) -> tuple[float, float, float]:
        """(along, cross, vertical) position in the active wayline's track frame [m]; NaN when done."""
        return float(self._gstate[GS_XT]), float(self._gstate[GS_YT]), float(self._gstate[GS_ZT])
