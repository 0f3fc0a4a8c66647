"""The ground station's guidance flying a MAVLink vehicle that has none of its own
(`MavlinkSessionRequest.guidance = "ground"`).

The mission's waypoints and the guidance settings stay in the ground station (nothing is
uploaded; the vehicle's own mission, if any, is left alone). Mode waypoint puts the vehicle in its
closed_loop mode (MAV_CMD_DO_SET_MODE, custom_mode 2) and starts a `control.guidance_runner
.GuidanceRunner`: on each sample the link decodes (one per ATTITUDE frame, with the latest
LOCAL_POSITION_NED; the SITL streams both at 50 Hz) it builds the measured state, steps the
guidance with the time since the previous sample, and hands the setpoints to the link, whose timer
sends them at a fixed GUIDANCE_RATE_HZ (20 Hz) as
- SET_POSITION_TARGET_LOCAL_NED, MAV_FRAME_BODY_OFFSET_NED, type_mask ignoring x, y, vy, vz, ax, ay,
  az and yaw_rate (0x9F3 = 2547): z = -h_d [m], vx = u_d [m/s] (forward speed, body x), yaw = psi_d
  [rad, wrapped to +-pi];
- SET_ATTITUDE_TARGET, type_mask ignoring the body rates and thrust (0x47): q from (phi_d, theta_d,
  psi_d) (Z-Y-X Euler angles).
The published samples carry the guidance's desired values in the flight-log columns (roll_d_deg,
pitch_d_deg, yaw_d_deg, u_d_mps, height_d_m, yaw_rate_d_dps blank, xtrack_m, vtrack_m, wp_index)
and mode "waypoint" while the vehicle reports closed_loop; the guidance' events (waypoint_reached,
hold_start, hold_end, loop_back, mission_complete, geofence_breach) are events, as from the
simulator. A mission flies its timeline and geofence (flight.modes.mission_options); after a
breach the samples carry the warning key server.runtime.warnings.GEOFENCE_BREACH while it holds.

Link loss (no HEARTBEAT for 3 s) stops the setpoints at once, and they also stop 0.5 s after the
last sample: the vehicle's own setpoint-timeout failsafe takes over (the SITL holds height and
heading after 1 s). When the link comes back and the ground station is still in waypoint mode, the
guidance resumes toward the same target with its setpoints starting again from the measured state;
if the vehicle left closed_loop meanwhile (rebooted, switched by a pilot), the guidance stops with
a warning and is not re-armed. Any other mode requested by the operator stops it first.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from control.guidance import GuidanceConfig
from control.guidance_runner import GuidanceRunner
from control.kinematics import wrap_angle
from control.layout import (
    M_DOWN,
    M_EAST,
    M_NORTH,
    M_P,
    M_PITCH,
    M_Q,
    M_R,
    M_ROLL,
    M_VD,
    M_VE,
    M_VN,
    M_YAW,
    MEAS_SIZE,
)
from server.runtime.warnings import GEOFENCE_BREACH
from telemetry.mavlink.link import GUIDANCE_HOLD_S

RAD = math.pi / 180.0
# flight-log field -> (measurement index, scale to SI)
MEASURED = {"north_m": (M_NORTH, 1.0), "east_m": (M_EAST, 1.0), "down_m": (M_DOWN, 1.0),
            "vn_mps": (M_VN, 1.0), "ve_mps": (M_VE, 1.0), "vd_mps": (M_VD, 1.0),
            "roll_deg": (M_ROLL, RAD), "pitch_deg": (M_PITCH, RAD), "yaw_deg": (M_YAW, RAD),
            "p_dps": (M_P, RAD), "q_dps": (M_Q, RAD), "r_dps": (M_R, RAD)}


def measurement(sample: dict[str, Any]) -> np.ndarray | None:
    """The controller's measurement (control.layout M_*) from a decoded sample; None while any
    of its fields is unknown (no position yet)."""
    meas = np.empty(MEAS_SIZE)
    for field, (index, scale) in MEASURED.items():
        value = sample.get(field)
        if value is None:
            return None
        meas[index] = value * scale
    return meas if np.all(np.isfinite(meas)) else None


def _value(x: float) -> float | None:
    return None if math.isnan(x) else x


class GroundGuidance:
    """The guidance of one MAVLink source; `link` is its MavlinkLink (only `stream_guidance` is
    used), `emit(event)` queues a session event ({"kind": ..., ...})."""

    def __init__(self, link: Any, emit: Callable[[dict[str, Any]], None]) -> None:
        self.link = link
        self.emit = emit
        self.config = GuidanceConfig()  # in force: the operator's settings with the mission's on top
        self.operator_config = GuidanceConfig()  # the operator's (PUT gains `hlc`) alone
        self.waypoints: list[list[float]] | None = None
        self.route: dict[str, Any] = {}  # the mission's timeline and fence: GuidanceRunner's keywords
        self.breach: str | None = None
        self.steps = 0
        self._runner: GuidanceRunner | None = None
        self._paused = False
        self._last_at: float | None = None
        self._lock = threading.Lock()

    @property
    def active(self) -> bool:
        return self._runner is not None

    # -- what the operator asks -------------------------------------------------------------
    def load(self, waypoints: Sequence[Sequence[float]], update: dict[str, Any],
             options: dict[str, Any] | None = None) -> None:
        """Keep a mission (checked) and its guidance settings; a running guidance starts over on it.
        `options`: the waypoint mode's timeline and geofence (flight.modes.mission_options' keys)."""
        config = self.operator_config.updated(update)  # ValidationError (a ValueError) naming the setting
        options = options or {}
        geofence = options.get("geofence")
        route = {"leg_speeds_mps": options.get("leg_speeds_mps"), "holds_s": options.get("holds_s"),
                 "loop_to": options.get("loop_to"), "fence": None if geofence is None else geofence.to_array()}
        runner = GuidanceRunner(waypoints, config, **route)  # ValueError naming the waypoints
        with self._lock:
            self.waypoints = runner.waypoints[:, :3].tolist()
            self.route = route
            self.config = config
            if self._runner is not None:
                self._runner, self._last_at, self.breach = runner, None, None
        self.emit({"kind": "mission_loaded", "waypoints": len(self.waypoints), "guidance": "ground"})

    def tune(self, hlc: dict[str, Any]) -> None:
        """The operator's change of guidance settings, in force from the next sample on."""
        operator_config, config = self.operator_config.updated(hlc), self.config.updated(hlc)
        with self._lock:
            self.operator_config, self.config = operator_config, config
            if self._runner is not None:
                self._runner.set_config(config)

    def start(self) -> None:
        """Fly the kept mission from its first wayline (the vehicle is in closed_loop now)."""
        with self._lock:
            if self.waypoints is None:
                raise ValueError("mode: waypoint needs a mission: POST /api/session/mission first")
            self._runner = GuidanceRunner(self.waypoints, self.config, **self.route)
            self._paused, self._last_at, self.steps, self.breach = False, None, 0, None
        self.emit({"kind": "ground_guidance", "state": "flying", "waypoints": len(self.waypoints),
                   "message": "the ground station's guidance flies the vehicle by setpoints"})

    def stop(self, reason: str = "mode change", level: str | None = None) -> None:
        """Stop stepping and sending (idempotent)."""
        with self._lock:
            was_active, self._runner, self.breach = self._runner is not None, None, None
            self.link.stream_guidance(None)
        if was_active:
            event = {"kind": "ground_guidance", "state": "stopped", "reason": reason,
                     "message": f"ground guidance stopped: {reason}"}
            self.emit(event if level is None else {**event, "level": level})

    # -- what the link reports ----------------------------------------------------------------
    def link_lost(self) -> None:
        with self._lock:
            if self._runner is None:
                return
            self._paused = True
            self.link.stream_guidance(None)
        self.emit({"kind": "ground_guidance", "state": "paused", "level": "warning",
                   "message": "link lost: ground guidance setpoints stopped (the vehicle's failsafe holds)"})

    def link_restored(self) -> None:
        with self._lock:
            if self._runner is None or not self._paused:
                return
            self._runner.resume()
            self._paused, self._last_at = False, None
        self.emit({"kind": "ground_guidance", "state": "resumed",
                   "message": "link restored: ground guidance resumes from the current state"})

    def vehicle_mode(self, old: str | None, new: str) -> None:
        if self.active and old == "closed_loop" and new != "closed_loop":
            self.stop(f"the vehicle left closed_loop for {new}", level="warning")

    def on_sample(self, sample: dict[str, Any], now: float) -> None:
        """Step the guidance on a fresh sample (monotonic arrival time `now`), send its setpoints
        and write its desired values into the sample."""
        with self._lock:
            runner = self._runner
            if runner is None or self._paused:
                return
            meas = measurement(sample)
            if meas is None:
                return
            if self._last_at is not None and now - self._last_at > GUIDANCE_HOLD_S:
                runner.resume()  # the setpoints had stopped: start again from the measured state
            dt = 0.0 if self._last_at is None else now - self._last_at
            self._last_at = now
            sp = runner.step(meas, dt)
            self.steps += 1
            yaw_deg = math.degrees(wrap_angle(sp["yaw_rad"]))
            self.link.stream_guidance({"roll_deg": math.degrees(sp["roll_rad"]),
                                       "pitch_deg": math.degrees(sp["pitch_rad"]), "yaw_deg": yaw_deg,
                                       "u_mps": sp["u_mps"], "height_m": sp["height_m"]})
            _, cross, vertical = runner.track_errors()
            events = runner.drain_events()
        sample.update(roll_d_deg=math.degrees(sp["roll_rad"]), pitch_d_deg=math.degrees(sp["pitch_rad"]),
                      yaw_d_deg=yaw_deg, u_d_mps=sp["u_mps"], height_d_m=sp["height_m"],
                      yaw_rate_d_dps=None, xtrack_m=_value(cross), vtrack_m=_value(vertical),
                      wp_index=runner.target)
        if sample.get("mode") == "closed_loop":
            sample["mode"] = "waypoint"
        for event in events:
            if event["type"] == "geofence_breach":
                self.breach = event["message"]
            self.emit({"kind": event.pop("type"), **event})
        if self.breach:
            sample[GEOFENCE_BREACH] = self.breach

    def status(self) -> dict[str, Any]:
        runner = self._runner
        return {"where": "ground", "active": runner is not None, "paused": self._paused,
                "steps": self.steps, "target": None if runner is None else runner.target,
                "mission_complete": runner is not None and runner.done}
