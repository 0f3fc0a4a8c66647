"""Model parameters from a flight log, by output error (`airship-gs identify`).

The model flies the log: in segments of `SEGMENT_S` seconds, each started from the logged state
(position, attitude, body velocities, rates and the thrusters' actual thrust and servo angle),
under the logged thrust and servo COMMANDS (thrust{i}_cmd_n, servo{i}_cmd_deg), each held over
its tick as the flight software held it, in the logged wind (wind_*_mps, moving linearly from
tick to tick). The commands, not the actuator states, are the inputs: the thrust lag and the
servo's rate limit are part of the model (tau_thrust can be fitted), the command is exactly what
the thrusters were given over each tick, whereas the actuator states are samples of a signal
that moves within the tick. On a simulated log the true parameters reproduce it to 1e-13.
An open-loop airship is unstable, so one long open-loop run would diverge whatever the
parameters: short segments keep each one near the log.

`identify` minimises the weighted error of the logged body velocities u, v, w, rates p, q, r,
roll, pitch, yaw and height (each channel divided by the noise of the sensor that gives it,
`CHANNEL_SIGMA`) over the fitted parameters with `scipy.optimize.least_squares` (trust region
reflective, within bounds from physics, `bounds_for`). Each evaluation flies the segments under
the parameters and under one forward-difference perturbation of each, in ONE compiled call
(`flight.open_loop.fly_segments`: one airship per segment and parameter set), and hands
least_squares the Jacobian it made on the way.

Confidence intervals (95 %): value +- 1.96 sd, the variance the larger of
- s^2 (J^T J)^-1, J the weighted Jacobian, s^2 the weighted residual variance RSS / (n - p),
  but at least 1: a log is never better than its sensors, so a simulated (noise-free) log is
  judged as if it had the sensors' noise (`CHANNEL_SIGMA`);
- the segment-clustered (sandwich) variance A^-1 (sum_s g_s g_s^T) A^-1, A = J^T J, g_s = J_s^T r_s
  of segment s: residuals within a segment are correlated (model error, turbulence), the
  segments nearly independent, and the first formula would then be too narrow.
The correlation matrix is that of s^2 (J^T J)^-1.

Verdict, per parameter:
- "poorly identified: the log does not excite it at all, fly ..." when its column of J is zero
  (no residual moves with it);
- "poorly identified: ..., fly ..." when the interval's half-width exceeds 25 % of the fitted
  value (of `RESOLUTION` instead, for a component that may be near 0: the CG offsets, J's
  off-diagonal); the verdict names the parameter it is most correlated with when |r| > 0.95
  (a collinear pair: the log cannot tell them apart);
- "identified" otherwise.
`params` keeps the preset's value of a poorly identified parameter, so that a saved preset
holds only what the log showed. The intervals cover the log's noise, not the model's error: a
parameter left at a wrong preset value biases the fitted ones beyond their intervals (fit it too).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flight.open_loop import (
    CHANNELS,
    N_CHANNELS,
    STATE_CHANNELS,
    fly_segments,
    initial_states,
    stack_models,
)
from flight.outputs import Outputs, UsageError
from sim.dynamics import build_model
from sim.params import PRESETS, ParamError, Params, load_params
from sim.plant import substeps

SEGMENT_S = 5.0  # length of one open-loop segment
MIN_LOG_S = 10.0  # a log (or window) shorter than this cannot be fitted
MAX_EVALUATIONS = 60
IC_STEP = 1e-3  # forward-difference step of an initial state, in its channel's sigma
STEP = 1e-6  # forward-difference step, relative to the parameter's scale
Z95 = 1.959963984540054
WIDE = 0.25  # a half-width above this fraction of the value: poorly identified
COLLINEAR = 0.95

# The noise of the sensor behind each channel (sim.sensors: the IMU's attitude and gyro noise,
# DGPS-grade velocity and height): the residual weights, and the floor of the residual variance.
CHANNEL_SIGMA = {"u_mps": 0.02, "v_mps": 0.02, "w_mps": 0.02, "p_dps": 0.2, "q_dps": 0.2, "r_dps": 0.2,
                 "roll_deg": 0.3, "pitch_deg": 0.3, "yaw_deg": 0.5, "height_m": 0.02}
SIGMA = np.array([CHANNEL_SIGMA[c] for c in CHANNELS])
YAW = CHANNELS.index("yaw_deg")
IC_SIGMA = np.array([CHANNEL_SIGMA[c] for c in STATE_CHANNELS])

THRUSTERS = (1, 2, 3, 4)
COMMAND_COLUMNS = (*(f"thrust{i}_cmd_n" for i in THRUSTERS), *(f"servo{i}_cmd_deg" for i in THRUSTERS))
ACTUATOR_COLUMNS = (*(f"thrust{i}_n" for i in THRUSTERS), *(f"servo{i}_deg" for i in THRUSTERS))
STATE_COLUMNS = ("north_m", "east_m", "height_m", "u_mps", "v_mps", "w_mps", "roll_deg", "pitch_deg",
                 "yaw_deg", "p_dps", "q_dps", "r_dps")
WIND_COLUMNS = ("wind_n_mps", "wind_e_mps", "wind_d_mps")
NEEDED_COLUMNS = ("t_s", *STATE_COLUMNS, *ACTUATOR_COLUMNS, *COMMAND_COLUMNS)

# ----- parameter keys ---------------------------------------------------------------------------
# The scalar parameters the equations of motion use (sim.dynamics.build_model), less the flags and
# the saturation limits (thrust_max, servo_max: the fit's derivatives are zero away from them).
SCALAR_KEYS = ("rho", "g", "mass", "volume", "A_f", "A_p", "m11", "m22", "m33", "C_d", "eta", "C_A0",
               "k_omega", "tau_thrust", "k_T", "k_Q", "I_t", "servo_rate")
AXES = {"x": 0, "y": 1, "z": 2}
POSITIVE = {"rho", "g", "mass", "volume", "A_f", "A_p", "tau_thrust", "k_T", "servo_rate"}
RESOLUTION = {"r_cg": 0.02, "J.off": 0.5}  # the floor under |value| in the width rule (m, kg m^2)
R_CG_RANGE = 0.5  # |r_cg component| <= 0.5 m: the CG within the gondola's reach of the CB
J_OFF_RANGE = 2.0  # kg m^2

HEAVINESS = "a drop test and a hover (sec 4.2.2-4.2.3: the heaviness)"
DROP = "a drop test (sec 4.2.3: thrust off from a hover at 12 m)"
YAW_SWEEP = "a yaw-rate sweep (sec 4.2.5: yaw-rate steps of 40-120 deg/s)"
SPEED_STEPS = "forward-speed steps (sec 4.2.4, 4.2.6.1)"
PITCH_STEPS = "pitch steps (sec 3.2.1)"
MANOEUVRES = {
    "rho": HEAVINESS, "g": HEAVINESS, "mass": HEAVINESS, "volume": HEAVINESS,
    "A_p": DROP, "C_d": DROP, "eta": DROP, "A_f": SPEED_STEPS, "C_A0": SPEED_STEPS, "m11": SPEED_STEPS,
    "m22": "a drop test or yaw turns at forward speed (sec 4.2.3, 4.2.6.2, 4.2.8)",
    "m33": YAW_SWEEP, "k_omega": YAW_SWEEP, "J.zz": YAW_SWEEP,
    "k_Q": "a yaw-rate sweep (sec 4.2.5, 4.2.7: the reaction torques)", "I_t": YAW_SWEEP, "k_T": YAW_SWEEP,
    "tau_thrust": "thrust steps (sec 4.2.6.1: height and speed steps)", "servo_rate": "fast servo steps",
    "r_cg.x": "a hover and pitch steps (sec 4.2.2)", "r_cg.y": "a hover and roll steps (sec 4.2.2)",
    "r_cg.z": PITCH_STEPS, "J.yy": PITCH_STEPS, "J.xx": "roll steps",
}


@dataclass(frozen=True)
class Key:
    """One fitted parameter: a scalar of Params, or a component of r_cg or J."""

    name: str  # as given: "C_d", "r_cg.z", "J.zz"
    field: str  # the Params field
    index: tuple[int, ...] = ()  # flat indices into the vector or matrix (both of a symmetric pair)

    def value(self, params: Params) -> float:
        raw = getattr(params, self.field)
        return float(raw[self.index[0]]) if self.index else float(raw)

    @property
    def manoeuvre(self) -> str:
        if self.field == "J" and self.index[0] not in (0, 4, 8):
            return "roll, pitch and yaw steps together"
        return MANOEUVRES[self.name if self.name in MANOEUVRES else self.field]


def parse_key(name: str) -> Key:
    """The Key of a KEY (mk2-parameters.md's key, or `r_cg.z`, `J.zz`); UsageError naming it."""
    known = f"known: {', '.join(SCALAR_KEYS)}, r_cg.x/y/z, J.xx/yy/zz/xy/xz/yz"
    base, _, part = name.partition(".")
    if base == "r_cg":
        if part not in AXES:
            raise UsageError(f"fit: {name}: give a component of r_cg: r_cg.x, r_cg.y or r_cg.z")
        return Key(name, "r_cg", (AXES[part],))
    if base == "J":
        if len(part) != 2 or any(a not in AXES for a in part):
            raise UsageError(f"fit: {name}: give a component of J: J.xx, J.yy, J.zz, J.xy, J.xz or J.yz")
        row, col = AXES[part[0]], AXES[part[1]]
        return Key(name, "J", tuple(sorted({3 * row + col, 3 * col + row})))
    if part or name not in SCALAR_KEYS:
        fields = {f.name for f in dataclasses.fields(Params)}
        why = "is not in the model's equations of motion" if name in fields else "unknown parameter"
        raise UsageError(f"fit: {name}: {why} ({known})")
    return Key(name, name)


def parse_keys(names: Sequence[str]) -> list[Key]:
    keys = [parse_key(n.strip()) for n in names if n.strip()]
    if not keys:
        raise UsageError("fit: name at least one parameter to fit")
    seen: set[tuple[str, tuple[int, ...]]] = set()
    for key in keys:
        if (key.field, key.index) in seen:
            raise UsageError(f"fit: {key.name} is named twice")
        seen.add((key.field, key.index))
    return keys


def scale_of(key: Key, initial: float) -> float:
    """The fit's unit of a parameter: its preset value, or a typical size where that may be 0."""
    if key.field == "r_cg":
        return max(abs(initial), 0.05)
    if key.field == "J" and key.index[0] not in (0, 4, 8):
        return max(abs(initial), 1.0)
    return abs(initial) if initial != 0 else max(abs(getattr(Params, key.field)), 1e-3)


def bounds_for(key: Key, initial: float) -> tuple[float, float]:
    """Physical bounds: the CG within R_CG_RANGE of the CB; J's diagonal positive and its
    off-diagonal within J_OFF_RANGE; positive quantities above 0.1 % of the preset's value,
    coefficients and added masses not negative; all at most sim.params.MAX_SCALE (100) times the
    Mk-II's value (what load_params accepts)."""
    from sim.params import MAX_SCALE

    if key.field == "r_cg":
        return -R_CG_RANGE, R_CG_RANGE
    if key.field == "J":
        if key.index[0] in (0, 4, 8):
            return 0.01 * initial, MAX_SCALE * initial
        return -J_OFF_RANGE, J_OFF_RANGE
    mk2 = float(getattr(Params, key.field))
    upper = MAX_SCALE * mk2 if mk2 > 0 else MAX_SCALE * max(initial, 1.0)
    return (1e-3 * initial if key.field in POSITIVE else 0.0), upper


def overrides(keys: Sequence[Key], values: Sequence[float], base: Params) -> dict[str, Any]:
    """The `params` overrides (by key, vectors whole) that set `keys` to `values` on `base`."""
    out: dict[str, Any] = {}
    for key, value in zip(keys, values):
        if not key.index:
            out[key.field] = float(value)
            continue
        vector = list(out.get(key.field, getattr(base, key.field)))
        for i in key.index:
            vector[i] = float(value)
        out[key.field] = vector
    if "J" in out:
        out["J"] = np.array(out["J"]).reshape(3, 3).tolist()
    return out


# ----- the log ----------------------------------------------------------------------------------
def load_log(source: str, db_url: str | None = None) -> dict[str, np.ndarray]:
    """The flight-log columns (by name, float arrays, NaN for a blank cell) of `source`: a CSV
    of the flight-log columns, a MAVLink .tlog, or `flight:ID` (a stored flight of the database
    at `db_url`). UsageError with one line naming what is wrong or missing: an unreadable file,
    no thrust or servo command columns, another missing channel, a log too short to fit, blank
    cells (NaN) in a needed channel, a tlog of a vehicle that is not an airship."""
    if source.startswith("flight:"):
        columns = _read_flight(source, db_url)
    else:
        path = Path(source)
        if not path.is_file():
            raise UsageError(f"{source}: no such file" if not path.exists() else f"{source}: is not a file")
        columns = _read_tlog(path) if path.suffix.lower() == ".tlog" else _read_csv(path)
    check_log(columns, source)
    return columns


def check_log(columns: Mapping[str, np.ndarray], name: str = "log") -> None:
    """UsageError naming the first thing that makes `columns` unusable for identification."""
    if not any(c in columns for c in COMMAND_COLUMNS[:4]) or not _has_values(columns, COMMAND_COLUMNS[0]):
        raise UsageError(f"{name}: no thrust columns (thrust1_cmd_n .. thrust4_cmd_n): nothing to fly "
                         "the model with")
    for column in NEEDED_COLUMNS:
        if column not in columns:
            raise UsageError(f"{name}: no {column} column (identification needs {', '.join(NEEDED_COLUMNS)})")
    t = np.asarray(columns["t_s"], dtype=float)
    if len(t) < 2 or not np.isfinite(t).all() or t[-1] - t[0] < MIN_LOG_S:
        span = t[-1] - t[0] if len(t) >= 2 and np.isfinite(t).all() else 0.0
        raise UsageError(f"{name}: too short: {span:.1f} s of samples; identification needs at "
                         f"least {MIN_LOG_S:g} s")
    if np.any(np.diff(t) <= 0):
        raise UsageError(f"{name}: t_s does not increase at t = {t[np.argmax(np.diff(t) <= 0)]:.3f} s")
    for column in NEEDED_COLUMNS[1:]:
        bad = ~np.isfinite(np.asarray(columns[column], dtype=float))
        if bad.any():
            raise UsageError(f"{name}: NaNs (blank cells) in {column}: {int(bad.sum())} samples, the "
                             f"first at t = {t[np.argmax(bad)]:.2f} s")


def _has_values(columns: Mapping[str, np.ndarray], column: str) -> bool:
    return column in columns and bool(np.isfinite(np.asarray(columns[column], dtype=float)).any())


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    from telemetry.csvlog import read_csv

    try:
        data = read_csv(path)
    except (OSError, UnicodeDecodeError, StopIteration, ValueError, IndexError) as exc:
        raise UsageError(f"{path}: not a flight-log CSV ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'empty'})") from None
    return {k: v for k, v in data.items() if isinstance(v, np.ndarray)}


def _read_tlog(path: Path) -> dict[str, np.ndarray]:
    """The samples a .tlog's vehicle sent (telemetry.mavlink.tlogread: the live link's decoder, one
    per ATTITUDE, timed here by its boot clock), resampled onto their mean period when the stream
    was irregular."""
    from telemetry.mavlink.decoder import SAMPLE_FIELDS
    from telemetry.mavlink.dialect import mavlink
    from telemetry.mavlink.tlogread import TlogError, read_tlog

    try:
        log = read_tlog(path)
    except OSError as exc:
        raise UsageError(f"{path}: {exc.strerror}") from None
    except TlogError as exc:
        raise UsageError(f"{path}: {exc}") from None
    rows, times, vehicle_type = log.samples, log.boot_s, log.vehicle_type
    if vehicle_type is None:
        raise UsageError(f"{path}: no vehicle HEARTBEAT: not a vehicle's tlog")
    if vehicle_type != mavlink.MAV_TYPE_AIRSHIP:
        kind = mavlink.enums["MAV_TYPE"][vehicle_type].name if vehicle_type in mavlink.enums["MAV_TYPE"] else \
            str(vehicle_type)
        what = "a quadcopter's" if vehicle_type == mavlink.MAV_TYPE_QUADROTOR else "not an airship's"
        raise UsageError(f"{path}: {what} log (HEARTBEAT type {kind}): the model is the Mk-II airship's")
    if not rows:
        raise UsageError(f"{path}: no ATTITUDE messages: no samples")
    numeric = [f for f in SAMPLE_FIELDS if f != "mode"]
    columns = {f: np.array([np.nan if r[f] is None else float(r[f]) for r in rows]) for f in numeric}
    columns["t_s"] = np.array(times)
    # the first samples before every stream has been heard (LOCAL_POSITION_NED before the first
    # ATTITUDE, the actuators' status) have blanks: the log starts at the first complete sample
    known = np.all([np.isfinite(columns[c]) for c in NEEDED_COLUMNS if c in columns], axis=0)
    first = int(np.argmax(known)) if known.any() else 0
    columns = {c: v[first:] for c, v in columns.items()}
    columns["t_s"] = columns["t_s"] - columns["t_s"][0]
    return resampled(columns)


def resampled(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`columns` on a uniform tick grid: as they are when t_s is uniform to 1 %, else onto the
    mean period (states linearly, commands held from the last sample)."""
    t = columns["t_s"]
    if len(t) < 3:
        return columns
    dt = np.diff(t)
    period = float(np.median(dt))
    if period > 0 and np.all(np.abs(dt - period) <= 0.01 * period):
        return columns
    period = (t[-1] - t[0]) / (len(t) - 1)
    if not period > 0:
        return columns
    grid = t[0] + period * np.arange(int((t[-1] - t[0]) / period + 1e-9) + 1)
    held = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)
    out = {"t_s": grid - grid[0]}
    for name, values in columns.items():
        if name == "t_s":
            continue
        out[name] = values[held] if name in COMMAND_COLUMNS else np.interp(grid, t, values)
    return out


def _read_flight(source: str, db_url: str | None) -> dict[str, np.ndarray]:
    """A stored flight's samples (the server's `samples` table, in time order)."""
    import sqlalchemy as sa

    from telemetry.columns import COLUMNS, TEXT_COLUMNS

    text = source.partition(":")[2]
    if not re.fullmatch(r"\d+", text):
        raise UsageError(f"{source}: expected flight:ID with a flight's number")
    if not db_url:
        raise UsageError(f"{source}: a stored flight needs the database's URL (--db URL)")
    flight_id = int(text)
    numeric = [c for c in COLUMNS if c not in TEXT_COLUMNS]
    samples = sa.table("samples", sa.column("flight_id"), sa.column("seq"), *(sa.column(c) for c in numeric))
    flights = sa.table("flights", sa.column("id"))
    try:
        engine = sa.create_engine(db_url)
    except (sa.exc.ArgumentError, ImportError) as exc:
        raise UsageError(f"--db: cannot use {db_url!r}: {exc}") from None
    try:
        with engine.connect() as conn:
            if conn.execute(sa.select(flights.c.id).where(flights.c.id == flight_id)).first() is None:
                raise UsageError(f"{source}: no such flight in the database")
            rows = conn.execute(sa.select(*(samples.c[c] for c in numeric))
                                .where(samples.c.flight_id == flight_id).order_by(samples.c.seq)).all()
    except sa.exc.SQLAlchemyError as exc:
        raise UsageError(f"--db: {str(exc).splitlines()[0]}") from None
    finally:
        engine.dispose()
    values = np.array(rows, dtype=float).reshape(len(rows), len(numeric)) if rows else np.zeros((0, len(numeric)))
    return {c: values[:, j] for j, c in enumerate(numeric)}


# ----- the fit ----------------------------------------------------------------------------------
@dataclass
class Identification:
    """What `identify` found: per key its preset (initial) and fitted value, 95 % interval and
    verdict; the correlation matrix; the residual RMS per channel before and after; and `params`,
    the overrides to save as params.json (a scenario's `params`: by key, vectors whole)."""

    keys: list[str]
    preset: str
    initial: list[float]
    fitted: list[float]
    interval: list[tuple[float, float]]
    correlation: list[list[float]]
    channels: list[str]
    rms_before: dict[str, float]
    rms_after: dict[str, float]
    verdicts: list[str]
    params: dict[str, Any]
    window: tuple[float, float]
    segments: int
    segment_s: float
    evaluations: int
    inputs: str = "commands (thrust{i}_cmd_n, servo{i}_cmd_deg)"
    notes: list[str] = field(default_factory=list)
    traces: dict[str, np.ndarray] = field(default_factory=dict, repr=False)  # for the plots

    def identified(self, key: str) -> bool:
        return self.verdicts[self.keys.index(key)] == "identified"

    def table(self) -> str:
        """The fitted parameters (key, preset, fitted, 95 % interval, verdict) and the residual
        RMS per channel before and after, as text."""
        rows = [(k, _num(a), _num(b), f"[{_num(lo)}, {_num(hi)}]", v)
                for k, a, b, (lo, hi), v in zip(self.keys, self.initial, self.fitted, self.interval, self.verdicts)]
        out = _text_table(("key", "preset", "fitted", "95 % interval", "verdict"), rows)
        rms = [(c, _num(self.rms_before[c]), _num(self.rms_after[c])) for c in self.channels]
        return out + "\n\n" + _text_table(("channel", "RMS before", "RMS after"), rms)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe (an infinite or undefined interval end is None)."""
        return {
            "preset": self.preset, "window_s": list(self.window), "segments": self.segments,
            "segment_s": self.segment_s, "evaluations": self.evaluations, "inputs": self.inputs,
            "parameters": [{"key": k, "preset": _safe(a), "fitted": _safe(b), "interval": [_safe(lo), _safe(hi)],
                            "verdict": v, "identified": v == "identified"}
                           for k, a, b, (lo, hi), v in zip(self.keys, self.initial, self.fitted, self.interval,
                                                            self.verdicts)],
            "correlation": [[_safe(x) for x in row] for row in self.correlation],
            "rms": {c: {"before": _safe(self.rms_before[c]), "after": _safe(self.rms_after[c])}
                    for c in self.channels},
            "params": self.params, "notes": list(self.notes),
        }

    def write(self, folder: str | Path, outputs: Outputs | None = None) -> None:
        """params.json, report.md, before.png and after.png (the logged channels against the
        model's, with the preset's and the fitted parameters) in `folder`, all or none. With
        `outputs` (which reserved `output_paths(folder)`), into its files, committed by the caller."""
        folder = Path(folder)
        paths = output_paths(folder)
        if outputs is not None:
            self._write_into(outputs, paths)
            return
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"{folder}: {exc.strerror or exc}") from None
        with Outputs(*paths.values()) as own:
            self._write_into(own, paths)
            own.commit()

    def _write_into(self, outputs: Outputs, paths: Mapping[str, Path]) -> None:
        Path(outputs[paths["params"]]).write_text(json.dumps(self.params, indent=2) + "\n")
        Path(outputs[paths["report"]]).write_text(self.report())
        for label in ("before", "after"):
            self.plot(label, outputs[paths[label]])

    def report(self) -> str:
        lo, hi = self.window
        keys = self.keys
        corr = [["", *keys]] + [[k, *(f"{x:+.2f}" for x in row)] for k, row in zip(keys, self.correlation)]
        lines = ["# Model identification", "",
                 f"Preset `{self.preset}`, log window {lo:g}-{hi:g} s: {self.segments} open-loop segments of "
                 f"{self.segment_s:g} s, each from the logged state, under the logged {self.inputs}; "
                 f"{self.evaluations} batched evaluations (`airship-gs identify`, method: flight/identify.py).", "",
                 "| key | preset | fitted | 95 % interval | verdict |", "|---|---|---|---|---|"]
        lines += [f"| {k} | {_num(a)} | {_num(b)} | [{_num(l_)}, {_num(h_)}] | {v} |"
                  for k, a, b, (l_, h_), v in zip(keys, self.initial, self.fitted, self.interval, self.verdicts)]
        lines += ["", "Residual RMS per channel (logged minus simulated):", "",
                  "| channel | before (preset) | after (fitted) |", "|---|---|---|"]
        lines += [f"| {c} | {_num(self.rms_before[c])} | {_num(self.rms_after[c])} |" for c in self.channels]
        lines += ["", "Correlation of the estimates:", "", "| " + " | ".join(corr[0]) + " |",
                  "|" + "---|" * len(corr[0])]
        lines += ["| " + " | ".join(row) + " |" for row in corr[1:]]
        lines += ["", "`params.json` (a scenario's `params`; a poorly identified parameter keeps the preset's "
                  "value):", "", "```json", json.dumps(self.params, indent=2), "```"]
        if self.notes:
            lines += ["", "Notes:"] + [f"- {n}" for n in self.notes]
        lines += ["", "Logged against simulated, preset parameters:", "", "![before](before.png)", "",
                  "Fitted parameters:", "", "![after](after.png)"]
        return "\n".join(lines) + "\n"

    def plot(self, label: str, path: str | Path) -> None:
        """The logged channels and the model's segments (`label`: before or after) as a PNG."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t, logged, sim = self.traces["t"], self.traces["logged"], self.traces[label]
        fig, axes = plt.subplots(5, 2, figsize=(12, 11), sharex=True, layout="constrained")
        title = "preset parameters" if label == "before" else "fitted parameters"
        fig.suptitle(f"Logged (black) and simulated segments (colour), {title}")
        for c, ax in enumerate(axes.T.ravel()):
            ax.plot(t, logged[:, c], color="k", lw=0.8)
            ax.plot(t, sim[:, c], color="tab:red" if label == "before" else "tab:blue", lw=0.9)
            ax.set_ylabel(self.channels[c])
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
        fig.savefig(path, dpi=80, format="png")
        plt.close(fig)


def output_paths(folder: Path) -> dict[str, Path]:
    """The files `Identification.write` writes in `folder`."""
    return {"params": folder / "params.json", "report": folder / "report.md",
            "before": folder / "before.png", "after": folder / "after.png"}


def _safe(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _num(x: float) -> str:
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf" if x < 0 else "nan"
    return f"{x:.4g}"


def _text_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


class _Problem:
    """The segments of a log window and the batched flights of parameter sets and initial states
    over them."""

    def __init__(self, columns: Mapping[str, np.ndarray], keys: list[Key], base: Params, preset: str,
                 t_from: float | None, t_to: float | None, segment_s: float) -> None:
        t = np.asarray(columns["t_s"], dtype=float)
        dt = float(np.median(np.diff(t)))
        lo = t[0] if t_from is None else t_from
        hi = t[-1] if t_to is None else t_to
        if hi <= lo:
            raise UsageError(f"--from/--to: the window {lo:g}-{hi:g} s is empty")
        i0 = int(np.searchsorted(t, lo - 1e-9))
        i1 = int(np.searchsorted(t, hi + 1e-9, side="right")) - 1
        length = max(1, int(round(segment_s / dt)))
        n_seg = (i1 - i0) // length if i1 > i0 else 0
        if i1 <= i0 or t[i1] - t[i0] < MIN_LOG_S or n_seg < 2:
            span = t[i1] - t[i0] if i1 > i0 else 0.0
            raise UsageError(f"--from/--to: too short: {span:.1f} s of the log in {lo:g}-{hi:g} s; "
                             f"identification needs at least {MIN_LOG_S:g} s")
        self.keys, self.base, self.preset = keys, base, preset
        self.dt, self.sub, self.length = dt, substeps(dt), length
        self.starts = (i0 + length * np.arange(n_seg)).astype(np.int64)
        self.window = (float(t[i0]), float(t[self.starts[-1] + length]))
        cols = {c: np.asarray(columns[c], dtype=float) for c in NEEDED_COLUMNS}
        self.ic_logged = np.stack([cols[c][self.starts] for c in STATE_CHANNELS], axis=1)  # S x 10
        self.north, self.east = cols["north_m"][self.starts], cols["east_m"][self.starts]
        self.act0 = np.ascontiguousarray(np.stack([cols[c][self.starts] if "thrust" in c else
                                                   np.radians(cols[c][self.starts]) for c in ACTUATOR_COLUMNS]))
        self.cmds = np.ascontiguousarray(np.stack([cols[c] if "thrust" in c else np.radians(cols[c])
                                                   for c in COMMAND_COLUMNS], axis=1))
        self.notes: list[str] = []
        if all(_has_values(columns, c) for c in WIND_COLUMNS):
            wind = np.stack([np.asarray(columns[c], dtype=float) for c in WIND_COLUMNS], axis=1)
            blank = ~np.isfinite(wind).all(axis=1)
            if blank.any():
                self.notes.append(f"wind: {int(blank.sum())} samples blank, taken as still air")
                wind[blank] = 0.0
        else:
            wind = np.zeros((len(t), 3))
            self.notes.append("wind: not logged, taken as still air")
        self.winds = np.ascontiguousarray(wind)
        index = self.starts[:, None] + 1 + np.arange(length)[None, :]  # the ticks each segment is compared at
        self.logged = np.stack([cols[c][index] for c in CHANNELS], axis=-1)  # S x L x C
        self.t = t[index]
        self.flights = 0

    def params_for(self, values: Sequence[float]) -> Params:
        try:
            return load_params(self.preset, {**PRESETS[self.preset],
                                             **overrides(self.keys, values, self.base)})
        except ParamError as exc:
            raise UsageError(f"fit: {exc}") from None

    def fly(self, value_sets: Sequence[Sequence[float]], ic_sets: Sequence[np.ndarray]) -> np.ndarray:
        """The channels (P x S x L x C) of every segment under each parameter set, from each set's
        initial states (S x 10, STATE_CHANNELS), in one batch."""
        models = stack_models([build_model(self.params_for(v)) for v in value_sets])
        x0 = np.ascontiguousarray(np.stack([initial_states(ic, self.north, self.east) for ic in ic_sets]))
        out = np.empty((len(value_sets), len(self.starts), self.length, N_CHANNELS))
        fly_segments(x0, self.act0, self.cmds, self.winds, self.starts, self.length, self.dt, self.sub,
                     models, out)
        self.flights += 1
        return out

    def errors(self, sim: np.ndarray) -> np.ndarray:
        """Simulated minus logged (the yaw error wrapped), in the channels' units: ... x S x L x C."""
        error = sim - self.logged
        error[..., YAW] = (error[..., YAW] + 180.0) % 360.0 - 180.0
        return error


def identify(columns: Mapping[str, np.ndarray], fit: Sequence[str], preset: str = "mk2",
             t_from: float | None = None, t_to: float | None = None,
             progress: Callable[[float], None] | None = None, segment_s: float = SEGMENT_S) -> Identification:
    """Fit the parameters `fit` (keys, `parse_key`) of `preset` to the log `columns` (`load_log`)
    between t_from and t_to (s, the whole log when None), by output error: see the module's
    docstring for the method, the intervals and the verdict rule. `progress` is called with the
    fraction done (0-1) after each batched evaluation. UsageError on bad input."""
    from scipy import sparse
    from scipy.optimize import least_squares

    if preset not in PRESETS:
        raise UsageError(f"preset: unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    check_log(columns)
    keys = parse_keys(fit)
    base = load_params(preset)
    initial = np.array([k.value(base) for k in keys])
    scale = np.array([scale_of(k, v) for k, v in zip(keys, initial)])
    bounds = np.array([bounds_for(k, v) for k, v in zip(keys, initial)])
    problem = _Problem(columns, keys, base, preset, t_from, t_to, segment_s)
    n_p, n_seg, n_ic = len(keys), len(problem.starts), len(STATE_CHANNELS)
    per_segment = problem.length * N_CHANNELS
    n_traj = n_seg * per_segment
    lo_z, hi_z = bounds[:, 0] / scale, bounds[:, 1] / scale
    weights = 1.0 / SIGMA
    # The sparse Jacobian's pattern: the parameters' columns are dense over the segments' samples;
    # the initial state c of segment s moves that segment's samples and its own logged value.
    rows_traj = np.arange(n_traj)
    ic_cols = n_p + (rows_traj // per_segment)[None, :] * n_ic + np.arange(n_ic)[:, None]  # n_ic x n_traj
    rows = np.concatenate([np.tile(rows_traj, n_p + n_ic), n_traj + np.arange(n_seg * n_ic)])
    cols = np.concatenate([np.repeat(np.arange(n_p), n_traj), ic_cols.ravel(), n_p + np.arange(n_seg * n_ic)])
    shape = (n_traj + n_seg * n_ic, n_p + n_seg * n_ic)

    cache: dict[bytes, tuple[np.ndarray, Any, np.ndarray]] = {}
    calls = [0]

    def evaluate(theta: np.ndarray) -> tuple[np.ndarray, Any, np.ndarray]:
        """(weighted residuals, their sparse Jacobian, the simulated channels) at theta = the
        normalised parameters, then each segment's initial-state offsets in its channels' sigma:
        one batch of 1 + n_p + 10 sets."""
        tag = np.asarray(theta, dtype=float).tobytes()
        if tag in cache:
            return cache[tag]
        z, offsets = theta[:n_p], theta[n_p:].reshape(n_seg, n_ic)
        steps = np.where(z + STEP <= hi_z, STEP, -STEP)
        ic = problem.ic_logged + offsets * IC_SIGMA
        value_sets = [z * scale] + [(z + steps[i] * np.eye(n_p)[i]) * scale for i in range(n_p)] + [z * scale] * n_ic
        ic_sets = [ic] * (1 + n_p) + [ic + IC_STEP * IC_SIGMA * np.eye(n_ic)[c] for c in range(n_ic)]
        sim = problem.fly(value_sets, ic_sets)
        err = (problem.errors(sim) * weights).reshape(len(value_sets), -1)
        err = np.nan_to_num(err, nan=1e6, posinf=1e6, neginf=-1e6).clip(-1e6, 1e6)
        res = np.concatenate([err[0], offsets.ravel()])
        dparams = (err[1:1 + n_p] - err[0]) / steps[:, None]
        dic = (err[1 + n_p:] - err[0]) / IC_STEP
        data = np.concatenate([dparams.ravel(), dic.ravel(), np.ones(n_seg * n_ic)])
        jac = sparse.csr_matrix((data, (rows, cols)), shape=shape)
        cache.clear()
        cache[tag] = (res, jac, sim[0])
        calls[0] += 1
        if progress is not None:
            progress(min(0.95, 1.0 - 0.85 ** calls[0]))
        return cache[tag]

    theta0 = np.concatenate([initial / scale, np.zeros(n_seg * n_ic)])
    before = evaluate(theta0)
    if np.abs(before[0]).max() >= 1e6:
        raise UsageError("the preset's model diverges from the log within a segment: try a shorter window")
    lower = np.concatenate([lo_z, np.full(n_seg * n_ic, -np.inf)])
    upper = np.concatenate([hi_z, np.full(n_seg * n_ic, np.inf)])
    result = least_squares(lambda th: evaluate(th)[0], theta0, jac=lambda th: evaluate(th)[1],
                           bounds=(lower, upper), method="trf", x_scale="jac", ftol=1e-8, xtol=1e-8, gtol=1e-8,
                           tr_solver="lsmr",
                           max_nfev=MAX_EVALUATIONS)
    theta = result.x
    res, jac, sim_after = evaluate(theta)
    fitted = theta[:n_p] * scale
    variance, correlation, zero = _covariance(jac, res, n_p, n_seg, per_segment, n_ic)
    variance = variance * scale**2
    half = Z95 * np.sqrt(variance)
    verdicts = [_verdict(k, i, fitted, half, correlation, zero, keys) for i, k in enumerate(keys)]
    good = [i for i, v in enumerate(verdicts) if v == "identified"]
    params = {**PRESETS[preset], **overrides([keys[i] for i in good], fitted[good], base)}

    err_before, err_after = problem.errors(before[2]), problem.errors(sim_after)
    rms = lambda e: {c: float(np.sqrt(np.mean(e[..., j] ** 2))) for j, c in enumerate(CHANNELS)}  # noqa: E731
    if progress is not None:
        progress(1.0)
    notes = list(problem.notes)
    if not result.success:
        notes.append(f"the optimiser stopped: {result.message}")
    offsets = theta[n_p:].reshape(n_seg, n_ic)
    moved = np.sqrt(np.mean(offsets**2, axis=0))
    notes.append("initial states estimated with the parameters; RMS offset from the logged state, in "
                 "sensor sigmas: " + ", ".join(f"{c} {m:.2f}" for c, m in zip(STATE_CHANNELS, moved)))
    nan_row = np.full((1, N_CHANNELS), np.nan)  # breaks the plotted line between segments

    def trace(a: np.ndarray) -> np.ndarray:
        return np.concatenate([np.concatenate([seg, nan_row]) for seg in a])

    t_trace = np.concatenate([np.append(seg, np.nan) for seg in problem.t])
    return Identification(
        keys=[k.name for k in keys], preset=preset, initial=initial.tolist(), fitted=fitted.tolist(),
        interval=[(float(f - h), float(f + h)) for f, h in zip(fitted, half)],
        correlation=correlation.tolist(), channels=list(CHANNELS), rms_before=rms(err_before),
        rms_after=rms(err_after), verdicts=verdicts, params=params, window=problem.window,
        segments=n_seg, segment_s=round(problem.length * problem.dt, 9), evaluations=problem.flights,
        notes=notes, traces={"t": t_trace, "logged": trace(problem.logged), "before": trace(before[2]),
                             "after": trace(sim_after)})


def _covariance(jac: Any, res: np.ndarray, n_p: int, n_seg: int, per_segment: int,
                n_ic: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(variance per normalised parameter, their correlation matrix, which parameters' columns of
    J are zero), the initial states estimated with them (the parameters' block of the inverse):
    see the module's docstring."""
    from scipy import sparse

    n, m = jac.shape
    a = (jac.T @ jac).toarray()
    norms = np.sqrt(np.diag(a)[:n_p])
    zero = norms <= 1e-12 * max(float(norms.max()), 1e-300)
    variance = np.full(n_p, np.inf)
    correlation = np.eye(n_p)
    live = np.concatenate([~zero, np.ones(m - n_p, dtype=bool)])
    a_inv = np.zeros_like(a)
    a_inv[np.ix_(live, live)] = np.linalg.pinv(a[np.ix_(live, live)], rcond=1e-14, hermitian=True)
    n_traj = n_seg * per_segment
    s2 = max(float(res[:n_traj] @ res[:n_traj]) / max(n_traj - n_p, 1), 1.0)
    white = s2 * a_inv[:n_p, :n_p]
    segment_of_row = np.concatenate([np.arange(n_traj) // per_segment, np.arange(n_seg * n_ic) // n_ic])
    group = sparse.csr_matrix((np.ones(n), (segment_of_row, np.arange(n))), shape=(n_seg, n))
    scores = (group @ sparse.csr_matrix(jac.multiply(res[:, None]))).toarray()  # n_seg x m: g_s = J_s^T r_s
    projected = scores @ a_inv[:, :n_p]  # each segment's pull on the parameters
    clustered = projected.T @ projected * (n_seg / max(n_seg - n_p, 1))
    ok = ~zero
    variance[ok] = np.maximum(np.diag(white), np.diag(clustered))[ok]
    sd = np.sqrt(np.diag(white)[ok])
    correlation[np.ix_(ok, ok)] = white[np.ix_(ok, ok)] / np.outer(sd, sd)
    return variance, correlation, zero


def _verdict(key: Key, i: int, fitted: np.ndarray, half: np.ndarray, correlation: np.ndarray,
             zero: np.ndarray, keys: list[Key]) -> str:
    fly = f"fly {key.manoeuvre}"
    if zero[i]:
        return f"poorly identified: the log does not excite it at all, {fly}"
    floor = RESOLUTION["r_cg"] if key.field == "r_cg" else \
        RESOLUTION["J.off"] if key.field == "J" and key.index[0] not in (0, 4, 8) else 0.0
    reference = max(abs(fitted[i]), floor)
    if math.isfinite(half[i]) and half[i] <= WIDE * reference:
        return "identified"
    others = [(abs(correlation[i, j]), j) for j in range(len(keys)) if j != i]
    r, j = max(others, default=(0.0, -1))
    width = f"+-{100 * half[i] / reference:.0f} %" if math.isfinite(half[i]) and reference > 0 else "unbounded"
    if r > COLLINEAR:
        return (f"poorly identified ({width}): the log cannot tell it from {keys[j].name} "
                f"(correlation {correlation[i, j]:+.2f}), {fly}")
    return f"poorly identified ({width}): the log does not excite it, {fly}"
