"""Operator setpoints and scenario phases (scenario-format.md) handed to the flight controller."""

from __future__ import annotations

import math

from control.controller import FlightController
from control.guidance import GuidanceConfig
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


def apply_phase(fc: FlightController, phase: Phase, t: float) -> None:
    """Hand one scenario phase, starting at time t, to the flight controller."""
    if phase.mode == "idle":
        fc.idle(t)
    elif phase.mode == "manual":
        fc.manual(phase.thrust_n, [math.radians(a) for a in phase.servo_deg], t)
    elif phase.mode == "closed_loop":
        fc.closed_loop(setpoints_si(phase.setpoints.model_dump(exclude_none=True)), t=t)
    elif phase.mode == "frozen":
        servo = None if phase.servo_deg is None else [math.radians(a) for a in phase.servo_deg]
        fc.frozen(phase.average_s, servo, t)
    else:  # each waypoint phase's own settings on Table 4-9's: none carry over from the last
        fc.waypoint(phase.waypoints, GuidanceConfig().updated(phase.guidance_update()), t)
