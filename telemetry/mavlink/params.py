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
| HLC_LAW | guidance law: 0 dynamics-based (sec 3.3.2), 1 ghost vehicle (sec 3.3.1) |
| HLC_KP_CHI, HLC_KP_ETA, HLC_KP_H | K_P_chi, K_P_eta, K_P_h, 1/s |
| HLC_CHI_MAX, HLC_ETA_MAX | chi~_max, eta^_max, deg |
| HLC_A, HLC_B | a, b, 1/m |
| HLC_PSI_RATE, HLC_THT_RATE | psi_d and theta_d rate limits, deg/s |
| HLC_THT_MAX | theta_d limit, deg |
| HLC_U_D, HLC_PHI_D | desired forward speed m/s, desired roll deg |
| HLC_SWITCH_R, HLC_LOOKAHEAD | wayline switch radius, ghost look-ahead Delta, m |
| HLC_MIN_GS | ground speed below which the course angles fall back to yaw and pitch, m/s |
| HLC_TURN_ANTIC | turn anticipation, 0 (the law as printed) to 1 (u_d cut at the turns) |

Each maps to a (section, key) of the controller's settings: the gain dict ({"height": {"P":
0.7}, "filters": {"height_hz": 1.0}, ...}) and, under "guidance", the guidance settings
(control.guidance.GuidanceConfig fields). Values travel as MAV_PARAM_TYPE_REAL32.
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

GUIDANCE_PARAMS: dict[str, str] = {
    "law": "HLC_LAW", "kp_chi": "HLC_KP_CHI", "kp_eta": "HLC_KP_ETA", "kp_h": "HLC_KP_H",
    "chi_max_deg": "HLC_CHI_MAX", "a_per_m": "HLC_A", "eta_max_deg": "HLC_ETA_MAX", "b_per_m": "HLC_B",
    "psi_rate_max_dps": "HLC_PSI_RATE", "theta_rate_max_dps": "HLC_THT_RATE",
    "theta_max_deg": "HLC_THT_MAX", "u_d_mps": "HLC_U_D", "phi_d_deg": "HLC_PHI_D",
    "switch_radius_m": "HLC_SWITCH_R", "lookahead_m": "HLC_LOOKAHEAD",
    "min_ground_speed_mps": "HLC_MIN_GS", "turn_anticipation": "HLC_TURN_ANTIC",
}
LAWS = ("dynamic", "ghost")  # HLC_LAW 0, 1

PARAMS: dict[str, tuple[str, str]] = {
    **{f"LLC_{code}_{term}": (loop, term) for loop, code in LOOP_CODES.items() for term in TERMS},
    **{name: ("filters", key) for key, name in FILTER_PARAMS.items()},
    **{name: ("guidance", key) for key, name in GUIDANCE_PARAMS.items()},
}
PARAM_NAMES: dict[tuple[str, str], str] = {path: name for name, path in PARAMS.items()}


def params_from_gains(gains: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """Parameter name -> value for every setting the table names, in table order."""
    return {name: _wire_value(key, gains[section][key]) for name, (section, key) in PARAMS.items()
            if section in gains and key in gains[section]}


def _wire_value(key: str, value: Any) -> float:
    return float(LAWS.index(value)) if key == "law" else float(value)


def gains_update(name: str, value: Any) -> dict[str, dict[str, float]]:
    """The partial gain update a PARAM_SET asks for; ValueError naming an unknown or non-finite one."""
    try:
        section, key = PARAMS[name]
    except KeyError:
        raise ValueError(f"unknown parameter {name!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    if key == "law":
        if value not in range(len(LAWS)):
            raise ValueError(f"{name}: must be 0 (dynamic) or 1 (ghost), got {value!r}")
        return {section: {key: LAWS[int(value)]}}
    return {section: {key: float(value)}}


def refusal_text(name: str, value: float, exc: ValueError) -> str:
    """Why a PARAM_SET of `name` to `value` was refused, naming the parameter and its limit, for a
    STATUSTEXT: "LLC_ROLL_P: 999 is out of range [0, 2] N/deg" (the controller's own message, with the
    parameter's name for the setting's)."""
    errors = getattr(exc, "errors", None)
    if callable(errors):  # pydantic's ValidationError (a guidance setting): its first complaint
        first = errors()[0]["msg"]
        return f"{name}: {value:g} {first.replace('Input should be', 'must be')}"
    text = str(exc).splitlines()[0] if str(exc) else "refused"
    section, key = PARAMS.get(name, ("", ""))
    for prefix in (f"{section}.{key}:", f"{key}:"):
        if text.startswith(prefix):
            return f"{name}:{text[len(prefix):]}"
    return text if text.startswith(name) else f"{name}: {text}"


def updates_as_params(update: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """A partial gain update ({"height": {"P": 0.5}}) as parameter name -> value;
    ValueError naming a field that has no parameter."""
    out = {}
    for section, values in update.items():
        for key, value in values.items():
            name = PARAM_NAMES.get((section, key))
            if name is None:
                raise ValueError(f"{section}.{key}: no MAVLink parameter carries it")
            out[name] = _wire_value(key, value)
    return out
