"""The controller's gains as MAVLink parameters: one name per loop and term (16 chars at most).

| parameter | gain (thesis units, per thruster) |
|---|---|
| LLC_ROLL_P, _I, _D | roll loop: N/deg, N/(deg s), N/(deg/s) |
| LLC_PTCH_P, _I, _D | pitch loop: N/deg, N/(deg s), N/(deg/s) |
| LLC_YAW_P, _I, _D | yaw loop: N/deg, N/(deg s), N/(deg/s) |
| LLC_SPD_P, _I, _D | forward-speed loop: N/(m/s), N/m, N/(m/s^2) |
| LLC_HGT_P, _I, _D | height loop: N/m, N/(m s), N/(m/s) |
| LLC_YAWR_P, _I, _D | yaw-rate loop (sec 4.2.5): N/(deg/s), N/deg, N/(deg/s^2) |
| FLT_ATT_HZ, FLT_HDG_HZ, FLT_HGT_HZ, FLT_VEL_HZ | derivative-filter cut-offs, Hz (attitude, heading, height, velocity) |

Each maps to a (section, key) of the controller's gain dict ({"height": {"P": 0.7}, "filters":
{"height_hz": 1.0}, ...}); values travel as MAV_PARAM_TYPE_REAL32.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

LOOP_CODES: dict[str, str] = {
    "roll": "ROLL", "pitch": "PTCH", "yaw": "YAW", "speed": "SPD", "height": "HGT", "yaw_rate": "YAWR",
}
TERMS = ("P", "I", "D")
FILTER_PARAMS: dict[str, str] = {
    "attitude_hz": "FLT_ATT_HZ", "heading_hz": "FLT_HDG_HZ",
    "height_hz": "FLT_HGT_HZ", "velocity_hz": "FLT_VEL_HZ",
}

PARAMS: dict[str, tuple[str, str]] = {
    **{f"LLC_{code}_{term}": (loop, term) for loop, code in LOOP_CODES.items() for term in TERMS},
    **{name: ("filters", key) for key, name in FILTER_PARAMS.items()},
}
PARAM_NAMES: dict[tuple[str, str], str] = {path: name for name, path in PARAMS.items()}


def params_from_gains(gains: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """Parameter name -> value for every gain the table names, in table order."""
    return {name: float(gains[section][key]) for name, (section, key) in PARAMS.items()
            if section in gains and key in gains[section]}


def gains_update(name: str, value: Any) -> dict[str, dict[str, float]]:
    """The partial gain update a PARAM_SET asks for; ValueError naming an unknown or non-finite one."""
    try:
        section, key = PARAMS[name]
    except KeyError:
        raise ValueError(f"unknown parameter {name!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    return {section: {key: float(value)}}


def updates_as_params(update: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """A partial gain update ({"height": {"P": 0.5}}) as parameter name -> value;
    ValueError naming a field that has no parameter."""
    out = {}
    for section, values in update.items():
        for key, value in values.items():
            name = PARAM_NAMES.get((section, key))
            if name is None:
                raise ValueError(f"{section}.{key}: no MAVLink parameter carries it")
            out[name] = float(value)
    return out
