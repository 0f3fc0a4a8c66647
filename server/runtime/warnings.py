"""Warnings read off the samples, as events when they start and when they clear.

Besides the flight-log columns a rule may read a row's own keys (`ROW_KEYS`, given by
`warning_input`): NO_ORIGIN (a MAVLink position that cannot be placed yet) and GEOFENCE_BREACH
(the guidance' geofence failsafe holds the airship: its breach message, set by the source while
it holds, until the mode changes).

A condition must hold (or be gone) for `HOLD_S` of flight time before it is reported, so a single
saturated tick does not flood the log. Checked per sample: a handful of comparisons.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from control.gains import THRUST_MAX_N
from telemetry.columns import THRUSTERS
from telemetry.mavlink.decoder import NO_ORIGIN  # a row's key (not a column): lat/lon cannot be placed yet

HOLD_S = 0.5
SERVO_LIMIT_DEG = 90.0 - 0.05  # sec 3.2: servos reach +-90 deg
MIN_GPS_SATS = 4
LOW_BATTERY_V = {"battery_cpu_v": 7.0, "battery_motor_v": 10.5}  # 2S and 3S LiPo at 3.5 V per cell
GEOFENCE_BREACH = "geofence_breach"  # a row's key (not a column): the breach message while the guidance holds
ROW_KEYS = (NO_ORIGIN, GEOFENCE_BREACH)


def warning_input(clean: dict[str, Any], row: dict[str, Any]) -> dict[str, Any]:
    """What the rules read of a source row: its flight-log fields (`clean`) and its ROW_KEYS."""
    flags = {key: row[key] for key in ROW_KEYS if row.get(key)}
    return {**clean, **flags} if flags else clean


def _saturated_thrusters(s: dict[str, Any]) -> str | None:
    hit = [i for i in THRUSTERS if (s.get(f"thrust{i}_cmd_n") or 0.0) >= THRUST_MAX_N - 1e-6]
    return f"thrust saturation: thruster {', '.join(map(str, hit))} at {THRUST_MAX_N:g} N" if hit else None


def _servo_limit(s: dict[str, Any]) -> str | None:
    if s.get("mode") == "idle":
        return None
    hit = [i for i in THRUSTERS if abs(s.get(f"servo{i}_cmd_deg") or 0.0) >= SERVO_LIMIT_DEG]
    return f"servo at its limit: thruster {', '.join(map(str, hit))}" if hit else None


def _gps_lost(s: dict[str, Any]) -> str | None:
    sats = s.get("gps_sats")
    if sats is not None and sats < MIN_GPS_SATS:
        return f"GPS lost: {sats} satellites"
    return "GPS lost: no position" if s.get("north_m") is None else None


def _low_battery(s: dict[str, Any]) -> str | None:
    low = [f"{key.split('_')[1]} {s[key]:.2f} V" for key, limit in LOW_BATTERY_V.items()
           if s.get(key) is not None and s[key] < limit]
    return f"low battery: {', '.join(low)}" if low else None


def _no_origin(s: dict[str, Any]) -> str | None:
    if not s.get(NO_ORIGIN):
        return None
    return ("no origin: the vehicle's GLOBAL_POSITION_INT cannot be placed until its HOME_POSITION or a "
            "GPS fix arrives (or give the station an origin)")


def _geofence_breach(s: dict[str, Any]) -> str | None:
    return s.get(GEOFENCE_BREACH) or None


RULES: dict[str, Callable[[dict[str, Any]], str | None]] = {
    "thrust_saturation": _saturated_thrusters, "servo_limit": _servo_limit,
    "gps_lost": _gps_lost, "low_battery": _low_battery, NO_ORIGIN: _no_origin,
    GEOFENCE_BREACH: _geofence_breach,
}


class WarningMonitor:
    """Feed it every sample; it returns the warning events (raised or cleared) the sample causes."""

    def __init__(self) -> None:
        self.active: dict[str, str] = {}  # code -> message of a reported warning
        self._since: dict[str, float] = {}  # code -> flight time its state started to differ

    def check(self, sample: dict[str, Any]) -> list[dict[str, Any]]:
        t = sample.get("t_s") or 0.0
        events = []
        for code, rule in RULES.items():
            message = rule(sample)
            if (message is not None) == (code in self.active):
                self._since.pop(code, None)
                continue
            since = self._since.setdefault(code, t)
            if t - since < HOLD_S:
                continue
            del self._since[code]
            if message is not None:
                self.active[code] = message
                events.append({"code": code, "active": True, "message": message})
            else:
                events.append({"code": code, "active": False, "message": f"cleared: {self.active.pop(code)}"})
        return events
