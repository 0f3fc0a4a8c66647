"""`FlightController`: the operating modes, events and gain management on top of the kernels.

Modes (sec 3, 4.1.2, 4.2.7-4.2.8):
- idle: thrust 0, servos 0; the LLC state is reset (i-terms to their defaults).
- manual: open loop, the given thrust [N] and servo angle [rad] per thruster.
- closed_loop: the LLC tracks operator setpoints; a partial update keeps the other values.
- frozen: each thruster held at its average over the last `average_s` seconds of commands.
- waypoint: the guidance (dynamic or ghost) feeds the LLC.

Hand-over into closed_loop or waypoint is bumpless: setpoints not given start from the
measured state at the next tick, and coming from manual or frozen the integrators take over
the previous command (`control.llc.llc_engage`). Between closed_loop and waypoint the LLC
just continues. Failsafe: setpoints marked as streamed (joystick) carry their arrival time;
when none arrives for longer than the timeout, the controller holds the current height and
heading at zero forward speed (roll and pitch level) and emits a "failsafe" event; the next
streamed setpoint resumes and emits "failsafe_cleared".

No clock, no I/O: the caller passes every time [s]. Events are plain dicts the caller drains:
{"type": "mode" | "gains" | "i_terms" | "guidance" | "failsafe" | "failsafe_cleared" |
"waypoint_reached" | "hold_start" | "hold_end" | "loop_back" | "mission_complete" |
"geofence_breach", "t": ..., ...} (the guidance's: control.guidance_runner.progress_events).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import numpy as np

from control.frozen import CommandHistory, frozen_command
from control.gains import HOVER_TRIM_N, LOOP_INDEX, THRUST_MAX_N, GainSet
from control.geofence import NO_FENCE, checked_fence
from control.guidance import (
    GuidanceConfig,
    checked_waypoints,
    guidance_array,
    guidance_initial_state,
    guidance_reset,
    guidance_step,
)
from control.guidance_runner import Progress, breach_fields, progress, progress_events
from control.kinematics import body_forward_speed, wrap_angle
from control.layout import (
    C_SERVO,
    C_THRUST,
    CMD_SIZE,
    GS_BREACH,
    GS_DONE,
    GS_TARGET,
    GS_XT,
    GS_YT,
    GS_ZT,
    M_DOWN,
    M_PITCH,
    M_ROLL,
    M_VD,
    M_VE,
    M_VN,
    M_YAW,
    MEAS_SIZE,
    N_THRUSTERS,
    P_HOVER_TRIM,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
    SETP_SIZE,
    X_ITERM,
)
from control.llc import llc_engage, llc_initial_state, llc_reset, llc_retune, llc_step

MODES = ("idle", "manual", "closed_loop", "frozen", "waypoint")
SETPOINTS = {"roll_rad": S_ROLL, "pitch_rad": S_PITCH, "yaw_rad": S_YAW, "u_mps": S_U,
             "height_m": S_HEIGHT, "yaw_rate_rps": S_YAW_RATE}
HISTORY_S = 60.0  # s of commands kept: the longest frozen-mode averaging window
SETPOINT_RANGE = {"roll_rad": (-math.pi / 2, math.pi / 2), "pitch_rad": (-math.pi / 2, math.pi / 2),
                   "yaw_rad": (-1e6, 1e6), "u_mps": (-5.0, 5.0), "height_m": (0.0, 1000.0),
                   "yaw_rate_rps": (-math.pi, math.pi)}
_CLOSED = ("closed_loop", "waypoint")
_MAX_DT_S = 0.1  # a longer gap between ticks is integrated as this (no integrator jumps)
_ON_GRID_S = 1e-9  # ticks this close to the control period apart are a period apart


def _finite(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value):
        raise ValueError(f"{field}: must be a finite number, got {value!r}")
    return float(value)


def _known(value: float, active: bool) -> float | None:
    """A log value: None when inactive or unknown (NaN)."""
    return float(value) if active and not math.isnan(value) else None


def _four(field: str, values: Iterable[Any], lo: float, hi: float) -> np.ndarray:
    items = list(values)
    if len(items) != N_THRUSTERS:
        raise ValueError(f"{field}: need {N_THRUSTERS} values (thrusters 1-4), got {len(items)}")
    out = np.array([_finite(f"{field}[{i}]", v) for i, v in enumerate(items)])
    for i, v in enumerate(out):
        if not lo <= v <= hi:
            raise ValueError(f"{field}[{i}]: {v:g} is out of range [{lo:g}, {hi:g}]")
    return out


class ControllerState(NamedTuple):
    """The flight controllers' kernel arrays, of one airship (`FlightController.kernel_state`:
    live views) or of a group, one airship per row (the compiled flight's): the LLC parameters
    and guidance settings (shared), LLC state, setpoints, guidance state, the waypoints (shared),
    the command (the previous one in, the last one out), the held command of the idle, manual
    and frozen modes, and the frozen mode's command history: times, commands and the next slot
    (`control.frozen.CommandHistory`; no times: none kept). In closed_loop and waypoint,
    llc_step(params, llc, meas, setp, dt, cmd) makes the command, and in waypoint
    guidance_step(gcfg, gstate, waypoints, meas, dt, setp) the setpoints before it."""

    params: np.ndarray
    llc: np.ndarray
    setp: np.ndarray
    gcfg: np.ndarray
    gstate: np.ndarray
    waypoints: np.ndarray
    cmd: np.ndarray
    held: np.ndarray
    history_t: np.ndarray
    history_cmd: np.ndarray
    history_next: np.ndarray


class FlightController:
    """The flight software of one airship, stepped by `tick(meas, t)` at the control rate."""

    def __init__(self, gains: GainSet | None = None, *, guidance: GuidanceConfig | None = None,
                 thrust_max_n: float = THRUST_MAX_N, hover_trim_n: float = HOVER_TRIM_N,
                 dt_s: float = 0.02, failsafe_timeout_s: float = 1.0, history_s: float = HISTORY_S):
        """`hover_trim_n` is the default height i-term [N per thruster]: 6.91 N / 4, the hover
        thrust measured in sec 4.2.2. `history_s` bounds the frozen mode's averaging window."""
        self._gains = gains if gains is not None else GainSet.preset()
        self._thrust_max = thrust_max_n
        self._hover_trim = hover_trim_n
        self._params = self._gains.to_params(thrust_max_n, hover_trim_n)
        self._llc = llc_initial_state(self._params)
        self._guidance = guidance if guidance is not None else GuidanceConfig()
        self._gcfg = self._guidance.to_array()
        self._gstate = guidance_initial_state()
        self._waypoints = np.zeros((0, 3))
        self._fence = NO_FENCE
        self._breach: str | None = None  # the geofence breach's message while the guidance holds
        self._dt_s = dt_s
        self._failsafe_timeout_s = failsafe_timeout_s
        self._history = CommandHistory(history_s, dt_s)
        self._mode = "idle"
        self._setp = np.full(SETP_SIZE, math.nan)
        self._capture: set[str] = set()  # setpoints to take from the next measurement
        self._engage = False  # run llc_engage at the next tick
        self._cmd = np.zeros(CMD_SIZE)
        self._held = np.zeros(CMD_SIZE)  # manual or frozen command
        self._t: float | None = None
        self._stream_t: float | None = None
        self._failsafe = False
        self._events: list[dict[str, Any]] = []

    # ----- properties ---------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return self._mode

    @property
    def gains(self) -> GainSet:
        return self._gains

    @property
    def guidance(self) -> GuidanceConfig:
        return self._guidance

    @property
    def failsafe(self) -> bool:
        return self._failsafe

    @property
    def geofence_breach(self) -> str | None:
        """The geofence breach's message while the guidance holds after one (until the mode changes)."""
        return self._breach

    def i_terms(self) -> dict[str, float]:
        """The integrators (i-terms) of every loop [N per thruster]."""
        return {name: float(self._llc[X_ITERM + index]) for name, index in LOOP_INDEX.items()}

    def drain_events(self) -> list[dict[str, Any]]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    # ----- modes ----------------------------------------------------------------------------
    def idle(self, t: float | None = None) -> None:
        """Thrusters off, servos 0; the LLC state is reset."""
        self._enter("idle", t)
        self._held[:] = 0.0
        llc_reset(self._params, self._llc)

    def manual(self, thrust_n: Iterable[float], servo_rad: Iterable[float],
               t: float | None = None) -> None:
        """Open loop: hold these thrusts [N] and servo angles [rad] (thrusters 1-4)."""
        thrust = _four("thrust_n", thrust_n, 0.0, self._thrust_max)
        servo = _four("servo_rad", servo_rad, -math.pi / 2, math.pi / 2)
        self._enter("manual", t)
        self._held[C_THRUST:C_THRUST + N_THRUSTERS] = thrust
        self._held[C_SERVO:C_SERVO + N_THRUSTERS] = servo

    def frozen(self, average_s: float, servo_override_rad: Iterable[float] | None = None,
               t: float | None = None) -> None:
        """Hold each thruster at its average over the last `average_s` s of commands (up to the
        last tick); optionally with the servos at `servo_override_rad`."""
        override = np.full(N_THRUSTERS, math.nan) if servo_override_rad is None else \
            _four("servo_rad", servo_override_rad, -math.pi / 2, math.pi / 2)
        window = self._history.window(-math.inf if self._t is None else self._t,
                                      _finite("average_s", average_s))
        held = np.zeros(CMD_SIZE)
        if window.shape[0]:
            frozen_command(window, override, held)
        else:
            held[:] = self._cmd
        self._enter("frozen", t)
        self._held[:] = held

    def closed_loop(self, setpoints: Mapping[str, float | None] | None = None, *,
                    streamed: bool = False, t: float | None = None) -> None:
        """Track operator setpoints (keys of SETPOINTS, SI). Entering the mode, the ones not
        given start from the measured state; in the mode, this is a partial update."""
        if self._mode == "closed_loop":
            self.set_setpoints(setpoints or {}, streamed=streamed, t=t)
            return
        values = self._checked_setpoints(setpoints or {})
        if streamed and t is None:
            raise ValueError("t: streamed setpoints need their arrival time")
        self._enter_closed("closed_loop", t)
        self._setp[:] = math.nan
        self._capture = {k for k in SETPOINTS if k != "yaw_rate_rps"} - set(values)
        self._apply(values)
        self._stream_t = t if streamed else None

    def set_setpoints(self, setpoints: Mapping[str, float | None], *, streamed: bool = False,
                      t: float | None = None) -> None:
        """Partial setpoint update in closed_loop; `yaw_rate_rps` None, or a `yaw_rad` given
        without a yaw rate, returns to the yaw loop (the yaw setpoint then starts from the
        measured yaw unless given)."""
        if self._mode != "closed_loop":
            raise ValueError(f"setpoints: only accepted in closed_loop mode, not {self._mode}")
        values = self._checked_setpoints(setpoints)
        if "yaw_rad" in values:
            values.setdefault("yaw_rate_rps", None)
        if streamed and t is None:
            raise ValueError("t: streamed setpoints need their arrival time")
        if values.get("yaw_rate_rps", 0.0) is None and "yaw_rad" not in values \
                and not math.isnan(self._setp[S_YAW_RATE]):
            self._capture.add("yaw_rad")
        self._apply(values)
        self._stream_t = t if streamed else None
        if self._failsafe:
            self._failsafe = False
            self._emit("failsafe_cleared", t)

    def waypoint(self, waypoints: Iterable[Iterable[float]],
                 config: GuidanceConfig | Mapping[str, Any] | None = None,
                 t: float | None = None, *, leg_speeds_mps: Iterable[float | None] | None = None,
                 holds_s: Iterable[float] | None = None, loop_to: int | None = None,
                 fence: np.ndarray | None = None) -> None:
        """Fly the waylines through `waypoints` ([N, E, D] m; the first wayline starts at
        waypoint 0) with the guidance; `config` replaces or updates the guidance settings. The
        timeline (`leg_speeds_mps`, `holds_s`, `loop_to`: control.guidance.checked_waypoints)
        and the geofence (`fence`, control.geofence's array; None: none) are this mission's."""
        arr = checked_waypoints(waypoints, leg_speeds_mps, holds_s, loop_to)
        fence_rows = checked_fence(fence)
        if config is not None:
            self.set_guidance(config, t)
        self._enter_closed("waypoint", t)
        self._fence = fence_rows
        self._gcfg = guidance_array(self._guidance, self._fence)
        self._waypoints = arr
        guidance_reset(self._gstate)

    # ----- gains ------------------------------------------------------------------------------
    def set_gains(self, update: GainSet | Mapping[str, Any], t: float | None = None) -> GainSet:
        """Apply a gain preset or partial update (thesis units), bumplessly; emits a "gains"
        event listing every change. Bad input raises ValueError and changes nothing."""
        new = update if isinstance(update, GainSet) else self._gains.updated(update)
        changes = self._gains.changes(new)
        if changes:
            params = new.to_params(self._thrust_max, self._hover_trim)
            llc_retune(self._params, params, self._llc)
            self._gains, self._params = new, params
            self._emit("gains", t, changes=changes)
        return self._gains

    def set_i_terms(self, values: Mapping[str, float], t: float | None = None) -> None:
        """"Set i-terms": set integrators by loop name [N per thruster], e.g. {"height": 1.73}."""
        checked = {}
        for loop, value in values.items():
            if loop not in LOOP_INDEX:
                raise ValueError(f"{loop}: unknown loop (expected one of {', '.join(LOOP_INDEX)})")
            v = _finite(loop, value)
            if abs(v) > self._thrust_max:
                limit = self._thrust_max
                raise ValueError(f"{loop}: {v:g} is out of range [-{limit:g}, {limit:g}] N")
            checked[loop] = v
        for loop, v in checked.items():
            self._llc[X_ITERM + LOOP_INDEX[loop]] = v
        self._emit("i_terms", t, values=checked)

    def reset_i_terms(self, t: float | None = None) -> None:
        """Reset every integrator: 0, and the height one to the hover trim."""
        values = {loop: 0.0 for loop in LOOP_INDEX}
        values["height"] = float(self._params[P_HOVER_TRIM])
        self.set_i_terms(values, t)

    def set_guidance(self, config: GuidanceConfig | Mapping[str, Any],
                     t: float | None = None) -> GuidanceConfig:
        """Replace or update (thesis units) the guidance settings; applies at the next tick."""
        new = config if isinstance(config, GuidanceConfig) else self._guidance.updated(dict(config))
        if new != self._guidance:
            old = self._guidance.model_dump()
            changes = [{"name": k, "old": old[k], "new": v} for k, v in new.model_dump().items()
                       if old[k] != v]
            self._guidance, self._gcfg = new, guidance_array(new, self._fence)
            self._emit("guidance", t, changes=changes)
        return self._guidance

    # ----- the tick ---------------------------------------------------------------------------
    def tick(self, meas: np.ndarray, t: float) -> np.ndarray:
        """One control tick at time t [s]: the command float64[CMD_SIZE] for measurement `meas`
        (float64[MEAS_SIZE], layout M_*)."""
        meas, dt = self._start_tick(meas, t)
        cmd = np.zeros(CMD_SIZE)
        if self._mode in _CLOSED:
            self._closed_tick(meas, t, dt, cmd)
        else:
            cmd[:] = self._held
        self._history.push(t, cmd)
        self._cmd = cmd
        return cmd.copy()

    def _start_tick(self, meas: np.ndarray, t: float) -> tuple[np.ndarray, float]:
        """Check a tick's input and advance the clock: (measurement array, dt)."""
        meas = np.asarray(meas, dtype=np.float64)
        if meas.shape != (MEAS_SIZE,) or not np.all(np.isfinite(meas)):
            raise ValueError(f"meas: need {MEAS_SIZE} finite numbers (control.layout M_*)")
        t = _finite("t", t)
        if self._t is not None and t < self._t:
            raise ValueError(f"t: {t:g} s is before the previous tick at {self._t:g} s")
        dt = self._dt_s if self._t is None else min(max(t - self._t, 1e-3), _MAX_DT_S)
        if abs(dt - self._dt_s) < _ON_GRID_S:  # a tick on the grid: its period, not the rounded times' difference
            dt = self._dt_s
        self._t = t
        return meas, dt

    def _closed_tick(self, meas: np.ndarray, t: float, dt: float, cmd: np.ndarray) -> None:
        # The setpoints to capture are the operator's (closed_loop): none in waypoint, where
        # the guidance writes them, so capturing first keeps the tick's order of effects.
        self._capture_setpoints(meas)
        if self._mode == "waypoint":
            before = progress(self._gstate)
            guidance_step(self._gcfg, self._gstate, self._waypoints, meas, dt, self._setp)
            self._waypoint_events(before, meas, t)
        if self._engage:
            llc_engage(self._params, self._llc, meas, self._setp, self._cmd)
            self._engage = False
        if self._stream_t is not None and not self._failsafe \
                and t - self._stream_t > self._failsafe_timeout_s:
            self._enter_failsafe(meas, t)
        llc_step(self._params, self._llc, meas, self._setp, dt, cmd)

    def _capture_setpoints(self, meas: np.ndarray) -> None:
        """Set the setpoints that start from the measured state (entering closed_loop)."""
        if self._capture:
            measured = self._measured_setpoints(meas)
            for key in self._capture:
                self._setp[SETPOINTS[key]] = measured[key]
            self._capture = set()

    def begin_external_tick(self, meas: np.ndarray, t: float) -> bool:
        """The Python part of a tick at time t whose kernels a batch runner steps in compiled
        code (see `kernel_state`): the clock and, in closed_loop or waypoint, the setpoints
        captured from `meas`; whether the LLC engages on this tick (llc_engage before llc_step).
        No streamed setpoints or events: call `ticked_externally` after the compiled ticks."""
        meas, _ = self._start_tick(meas, t)
        if self._mode not in _CLOSED:
            return False
        self._capture_setpoints(meas)
        engage, self._engage = self._engage, False
        return engage

    def kernel_state(self) -> ControllerState:
        """The arrays the compiled kernels step (live views, not copies), for batch runners that
        tick many airships in compiled code between the mode changes made through this class.
        After stepping them, call `ticked_externally`."""
        h = self._history
        return ControllerState(self._params, self._llc, self._setp, self._gcfg, self._gstate, self._waypoints,
                               self._cmd, self._held, h.times, h.cmds, h.next)

    def ticked_externally(self, t: float) -> None:
        """The kernels were stepped outside `tick` up to the tick at time t: the command array of
        `kernel_state` holds its command, and its history arrays every tick's. A geofence breach
        in those ticks is the "geofence_breach" event of its own tick, as `tick` emits it."""
        self._t = t
        steps = float(self._gstate[GS_BREACH])
        if self._mode == "waypoint" and self._breach is None and steps != 0.0:
            fields = breach_fields(self._fence, self._gstate)
            self._emit("geofence_breach", round(t - (steps - 1.0) * self._dt_s, 9), **fields)
            self._breach = fields["message"]

    # ----- status -----------------------------------------------------------------------------
    def sample(self) -> dict[str, Any]:
        """The flight-log fields the controller knows (names of telemetry.columns.COLUMNS);
        setpoints are None when the LLC is off (or not yet set), track fields None when no
        wayline is active, wp_index None outside the waypoint mode."""
        active = self._mode in _CLOSED
        sp = self._setp
        out: dict[str, Any] = {
            "mode": self._mode,
            "roll_d_deg": _known(math.degrees(sp[S_ROLL]), active),
            "pitch_d_deg": _known(math.degrees(sp[S_PITCH]), active),
            "yaw_d_deg": _known(math.degrees(wrap_angle(sp[S_YAW])), active),
            "u_d_mps": _known(sp[S_U], active),
            "height_d_m": _known(sp[S_HEIGHT], active),
            "yaw_rate_d_dps": _known(math.degrees(sp[S_YAW_RATE]), active),
        }
        for i in range(N_THRUSTERS):
            out[f"thrust{i + 1}_cmd_n"] = float(self._cmd[C_THRUST + i])
        for i in range(N_THRUSTERS):
            out[f"servo{i + 1}_cmd_deg"] = math.degrees(self._cmd[C_SERVO + i])
        flying = self._mode == "waypoint"
        out["xtrack_m"] = _known(self._gstate[GS_YT], flying)
        out["vtrack_m"] = _known(self._gstate[GS_ZT], flying)
        out["wp_index"] = int(self._gstate[GS_TARGET]) if flying else None
        return out

    def status(self) -> dict[str, Any]:
        """`sample()` plus the controller's own state: failsafe, i-terms, guidance progress."""
        return {**self.sample(), "failsafe": self._failsafe, "i_terms_n": self.i_terms(),
                "guidance_law": self._guidance.law if self._mode == "waypoint" else None,
                "along_track_m": _known(self._gstate[GS_XT], self._mode == "waypoint"),
                "mission_complete": self._mode == "waypoint" and self._gstate[GS_DONE] != 0.0}

    # ----- internals --------------------------------------------------------------------------
    def _emit(self, kind: str, t: float | None, **fields: Any) -> None:
        self._events.append({"type": kind, "t": self._t if t is None else t, **fields})

    def _enter(self, mode: str, t: float | None) -> None:
        self._emit("mode", t, **{"from": self._mode, "to": mode})
        self._mode = mode
        self._stream_t = None
        self._failsafe = False
        self._breach = None
        self._capture = set()
        self._engage = False

    def _enter_closed(self, mode: str, t: float | None) -> None:
        """Enter closed_loop or waypoint; the LLC engages unless it is already running."""
        engage = self._mode not in _CLOSED
        self._enter(mode, t)
        self._engage = engage

    def _checked_setpoints(self, setpoints: Mapping[str, float | None]) -> dict[str, float | None]:
        values: dict[str, float | None] = {}
        for key, value in setpoints.items():
            if key not in SETPOINTS:
                raise ValueError(f"{key}: unknown setpoint (expected one of {', '.join(SETPOINTS)})")
            if key == "yaw_rate_rps" and value is None:
                values[key] = None
                continue
            v = _finite(key, value)
            lo, hi = SETPOINT_RANGE[key]
            if not lo <= v <= hi:
                raise ValueError(f"{key}: {v:g} is out of range [{lo:g}, {hi:g}]")
            values[key] = v
        return values

    def _apply(self, values: Mapping[str, float | None]) -> None:
        for key, v in values.items():
            self._setp[SETPOINTS[key]] = math.nan if v is None else v
            self._capture.discard(key)

    @staticmethod
    def _measured_setpoints(meas: np.ndarray) -> dict[str, float]:
        return {"roll_rad": meas[M_ROLL], "pitch_rad": meas[M_PITCH], "yaw_rad": meas[M_YAW],
                "u_mps": body_forward_speed(meas[M_VN], meas[M_VE], meas[M_VD],
                                            math.sin(meas[M_PITCH]), math.cos(meas[M_PITCH]),
                                            math.sin(meas[M_YAW]), math.cos(meas[M_YAW])),
                "height_m": -meas[M_DOWN]}

    def _enter_failsafe(self, meas: np.ndarray, t: float) -> None:
        silent = t - self._stream_t
        height, yaw = -float(meas[M_DOWN]), float(meas[M_YAW])
        self._setp[:] = (0.0, 0.0, yaw, 0.0, height, math.nan)
        self._failsafe = True
        self._emit("failsafe", t, silent_s=silent, timeout_s=self._failsafe_timeout_s,
                   height_m=height, yaw_deg=math.degrees(yaw),
                   message=(f"no streamed setpoints for {silent:.2f} s (timeout "
                            f"{self._failsafe_timeout_s:g} s): holding height {height:.2f} m and "
                            f"heading {math.degrees(yaw):.1f} deg at zero forward speed"))

    def _waypoint_events(self, before: Progress, meas: np.ndarray, t: float) -> None:
        for kind, fields in progress_events(self._waypoints, before, self._gstate, meas, self._fence):
            self._emit(kind, t, **fields)
            if kind == "geofence_breach":
                self._breach = fields["message"]
