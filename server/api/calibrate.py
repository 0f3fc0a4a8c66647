"""Calibration of the model from a stored flight (`flight.identify`) and the parameter presets.

POST /api/flights/{id}/calibrate checks the request, loads the flight's log and starts a job in a
worker process (`server.runtime.calibrations`); GET /api/calibrations/{job} reports its progress and
then its result, GET .../plots/{name}.png its before/after plots. GET /api/presets lists the
built-in and saved presets (`flight.presets`, `<data_dir>/presets/NAME.json`), POST /api/presets
saves one (a calibration's `params`, say), which POST /api/session's `preset` then takes.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Path as PathParam, Request
from fastapi.responses import FileResponse
from pydantic import Field, model_validator
from sqlalchemy.orm import Session as DBSession

from flight import presets
from flight.outputs import UsageError
from server.api import deps
from server.api.schemas import RowId, Strict
from server.auth import require_operator
from server.db.models import Flight
from server.runtime.calibrations import CalibrationBusy, Calibrations

router = APIRouter(tags=["calibration"])
DB = Annotated[DBSession, Depends(deps.db)]
Operator = Annotated[str, Depends(require_operator)]
JobId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$")]
PlotName = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_.-]{1,100}$")]
ParamValue = float | list[float] | list[list[float]]


class CalibrateRequest(Strict):
    """Which parameters to fit (keys of mk2-parameters.md, a component as `r_cg.z`, `J.zz`), over
    which part of the log (flight time, s), from which preset (default: the one it was flown on)."""

    fit: list[Annotated[str, Field(min_length=1, max_length=64)]] = Field(
        min_length=1, max_length=32, examples=[["C_d", "k_omega"]])
    from_s: float | None = Field(None, ge=0.0, description="from this flight time, s")
    to_s: float | None = Field(None, gt=0.0, description="to this flight time, s")
    preset: str | None = Field(None, max_length=64, description="built-in preset to start from "
                               "(default: the flight's own if built-in, else mk2)")

    @model_validator(mode="after")
    def _check(self) -> CalibrateRequest:
        if len(set(self.fit)) != len(self.fit):
            raise ValueError("fit: a key is named twice")
        if self.from_s is not None and self.to_s is not None and self.from_s >= self.to_s:
            raise ValueError(f"from_s: {self.from_s:g} is not before to_s {self.to_s:g}")
        return self


class PresetRequest(Strict):
    """A preset to save: overrides by key (SI) on a built-in preset."""

    name: str = Field(pattern=f"^{presets.NAME_PATTERN}$", description="file name: letters, digits, _ and -")
    params: dict[Annotated[str, Field(max_length=64)], ParamValue] = Field(max_length=200)
    base: str = Field("mk2", max_length=64, description="the built-in preset these override")
    note: str | None = Field(None, max_length=500, description="where the values came from")


def calibrations(request: Request) -> Calibrations:
    return request.app.state.calibrations


def _presets_folder(request: Request):
    return request.app.state.settings.data_dir / "presets"


def _identify_module():
    from flight import identify  # scipy and the identification's kernels: loaded when first used

    return identify


def _check_fit(module: Any, fit: list[str]) -> None:
    """Every key one `identify` can fit; 422 naming `fit` otherwise (before any job starts)."""
    try:
        module.parse_keys(fit)
    except UsageError as exc:  # "fit: KEY: why"
        message = str(exc).splitlines()[0]
        raise HTTPException(422, message if message.startswith("fit") else f"fit: {message}") from None


def _check_window(module: Any, t: Any, from_s: float | None, to_s: float | None) -> None:
    """The window holds enough of the log to fit (identify's own rule); 422 naming the bound."""
    t0, t1 = float(t[0]), float(t[-1])
    lo, hi = max(t0, from_s if from_s is not None else t0), min(t1, to_s if to_s is not None else t1)
    if hi - lo < module.MIN_LOG_S:
        field = "from_s" if from_s is not None else "to_s" if to_s is not None else "flight_id"
        raise HTTPException(422, f"{field}: the window holds {max(hi - lo, 0.0):.1f} s of the log "
                                 f"({t0:g}-{t1:g} s); identification needs at least {module.MIN_LOG_S:g} s")


@router.post("/api/flights/{flight_id}/calibrate", status_code=202, summary="Start calibrating the model "
             "from a stored flight: fit parameters to its log (a job; poll GET /api/calibrations/{job})")
def start_calibration(flight_id: RowId, body: CalibrateRequest, db: DB, request: Request,
                      operator: Operator) -> dict[str, Any]:
    jobs = calibrations(request)
    flight = db.get(Flight, flight_id)
    if flight is None:
        raise HTTPException(404, f"flight_id: no flight {flight_id}")
    if flight_id in request.app.state.runtime.flight_ids():
        raise HTTPException(409, f"flight_id: flight {flight_id} is flying: stop the session first")
    preset = body.preset or (flight.preset if flight.preset and presets.is_builtin(flight.preset) else "mk2")
    if not presets.is_builtin(preset):
        raise HTTPException(422, f"preset: must be a built-in preset ({', '.join(presets.PRESETS)}), "
                                 f"got {preset!r}")
    module = _identify_module()
    _check_fit(module, body.fit)
    if running := jobs.running():  # before the log is read (start checks it again, under its lock)
        raise HTTPException(409, running)
    try:  # a log it cannot use (no thrusts, too short, NaNs): said now, not by a failed job
        columns = module.load_log(f"flight:{flight_id}", request.app.state.settings.database_url())
    except UsageError as exc:
        raise HTTPException(422, f"flight_id: {str(exc).splitlines()[0]}") from None  # "flight:ID: why"
    _check_window(module, columns["t_s"], body.from_s, body.to_s)
    try:
        job = jobs.start(flight_id, columns, body.fit, preset, body.from_s, body.to_s)
    except CalibrationBusy as exc:
        raise HTTPException(409, str(exc)) from None
    return {"job": job.id, **job.status()}


@router.get("/api/calibrations/{job_id}", summary="A calibration job: state, progress, and its result when done")
def get_calibration(job_id: JobId, request: Request) -> dict[str, Any]:
    job = calibrations(request).get(job_id)
    if job is None:
        raise HTTPException(404, f"job: no calibration {job_id}")
    return _json_safe(job.status())


@router.get("/api/calibrations/{job_id}/plots/{name}.png", summary="A calibration's plot (logged against "
            "simulated channels, before and after)", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}}}})
def calibration_plot(job_id: JobId, name: PlotName, request: Request) -> FileResponse:
    job = calibrations(request).get(job_id)
    if job is None:
        raise HTTPException(404, f"job: no calibration {job_id}")
    if name not in job.plots:
        raise HTTPException(404, f"name: no plot {name!r} (plots: {', '.join(job.plots) or 'none yet'})")
    return FileResponse(job.folder / f"{name}.png", media_type="image/png",
                        headers={"Cache-Control": "no-store"})


@router.get("/api/presets", summary="Parameter presets: the built-in ones, then those saved in the data folder")
def list_presets(request: Request) -> dict[str, Any]:
    folder = _presets_folder(request)
    return {"presets": [p.to_dict() for p in presets.list_presets(folder)], "problems": presets.problems(folder)}


@router.post("/api/presets", status_code=201, summary="Save a parameter preset (replacing a saved one of that "
             "name; a built-in name is 409)")
def save_preset(body: PresetRequest, request: Request, operator: Operator) -> dict[str, Any]:
    if presets.is_builtin(body.name):
        raise HTTPException(409, f"name: {body.name!r} is a built-in preset and cannot be replaced")
    try:
        saved = presets.save(body.name, body.params, body.base, _presets_folder(request), body.note)
    except presets.PresetError as exc:
        raise HTTPException(422, str(exc)) from None
    return saved.to_dict()


def _json_safe(value: Any) -> Any:
    """NaN and infinity as null (JSON has neither); what `to_dict` says is JSON-safe stays as it is."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value
