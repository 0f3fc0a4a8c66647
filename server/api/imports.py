"""POST /api/flights/import: a .tlog or flight-log CSV upload stored as a flight (server.imports)."""

from __future__ import annotations

import asyncio
import uuid
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Request
from starlette.datastructures import UploadFile

from server.auth import require_operator
from server.imports import ImportRefused, import_log, parse_origin

router = APIRouter(prefix="/api/flights", tags=["flights"])
Operator = Annotated[str, Depends(require_operator)]
CHUNK = 1 << 20

_UPLOAD_BODY = {"requestBody": {"required": True, "content": {
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary", "description": "a MAVLink .tlog or a flight-log CSV"},
        "origin": {"type": "string", "description": "LAT,LON,ALT of the local frame (default: the station's, "
                                                   "else the vehicle's home or first fix)"},
        "name": {"type": "string", "maxLength": 200, "description": "shown with the flight"},
    }}}}}}


@router.post("/import", status_code=201, summary="Import a .tlog or flight-log CSV as a stored flight",
             openapi_extra=_UPLOAD_BODY)
async def import_flight(request: Request, operator: Operator) -> dict[str, Any]:
    settings = request.app.state.settings
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        raise HTTPException(422, "file: send the log as a multipart/form-data `file` field")
    form = await request.form(max_files=1, max_fields=4, max_part_size=settings.max_upload_bytes)
    upload = form.get("file")
    if not isinstance(upload, UploadFile):
        raise HTTPException(422, "file: a multipart upload needs a `file` field with the .tlog or CSV")
    try:
        origin = parse_origin(str(form["origin"])) if form.get("origin") else settings.origin()
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from None
    name = str(form["name"]).strip()[:200] or None if form.get("name") else None
    file_name = (upload.filename or "upload.tlog").replace("\\", "/").rsplit("/", 1)[-1][:200] or "upload.tlog"
    tlog_dir = settings.data_dir / "tlogs"
    tlog_dir.mkdir(parents=True, exist_ok=True)
    spool = tlog_dir / f"upload-{uuid.uuid4().hex}"
    try:
        with open(spool, "wb") as out:
            while chunk := await upload.read(CHUNK):
                out.write(chunk)
        result = await asyncio.to_thread(import_log, request.app.state.engine, tlog_dir, spool,
                                         file_name=file_name, name=name, origin=origin, operator=operator)
    except ImportRefused as exc:
        raise HTTPException(422, str(exc)) from None
    finally:
        spool.unlink(missing_ok=True)
    return result.as_dict()
