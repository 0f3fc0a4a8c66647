"""Joystick setpoints <-> MANUAL_CONTROL, the scaling both ends of the link share.

The ground station's joystick gives absolute setpoints (the operator's yaw, forward speed and
height; optionally roll and pitch), and the airship's low-level controller tracks exactly those,
so each MANUAL_CONTROL axis carries one setpoint, scaled to the axis' range:

| axis | setpoint | full scale |
|---|---|---|
| x | forward speed u_mps | -1000..1000 = -U_MAX..+U_MAX m/s |
| y | roll_deg | -1000..1000 = -ANGLE_MAX..+ANGLE_MAX deg |
| s (extension bit 0) | pitch_deg | -1000..1000 = -ANGLE_MAX..+ANGLE_MAX deg |
| r | yaw_deg | -1000..1000 = -180..+180 deg |
| z | height_m | 0..1000 = 0..HEIGHT_MAX m |

An axis set to INT16_MAX (32767) carries no setpoint: the vehicle keeps its current one.
"""

from __future__ import annotations

from typing import Any

U_MAX_MPS = 2.0
ANGLE_MAX_DEG = 20.0
YAW_MAX_DEG = 180.0
HEIGHT_MAX_M = 20.0
FULL = 1000
INVALID = 32767
PITCH_EXTENSION = 1  # MANUAL_CONTROL.enabled_extensions bit 0: the 's' axis is valid

# setpoint -> (axis, low, high) with low..high mapped to -1000..1000 (z: 0..1000)
AXES: dict[str, tuple[str, float, float]] = {
    "u_mps": ("x", -U_MAX_MPS, U_MAX_MPS),
    "roll_deg": ("y", -ANGLE_MAX_DEG, ANGLE_MAX_DEG),
    "pitch_deg": ("s", -ANGLE_MAX_DEG, ANGLE_MAX_DEG),
    "yaw_deg": ("r", -YAW_MAX_DEG, YAW_MAX_DEG),
    "height_m": ("z", 0.0, HEIGHT_MAX_M),
}


def _axis_value(setpoint: str, value: float) -> int:
    axis, low, high = AXES[setpoint]
    if setpoint == "yaw_deg":
        value = (value + 180.0) % 360.0 - 180.0
    value = min(max(value, low), high)
    if axis == "z":
        return int(round(FULL * (value - low) / (high - low)))
    return int(round(FULL * (2.0 * (value - low) / (high - low) - 1.0)))


def _setpoint_value(setpoint: str, raw: int) -> float:
    axis, low, high = AXES[setpoint]
    if axis == "z":
        return low + (high - low) * raw / FULL
    return low + (high - low) * (raw / FULL + 1.0) / 2.0


def manual_control_fields(setpoints: dict[str, float]) -> dict[str, int]:
    """MANUAL_CONTROL fields (x, y, z, r, s, enabled_extensions) for a partial set of setpoints;
    ValueError naming an unknown setpoint."""
    unknown = set(setpoints) - set(AXES)
    if unknown:
        raise ValueError(f"unknown joystick setpoint(s) {sorted(unknown)}; known: {', '.join(AXES)}")
    fields = {axis: INVALID for axis, _, _ in AXES.values()}
    for setpoint, value in setpoints.items():
        fields[AXES[setpoint][0]] = _axis_value(setpoint, float(value))
    fields["enabled_extensions"] = PITCH_EXTENSION if "pitch_deg" in setpoints else 0
    if not fields["enabled_extensions"]:
        fields["s"] = 0
    return fields


def setpoints_from_manual_control(msg: Any) -> dict[str, float]:
    """The setpoints a MANUAL_CONTROL message carries (axes at INT16_MAX or out of range skipped)."""
    setpoints = {}
    for setpoint, (axis, _, _) in AXES.items():
        if axis == "s" and not msg.enabled_extensions & PITCH_EXTENSION:
            continue
        raw = getattr(msg, axis)
        if raw == INVALID or not (0 if axis == "z" else -FULL) <= raw <= FULL:
            continue
        setpoints[setpoint] = _setpoint_value(setpoint, raw)
    return setpoints
