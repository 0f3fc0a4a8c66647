"""The MAVLink dialect and identities the project speaks: pymavlink's 'common', MAVLink 2.

Import `mavlink` and `mavutil` from here, never from pymavlink directly: pymavlink picks the wire
protocol from the MAVLINK20 environment variable when `mavutil` is first imported.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (must follow MAVLINK20)
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from control.frozen import FROZEN_AVERAGE_S  # noqa: E402  (frozen over MAVLink averages this window)

__all__ = [
    "DIALECT", "FROZEN_AVERAGE_S", "GCS_COMPONENT_ID", "GCS_SYSTEM_ID", "MODES", "MODE_NUMBERS",
    "VEHICLE_AUTOPILOT", "VEHICLE_COMPONENT_ID", "VEHICLE_SYSTEM_ID", "mavlink", "mavutil", "mode_name", "mode_number",
]

DIALECT = "common"

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
VEHICLE_SYSTEM_ID = 1
VEHICLE_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
VEHICLE_AUTOPILOT = mavlink.MAV_AUTOPILOT_GENERIC  # HEARTBEAT.autopilot of this project's vehicle (the SITL's)

# The airship's operating modes as HEARTBEAT.custom_mode (with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED).
MODES: dict[int, str] = {
    0: "idle",
    1: "manual",
    2: "closed_loop",
    3: "frozen",
    4: "waypoint",
}
MODE_NUMBERS: dict[str, int] = {name: number for number, name in MODES.items()}


def mode_name(custom_mode: int) -> str:
    """The operating-mode name of a HEARTBEAT custom_mode ('mode_N' for one we do not know)."""
    return MODES.get(custom_mode, f"mode_{custom_mode}")


def mode_number(name: str) -> int:
    """The custom_mode of an operating-mode name; ValueError naming it when unknown."""
    try:
        return MODE_NUMBERS[name]
    except KeyError:
        raise ValueError(f"unknown mode {name!r}; known: {', '.join(MODE_NUMBERS)}") from None
