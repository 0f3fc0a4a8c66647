"""The MAVLink dialect and identities the project speaks: pymavlink's 'development' (common plus
AVAILABLE_MODES and CURRENT_MODE, MAVLink's standard modes), MAVLink 2; and the airship's modes.

Import `mavlink` and `mavutil` from here, never from pymavlink directly: pymavlink picks the wire
protocol from the MAVLINK20 environment variable when `mavutil` is first imported; open every
connection with `dialect=DIALECT`.

Modes. HEARTBEAT.custom_mode (with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) is numbered so that pymavlink's
table for MAV_TYPE_AIRSHIP (ArduPilot Blimp's: LAND 0, MANUAL 1, VELOCITY 2, LOITER 3, RTL 4, AUTO 5,
HOLD 6), which MAVProxy and other ground stations show, names each mode for what it does: idle LAND (0,
thrusters off: a buoyant airship settles), manual MANUAL (1), closed_loop VELOCITY (2), waypoint AUTO
(5, `mode AUTO` flies the loaded mission), HOLD (6) reported while the vehicle holds on its own inside
closed_loop (the setpoint failsafe) or waypoint (the hover after the mission), and frozen 100, outside
Blimp's table, so that no ground station borrows a name for it. AVAILABLE_MODES and CURRENT_MODE carry
each mode's own name (MODE_LABELS). Vehicles older than VEHICLE_SW_VERSION (their AUTOPILOT_VERSION
announces an older flight_sw_version, or none: 0) number them LEGACY_MODES (frozen 3, waypoint 4).
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (must follow MAVLINK20)
from pymavlink.dialects.v20 import development as mavlink  # noqa: E402

from control.frozen import FROZEN_AVERAGE_S  # noqa: E402  (frozen over MAVLink averages this window)

__all__ = [
    "BLIMP", "DIALECT", "FROZEN_AVERAGE_S", "GCS_COMPONENT_ID", "GCS_SYSTEM_ID", "HOLD", "HOLD_MODE", "LEGACY",
    "LEGACY_MODES", "MODES", "MODE_LABELS", "MODE_NUMBERINGS", "STANDARD_MODES", "VEHICLE_AUTOPILOT",
    "VEHICLE_COMPONENT_ID", "VEHICLE_SW_VERSION", "VEHICLE_SYSTEM_ID", "flight_sw_version", "mavlink", "mavutil",
    "mode_name", "mode_number", "numbering_of_version",
]

DIALECT = "development"

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
VEHICLE_SYSTEM_ID = 1
VEHICLE_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
VEHICLE_AUTOPILOT = mavlink.MAV_AUTOPILOT_GENERIC  # HEARTBEAT.autopilot of this project's vehicle (the SITL's)

BLIMP, LEGACY = "blimp", "legacy"  # the two numberings of HEARTBEAT.custom_mode
MODE_NUMBERINGS = (BLIMP, LEGACY)
HOLD = "hold"  # not a mode one commands: the vehicle's report that it holds on its own
HOLD_MODE = 6  # custom_mode of HOLD (Blimp's HOLD)

# The operating modes (the ones a ground station commands) as HEARTBEAT.custom_mode, per numbering.
MODES: dict[int, str] = {0: "idle", 1: "manual", 2: "closed_loop", 5: "waypoint", 100: "frozen"}
LEGACY_MODES: dict[int, str] = {0: "idle", 1: "manual", 2: "closed_loop", 3: "frozen", 4: "waypoint"}
_TABLES = {BLIMP: MODES, LEGACY: LEGACY_MODES}
_NUMBERS = {numbering: {name: number for number, name in table.items()} for numbering, table in _TABLES.items()}

# Each mode's own name, for AVAILABLE_MODES and CURRENT_MODE, and its MAV_STANDARD_MODE where one fits.
MODE_LABELS: dict[str, str] = {"idle": "Idle", "manual": "Manual", "closed_loop": "Closed loop",
                               "waypoint": "Waypoint", "frozen": "Frozen", HOLD: "Hold"}
STANDARD_MODES: dict[str, int] = {"waypoint": mavlink.MAV_STANDARD_MODE_MISSION}

# The vehicle's software version, announced in AUTOPILOT_VERSION.flight_sw_version: the first with the
# Blimp numbering of the modes.
VEHICLE_SW_VERSION = (0, 2, 0)


def flight_sw_version(version: tuple[int, int, int] = VEHICLE_SW_VERSION) -> int:
    """AUTOPILOT_VERSION.flight_sw_version of (major, minor, patch), MAVLink's packing: one byte each,
    then FIRMWARE_VERSION_TYPE_OFFICIAL."""
    major, minor, patch = version
    return major << 24 | minor << 16 | patch << 8 | mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL


def numbering_of_version(flight_sw: int) -> str:
    """The mode numbering of a vehicle of ours announcing this flight_sw_version (0: an older vehicle
    that announced none)."""
    major, minor, patch = flight_sw >> 24 & 0xFF, flight_sw >> 16 & 0xFF, flight_sw >> 8 & 0xFF
    return BLIMP if (major, minor, patch) >= VEHICLE_SW_VERSION else LEGACY


def mode_name(custom_mode: int, numbering: str = BLIMP) -> str:
    """The operating-mode name of a HEARTBEAT custom_mode in a numbering ('hold' for HOLD in the Blimp
    one, 'mode_N' for one we do not know)."""
    if numbering == BLIMP and custom_mode == HOLD_MODE:
        return HOLD
    return _TABLES[numbering].get(custom_mode, f"mode_{custom_mode}")


def mode_number(name: str, numbering: str = BLIMP) -> int:
    """The custom_mode of an operating-mode name in a numbering; ValueError naming it when unknown."""
    try:
        return _NUMBERS[numbering][name]
    except KeyError:
        raise ValueError(f"unknown mode {name!r}; known: {', '.join(_NUMBERS[numbering])}") from None
