"""The one way a mode is commanded: operator setpoints, scenario phases and MAVLink mode changes
all become `command_mode` (scenario-format.md's modes, the thesis' sec 3 and 4.2.7-4.2.8)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from control.controller import FlightController
from control.frozen import FROZEN_AVERAGE_S
from control.guidance import GuidanceConfig
from telemetry.documents import GuidanceSettings
from telemetry.geofence import Geofence
from telemetry.scenario import Phase

# operator setpoints at the edge (degrees) -> the controller's SI keys
SETPOINT_KEYS = {"roll_deg": "roll_rad", "pitch_deg": "pitch_rad", "yaw_deg": "yaw_rad",
                 "u_mps": "u_mps", "height_m": "height_m", "yaw_rate_dps": "yaw_rate_rps"}
DEGREE_KEYS = {"roll_deg", "pitch_deg", "yaw_deg", "yaw_rate_dps"}


def setpoints_si(setpoints: dict[str, float | None]) -> dict[str, float | None]:
    """Operator setpoints (degrees, None to clear one) as the controller's SI setpoints; an
    unknown key raises ValueError naming it."""
    out: dict[str, float | None] = {}
    for key, value in setpoints.items():
        if key not in SETPOINT_KEYS:
            raise ValueError(f"{key}: unknown setpoint (expected one of {', '.join(SETPOINT_KEYS)})")
        out[SETPOINT_KEYS[key]] = math.radians(value) if key in DEGREE_KEYS and value is not None else value
    return out


def _radians(values: Sequence[float]) -> list[float]:
    return [math.radians(v) for v in values]


def command_mode(fc: FlightController, mode: str, t: float, *, thrust_n: Sequence[float] | None = None,
                 servo_deg: Sequence[float] | None = None, setpoints: dict[str, float | None] | None = None,
                 average_s: float = FROZEN_AVERAGE_S, waypoints: Sequence[Sequence[float]] | None = None,
                 guidance: GuidanceConfig | None = None, leg_speeds_mps: Sequence[float | None] | None = None,
                 holds_s: Sequence[float] | None = None, loop_to: int | None = None,
                 geofence: Geofence | None = None) -> None:
    """Enter `mode` at time t [s]:
    - idle;
    - manual: hold `thrust_n` [N] and `servo_deg` (0 where not given);
    - closed_loop: track `setpoints` (degrees at the edge; those not given start from the
      measured state);
    - frozen: hold the average of the last `average_s` s of commands, with the servos at
      `servo_deg` when given;
    - waypoint: fly `waypoints` ([N, E, D] m) with the guidance settings `guidance` (None: the
      controller's own), the timeline `leg_speeds_mps`, `holds_s`, `loop_to` (per waypoint, as
      telemetry.missions.Mission has them) and the `geofence` the guidance enforces.
    Bad input raises ValueError naming it, and changes nothing."""
    if mode == "idle":
        fc.idle(t)
    elif mode == "manual":
        fc.manual(thrust_n or [0.0] * 4, _radians(servo_deg or [0.0] * 4), t)
    elif mode == "closed_loop":
        fc.closed_loop(setpoints_si(setpoints or {}), t=t)
    elif mode == "frozen":
        fc.frozen(average_s, None if servo_deg is None else _radians(servo_deg), t)
    elif mode == "waypoint":
        if waypoints is None:
            raise ValueError("mode: waypoint needs a mission: POST /api/session/mission first")
        fc.waypoint(waypoints, guidance, t, leg_speeds_mps=leg_speeds_mps, holds_s=holds_s, loop_to=loop_to,
                    fence=None if geofence is None else geofence.to_array())
    else:
        raise ValueError(f"mode: unknown mode {mode!r}")


def phase_options(phase: Phase) -> dict[str, Any]:
    """A scenario phase's `command_mode` options. Each waypoint phase flies its own guidance
    settings on Table 4-9's: none carry over from the phase before."""
    options: dict[str, Any] = {"servo_deg": getattr(phase, "servo_deg", None)}
    if phase.mode == "manual":
        options["thrust_n"] = phase.thrust_n
    elif phase.mode == "closed_loop":
        options["setpoints"] = phase.setpoints.model_dump(exclude_none=True)
    elif phase.mode == "frozen":
        options["average_s"] = phase.average_s
    elif phase.mode == "waypoint":
        options["waypoints"] = phase.waypoints
        options["guidance"] = GuidanceConfig().updated(phase.guidance_update())
        options["geofence"] = phase.geofence
    return options


def mission_options(mission: Any, base: GuidanceConfig | None = None) -> dict[str, Any]:
    """The waypoint mode's `command_mode` options of a mission (telemetry.missions.Mission):
    its waypoints, its guidance settings on `base` (None: Table 4-9's), its timeline
    (leg_speeds_mps, holds_s, loop_to) and its geofence. The one place a mission becomes a
    flight's options: the simulator source, the ground guidance and the SITL call it."""
    settings = {key: getattr(mission, key) for key in GuidanceSettings.model_fields}
    return {"waypoints": [list(map(float, w)) for w in mission.waypoints],
            "guidance": (base or GuidanceConfig()).updated(mission_guidance(settings)),
            "leg_speeds_mps": mission.leg_speeds_mps, "holds_s": mission.holds_s, "loop_to": mission.loop_to,
            "geofence": None if mission.geofence is None or mission.geofence.is_empty() else mission.geofence}


def apply_phase(fc: FlightController, phase: Phase, t: float) -> None:
    """Hand one scenario phase, starting at time t, to the flight controller."""
    command_mode(fc, phase.mode, t, **phase_options(phase))


def mission_guidance(guidance: dict[str, Any]) -> dict[str, Any]:
    """A stored mission's guidance settings as a GuidanceConfig update (`guidance` names the law)."""
    update = {k: v for k, v in guidance.items() if k != "guidance" and v is not None}
    if "guidance" in guidance:
        update["law"] = guidance["guidance"]
    return update
