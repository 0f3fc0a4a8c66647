"""Low-level controller gain sets: Table 3-1 presets in the thesis' units, validation of
partial updates, and conversion to the SI parameter array the kernels read.

Gains are per thruster, in the thesis' units at this edge (angle loops in N/deg, N/(deg s),
N/(deg/s); speed in N/(m/s), N/m, N/(m/s^2); height in N/m, N/(m s), N/(m/s); the yaw-rate
loop of sec 4.2.5 in N/(deg/s), N/deg, N/(deg/s^2)) and SI inside (`to_params`).
Derivative-filter cut-offs (Hz) travel with the gains under the key "filters": the field
GUI's heading, height and velocity filter cut-offs (Fig 4-2, 1 Hz each) plus the attitude
cut-off for the roll and pitch rates (not in the GUI; 5 Hz, a light smoothing of the 20 Hz IMU).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from control.layout import (
    F_ATTITUDE,
    F_HEADING,
    F_HEIGHT,
    F_VELOCITY,
    L_HEIGHT,
    L_PITCH,
    L_ROLL,
    L_SPEED,
    L_YAW,
    L_YAW_RATE,
    P_CUTOFF,
    P_GAIN,
    P_HOVER_TRIM,
    P_THRUST_MAX,
    PARAMS_SIZE,
)

LOOPS: tuple[str, ...] = ("roll", "pitch", "yaw", "speed", "height", "yaw_rate")
TERMS: tuple[str, ...] = ("P", "I", "D")
FILTERS: tuple[str, ...] = ("attitude_hz", "heading_hz", "height_hz", "velocity_hz")
LOOP_INDEX = {"roll": L_ROLL, "pitch": L_PITCH, "yaw": L_YAW, "speed": L_SPEED,
              "height": L_HEIGHT, "yaw_rate": L_YAW_RATE}
FILTER_INDEX = {"attitude_hz": F_ATTITUDE, "heading_hz": F_HEADING, "height_hz": F_HEIGHT,
                "velocity_hz": F_VELOCITY}

_ANGLE_UNITS = ("N/deg", "N/(deg s)", "N/(deg/s)")
GAIN_UNITS: dict[str, tuple[str, str, str]] = {
    "roll": _ANGLE_UNITS, "pitch": _ANGLE_UNITS, "yaw": _ANGLE_UNITS,
    "speed": ("N/(m/s)", "N/m", "N/(m/s^2)"),
    "height": ("N/m", "N/(m s)", "N/(m/s)"),
    "yaw_rate": ("N/(deg/s)", "N/deg", "N/(deg/s^2)"),
}
_DEG = 180.0 / math.pi
# factor from the thesis unit to SI (per rad instead of per deg)
_TO_SI = {"roll": _DEG, "pitch": _DEG, "yaw": _DEG, "speed": 1.0, "height": 1.0, "yaw_rate": _DEG}
# upper bound of each term in thesis units (lower bound 0: a negative gain flips a loop's sign)
GAIN_MAX: dict[str, tuple[float, float, float]] = {
    "roll": (2.0, 2.0, 2.0), "pitch": (2.0, 2.0, 2.0), "yaw": (2.0, 2.0, 2.0),
    "speed": (20.0, 20.0, 20.0), "height": (20.0, 20.0, 20.0), "yaw_rate": (2.0, 2.0, 2.0),
}
CUTOFF_RANGE_HZ = (0.01, 25.0)  # up to the Nyquist frequency of the 50 Hz controller

THRUST_MAX_N = 10.0  # per thruster; assumed (mk2-parameters.md: not given in the thesis)
HOVER_TRIM_N = 6.91 / 4.0  # sec 4.2.2: measured total up-thrust in hover 6.91 N, per thruster

_YAW_RATE = {"P": 0.05, "I": 0.05, "D": 0.0}  # sec 4.2.5, eq 4.8; not part of Table 3-1
_FILTER_DEFAULTS = {"attitude_hz": 5.0, "heading_hz": 1.0, "height_hz": 1.0, "velocity_hz": 1.0}
PRESETS: dict[str, dict[str, dict[str, float]]] = {
    "retuned": {  # Table 3-1, re-tuned columns (default)
        "roll": {"P": 0.02, "I": 0.0, "D": 0.05},
        "pitch": {"P": 0.05, "I": 0.03, "D": 0.1},
        "yaw": {"P": 0.25, "I": 0.0, "D": 0.1},
        "speed": {"P": 0.8, "I": 0.5, "D": 1.2},
        "height": {"P": 0.7, "I": 0.05, "D": 1.5},
        "yaw_rate": dict(_YAW_RATE),
        "filters": dict(_FILTER_DEFAULTS),
    },
    "as_in_8": {  # Table 3-1, "PID gains as in [8]" (Peddiraju)
        "roll": {"P": 0.05, "I": 0.01, "D": 0.07},
        "pitch": {"P": 0.28, "I": 0.0, "D": 0.22},
        "yaw": {"P": 0.25, "I": 0.0, "D": 0.1},
        "speed": {"P": 0.75, "I": 0.0, "D": 0.0},
        "height": {"P": 0.37, "I": 0.0, "D": 0.25},
        "yaw_rate": dict(_YAW_RATE),
        "filters": dict(_FILTER_DEFAULTS),
    },
}
DEFAULT_PRESET = "retuned"


def _number(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{field}: must be a finite number, got {value!r}")
    return float(value)


def _checked_gain(loop: str, term: str, value: Any) -> float:
    x = _number(f"{loop}.{term}", value)
    hi = GAIN_MAX[loop][TERMS.index(term)]
    if not 0.0 <= x <= hi:
        unit = GAIN_UNITS[loop][TERMS.index(term)]
        raise ValueError(f"{loop}.{term}: {x:g} is out of range [0, {hi:g}] {unit}")
    return x


def _checked_cutoff(name: str, value: Any) -> float:
    x = _number(f"filters.{name}", value)
    lo, hi = CUTOFF_RANGE_HZ
    if not lo <= x <= hi:
        raise ValueError(f"filters.{name}: {x:g} is out of range [{lo:g}, {hi:g}] Hz")
    return x


def _section(key: str, value: Any, names: tuple[str, ...]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{key}: must be an object of {', '.join(names)}, got {value!r}")
    for name in value:
        if name not in names:
            raise ValueError(f"{key}.{name}: unknown (expected one of {', '.join(names)})")
    return value


class GainSet:
    """An immutable, validated set of LLC gains (thesis units) and filter cut-offs (Hz)."""

    def __init__(self, values: Mapping[str, Any]):
        """Build from a complete dict shaped like a preset; raises ValueError naming the field."""
        base = {loop: {term: math.nan for term in TERMS} for loop in LOOPS}
        base["filters"] = {name: math.nan for name in FILTERS}
        self._values = _merged(base, values)
        missing = [f"{k}.{n}" for k, sec in self._values.items() for n, v in sec.items()
                   if math.isnan(v)]
        if missing:
            raise ValueError(f"{missing[0]}: missing")

    @classmethod
    def preset(cls, name: str = DEFAULT_PRESET) -> GainSet:
        """A named preset: "retuned" (Table 3-1 re-tuned, default) or "as_in_8"."""
        if name not in PRESETS:
            raise ValueError(f"preset: unknown {name!r} (expected one of {', '.join(PRESETS)})")
        return cls(PRESETS[name])

    def updated(self, update: Mapping[str, Any]) -> GainSet:
        """A new set with a partial update applied, e.g. {"height": {"P": 0.5}} or
        {"filters": {"height_hz": 2.0}}; raises ValueError naming the first bad field."""
        return GainSet(_merged(self._values, update))

    def as_dict(self) -> dict[str, dict[str, float]]:
        """A deep copy in thesis units, shaped like `PRESETS[...]`."""
        return {key: dict(sec) for key, sec in self._values.items()}

    def gain(self, loop: str, term: str) -> float:
        """One gain in thesis units."""
        return self._values[loop][term]

    def changes(self, new: GainSet) -> list[dict[str, Any]]:
        """Every field that differs in `new`: [{"loop", "term", "old", "new"}, ...]."""
        return [{"loop": key, "term": name, "old": old, "new": new._values[key][name]}
                for key, sec in self._values.items() for name, old in sec.items()
                if new._values[key][name] != old]

    def to_params(self, thrust_max_n: float = THRUST_MAX_N,
                  hover_trim_n: float = HOVER_TRIM_N) -> np.ndarray:
        """The SI parameter array of the LLC kernels (layout P_*, see control.layout)."""
        thrust_max_n = _number("thrust_max_n", thrust_max_n)
        hover_trim_n = _number("hover_trim_n", hover_trim_n)
        if thrust_max_n <= 0.0:
            raise ValueError(f"thrust_max_n: must be > 0 N, got {thrust_max_n:g}")
        if not 0.0 <= hover_trim_n <= thrust_max_n:
            raise ValueError(f"hover_trim_n: {hover_trim_n:g} is out of range [0, {thrust_max_n:g}] N")
        params = np.zeros(PARAMS_SIZE)
        for loop, index in LOOP_INDEX.items():
            for t, term in enumerate(TERMS):
                params[P_GAIN + 3 * index + t] = self._values[loop][term] * _TO_SI[loop]
        for name, index in FILTER_INDEX.items():
            params[P_CUTOFF + index] = self._values["filters"][name]
        params[P_THRUST_MAX] = thrust_max_n
        params[P_HOVER_TRIM] = hover_trim_n
        return params

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GainSet) and other._values == self._values

    def __repr__(self) -> str:
        return f"GainSet({self._values!r})"


def _merged(current: Mapping[str, Mapping[str, float]], update: Mapping[str, Any]) -> dict:
    """`current` with `update` applied, every updated field validated."""
    if not isinstance(update, Mapping):
        raise ValueError(f"gains: must be an object keyed by loop, got {update!r}")
    out = {key: dict(sec) for key, sec in current.items()}
    for key, section in update.items():
        if key == "filters":
            for name, value in _section(key, section, FILTERS).items():
                out[key][name] = _checked_cutoff(name, value)
        elif key in LOOPS:
            for term, value in _section(key, section, TERMS).items():
                out[key][term] = _checked_gain(key, term, value)
        else:
            raise ValueError(f"{key}: unknown loop (expected one of {', '.join(LOOPS)}, filters)")
    return out
