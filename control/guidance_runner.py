"""`GuidanceRunner`: the guidance (control.guidance.guidance_step) without the LLC, for a vehicle
that runs its own low-level controller but has no guidance of its own: the ground station steps
it on each live measurement and sends the setpoints it returns.

It is the same kernel the FlightController's waypoint mode steps (same config array, guidance
state and waypoints, `guidance_step` unchanged), so for the same measurements and time steps it
returns the very setpoints that mode hands its LLC. Pure: no clock, no I/O; the caller passes
each step's dt [s]. A step of less than MIN_STEP_S is not integrated: its time is carried into
the next step (live samples may arrive in bursts); one longer than MAX_DT_S is integrated as
MAX_DT_S, as the FlightController does (no setpoint jumps after a gap).

Events, as the FlightController's (`progress_events`): "waypoint_reached" (index, distance_m),
"hold_start" (index, hold_s), "hold_end" (index, held_s), "loop_back" (from, to),
"mission_complete" (hover_at) and "geofence_breach" (fence, shape, hold_at, message), drained by
the caller (who adds the time).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np

from control.geofence import FENCE_LOOKAHEAD_S, NO_FENCE, breached_shape, checked_fence, shape_names
from control.guidance import (
    GuidanceConfig,
    checked_waypoints,
    guidance_array,
    guidance_initial_state,
    guidance_reset,
    guidance_step,
)
from control.layout import (
    GS_BREACH,
    GS_BREACH_AT,
    GS_DONE,
    GS_FRESH,
    GS_HOLD_LEFT,
    GS_SAFE,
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
    W_HOLD,
    W_NEXT,
)

MIN_STEP_S = 1e-3
MAX_DT_S = 0.1
BREACH_PREFIX = "geofence breach"  # how every breach message starts (`breach_message`)
SETPOINT_INDEX = {"roll_rad": S_ROLL, "pitch_rad": S_PITCH, "yaw_rad": S_YAW, "u_mps": S_U,
                  "height_m": S_HEIGHT}


class Progress(NamedTuple):
    """Where the guidance is on its route (`progress`), to compare before and after a step."""

    target: int
    done: bool
    holding: bool
    breach: bool


def progress(gstate: np.ndarray) -> Progress:
    """The guidance state's progress now."""
    return Progress(int(gstate[GS_TARGET]), bool(gstate[GS_DONE] != 0.0), not math.isnan(gstate[GS_HOLD_LEFT]),
                    bool(gstate[GS_BREACH] != 0.0))


def progress_events(route: np.ndarray, before: Progress, gstate: np.ndarray, meas: np.ndarray,
                    fence: np.ndarray = NO_FENCE) -> list[tuple[str, dict[str, Any]]]:
    """The events of one guidance step on `route` (control.layout W_*), as (type, fields): a
    hold's end ("hold_end"), every waypoint passed ("waypoint_reached"), the loop back after the
    last one ("loop_back"), a hold's start ("hold_start"), the end of the route
    ("mission_complete") and a geofence breach ("geofence_breach", naming the shape)."""
    now = progress(gstate)
    following = route[:, W_NEXT].astype(int)
    last = route.shape[0] - 1
    position = (float(meas[M_NORTH]), float(meas[M_EAST]), float(meas[M_DOWN]))
    events: list[tuple[str, dict[str, Any]]] = []

    def reached(index: int) -> None:
        events.append(("waypoint_reached", {"index": index, "distance_m": math.dist(position, route[index, :3])}))

    def left(index: int) -> None:
        if index == last and following[index] >= 0:
            events.append(("loop_back", {"from": index, "to": int(following[index])}))

    k = before.target
    new_hold = now.holding and (not before.holding or now.target != before.target)
    if before.holding and (not now.holding or now.target != before.target) and not now.breach:
        events.append(("hold_end", {"index": k, "held_s": float(route[k, W_HOLD])}))
        left(k)
        k = int(following[k]) if not now.done else k
    if not (before.holding or before.done or before.breach) or k != before.target:
        for _ in range(route.shape[0]):
            if k == now.target or k < 0:
                break
            reached(k)
            left(k)
            k = int(following[k])
    if new_hold:
        reached(now.target)
        events.append(("hold_start", {"index": now.target, "hold_s": float(route[now.target, W_HOLD])}))
    if now.done and not before.done:
        if not before.holding:
            reached(now.target)
        events.append(("mission_complete", {"hover_at": route[now.target, :3].tolist()}))
    if now.breach and not before.breach:
        events.append(("geofence_breach", breach_fields(fence, gstate)))
    return events


def breach_fields(fence: np.ndarray, gstate: np.ndarray) -> dict[str, Any]:
    """A geofence breach event's fields, from the guidance state after the breach: the shape
    left or entered (where the airship was at the breach step, or where its ground velocity took
    it within the look-ahead: GS_BREACH_AT), where it holds, and a message (`breach_message`)."""
    north, east, vn, ve = (float(gstate[GS_BREACH_AT + k]) for k in range(4))
    shape = breached_shape(fence, north, east)
    if shape < 0:
        shape = breached_shape(fence, north + FENCE_LOOKAHEAD_S * vn, east + FENCE_LOOKAHEAD_S * ve)
    name = shape_names(fence)[shape] if shape >= 0 else "geofence"
    hold = [float(gstate[GS_SAFE + k]) for k in range(3)]
    return {"fence": name, "shape": shape, "hold_at": hold, "message": breach_message(name, hold)}


def breach_message(fence: str, hold_at: Sequence[float], t_s: float | None = None) -> str:
    """What the operator reads of a breach of the shape named `fence`, holding at `hold_at` (NED
    m), at time t_s [s] if given, e.g. "geofence breach at t=41.32 s (exclusion circle 0): holding
    at N 12.3 m, E 24.7 m, height 5.0 m until the mode changes"."""
    at = "" if t_s is None else f" at t={t_s:.9g} s"
    return (f"{BREACH_PREFIX}{at} ({fence}): holding at N {hold_at[0]:.1f} m, E {hold_at[1]:.1f} m, "
            f"height {-hold_at[2]:.1f} m until the mode changes")


def breached_fence(text: str) -> str | None:
    """The shape's name in a `breach_message` without a time (e.g. a vehicle's STATUSTEXT of it,
    whose first 50-byte chunk holds the name), None for any other text."""
    head = f"{BREACH_PREFIX} ("
    if not text.startswith(head) or ")" not in text[len(head):]:
        return None
    return text[len(head):].split(")", 1)[0]


class GuidanceRunner:
    """The guidance over `waypoints` ([N, E, D] m) with `config` (see the module docstring), and
    the route's timeline and geofence as `control.guidance.checked_waypoints` and
    `guidance_array` take them."""

    def __init__(self, waypoints: Iterable[Iterable[float]], config: GuidanceConfig | None = None, *,
                 leg_speeds_mps: Iterable[float | None] | None = None, holds_s: Iterable[float] | None = None,
                 loop_to: int | None = None, fence: np.ndarray | None = None) -> None:
        self.waypoints = checked_waypoints(waypoints, leg_speeds_mps, holds_s, loop_to)
        self.fence = checked_fence(fence)
        self.config = config if config is not None else GuidanceConfig()
        self._gcfg = guidance_array(self.config, self.fence)
        self._gstate = guidance_initial_state()
        self._setp = np.full(SETP_SIZE, math.nan)
        self._carry_s = 0.0
        self._events: list[dict[str, Any]] = []

    def set_config(self, config: GuidanceConfig) -> None:
        """New guidance settings from the next step on (the mission's progress is kept)."""
        self.config, self._gcfg = config, guidance_array(config, self.fence)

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
        before = progress(self._gstate)
        guidance_step(self._gcfg, self._gstate, self.waypoints, meas, step_s, self._setp)
        for kind, fields in progress_events(self.waypoints, before, self._gstate, meas, self.fence):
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

    @property
    def breach(self) -> bool:
        """The geofence was breached: holding inside it for good."""
        return bool(self._gstate[GS_BREACH] != 0.0)

    def track_errors(self) -> tuple[float, float, float]:
        """(along, cross, vertical) position in the active wayline's track frame [m]; NaN when done."""
        return float(self._gstate[GS_XT]), float(self._gstate[GS_YT]), float(self._gstate[GS_ZT])
