"""The contract between the runtime and a vehicle source (the simulator now, live MAVLink next).

The session loop calls, once per 50 Hz tick and always on the event-loop thread:
  1. the operator commands queued since the last tick (`set_mode`, `set_setpoints`, ... below),
  2. `produce(steps)`: a paced source (the simulator) advances `steps` controller ticks and returns
     their rows; the loop calls it with 1 per controller tick due at the time warp (0 when paused),
     within a per-tick time budget, then once with 0. A live source returns the rows that arrived
     since the last call (or pushes each row at once with `Session.ingest` for lower latency),
  3. `drain_events()`: what the vehicle or its controller reported (mode changes, failsafe, ...).
Rows are flight-log samples keyed by `telemetry.columns.COLUMNS` (None for unknown values).
Command methods raise ValueError with a message naming the field for a request they cannot apply;
`SourceError` says the source cannot do it at all (e.g. time warp on a live vehicle).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from pydantic import BaseModel, ValidationError


class SourceError(ValueError):
    """The source cannot do what was asked (the request itself was well formed)."""


def one_line(exc: ValidationError, prefix: str = "") -> str:
    """The first error of a pydantic ValidationError as "path.to.field: message"."""
    first = exc.errors()[0]
    path = ".".join(str(p) for p in (prefix, *first["loc"]) if p != "")
    return f"{path}: {first['msg']}" if path else first["msg"]


def error_line(exc: ValueError) -> str:
    """A refused request's message in one line (a pydantic ValidationError's first error)."""
    return one_line(exc) if isinstance(exc, ValidationError) else str(exc)


class VehicleSource(Protocol):
    name: str  # "sim", "mavlink"
    detail: str | None  # shown with the flight, e.g. the MAVLink URL
    dt_s: float  # the controller tick
    steps_in_time: bool  # True: the runtime paces it (pause, time warp); False: live, paced by the vehicle

    def produce(self, steps: int) -> list[dict[str, Any]]: ...
    def drain_events(self) -> list[dict[str, Any]]: ...
    def set_mode(self, mode: str, options: dict[str, Any]) -> None: ...
    def set_setpoints(self, setpoints: dict[str, float], streamed: bool) -> None: ...
    def load_mission(self, waypoints: Sequence[Sequence[float]], guidance: dict[str, Any],
                     extras: dict[str, Any] | None = None) -> None: ...  # extras: `loaded_mission`
    def gains(self) -> dict[str, Any]: ...
    def update_gains(self, update: dict[str, Any]) -> dict[str, Any]: ...  # returns the new gain set
    def set_iterms(self, iterms: dict[str, float]) -> None: ...
    def set_wind(self, speed_mps: float, from_deg: float, gust_sigma_mps: float) -> None: ...
    def link(self) -> dict[str, Any]: ...  # link health and counters for GET /api/session
    def sim_settings(self) -> dict[str, Any] | None: ...  # a simulator's preset, sensors and wind
    def close(self) -> None: ...


def loaded_mission(waypoints: Sequence[Sequence[float]], guidance: dict[str, Any],
                   extras: dict[str, Any] | None = None) -> Any:
    """A stored mission's parts (its row's waypoints, guidance settings and extras: timeline,
    geofence, ...) as the telemetry.missions.Mission a source flies (flight.modes.mission_options)."""
    from telemetry.missions import Mission

    return Mission.model_validate({"name": "loaded", "waypoints": waypoints, **guidance, **(extras or {})},
                                  context={"max_waypoints": len(waypoints)}, strict=False)


@dataclass(frozen=True)
class SourceSpec:
    """How POST /api/session builds a source: its request model and a factory (run off the event loop)."""

    name: str
    request: type[BaseModel]
    create: Callable[[Any], VehicleSource]
    config: Callable[[Any], dict[str, Any]]  # what the flight row records about the request
    warm_up: Callable[[], None] | None = None  # e.g. compile numba kernels before the first tick
