"""Import a flight log from a file: a MAVLink .tlog or a flight-log CSV, stored as a flight like a live one.

A .tlog goes through the live link's decoder (telemetry.mavlink.tlogread, one clock: the tlog's
timestamps); its samples are cleaned and numbered as a live session's (server.runtime.session
clean_row), its events are the live source's (server.sources.mavlink.stored_event: STATUSTEXT,
mode changes, link gaps, reboots, the origin) with the station's warnings read off the samples
(server.runtime.warnings), and the raw file is kept as the flight's `link.tlog` (data folder's
`tlogs/flight-<id>.tlog`, as server.api.tlog serves it). A CSV of the flight-log columns gives
its samples and mode changes. The flight row, its samples and events are written in one
transaction (server.db.writer.write_batch): a file that cannot be imported stores nothing.
"""

from __future__ import annotations

import math
import shutil
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any

import sqlalchemy as sa

from server.db.models import Flight
from server.db.writer import WriteBatch, write_batch
from server.runtime.session import clean_row, json_safe
from server.runtime.warnings import NO_ORIGIN, WarningMonitor
from server.sources.mavlink import stored_event
from telemetry.columns import COLUMNS, TEXT_COLUMNS

SOURCE = "import"
CSV_SUFFIXES = (".csv",)


class ImportRefused(ValueError):
    """The file cannot be imported: one line naming what is wrong (422 / exit status 2)."""


@dataclass
class ImportResult:
    flight_id: int
    format: str  # "tlog", "csv"
    messages: int  # MAVLink frames read (0 for a CSV)
    samples: int
    events: int
    seconds: float  # wall time of the import
    counters: dict[str, int] | None

    def as_dict(self) -> dict[str, Any]:
        return {"flight_id": self.flight_id, "format": self.format, "messages": self.messages,
                "samples": self.samples, "events": self.events, "seconds": round(self.seconds, 3),
                "counters": self.counters}


def parse_origin(text: str) -> tuple[float, float, float]:
    """LAT,LON[,ALT] in degrees and metres; ValueError naming what is wrong."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise ValueError(f"origin: expected LAT,LON,ALT, got {text!r}")
    try:
        lat, lon, alt = (float(p) for p in (parts + ["0"])[:3])
    except ValueError:
        raise ValueError(f"origin: expected numbers LAT,LON,ALT, got {text!r}") from None
    if not all(math.isfinite(v) for v in (lat, lon, alt)) or not -90 <= lat <= 90 or not -180 <= lon <= 180:
        raise ValueError(f"origin: latitude within [-90, 90] and longitude within [-180, 180], got {text!r}")
    return lat, lon, alt


def import_log(engine: sa.Engine, tlog_dir: Path, path: Path, *, file_name: str | None = None,
               name: str | None = None, origin: tuple[float, float, float] | None = None,
               operator: str | None = None) -> ImportResult:
    """Store the log at `path` as a flight (see the module docstring). ImportRefused: a bad file."""
    started = time.perf_counter()
    path = Path(path)
    file_name = file_name or path.name
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ImportRefused(f"file: cannot read {file_name}: {exc.strerror}") from None
    if size == 0:
        raise ImportRefused(f"file: {file_name} is empty")
    is_csv = file_name.lower().endswith(CSV_SUFFIXES)
    rows, events, meta = _from_csv(path, file_name) if is_csv else _from_tlog(path, file_name, origin)
    meta.update({"file": file_name, "bytes": size, "name": name, "operator": operator})
    kept: Path | None = None
    if not is_csv:
        tlog_dir.mkdir(parents=True, exist_ok=True)
        kept = tlog_dir / f"pending-{uuid.uuid4().hex}.tlog"
        shutil.copyfile(path, kept)
    try:
        flight_id = _store(engine, rows, events, meta, kept, tlog_dir)
    except BaseException:
        if kept is not None:
            kept.unlink(missing_ok=True)
        raise
    return ImportResult(flight_id, meta["format"], meta.get("messages", 0), len(rows), len(events),
                        time.perf_counter() - started, meta.get("counters"))


def _from_tlog(path: Path, file_name: str, origin: tuple[float, float, float] | None
               ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, Any]]:
    from telemetry.mavlink.tlogread import TlogError, read_tlog

    try:
        log = read_tlog(path, origin=origin)
    except TlogError as exc:
        raise ImportRefused(f"file: {file_name}: {exc}") from None
    except OSError as exc:
        raise ImportRefused(f"file: cannot read {file_name}: {exc.strerror}") from None
    if log.counters.heartbeats == 0:
        raise ImportRefused(f"file: {file_name}: no vehicle HEARTBEAT among {log.frames} MAVLink frames: "
                            "not a vehicle's tlog")
    events = [{"t_s": e.pop("t_s"), **stored_event(e)} for e in log.events]
    warnings = WarningMonitor()
    rows = []
    for sample in log.samples:
        clean = clean_row(sample)
        for warning in warnings.check(clean if NO_ORIGIN not in sample else {**clean, NO_ORIGIN: True}):
            events.append({"t_s": clean["t_s"], "kind": "warning", **warning})
        rows.append(clean)
    events.sort(key=lambda e: e["t_s"])
    meta = {"format": "tlog", "messages": log.frames, "counters": log.counters.as_dict(),
            "vehicle_type": log.vehicle_type, "vehicle_autopilot": log.vehicle_autopilot,
            "origin": None if log.origin is None else dict(zip(("lat_deg", "lon_deg", "alt_m"), log.origin)),
            "origin_source": log.origin_source, "start_unix_s": log.start_unix_s,
            "duration_s": log.duration_s}
    return rows, events, meta


def _from_csv(path: Path, file_name: str) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, Any]]:
    import csv

    try:
        with open(path, newline="", encoding="utf-8") as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header is None:
                raise ImportRefused(f"file: {file_name} is empty")
            header = [h.strip() for h in header]
            if "t_s" not in header:
                raise ImportRefused(f"t_s: {file_name} has no t_s column: not a flight-log CSV")
            known = [(j, c) for j, c in enumerate(header) if c in COLUMNS]
            rows = []
            for line, cells in enumerate(reader, start=2):
                if not cells:
                    continue
                row: dict[str, Any] = {}
                for j, column in known:
                    cell = cells[j].strip() if j < len(cells) else ""
                    if column in TEXT_COLUMNS:
                        row[column] = cell or None
                    else:
                        try:
                            row[column] = float(cell) if cell else None
                        except ValueError:
                            raise ImportRefused(f"{column}: line {line} of {file_name}: not a number: "
                                                f"{cell[:40]!r}") from None
                if row["t_s"] is None:
                    raise ImportRefused(f"t_s: line {line} of {file_name}: blank")
                rows.append(clean_row(row))
    except UnicodeDecodeError:
        raise ImportRefused(f"file: {file_name} is not a text CSV (not UTF-8)") from None
    except csv.Error as exc:
        raise ImportRefused(f"file: {file_name}: not a CSV: {exc}") from None
    if not rows:
        raise ImportRefused(f"file: {file_name} has a header and no samples")
    events: list[dict[str, Any]] = []
    mode = None
    for row in rows:
        if row.get("mode") != mode:
            events.append({"t_s": row["t_s"], "kind": "vehicle_mode", "from": mode, "to": row["mode"]})
            mode = row["mode"]
    meta = {"format": "csv", "columns": [c for _, c in known],
            "ignored_columns": [c for c in header if c not in COLUMNS]}
    return rows, events, meta


def _store(engine: sa.Engine, rows: list[dict[str, Any]], events: list[dict[str, Any]],
           meta: dict[str, Any], kept: Path | None, tlog_dir: Path) -> int:
    start_unix = meta.get("start_unix_s")
    started_at = (datetime.fromtimestamp(start_unix, timezone.utc) if start_unix is not None
                  else datetime.now(timezone.utc))
    t0 = rows[0]["t_s"] if rows else 0.0
    duration = meta.get("duration_s", (rows[-1]["t_s"] - t0) if rows else 0.0)
    now = datetime.now(timezone.utc)
    for seq, row in enumerate(rows, start=1):
        row["seq"] = seq
    stored_events = [{"t_s": e["t_s"], "at": started_at + timedelta(seconds=max(e["t_s"], 0.0)),
                      "kind": str(e["kind"])[:32], "operator": None,
                      "data": json_safe({k: v for k, v in e.items() if k not in ("t_s", "kind")})}
                     for e in events]
    stored_events.insert(0, {"t_s": 0.0, "at": now, "kind": "import", "operator": meta.get("operator"),
                             "data": json_safe({k: meta.get(k) for k in ("file", "format", "bytes", "messages",
                                                                         "name")})})
    target: Path | None = None
    try:
        with engine.begin() as conn:
            flight_id = conn.execute(sa.insert(Flight).values(
                started_at=started_at, ended_at=started_at + timedelta(seconds=duration), written_at=now,
                status="completed", source=SOURCE, source_detail=(meta.get("name") or meta["file"])[:500],
                config={"import": json_safe(meta)}, gains={}, sample_count=len(rows),
                duration_s=float(duration))).inserted_primary_key[0]
            write_batch(conn, WriteBatch(flight_id, rows, stored_events, None))
            if kept is not None:  # in place before the commit; removed again if the commit fails
                target = tlog_dir / f"flight-{flight_id}.tlog"
                kept.rename(target)
    except BaseException:
        if target is not None:
            target.unlink(missing_ok=True)
        raise
    return flight_id
