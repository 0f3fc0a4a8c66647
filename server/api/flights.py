"""Stored flights: list, metadata with events, the log as CSV, windows of samples as JSON, delete."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

import sqlalchemy as sa
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import StreamingResponse
from sqlalchemy.orm import Session as DBSession, selectinload

from server.api import deps
from server.api.schemas import FlightDetail, FlightOut, RowId
from server.api.tlog import tlog_file
from server.auth import require_admin, require_operator
from server.csv_export import iter_flight_csv, parse_columns
from server.db.engine import reclaim_space
from server.db.models import Flight
from server.samples_window import MAX_POINTS, flight_metrics, samples_window

router = APIRouter(prefix="/api/flights", tags=["flights"])
DB = Annotated[DBSession, Depends(deps.db)]


def _flight(db: DBSession, flight_id: int) -> Flight:
    flight = db.get(Flight, flight_id, options=[selectinload(Flight.events)])
    if flight is None:
        raise HTTPException(404, f"flight_id: no flight {flight_id}")
    return flight


@router.get("", summary="Flights, newest first")
def list_flights(db: DB, status: Literal["active", "completed", "interrupted"] | None = None,
                 since: Annotated[datetime | None, Query(description="started at or after (ISO 8601)")] = None,
                 until: Annotated[datetime | None, Query(description="started before (ISO 8601)")] = None,
                 limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                 offset: Annotated[int, Query(ge=0, le=10**9)] = 0) -> list[FlightOut]:
    query = sa.select(Flight)
    if status is not None:
        query = query.where(Flight.status == status)
    if since is not None:
        query = query.where(Flight.started_at >= since)
    if until is not None:
        query = query.where(Flight.started_at < until)
    query = query.order_by(Flight.started_at.desc(), Flight.id.desc()).limit(limit).offset(offset)
    return [FlightOut.model_validate(f) for f in db.scalars(query)]


@router.get("/{flight_id}", summary="A flight's metadata and events")
def get_flight(flight_id: RowId, db: DB) -> FlightDetail:
    return FlightDetail.model_validate(_flight(db, flight_id), from_attributes=True)


def _window(columns: str | None, t_from: float | None, t_to: float | None) -> list[str]:
    """The columns asked for (all when none are), with the time window checked; 422 naming what is wrong."""
    try:
        names = parse_columns(columns)
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from None
    if t_from is not None and t_to is not None and t_from > t_to:
        raise HTTPException(422, f"t_from: {t_from:g} is after t_to {t_to:g}")
    return names


@router.get("/{flight_id}/log.csv", summary="The flight log as CSV (flight-log columns), streamed",
            response_class=StreamingResponse, responses={200: {"content": {"text/csv": {}}}})
def flight_csv(flight_id: RowId, request: Request, db: DB,
               columns: Annotated[str | None, Query(description="comma-separated selection, in order")] = None,
               t_from: Annotated[float | None, Query(allow_inf_nan=False, description="from t_s >= this")] = None,
               t_to: Annotated[float | None, Query(allow_inf_nan=False, description="to t_s <= this")] = None,
               ) -> StreamingResponse:
    names = _window(columns, t_from, t_to)
    _flight(db, flight_id)
    return StreamingResponse(iter_flight_csv(request.app.state.engine, flight_id, names, t_from, t_to),
                             media_type="text/csv",
                             headers={"Content-Disposition": f'attachment; filename="flight-{flight_id}.csv"'})


@router.get("/{flight_id}/samples", summary="A window of the flight's samples as columns, decimated keeping peaks")
def flight_samples(flight_id: RowId, request: Request, db: DB,
                   t_from: Annotated[float | None, Query(allow_inf_nan=False, description="from t_s >= this")] = None,
                   t_to: Annotated[float | None, Query(allow_inf_nan=False, description="to t_s <= this")] = None,
                   columns: Annotated[str | None, Query(description="comma-separated selection (t_s always)")] = None,
                   max_points: Annotated[int, Query(ge=4, le=MAX_POINTS,
                                                    description="at most this many rows: beyond, the "
                                                                "minimum and maximum of each time bucket")] = 2000,
                   ) -> dict:
    names = _window(columns, t_from, t_to)
    _flight(db, flight_id)
    return samples_window(request.app.state.engine, flight_id, names, t_from, t_to, max_points)


@router.get("/{flight_id}/metrics", summary="Mission metrics: time, largest and RMS cross-track error, energy")
def get_flight_metrics(flight_id: RowId, request: Request, db: DB) -> dict:
    _flight(db, flight_id)
    return flight_metrics(request.app.state.engine, flight_id)


@router.delete("/{flight_id}", status_code=204, summary="Delete a flight, its samples and events (admin)",
                dependencies=[Depends(require_admin)])
def delete_flight(flight_id: RowId, db: DB, request: Request,
                  operator: Annotated[str, Depends(require_operator)]) -> Response:
    flight = _flight(db, flight_id)
    if flight_id in request.app.state.runtime.flight_ids():
        raise HTTPException(409, f"flight_id: flight {flight_id} is flying: stop the session first")
    db.delete(flight)
    db.commit()
    reclaim_space(request.app.state.engine)  # a deleted flight gives its disk space back
    tlog_file(request, flight_id).unlink(missing_ok=True)  # a later flight may get this id
    return Response(status_code=204)
