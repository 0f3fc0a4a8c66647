"""GET /api/flights/{id}/link.tlog: the raw MAVLink link of a live flight, as pymavlink reads it."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse

router = APIRouter(prefix="/api/flights", tags=["flights"])


@router.get("/{flight_id}/link.tlog", summary="The raw MAVLink link of a flight (.tlog, mavlogdump reads it)",
            response_class=FileResponse, responses={404: {"description": "no such flight or no MAVLink link"}})
async def get_tlog(flight_id: int, request: Request) -> FileResponse:
    path = tlog_file(request, flight_id)
    if not path.is_file():
        raise HTTPException(404, f"flight_id: flight {flight_id} has no MAVLink .tlog")
    return FileResponse(path, media_type="application/octet-stream", filename=f"flight-{flight_id}.tlog")


def tlog_file(request: Request, flight_id: int) -> Path:
    """Where a flight's MAVLink link is recorded (`server.sources.mavlink` names it so)."""
    return request.app.state.settings.data_dir / "tlogs" / f"flight-{flight_id}.tlog"
