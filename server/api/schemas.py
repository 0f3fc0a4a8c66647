"""Request and response bodies of the REST API (strict: unknown keys, NaN and infinity are rejected)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import Path
from pydantic import BaseModel, ConfigDict, Field, model_validator

from server.sources.sim import WindRequest

MAX_ID = 2**31 - 1  # row ids fit a 32-bit INTEGER (PostgreSQL); larger ones cannot exist
RowId = Annotated[int, Path(ge=1, le=MAX_ID)]


ServoDeg = Annotated[float, Field(ge=-90.0, le=90.0)]  # the servos' range (sec 3.2)


class Strict(BaseModel):
    """No unknown keys, no NaN or infinity, no coercion (true is not 1, "3" is not 3)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class Setpoints(Strict):
    """Setpoints in the operator's units; any subset (the others keep their values).
    `yaw_rate_dps` switches the yaw loop to the yaw-rate loop; null switches back."""

    roll_deg: float | None = Field(None, ge=-45.0, le=45.0)
    pitch_deg: float | None = Field(None, ge=-45.0, le=45.0)
    yaw_deg: float | None = Field(None, ge=-360.0, le=360.0)
    u_mps: float | None = Field(None, ge=-5.0, le=5.0)
    height_m: float | None = Field(None, ge=0.0, le=500.0)
    yaw_rate_dps: float | None = Field(None, ge=-180.0, le=180.0)

    def given(self) -> dict[str, float | None]:
        """The fields the client sent (an explicit null yaw_rate_dps included)."""
        values = self.model_dump(exclude_unset=True)
        return {k: v for k, v in values.items() if v is not None or k == "yaw_rate_dps"}

    @model_validator(mode="after")
    def _not_empty(self) -> Setpoints:
        if not self.model_fields_set:
            raise ValueError("give at least one setpoint")
        for key in self.model_fields_set - {"yaw_rate_dps"}:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: must be a number")
        return self


class ModeRequest(Strict):
    """Switch the operating mode; manual needs thrust_n and servo_deg, frozen takes average_s."""

    mode: Literal["idle", "manual", "closed_loop", "frozen", "waypoint"]
    thrust_n: list[float] | None = Field(None, min_length=4, max_length=4, description="manual: per thruster, N")
    servo_deg: list[ServoDeg] | None = Field(None, min_length=4, max_length=4,
                                             description="manual: servo angles; frozen: optional override")
    average_s: float = Field(5.0, gt=0.0, le=60.0, description="frozen: averaging window")
    setpoints: Setpoints | None = Field(None, description="closed_loop: initial setpoints (others from the state)")

    @model_validator(mode="after")
    def _manual_needs_actuators(self) -> ModeRequest:
        if self.mode == "manual" and (self.thrust_n is None or self.servo_deg is None):
            raise ValueError("manual mode needs thrust_n and servo_deg (4 values each)")
        return self

    def options(self) -> dict[str, Any]:
        return {"thrust_n": self.thrust_n, "servo_deg": self.servo_deg, "average_s": self.average_s,
                "setpoints": None if self.setpoints is None else self.setpoints.given()}


class FlyMission(Strict):
    mission_id: int = Field(ge=1, le=MAX_ID)


class SimControl(Strict):
    """Simulator controls: pause/resume, time warp, wind (any subset)."""

    paused: bool | None = None
    time_warp: float | None = Field(None, ge=0.05, le=20.0)
    wind: WindRequest | None = None


class EventOut(BaseModel):
    id: int
    t_s: float
    at: datetime
    kind: str
    operator: str | None
    data: dict[str, Any]


class FlightOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    started_at: datetime
    ended_at: datetime | None
    status: Literal["active", "completed", "interrupted"]
    source: str
    source_detail: str | None
    mission_id: int | None
    mission_name: str | None
    preset: str | None
    sample_count: int
    duration_s: float


class FlightDetail(FlightOut):
    config: dict[str, Any]
    gains: dict[str, Any]
    events: list[EventOut]


class ReportEntry(BaseModel):
    """One item of an imported file and what it became (telemetry.missions.conversion_report)."""

    label: str
    command: str
    became: str
    flown: bool
    notes: list[str]
    inner: bool


class MissionSaved(BaseModel):
    """A created or replaced mission: its id, name, waypoint count and the conversion report of
    its file (empty for the project's own JSON without items)."""

    id: int
    name: str
    waypoints: int
    report: list[ReportEntry]
