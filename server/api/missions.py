"""Missions: create from the project's JSON or an uploaded .plan / QGC WPL file, list, get (json, plan,
wpl), replace, delete. Creating or replacing one answers the conversion report of its file (what each item
became); the stored mission keeps it with the file's items, which the exports write back. Latitude/longitude convert to local NED about the geodetic origin: the query's
`origin_*`, else the server's configured origin (the GPS base antenna), else the file's home."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

import sqlalchemy as sa
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session as DBSession
from starlette.datastructures import UploadFile

from server.api import deps
from server.api.schemas import MissionSaved, RowId
from server.auth import require_operator
from server.db.models import Mission as MissionRow
from telemetry.mission_items import ORIGIN_ALT_RANGE_M
from telemetry.missions import (
    EXTRA_FIELDS,
    GeodeticOrigin,
    Mission,
    MissionError,
    conversion_report,
    export_mission,
    import_mission,
)

router = APIRouter(prefix="/api/missions", tags=["missions"])
DB = Annotated[DBSession, Depends(deps.db)]
Operator = Annotated[str, Depends(require_operator)]
MEDIA = {"json": "application/json", "plan": "application/json", "wpl": "text/plain"}
SUFFIX = {"json": "json", "plan": "plan", "wpl": "waypoints"}

def _inlined(schema: dict[str, Any]) -> dict[str, Any]:
    """A JSON schema with its `$defs` references written in place (OpenAPI resolves refs elsewhere)."""
    defs = schema.pop("$defs", {})

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            if "$ref" in node:
                return walk(defs[node["$ref"].rsplit("/", 1)[-1]])
            return {k: walk(v) for k, v in node.items()}
        return [walk(v) for v in node] if isinstance(node, list) else node
    return walk(schema)


_UPLOAD_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": _inlined(Mission.model_json_schema())},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"],
                                       "properties": {"file": {"type": "string", "format": "binary"}}}},
    "text/plain": {"schema": {"type": "string", "description": "a QGC WPL 110 file"}},
}}}


class MissionSummary(BaseModel):
    id: int
    name: str
    waypoints: int
    guidance: dict[str, Any]
    created_at: datetime
    updated_at: datetime


class OriginQuery(BaseModel):
    """The geodetic origin of the local NED frame (the GPS base antenna), for this request."""

    model_config = ConfigDict(allow_inf_nan=False)
    origin_lat_deg: float | None = Field(None, ge=-90, le=90)
    origin_lon_deg: float | None = Field(None, ge=-180, le=180)
    origin_alt_m: float = Field(0.0, ge=ORIGIN_ALT_RANGE_M[0], le=ORIGIN_ALT_RANGE_M[1])


def _origin(request: Request, q: OriginQuery) -> GeodeticOrigin | None:
    """The query's origin, else the server's configured one, else None (the file decides)."""
    if (q.origin_lat_deg is None) != (q.origin_lon_deg is None):
        raise HTTPException(422, "origin_lat_deg: give origin_lat_deg and origin_lon_deg together")
    if q.origin_lat_deg is not None:
        return GeodeticOrigin(lat_deg=q.origin_lat_deg, lon_deg=q.origin_lon_deg, alt_m=q.origin_alt_m)
    configured = request.app.state.settings.origin()
    return None if configured is None else GeodeticOrigin(lat_deg=configured[0], lon_deg=configured[1],
                                                          alt_m=configured[2])


async def _read_mission(request: Request, origin: GeodeticOrigin | None) -> Mission:
    """The request's mission: a multipart `file` field, or the body itself (JSON, .plan or WPL)."""
    content_type = request.headers.get("content-type", "")
    filename = None
    if content_type.startswith("multipart/form-data"):
        form = await request.form(max_files=1, max_fields=4,
                                  max_part_size=request.app.state.settings.max_upload_bytes)
        upload = form.get("file")
        if not isinstance(upload, UploadFile):
            raise HTTPException(422, "file: a multipart upload needs a `file` field with the mission file")
        content, filename = await upload.read(), upload.filename
    else:
        content = await request.body()
    if not content.strip():
        raise HTTPException(422, "body: empty; send a mission (JSON, .plan or QGC WPL 110)")
    try:
        return import_mission(content, filename, origin)
    except MissionError as exc:
        raise HTTPException(422, str(exc)) from None


def _columns(mission: Mission) -> dict[str, Any]:
    extras = mission.model_dump(include=set(EXTRA_FIELDS), exclude_none=True)
    return {"name": mission.name, "waypoints": mission.waypoints,
            "guidance": mission.model_dump(include={"guidance", "u_d_mps", "switch_radius_m"}, exclude_none=True),
            "origin": None if mission.origin is None else mission.origin.model_dump(), "extras": extras or None}


def _row(db: DBSession, mission_id: int) -> MissionRow:
    row = db.get(MissionRow, mission_id)
    if row is None:
        raise HTTPException(404, f"mission_id: no mission {mission_id}")
    return row


def stored_mission(row: MissionRow) -> Mission:
    """A stored mission row as the Mission it was saved from (timeline, geofence and file items included)."""
    return Mission.model_validate({"name": row.name, "waypoints": row.waypoints, **row.guidance,
                                   "origin": row.origin, **(row.extras or {})},
                                  context={"max_waypoints": len(row.waypoints)}, strict=False)


def _saved(row: MissionRow, mission: Mission) -> MissionSaved:
    return MissionSaved(id=row.id, name=row.name, waypoints=len(row.waypoints), report=conversion_report(mission))


@router.post("", status_code=201, summary="Create a mission (own JSON, or a .plan / QGC WPL 110 upload)",
             openapi_extra=_UPLOAD_BODY)
async def create_mission(request: Request, db: DB, operator: Operator,
                         origin_q: Annotated[OriginQuery, Query()]) -> MissionSaved:
    mission = await _read_mission(request, _origin(request, origin_q))
    row = MissionRow(**_columns(mission))
    db.add(row)
    db.commit()
    return _saved(row, mission)


@router.get("", summary="Stored missions, newest first")
def list_missions(db: DB) -> list[MissionSummary]:
    rows = db.scalars(sa.select(MissionRow).order_by(MissionRow.id.desc()))
    return [MissionSummary(id=r.id, name=r.name, waypoints=len(r.waypoints), guidance=r.guidance,
                           created_at=r.created_at, updated_at=r.updated_at) for r in rows]


@router.get("/{mission_id}", summary="A mission as own JSON, QGroundControl .plan or QGC WPL 110",
            responses={200: {"content": {"application/json": {}, "text/plain": {}}}})
def get_mission(mission_id: RowId, request: Request, db: DB, origin_q: Annotated[OriginQuery, Query()],
                format: Literal["json", "plan", "wpl"] = "json") -> Response:
    row = _row(db, mission_id)
    mission = stored_mission(row)
    if format == "json":
        doc = {"id": row.id, **mission.model_dump(exclude_none=True),
               "created_at": row.created_at.isoformat(), "updated_at": row.updated_at.isoformat()}
        return JSONResponse(doc)
    try:
        text = export_mission(mission, format, _origin(request, origin_q) if mission.origin is None else None)
    except MissionError as exc:
        raise HTTPException(422, str(exc)) from None
    filename = f"mission-{row.id}.{SUFFIX[format]}"
    return Response(text, media_type=MEDIA[format],
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.put("/{mission_id}", summary="Replace a mission (own JSON, or a .plan / WPL upload)",
            openapi_extra=_UPLOAD_BODY)
async def replace_mission(mission_id: RowId, request: Request, db: DB, operator: Operator,
                          origin_q: Annotated[OriginQuery, Query()]) -> MissionSaved:
    row = _row(db, mission_id)
    mission = await _read_mission(request, _origin(request, origin_q))
    for key, value in _columns(mission).items():
        setattr(row, key, value)
    db.commit()
    return _saved(row, mission)


@router.delete("/{mission_id}", status_code=204, summary="Delete a mission (flights keep its name)")
def delete_mission(mission_id: RowId, db: DB, operator: Operator) -> Response:
    db.delete(_row(db, mission_id))
    db.commit()
    return Response(status_code=204)
