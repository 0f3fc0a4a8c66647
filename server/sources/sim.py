"""The simulator as a vehicle source: `flight.flight.Flight` stepped by the runtime in real time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from flight.modes import mission_guidance, mission_options, setpoints_si
from server.runtime.warnings import GEOFENCE_BREACH
from server.sources.base import SourceSpec, loaded_mission, one_line
from telemetry.scenario import Initial


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class WindRequest(_Strict):
    speed_mps: float = Field(0.0, ge=0.0, le=30.0)
    from_deg: float = Field(0.0, ge=-360.0, le=360.0, description="meteorological: where it blows from")
    gust_sigma_mps: float = Field(0.0, ge=0.0, le=10.0)


class SimSessionRequest(_Strict):
    """Start the simulator: parameter preset and overrides, gains, wind, sensors, initial state."""

    source: Literal["sim"] = "sim"
    preset: str = Field("mk2", max_length=64, description="mk2, flight-2012-04-12, flight-2012-04-15, "
                                                       "or a saved preset (GET /api/presets)")
    params: dict[str, float | list[float]] = Field(default_factory=dict, description="overrides by name, SI")
    gain_preset: str = Field("retuned", max_length=64, description="retuned or as_in_8 (Table 3-1)")
    gains: dict[str, dict[str, float]] = Field(default_factory=dict, description='e.g. {"height": {"P": 0.5}}')
    wind: WindRequest = Field(default_factory=WindRequest)
    sensors: Literal["ideal", "sgps", "dgps"] = "ideal"
    seed: int = Field(0, ge=0, le=2**31 - 1)
    initial: Initial = Field(default_factory=Initial, description="flight-log state fields, e.g. height_m")
    mission_id: int | None = Field(None, ge=1, le=2**31 - 1, description="load this stored mission (fly it with mode waypoint)")


class SimSource:
    """One simulated airship and its controller, paced by the runtime (pause and time warp allowed)."""

    name = "sim"
    detail = None
    steps_in_time = True

    def __init__(self, request: SimSessionRequest, presets: Path | None = None) -> None:
        """`presets`: the folder of saved presets (`flight.presets`) `request.preset` may name."""
        from control.gains import GainSet
        from flight.flight import Flight
        from flight.presets import resolve

        gains = GainSet.preset(request.gain_preset).updated(request.gains)
        base, params = resolve(request.preset, request.params, presets)  # ParamError naming preset
        self.flight = Flight(preset=base, params=params, gains=gains.as_dict(),
                                wind_speed_mps=request.wind.speed_mps, wind_from_deg=request.wind.from_deg,
                                gust_sigma_mps=request.wind.gust_sigma_mps, sensors=request.sensors,
                                seed=request.seed, initial=request.initial.given())
        self.controller = self.flight.controller
        self.dt_s = self.flight.dt
        self.waypoints: list[list[float]] | None = None
        self.mission: dict[str, Any] = {}  # the loaded mission's waypoint-mode options but its guidance settings
        self.preset, self.sensors = request.preset, request.sensors
        # The operator's guidance settings (PUT gains `hlc`): each mission's own go on top of these,
        # so one mission's settings do not carry over to the next.
        self.operator_guidance = self.controller.guidance
        self.wind = request.wind.model_dump()

    @property
    def t(self) -> float:
        """Time of the next tick (the controller's clock for what is applied now)."""
        return self.flight.t

    def produce(self, steps: int) -> list[dict[str, Any]]:
        rows = [self.flight.step() for _ in range(steps)]
        breach = self.controller.geofence_breach
        for row in rows if breach else ():
            row[GEOFENCE_BREACH] = breach  # server.runtime.warnings: the station warns
        return rows

    def drain_events(self) -> list[dict[str, Any]]:
        return [_event(e) for e in self.controller.drain_events()]

    def set_mode(self, mode: str, options: dict[str, Any]) -> None:
        self.flight.command(mode, **{"waypoints": self.waypoints, **self.mission, **options})

    def set_setpoints(self, setpoints: dict[str, float | None], streamed: bool) -> None:
        self.controller.set_setpoints(setpoints_si(setpoints), streamed=streamed, t=self.t)

    def load_mission(self, waypoints: Sequence[Sequence[float]], guidance: dict[str, Any],
                     extras: dict[str, Any] | None = None) -> None:
        """A stored mission: its waypoints, guidance settings and `extras` (timeline, geofence: the
        row's, telemetry.missions.EXTRA_FIELDS), flown by the next mode waypoint."""
        from control.guidance import checked_waypoints

        options = mission_options(loaded_mission(waypoints, guidance, extras), self.operator_guidance)
        checked_waypoints(options["waypoints"], options["leg_speeds_mps"], options["holds_s"], options["loop_to"])
        self.controller.set_guidance(self.operator_guidance.updated(mission_guidance(guidance)), self.t)
        options.pop("guidance")  # in force now; the operator may tune it before flying
        self.waypoints, self.mission = options.pop("waypoints"), options

    def gains(self) -> dict[str, Any]:
        return {**self.controller.gains.as_dict(), "hlc": self.controller.guidance.model_dump()}

    def update_gains(self, update: dict[str, Any]) -> dict[str, Any]:
        """Validate the whole update first (LLC gains, filters, `hlc`), then apply it all."""
        update = dict(update)
        hlc = update.pop("hlc", None)
        c = self.controller
        new_gains = c.gains.updated(update)
        try:
            new_guidance = c.guidance if hlc is None else c.guidance.updated(_mapping("hlc", hlc))
            operator_guidance = self.operator_guidance.updated(hlc or {})
        except ValidationError as exc:
            raise ValueError(one_line(exc, "hlc")) from None
        c.set_gains(new_gains, self.t)
        c.set_guidance(new_guidance, self.t)
        self.operator_guidance = operator_guidance
        return self.gains()

    def set_iterms(self, iterms: dict[str, float]) -> None:
        if iterms:
            self.controller.set_i_terms(iterms, self.t)
        else:
            self.controller.reset_i_terms(self.t)

    def set_wind(self, speed_mps: float, from_deg: float, gust_sigma_mps: float) -> None:
        self.flight.set_wind(speed_mps, from_deg, gust_sigma_mps)
        self.wind = {"speed_mps": speed_mps, "from_deg": from_deg, "gust_sigma_mps": gust_sigma_mps}

    def link(self) -> dict[str, Any]:
        return {"kind": "simulator", "failsafe": self.controller.failsafe}

    def sim_settings(self) -> dict[str, Any]:
        return {"preset": self.preset, "sensors": self.sensors, "wind": dict(self.wind)}

    def close(self) -> None:
        pass


def _mapping(field: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{field}: must be an object, got {value!r}")
    return value


def _event(evt: dict[str, Any]) -> dict[str, Any]:
    """A controller event for the log: `kind` from its type, its time `t_s` (the tick it happened
    on, however many ticks a time-warped loop tick steps), a one-line message, its fields."""
    out = {k: v for k, v in evt.items() if k not in ("type", "t")}
    if "t" in evt:
        out["t_s"] = evt["t"]
    kind = evt.get("type", "controller")
    if kind == "mode":
        out.setdefault("message", f"mode {evt.get('from')} -> {evt.get('to')}")
    elif kind == "gains":
        out.setdefault("message", "; ".join(f"{c['loop']}.{c['term']} {c['old']:g} -> {c['new']:g}"
                                            for c in evt.get("changes", [])))
    return {"kind": kind, **out}


def _config(request: SimSessionRequest) -> dict[str, Any]:
    return request.model_dump(exclude={"source", "mission_id"}, exclude_none=True)


def _warm_up() -> None:
    """Compile the simulator's and controller's numba kernels once, off the event loop: a few ticks in
    every mode, so no first use (of the guidance, say) compiles in the middle of a flight."""
    source = SimSource(SimSessionRequest())
    source.produce(2)
    source.set_mode("manual", {"thrust_n": [1.0] * 4, "servo_deg": [0.0] * 4})
    source.produce(2)
    source.set_mode("closed_loop", {"setpoints": {"height_m": 1.0}})
    source.produce(2)
    source.set_setpoints({"yaw_rate_dps": 10.0}, streamed=True)
    source.produce(2)
    source.set_mode("frozen", {"average_s": 0.05})
    source.produce(2)
    source.load_mission([[0.0, 0.0, -1.0], [10.0, 0.0, -1.0]], {"guidance": "ghost"})
    source.set_mode("waypoint", {})
    source.produce(2)
    source.update_gains({"height": {"P": 0.6}})
    source.produce(2)


SIM_SPEC = SourceSpec(name="sim", request=SimSessionRequest, create=SimSource, config=_config, warm_up=_warm_up)


def sim_spec(presets: Path) -> SourceSpec:
    """The simulator with the saved presets of the folder `presets`; a flight flown on one
    records what it held then (config `preset_saved`: its base and params)."""
    def config(request: SimSessionRequest) -> dict[str, Any]:
        from flight.presets import PresetError, get

        out = _config(request)
        try:
            preset = get(request.preset, presets)
        except PresetError:
            return out
        return out if preset.builtin else {**out, "preset_saved": {"base": preset.base, "params": preset.params}}

    return SourceSpec(name="sim", request=SimSessionRequest, create=lambda request: SimSource(request, presets),
                      config=config, warm_up=_warm_up)
