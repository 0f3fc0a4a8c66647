"""The simulated airship as a MAVLink vehicle (SITL): Flight + the controller suite behind a
VehicleEndpoint, in real time at 50 Hz.

It streams telemetry as a MAV_TYPE_AIRSHIP (telemetry.mavlink.encoder), and maps the ground
station's requests onto the flight controller:
- modes (MAV_CMD_DO_SET_MODE / SET_MODE, custom_mode of telemetry.mavlink.dialect.MODES, the
  numbers pymavlink's airship table names for what they do: MAVProxy's `mode AUTO` is waypoint):
  idle; manual (holds the last command); closed_loop (setpoints start from the measured state);
  frozen (average of the last FROZEN_AVERAGE_S s of commands); waypoint (flies the uploaded
  mission; refused without one of at least two waypoints). HEARTBEAT says HOLD while the airship
  holds on its own: closed_loop's setpoint failsafe, waypoint's hover after the mission;
- parameters: gains, filter cut-offs and guidance settings (telemetry.mavlink.params);
- missions: the items converted as the ground station imports a file
  (telemetry.missions.items_to_mission: TAKEOFF, LAND, RTL, LOITER_TIME, DO_CHANGE_SPEED, DO_JUMP...;
  relative altitudes above the SITL's home, its origin), refused as a whole naming every item it
  cannot fly (MISSION_ACK MAV_MISSION_UNSUPPORTED and a STATUSTEXT); seq 0 in MAV_FRAME_GLOBAL is
  the home position, kept but not flown; MISSION_CURRENT and MISSION_ITEM_REACHED give the seq of
  the item a waypoint came from; a new mission restarts the waypoint mode on it;
- MANUAL_CONTROL and SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET: streamed setpoints
  in closed_loop (the controller's failsafe holds when they stop), ignored in other modes
  (counted: `setpoint_counts`, printed by `airship-gs sitl` when it stops);
- geofence (mission_type FENCE): its guidance holds inside; a breach is a warning STATUSTEXT (its
  message) and SYS_STATUS's geofence health bit is clear while it holds.

With `guidance=False` (`airship-gs sitl --no-guidance`) it is a vehicle without guidance of its
own, for the ground station's guidance (server.sources.ground_guidance): it refuses mode waypoint
(COMMAND_ACK MAV_RESULT_DENIED) and mission uploads (MISSION_ACK MAV_MISSION_UNSUPPORTED), has no
HLC_* parameters, and flies SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET in closed_loop.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Mapping

import pymap3d

from flight.flight import Flight
from flight.modes import command_mode, mission_options, setpoints_si
from flight.pacing import TickSchedule
from telemetry.columns import THRUSTERS
from telemetry.geofence import Geofence, GeofenceError, fence_from_items
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.encoder import GEOFENCE_BREACHED, GEOFENCE_LOADED
from telemetry.mavlink.mission import DEFAULT_ORIGIN, LOCAL_FRAMES, MissionError, MissionItem, flown_items
from telemetry.mavlink.params import gains_update, params_from_gains
from telemetry.mavlink.vehicle import VehicleEndpoint, VehicleHandlers
from telemetry.missions import FileItem, GeodeticOrigin, Mission, MissionError as ConversionError, items_to_mission

MAX_BEHIND_TICKS = 25  # further behind real time than this (0.5 s), the loop skips ahead


class SitlVehicle:
    """One simulated airship on a MAVLink link (see the module docstring)."""

    def __init__(self, url: str, *, preset: str = "mk2", params: Mapping[str, Any] | None = None,
                 wind_speed_mps: float = 0.0,
                 wind_from_deg: float = 0.0, gust_sigma_mps: float = 0.0, sensors: str = "ideal",
                 seed: int = 0, initial: Mapping[str, float] | None = None,
                 origin: tuple[float, float, float] = DEFAULT_ORIGIN, system: int = 1,
                 secret_key: bytes | None = None, guidance: bool = True) -> None:
        self.flight = Flight(preset=preset, params=params, wind_speed_mps=wind_speed_mps,
                                wind_from_deg=wind_from_deg, gust_sigma_mps=gust_sigma_mps,
                                sensors=sensors, seed=seed, initial=initial)
        self.origin = origin
        self.has_guidance = guidance
        self.waypoints: list[list[float]] = []
        self.mission: Mission | None = None  # the uploaded one, converted
        self.geofence: Geofence | None = None  # the uploaded fence (mission_type FENCE)
        self.sample: dict[str, Any] = {}
        self.tick = 0
        self.accepted_setpoints = 0
        self.ignored_setpoints = 0
        handlers = VehicleHandlers(params=self._params, set_param=self._set_param,
                                   set_mode=self._set_mode, setpoints=self._setpoints,
                                   mission=self._mission)
        self.endpoint = VehicleEndpoint(url, handlers, origin=origin, system=system, secret_key=secret_key,
                                        missions=guidance, item_check=lambda item: mavlink.MAV_MISSION_ACCEPTED)
        self.endpoint.missions.keep_fence(self._fence)

    @property
    def controller(self) -> Any:
        return self.flight.controller

    # -- the loop -------------------------------------------------------------------------
    def step(self) -> dict[str, Any]:
        """One tick: answer the ground station, advance the flight, stream the telemetry."""
        self.endpoint.poll(time.monotonic())
        self.sample = self.flight.step()
        self.sample["holding"] = self.holding()
        self.sample[GEOFENCE_LOADED] = self.geofence is not None  # SYS_STATUS's geofence bits
        self.sample[GEOFENCE_BREACHED] = self.controller.geofence_breach is not None
        for event in self.controller.drain_events():
            self.endpoint.send_event(event)
        self.endpoint.send_telemetry(self.sample, self.tick)
        self.tick += 1
        return self.sample

    def run(self, stop: threading.Event | None = None, duration_s: float | None = None,
            clock: Callable[[], float] = time.monotonic) -> None:
        """Step in real time until `stop` is set or `duration_s` has passed: the ticks due at each
        deadline of a `TickSchedule` (more than MAX_BEHIND_TICKS behind, it skips ahead)."""
        stop = stop or threading.Event()
        dt = self.flight.dt
        schedule = TickSchedule(dt, clock(), MAX_BEHIND_TICKS)
        while not stop.is_set() and (duration_s is None or self.tick * dt < duration_s):
            delay = schedule.deadline - clock()
            if delay > 0:
                stop.wait(delay)
            for _ in range(schedule.take(clock())):
                self.step()

    def close(self) -> None:
        self.endpoint.close()

    def holding(self) -> bool:
        """Whether the airship holds on its own: the setpoint failsafe, the hover after the mission."""
        controller = self.controller
        return controller.failsafe or (controller.mode == "waypoint" and controller.status()["mission_complete"])

    # -- what the ground station asks -----------------------------------------------------
    def _settings(self) -> dict[str, Any]:
        return {**self.controller.gains.as_dict(), "guidance": self.controller.guidance.model_dump()}

    def _params(self) -> dict[str, float]:
        params = params_from_gains(self._settings())
        return params if self.has_guidance else {k: v for k, v in params.items() if not k.startswith("HLC_")}

    def setpoint_counts(self) -> dict[str, int]:
        """Streamed setpoints (MANUAL_CONTROL, SET_*_TARGET) the controller took, and those it ignored."""
        return {"accepted": self.accepted_setpoints, "ignored": self.ignored_setpoints}

    def _set_param(self, name: str, value: float) -> float:
        update = gains_update(name, value)
        t = self.flight.t
        if "guidance" in update:
            self.controller.set_guidance(self.controller.guidance.updated(update["guidance"]), t)
        else:
            self.controller.set_gains(update, t)
        return self._params()[name]

    def _set_mode(self, mode: str) -> bool:
        if mode == "waypoint" and not self.has_guidance:
            return False
        last = self.sample  # manual holds the last command
        try:
            self.flight.command(mode, thrust_n=[last.get(f"thrust{i}_cmd_n") or 0.0 for i in THRUSTERS],
                                servo_deg=[last.get(f"servo{i}_cmd_deg") or 0.0 for i in THRUSTERS]
                                if mode == "manual" else None, **self._waypoint_options())
        except ValueError:
            return False
        return True

    def _setpoints(self, setpoints: dict[str, float], now: float) -> None:
        if self.controller.mode != "closed_loop":
            self.ignored_setpoints += 1
            return
        try:
            self.controller.set_setpoints(setpoints_si(setpoints), streamed=True, t=self.flight.t)
        except ValueError:
            self.ignored_setpoints += 1
            return
        self.accepted_setpoints += 1

    def _mission(self, items: list[MissionItem]) -> None:
        """An upload: converted as a file's items are (MissionError naming what cannot be flown)."""
        flown = flown_items(items)  # without a seq-0 home item (kept for downloads, not flown)
        mission = None
        if flown:
            try:
                mission = items_to_mission(file_items(flown, self.origin), GeodeticOrigin(
                    lat_deg=self.origin[0], lon_deg=self.origin[1], alt_m=self.origin[2]), "MAVLink upload")
            except ConversionError as exc:
                self.endpoint.send_text(mavlink.MAV_SEVERITY_WARNING, f"mission refused: {exc}")
                raise MissionError(str(exc)) from None
        self.mission = mission
        self.waypoints = [] if mission is None else [list(w) for w in mission.waypoints]
        offset = len(items) - len(flown)
        seqs = list(range(offset, offset + len(self.waypoints)))
        for seq, record in enumerate(mission.items if mission is not None else [], start=offset):
            for index in record.waypoints:
                seqs[index] = seq
        self.endpoint.streamer.mission_seqs = seqs  # MISSION_CURRENT's and MISSION_ITEM_REACHED's seq
        if self.controller.mode == "waypoint" and len(self.waypoints) >= 2:
            command_mode(self.controller, "waypoint", self.flight.t, **self._waypoint_options())

    def _fence(self, items: list[MissionItem]) -> None:
        """A fence upload (mission_type FENCE): the guidance enforces it from the next waypoint mode
        on (at once when flying one); MissionError when its items do not make a fence."""
        try:
            self.geofence = fence_from_items(items, self.origin) if items else None
        except GeofenceError as exc:
            raise MissionError(str(exc)) from None
        if self.controller.mode == "waypoint" and len(self.waypoints) >= 2:
            command_mode(self.controller, "waypoint", self.flight.t, **self._waypoint_options())

    def _waypoint_options(self) -> dict[str, Any]:
        """The waypoint mode's options: the uploaded mission's (flight.modes.mission_options, on the
        SITL's own guidance settings, its HLC_ parameters) and the uploaded fence."""
        options = {"waypoints": self.waypoints} if self.mission is None else mission_options(self.mission)
        options.pop("guidance", None)
        return {**options, "geofence": self.geofence}


def file_items(items: list[MissionItem], origin: tuple[float, float, float]) -> list[FileItem]:
    """Uploaded items (without a home row) as the mission conversion reads them, labelled by their
    seq: a MAV_FRAME_LOCAL_NED one's position about `origin` as a relative-altitude global one."""
    out = []
    for item in items:
        frame, lat, lon, alt = item.frame, item.x * 1e-7, item.y * 1e-7, float(item.z)
        if frame in LOCAL_FRAMES:
            lat, lon, _ = pymap3d.ned2geodetic(item.x * 1e-4, item.y * 1e-4, 0.0, *origin)
            frame, alt = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, -alt
        out.append(FileItem(f"item {item.seq}", item.command, frame,
                            (item.param1, item.param2, item.param3, item.param4), lat, lon, alt,
                            auto_continue=bool(item.autocontinue), jump_id=item.seq))
    return out
