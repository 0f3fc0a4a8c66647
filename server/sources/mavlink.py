"""A live MAVLink vehicle as a source: `telemetry.mavlink.link.MavlinkLink` behind the runtime.

Samples are pushed to the session the moment their frame message arrives (`attach`), not polled at
the next tick, so a sample reaches the WebSocket clients within milliseconds. Commands that need
the vehicle's answer (mode, gains as PARAM_SET, mission upload) are validated at once (422 naming
the field) and then run in order on a worker thread (mode changes on their own, so that an
emergency mode change does not wait behind a stalled upload); they return a concurrent Future that the
session awaits off the tick, so the REST call answers with the vehicle's confirmation or refusal
(409) and the 50 Hz loop never waits. The raw link is recorded as `flight-<id>.tlog` in the data
folder's `tlogs/` (GET /api/flights/{id}/link.tlog).

Operator request -> MAVLink:
- mode -> MAV_CMD_DO_SET_MODE (custom_mode of telemetry.mavlink.dialect.MODES, or LEGACY_MODES for
  an older vehicle: by its AUTOPILOT_VERSION, or `mode_numbering`) -> COMMAND_ACK;
- PUT setpoints -> SET_POSITION_TARGET_LOCAL_NED (height, forward speed, yaw, yaw rate) and
  SET_ATTITUDE_TARGET (roll, pitch): the ground station's setpoints for a vehicle's LLC;
- joystick (/ws/control, streamed) -> MANUAL_CONTROL at a fixed 20 Hz (telemetry.mavlink.manual);
- gains -> one PARAM_SET per changed term (telemetry.mavlink.params), each confirmed by PARAM_VALUE;
- mission -> the mission protocol (a timeline's holds, leg speeds and loop as NAV_WAYPOINT param1,
  DO_CHANGE_SPEED and DO_JUMP: telemetry.missions.timeline_items); the guidance settings of the
  mission as HLC_* parameters.

A geofence breach of the vehicle's own guidance (the SITL's warning STATUSTEXT, read by
control.guidance_runner.breached_fence) puts the lasting warning server.runtime.warnings.GEOFENCE_BREACH
on its samples until this station commands a mode or uploads a mission, or the vehicle leaves waypoint.

With `guidance: "ground"` (for a vehicle without guidance of its own) the mission and the guidance
settings (`hlc`) stay in the ground station and mode waypoint is flown by the ground station's
guidance: the vehicle in closed_loop, SET_POSITION_TARGET_LOCAL_NED + SET_ATTITUDE_TARGET at
20 Hz (server.sources.ground_guidance, which documents the fields, frames and link loss).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import math
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable, Literal

from pydantic import BaseModel, ConfigDict, Field, SecretStr, ValidationError, field_validator

from control.guidance_runner import BREACH_PREFIX, breached_fence
from flight.modes import mission_guidance, mission_options
from server.runtime.warnings import GEOFENCE_BREACH
from server.sources.base import SourceError, SourceSpec, loaded_mission, one_line
from server.sources.ground_guidance import GroundGuidance
from telemetry.geofence import FENCE_MISSION_TYPE, fence_items
from telemetry.mavlink.decoder import NO_ORIGIN
from telemetry.mavlink.dialect import FROZEN_AVERAGE_S, mode_number
from telemetry.mavlink.link import LinkError, MavlinkLink, ParamRefused, signing_key
from telemetry.mavlink.mission import DEFAULT_ORIGIN, MissionError, waypoint_items
from telemetry.mavlink.params import PARAMS, gains_update, updates_as_params
from telemetry.missions import GeodeticOrigin, has_timeline, timeline_items

FIRST_HEARTBEAT_WAIT_S = 3.0
URL_PREFIXES = ("udpin:", "udpout:", "udp:", "tcp:")
SERIAL_PREFIXES = ("/dev/", "COM")


class MavlinkSessionRequest(BaseModel):
    """Connect to a live MAVLink vehicle (or the SITL) by pymavlink URL."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    source: Literal["mavlink"] = "mavlink"
    url: str = Field(..., min_length=3, max_length=256,
                     description="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device")
    baud: int = Field(57600, ge=1200, le=4_000_000, description="serial baud rate")
    vehicle_system: int | None = Field(None, ge=1, le=255, description="default: the first vehicle heard")
    signing_key: SecretStr | None = Field(None, min_length=1,
                                          description="MAVLink 2 signing: passphrase or 64 hex digits")
    mission_id: int | None = Field(None, description="upload this stored mission at the start")
    guidance: Literal["vehicle", "ground"] = Field(
        "vehicle", description="who flies mode waypoint: the vehicle's own guidance (the mission is uploaded "
                               "by the mission protocol) or the ground station's (for a vehicle without "
                               "guidance: the mission stays here; the vehicle, in closed_loop, gets "
                               "SET_POSITION_TARGET_LOCAL_NED and SET_ATTITUDE_TARGET at 20 Hz)")

    mode_numbering: Literal["blimp", "legacy"] | None = Field(
        None, description="the numbering of the vehicle's custom modes: blimp (this version's: pymavlink's "
                          "airship table) or legacy (vehicles before 0.2.0); default: by its AUTOPILOT_VERSION")

    @field_validator("url")
    @classmethod
    def _known_url(cls, url: str) -> str:
        if url.startswith(SERIAL_PREFIXES):
            return url
        if not url.startswith(URL_PREFIXES):
            raise ValueError(f"expected one of {', '.join(URL_PREFIXES)} or a serial device, got {url!r}")
        host, _, port = url.split(":", 1)[1].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"expected HOST:PORT after the scheme, got {url!r}")
        if ":" in host or "[" in host:
            raise ValueError(f"pymavlink's network links are IPv4 only: give an IPv4 address or a host name, "
                             f"got {url!r}")
        return url


def _checked_guidance(config: Any, update: dict[str, Any], field: str) -> None:
    """ValueError naming the first bad guidance setting of `update` (one line)."""
    try:
        config().updated(update)
    except ValidationError as exc:
        raise ValueError(one_line(exc, field)) from None


def stored_event(event: dict[str, Any]) -> dict[str, Any]:
    """A link or decoder event (telemetry.mavlink.link, .decoder) as the flight's event: its kind and
    data, with a message and level for the ones an operator must see (live and imported flights)."""
    kind = event.get("type", "link")
    data = {k: v for k, v in event.items() if k != "type"}
    if kind == "link_lost":
        data["message"] = f"link lost: no HEARTBEAT for {event['silent_s']:.1f} s"
        data["level"] = "warning"
    elif kind == "reboot":
        data["message"] = (f"vehicle rebooted (up {event['uptime_s']:.1f} s, was {event['before_s']:.1f} s): "
                           f"its parameters are read again; check its mode and mission")
        data["level"] = "warning"
    elif kind == "mode":
        kind, data = "vehicle_mode", {"from": event["old"], "to": event["new"]}
    return {"kind": kind, **data}


def _gain_dict(params: dict[str, float]) -> dict[str, Any]:
    """The vehicle's parameters as the runtime's gain dict ({loop: {P, I, D}, filters, hlc})."""
    out: dict[str, dict[str, Any]] = {}
    for name, value in params.items():
        if name in PARAMS:
            for section, values in gains_update(name, value).items():
                out.setdefault("hlc" if section == "guidance" else section, {}).update(values)
    return out


class MavlinkSource:
    """One live vehicle (see the module docstring)."""

    name = "mavlink"
    steps_in_time = False

    def __init__(self, request: MavlinkSessionRequest, *, tlog_dir: Path,
                 origin: tuple[float, float, float] | None) -> None:
        self.detail = request.url
        self.dt_s = 0.02
        self.origin = origin or DEFAULT_ORIGIN
        tlog_dir.mkdir(parents=True, exist_ok=True)
        self.tlog_dir = tlog_dir
        self._params: dict[str, float] = {}
        self._events: collections.deque[dict[str, Any]] = collections.deque()
        self._pending_rows: list[dict[str, Any]] = []
        self._push: Callable[[dict[str, Any]], None] | None = None
        self._lock = threading.Lock()
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mavlink-commands")
        self._modes = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mavlink-modes")
        self._mission_loaded = False
        self._held: dict[str, float] = {}  # the operator's setpoints, streamed while in closed_loop
        self._breach: str | None = None  # the vehicle's guidance holds after a geofence breach: the warning
        self._started = time.monotonic()
        secret = signing_key(request.signing_key.get_secret_value()) if request.signing_key else None
        # positions about the configured origin, else the vehicle's home or first fix (never a default)
        self.mav = MavlinkLink(request.url, baud=request.baud, vehicle_system=request.vehicle_system,
                                origin=origin, secret_key=secret, mode_numbering=request.mode_numbering,
                                tlog_path=tlog_dir / f"pending-{uuid.uuid4().hex}.tlog",
                                on_sample=self._on_sample, on_event=self._on_event)
        self.ground = GroundGuidance(self.mav, self._events.append) if request.guidance == "ground" else None
        try:
            self.mav.start()
        except OSError as exc:
            self.mav.close()  # and its .tlog, which holds nothing
            self.mav.tlog.path.unlink(missing_ok=True)
            raise ValueError(f"url: cannot open {request.url}: {exc}") from None
        deadline = time.monotonic() + FIRST_HEARTBEAT_WAIT_S
        while not self.mav.link_ok and time.monotonic() < deadline:
            time.sleep(0.02)
        if self.mav.link_ok:  # link_up queued the parameter fetch: let it finish
            self._worker.submit(lambda: None).result(timeout=10.0)

    # -- the runtime's hooks --------------------------------------------------------------
    def attach(self, session: Any) -> None:
        """Bound to its session: name the .tlog after the flight and push samples to it."""
        tlog = self.mav.tlog
        target = self.tlog_dir / f"flight-{session.flight_id}.tlog"
        tlog.path.rename(target)
        tlog.path = target
        loop = asyncio.get_running_loop()
        with self._lock:
            self._push = lambda row: loop.call_soon_threadsafe(session.ingest, row)
            rows, self._pending_rows = self._pending_rows, []
        for row in rows:
            session.ingest(row)

    def _on_sample(self, sample: dict[str, Any]) -> None:
        now = time.monotonic()
        sample["t_s"] = now - self._started
        if self.mav.decoder.needs_origin:
            sample[NO_ORIGIN] = True  # server.runtime.warnings: the station warns
        if self._breach:
            sample[GEOFENCE_BREACH] = self._breach  # until the mode changes or a mission restarts it
        if self.ground is not None:
            self.ground.on_sample(sample, now)
        with self._lock:
            push = self._push
            if push is None:
                self._pending_rows = self._pending_rows[-49:] + [sample]
                return
        try:
            push(sample)
        except RuntimeError:  # the event loop has closed
            pass

    def _on_event(self, event: dict[str, Any]) -> None:
        record = stored_event(event)
        kind = record["kind"]
        if kind in ("link_restored", "link_up", "reboot"):
            self._worker.submit(self._fetch_params_quietly)
        self._events.append(record)
        fence = breached_fence(str(record.get("text", ""))) if kind == "statustext" else None
        if fence is not None:  # the SITL's breach STATUSTEXT (its first chunk names the shape)
            self._breach = (f"{BREACH_PREFIX} ({fence}): the vehicle's guidance holds inside the fence "
                            f"until the mode changes")
        elif kind == "vehicle_mode" and event["old"] == "waypoint":
            self._breach = None  # another station's or the vehicle's own mode change
        if self.ground is not None:
            if kind == "link_lost":
                self.ground.link_lost()
            elif kind == "link_restored":
                self.ground.link_restored()
            elif kind == "vehicle_mode":
                self.ground.vehicle_mode(event["old"], event["new"])

    def _fetch_params_quietly(self) -> None:
        """Read the vehicle's parameters into our copy; the ones that differ from it (after a
        reboot or a link loss: unsaved gains lost, another ground station's changes) are an event."""
        try:
            params = self.mav.fetch_params()
        except LinkError as exc:
            self._events.append({"kind": "warning", "message": str(exc)})
            return
        with self._lock:
            changed = {name: {"old": self._params[name], "new": value} for name, value in params.items()
                       if name in self._params and self._params[name] != value}
            self._params.update(params)
        if changed:
            self._events.append({"kind": "params_changed", "level": "warning", "changed": changed,
                                 "message": "the vehicle's parameters changed: " + ", ".join(
                                     f"{name} {c['old']:g} -> {c['new']:g}" for name, c in changed.items())})

    # -- VehicleSource ----------------------------------------------------------------------
    def produce(self, steps: int) -> list[dict[str, Any]]:
        held = self._held
        if held:  # the operator's setpoints stream (20 Hz) while this session's loop runs
            self.mav.stream_guidance(held)
        return []  # samples are pushed as they arrive (attach)

    def drain_events(self) -> list[dict[str, Any]]:
        events = []
        while self._events:
            events.append(self._events.popleft())
        return events

    def _run(self, fn: Callable[[], Any], worker: ThreadPoolExecutor | None = None) -> Future:
        def guarded() -> Any:
            try:
                return fn()
            except (LinkError, MissionError) as exc:
                raise SourceError(str(exc)) from None
        future = (worker or self._worker).submit(guarded)
        future.add_done_callback(self._report_failure)
        return future

    def _report_failure(self, future: Future) -> None:
        """Every refused or failed exchange is also an event (some callers do not wait for it)."""
        if not future.cancelled() and future.exception() is not None:
            self._events.append({"kind": "command_failed", "level": "warning",
                                 "message": str(future.exception())})

    def set_mode(self, mode: str, options: dict[str, Any]) -> Future:
        mode_number(mode)  # ValueError naming an unknown mode
        setpoints = dict(options.get("setpoints") or {})
        extra = sorted(k for k in ("thrust_n", "servo_deg") if options.get(k) is not None)
        if options.get("average_s", FROZEN_AVERAGE_S) != FROZEN_AVERAGE_S:
            extra.append("average_s")
        if extra:
            raise SourceError(f"{', '.join(extra)}: not sent to a MAVLink vehicle (in manual it holds its "
                              f"last command, in frozen it averages over {FROZEN_AVERAGE_S:g} s)")

        ground = self.ground
        if ground is not None and mode == "waypoint" and ground.waypoints is None:
            raise ValueError("mode: waypoint needs a mission: POST /api/session/mission first")

        def apply() -> None:
            self._held = {}  # a new mode: the operator's setpoints of the last one stop
            if ground is not None:
                if mode == "waypoint":
                    self.mav.set_mode("closed_loop")  # the vehicle's LLC, fed by our guidance
                    ground.start()
                    return
                ground.stop(f"mode {mode}")
            elif mode == "waypoint" and not self._mission_loaded:
                raise ValueError("mode: waypoint needs a mission: POST /api/session/mission first")
            with self._restarting_guidance():
                self.mav.set_mode(mode)
            if setpoints:
                self._send_setpoints(setpoints)
        return self._run(apply, self._modes)  # COMMAND_LONG / COMMAND_ACK only

    def set_setpoints(self, setpoints: dict[str, float | None], streamed: bool) -> None:
        given = {k: v for k, v in setpoints.items() if v is not None}
        if self.ground is not None and self.ground.active:
            raise ValueError("setpoints: only accepted in closed_loop mode, not waypoint "
                             "(the ground station's guidance is flying)")
        if streamed:
            if "yaw_rate_dps" in given:
                raise ValueError("yaw_rate_dps: a MAVLink vehicle's joystick channel (MANUAL_CONTROL) "
                                 "carries a yaw, not a yaw rate")
            self._held = {}  # the joystick flies now
            self.mav.set_joystick(given)
            return
        held = dict(self._held)
        if "yaw_deg" in given or "yaw_rate_dps" in setpoints:  # the yaw loop, or the rate given
            held.pop("yaw_rate_dps", None)
        self._send_setpoints({**held, **given})

    def _send_setpoints(self, setpoints: dict[str, float]) -> None:
        """The operator's closed_loop setpoints: sent now and on every tick after (a vehicle's
        setpoint failsafe holds when they stop), until the mode changes or the joystick flies."""
        for key, value in setpoints.items():
            if not math.isfinite(value):
                raise ValueError(f"{key}: must be a finite number")
        self.mav.send_guidance_setpoints(setpoints)
        self._held = setpoints

    def load_mission(self, waypoints: Sequence[Sequence[float]], guidance: dict[str, Any],
                     extras: dict[str, Any] | None = None) -> Future | None:
        from control.guidance import GuidanceConfig, checked_waypoints

        checked_waypoints(waypoints)
        update = mission_guidance(guidance)
        _checked_guidance(GuidanceConfig, update, "guidance")  # before anything is sent
        mission = loaded_mission(waypoints, guidance, extras)
        options = mission_options(mission)
        if self.ground is not None:  # kept here, nothing uploaded
            self.ground.load(waypoints, update, options)
            return None
        params = updates_as_params({"guidance": update}) if update else {}
        if has_timeline(mission):  # its holds, leg speeds and loop as the items a WPL export writes
            lat, lon, alt = self.origin
            items = timeline_items(mission, GeodeticOrigin(lat_deg=lat, lon_deg=lon, alt_m=alt))
        else:
            items = waypoint_items([list(map(float, w)) for w in waypoints], self.origin)
        fence = options["geofence"]

        def apply() -> None:  # the settings first: refused, the mission is not sent either
            self._set_params(params)
            with self._restarting_guidance():
                if fence is not None:  # the fence first: a vehicle that refuses it gets no mission either
                    self.mav.upload_mission(fence_items(fence, self.origin), mission_type=FENCE_MISSION_TYPE)
                self.mav.upload_mission(items)
            self._mission_loaded = True
            self._events.append({"kind": "mission_uploaded", "waypoints": len(waypoints)})
        return self._run(apply)  # awaited by the caller: a refused upload leaves the old mission

    @contextlib.contextmanager
    def _restarting_guidance(self) -> Iterator[None]:
        """A mode command or mission upload: the vehicle's guidance starts again (as its own
        failsafe, flight.sitl), so a breach warning goes now (one after it is a new breach) and
        comes back when the vehicle refuses the command."""
        breach, self._breach = self._breach, None
        try:
            yield
        except BaseException:
            self._breach = self._breach or breach
            raise

    def gains(self) -> dict[str, Any]:
        with self._lock:
            gains = _gain_dict(self._params)
        if self.ground is not None:
            gains["hlc"] = self.ground.config.model_dump()
        return gains

    def update_gains(self, update: dict[str, Any]) -> Future:
        from control.gains import GainSet
        from control.guidance import GuidanceConfig

        update = dict(update)
        hlc = update.pop("hlc", None)
        GainSet.preset().updated(update)  # ranges and names, 422 before anything is sent
        if hlc is not None:
            if not isinstance(hlc, dict):
                raise ValueError(f"hlc: must be an object, got {hlc!r}")
            _checked_guidance(GuidanceConfig, hlc, "hlc")
            if self.ground is None:
                update["guidance"] = hlc
        params = updates_as_params(update)

        def apply() -> dict[str, Any]:
            self._set_params(params)
            if self.ground is not None and hlc is not None:
                self.ground.tune(hlc)
            return self.gains()
        return self._run(apply)

    def _set_params(self, params: dict[str, float]) -> None:
        """Set `params` on the vehicle, all or none: when one is refused or unanswered, the ones
        already set get their old values back."""
        done: dict[str, float] = {}
        try:
            for name, value in params.items():
                old = self._params.get(name)
                self._set_param(name, value)
                if old is not None:
                    done[name] = old
        except LinkError:
            for name, old in done.items():
                with contextlib.suppress(LinkError):
                    self._set_param(name, old)
            raise

    def _set_param(self, name: str, value: float) -> None:
        try:
            confirmed = self.mav.set_param(name, value)
        except ParamRefused as exc:  # the vehicle keeps its own value: so does our copy
            with self._lock:
                self._params[name] = exc.kept
            raise
        with self._lock:
            old = self._params.get(name)
            self._params[name] = confirmed
        self._events.append({"kind": "param_confirmed", "name": name, "old": old, "new": confirmed})

    def set_iterms(self, iterms: dict[str, float]) -> None:
        raise SourceError("i-terms: a MAVLink vehicle's integrators cannot be set from the ground station")

    def set_wind(self, speed_mps: float, from_deg: float, gust_sigma_mps: float) -> None:
        raise SourceError("a mavlink source has real wind: it cannot be set")

    def link(self) -> dict[str, Any]:
        guidance = {"where": "vehicle"} if self.ground is None else self.ground.status()
        return {"kind": "mavlink", **self.mav.status(), "guidance": guidance}

    def sim_settings(self) -> None:
        return None

    def close(self) -> None:
        if self.ground is not None:
            self.ground.stop("session stopped")
        for worker in (self._worker, self._modes):
            worker.shutdown(wait=False, cancel_futures=True)
        self.mav.close()


def _config(request: MavlinkSessionRequest) -> dict[str, Any]:
    config = request.model_dump(exclude={"source", "mission_id", "signing_key"})
    config["signing"] = request.signing_key is not None
    return config


def live_request(source: str, guidance: str = "vehicle") -> MavlinkSessionRequest:
    """The session request of `serve --source mavlink:URL [--guidance ground]` (ValidationError
    naming a bad URL or guidance)."""
    return MavlinkSessionRequest(url=source.removeprefix("mavlink:"), guidance=guidance)


def mavlink_spec(tlog_dir: Path, origin: tuple[float, float, float] | None) -> SourceSpec:
    """The MAVLink source for a server whose data folder holds `tlog_dir` and whose geodetic origin
    is `origin` (lat, lon, alt; the SITL's default when None)."""
    return SourceSpec(name="mavlink", request=MavlinkSessionRequest,
                      create=lambda request: MavlinkSource(request, tlog_dir=tlog_dir, origin=origin),
                      config=_config)


MAVLINK_SPEC = mavlink_spec(Path("data") / "tlogs", None)
