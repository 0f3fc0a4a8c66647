"""Session and vehicle endpoints: start/stop a flight, modes, setpoints, missions, gains, i-terms, simulator."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Union

from fastapi import APIRouter, Body, Depends, HTTPException, Request
from pydantic import Field, StrictFloat
from sqlalchemy.orm import Session as DBSession

from control.gains import GAIN_MAX, GAIN_UNITS, PRESETS
from server.api import deps
from server.api.schemas import FlyMission, ModeRequest, Setpoints, SimControl
from server.auth import require_operator
from server.db.models import Mission
from server.runtime.manager import Runtime, SessionConflict
from server.runtime.session import Session
from server.sources import SOURCES
from server.sources.base import SourceError, error_line

router = APIRouter(prefix="/api/session", tags=["session"])
Operator = Annotated[str, Depends(require_operator)]
ActiveSession = Annotated[Session, Depends(deps.active_session)]


def _session_request_type() -> Any:
    models = tuple(spec.request for spec in SOURCES.values())
    if len(models) == 1:
        return models[0]
    return Annotated[Union[models], Field(discriminator="source")]  # noqa: UP007 - built at run time


SessionRequest = _session_request_type()


async def run_command(session: Session, fn: Callable[[], Any], operator: str | None) -> Any:
    """Apply `fn` at the next tick boundary; bad values answer 422, impossible requests 409."""
    try:
        return await session.command(fn, operator)
    except SourceError as exc:
        raise HTTPException(409, str(exc)) from None
    except ValueError as exc:
        raise HTTPException(422, error_line(exc)) from None


def status_of(session: Session | None) -> dict[str, Any]:
    if session is None:
        return {"active": False}
    return {"active": True, **session.status()}


@router.post("", status_code=201, summary="Start a session (a new flight)")
async def start_session(request: Annotated[SessionRequest, Body()], operator: Operator,
                        runtime: Annotated[Runtime, Depends(deps.runtime)], http: Request) -> dict[str, Any]:
    try:  # our address goes with the vehicle's lock: another station's 409 names it
        session = await runtime.start(request, operator, str(http.base_url).rstrip("/"))
    except SessionConflict as exc:  # this station's session, or another one's on the same vehicle
        raise HTTPException(409, str(exc)) from None
    except LookupError as exc:
        raise HTTPException(404, str(exc).strip("'\"")) from None
    except SourceError as exc:  # e.g. the vehicle refused the mission
        raise HTTPException(409, str(exc)) from None
    except ValueError as exc:
        raise HTTPException(422, error_line(exc)) from None
    return status_of(session)


@router.delete("", summary="Stop the session: its flight becomes completed")
async def stop_session(operator: Operator, runtime: Annotated[Runtime, Depends(deps.runtime)]) -> dict[str, Any]:
    try:
        flight_id = await runtime.stop(operator)
    except SessionConflict as exc:
        raise HTTPException(409, str(exc)) from None
    return {"active": False, "flight_id": flight_id, "status": "completed"}


@router.get("", summary="Session status, link health and counters")
async def get_session(runtime: Annotated[Runtime, Depends(deps.runtime)]) -> dict[str, Any]:
    return status_of(runtime.current())


@router.put("/mode", summary="Switch the operating mode")
async def put_mode(body: ModeRequest, session: ActiveSession, operator: Operator) -> dict[str, Any]:
    await run_command(session, lambda: session.source.set_mode(body.mode, body.options()), operator)
    return {"mode": body.mode}


@router.put("/setpoints", summary="Setpoints of the low-level controller (closed_loop mode)")
async def put_setpoints(body: Setpoints, session: ActiveSession, operator: Operator) -> dict[str, Any]:
    values = body.given()

    def apply() -> None:
        session.source.set_setpoints(values, streamed=False)
        session.event("setpoints", values, operator)
    await run_command(session, apply, operator)
    return {"setpoints": values}


@router.post("/mission", summary="Fly a stored mission (waypoint mode)")
async def fly_mission(body: FlyMission, session: ActiveSession, operator: Operator,
                      db: Annotated[DBSession, Depends(deps.db)]) -> dict[str, Any]:
    mission = db.get(Mission, body.mission_id)
    if mission is None:
        raise HTTPException(404, f"mission_id: no mission {body.mission_id}")

    # first the vehicle takes it (a live one's upload awaited): a refused one changes nothing
    await run_command(session, lambda: session.source.load_mission(mission.waypoints, mission.guidance,
                                                                   mission.extras), operator)

    def fly() -> Any:
        session.load_mission(mission.id, mission.name, mission.waypoints, mission.guidance)
        session.event("mission", {"mission_id": mission.id, "name": mission.name,
                                  "waypoints": len(mission.waypoints)}, operator)
        return session.source.set_mode("waypoint", {})
    await run_command(session, fly, operator)
    return {"mission_id": mission.id, "mode": "waypoint"}


@router.get("/gains", summary="Every LLC loop's P, I, D, the filter cut-offs and the HLC settings")
async def get_gains(session: ActiveSession) -> dict[str, Any]:
    return {"gains": await run_command(session, session.source.gains, None),
            "units": GAIN_UNITS, "max": GAIN_MAX, "presets": PRESETS}


@router.put("/gains", summary="Change gains (partial, validated, applied atomically at a tick boundary)")
async def put_gains(body: Annotated[dict[str, dict[str, Any]], Body(  # values checked by the gain set
        examples=[{"height": {"P": 0.5}, "filters": {"height_hz": 2.0}, "hlc": {"kp_chi": 0.2}}])],
        session: ActiveSession, operator: Operator) -> dict[str, Any]:
    return {"gains": await run_command(session, lambda: session.source.update_gains(body), operator)}


@router.post("/iterms", summary="Set i-terms by loop (N per thruster); an empty body resets them")
async def post_iterms(body: Annotated[dict[str, StrictFloat], Body(examples=[{"height": 1.73}])],
                      session: ActiveSession, operator: Operator) -> dict[str, Any]:
    await run_command(session, lambda: session.source.set_iterms(body), operator)
    return {"iterms": body}


@router.put("/sim", summary="Simulator: pause, resume, time warp (up to 20x), wind")
async def put_sim(body: SimControl, session: ActiveSession, operator: Operator) -> dict[str, Any]:
    changes = body.model_dump(exclude_none=True)
    if not changes:
        raise HTTPException(422, "body: give paused, time_warp or wind")

    def apply() -> None:
        if body.wind is not None and not session.source.steps_in_time:
            raise SourceError(f"a {session.source.name} source has real wind: it cannot be set")
        session.set_sim(body.paused, body.time_warp)
        if body.wind is not None:  # the wind's keys not given keep their values
            wind = {**session.source.sim_settings()["wind"], **body.wind.model_dump(exclude_unset=True)}
            session.source.set_wind(**wind)
            changes["wind"] = wind
        session.event("sim", changes, operator)
    await run_command(session, apply, operator)
    return {"paused": session.paused, "time_warp": session.warp}
