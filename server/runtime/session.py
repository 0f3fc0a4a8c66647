"""One vehicle session (= one flight): the drift-free 50 Hz loop.

Each tick: wait for the tick's absolute deadline (never `sleep(dt)`, so no drift), apply the queued
operator commands (so a change lands atomically at a tick boundary), let the source produce its rows
(a paced source: the number of controller ticks due at the current time warp; 0 when paused),
broadcast each row to the WebSocket hub, buffer it for the database and hand the buffer to the
writer thread at least every `commit_interval_s`.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import numbers
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from datetime import datetime, timezone
from typing import Any

from flight.pacing import TickSchedule
from server.db.writer import SampleWriter, WriteBatch
from server.runtime.hub import Hub
from server.runtime.warnings import WarningMonitor, warning_input
from server.sources.base import SourceError, VehicleSource
from telemetry.columns import COLUMNS, INTEGER_COLUMNS

log = logging.getLogger(__name__)

MAX_WARP = 20.0
MIN_WARP = 0.05
MAX_CATCH_UP_TICKS = 50  # more than 1 s behind: skip ahead instead of stepping it all (counted)
STEP_BUDGET_S = 0.012  # per tick, the simulator steps at most this long, so the loop never stalls
MAX_CREDIT_S = 1.0  # owed simulator time beyond this is dropped (counted): the sim falls behind
EARLY_WAKE_S = 0.001  # a wake-up earlier than this before the deadline sleeps again
JITTER_WINDOW = 3000  # ticks kept for the jitter statistics (60 s)


def clean_row(row: dict[str, Any]) -> dict[str, Any]:
    """The flight-log fields of a source row, JSON- and SQL-safe: NaN/inf -> None, integers as int."""
    out: dict[str, Any] = {}
    for name in COLUMNS:
        value = row.get(name)
        if isinstance(value, float):
            if not math.isfinite(value):
                value = None
        elif value is not None and name in INTEGER_COLUMNS:
            value = int(value)
        out[name] = value
    return out


def json_safe(value: Any) -> Any:
    """Plain JSON types all the way down: numpy numbers as Python ones, NaN/inf as None, others as str."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value) if math.isfinite(value) else None
    return str(value)


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


class Session:
    """A running flight: its source, loop task, counters and the command queue.

    `clock` is the loop's: its tick deadlines, the simulator's step budget and the commit interval
    are read from it (time.perf_counter, not loop.time(): uvloop's is cached at millisecond
    resolution). A test passes a fake one to let the loop's time pass without waiting for it.
    """

    def __init__(self, flight_id: int, source: VehicleSource, hub: Hub, writer: SampleWriter,
                 commit_interval_s: float = 0.5, clock: Callable[[], float] = time.perf_counter) -> None:
        self.flight_id = flight_id
        self.source = source
        self.hub = hub
        self.writer = writer
        self.commit_interval_s = commit_interval_s
        self.clock = clock
        self.started_wall = datetime.now(timezone.utc)
        self.paused = False
        self.warp = 1.0
        self.seq = 0
        self.t_s = 0.0
        self.ticks = 0
        self.late_resets = 0
        self.skipped_steps = 0  # simulator ticks dropped because the machine could not keep up
        self.jitter_s: deque[float] = deque(maxlen=JITTER_WINDOW)
        self.last_sample_at: float | None = None  # monotonic time of the newest sample
        self.mode: str | None = None  # of the newest sample
        self.mission: dict[str, Any] | None = None  # the mission loaded: id, name, waypoints, guidance
        self._flight_changes: dict[str, Any] = {}  # Flight columns for the next write
        self.gains_recorded = True  # False: the flight's gain snapshot waits for the vehicle's
        self.warnings = WarningMonitor()
        self.last_write: Future | None = None
        self._credit = 0.0  # controller ticks owed to a paced source
        self._rows: list[dict[str, Any]] = []
        self._events: list[dict[str, Any]] = []
        self._commands: list[tuple[Callable[[], Any], asyncio.Future]] = []
        self._flush_now = False
        self._command_t_s: float | None = None  # while an operator command runs: see `event`
        self._stop_status: str | None = None
        self._task: asyncio.Task | None = None

    # ----- life cycle -----------------------------------------------------------------------
    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name=f"flight-{self.flight_id}")

    @property
    def running(self) -> bool:
        return self._task is not None and not self._task.done()

    async def stop(self, status: str = "completed", operator: str | None = None, reason: str = "stopped") -> None:
        """End the flight: the last rows and the flight's final state are committed before this returns."""
        if self._stop_status is None:
            self.event("session_stop", {"status": status, "reason": reason}, operator)
            self._stop_status = status
        if self._task is not None:
            await asyncio.shield(self._task)
        if self.last_write is not None:
            await asyncio.wrap_future(self.last_write)

    # ----- commands (applied at the next tick boundary) ---------------------------------------
    async def call(self, fn: Callable[[], Any]) -> Any:
        """Run `fn` at the next tick boundary and return its result (or raise its exception); a
        concurrent Future it returns is awaited (without holding up the loop) for its result."""
        if not self.running:
            raise SourceError("the session has ended")
        fut = asyncio.get_running_loop().create_future()
        self._commands.append((fn, fut))
        result = await fut
        if isinstance(result, Future):  # a live source's exchange with the vehicle, awaited off the tick
            result = await asyncio.wrap_future(result)
        return result

    async def command(self, fn: Callable[[], Any], operator: str | None) -> Any:
        """An operator command: `fn` at the next tick boundary; the events it causes name the operator
        and are stamped with the time of the first sample it acts on (the next one)."""
        def run() -> Any:
            self._command_t_s = 0.0 if self.seq == 0 else round(self.t_s + self.source.dt_s, 9)
            try:
                result = fn()
                self._drain_events(operator)
            finally:
                self._command_t_s = None
            return result
        return await self.call(run)

    def event(self, kind: str, data: dict[str, Any], operator: str | None = None,
              t_s: float | None = None) -> dict[str, Any]:
        """Record an event now: broadcast it and have it committed with the next write (soon). It is
        stamped `t_s` if given (the source's own time of it), else the time of the sample the running
        operator command acts on, else the newest sample's."""
        data = json_safe(data)
        if t_s is None:
            t_s = self.t_s if self._command_t_s is None else self._command_t_s
        evt = {"t_s": t_s, "at": datetime.now(timezone.utc), "kind": kind, "operator": operator,
               "data": data}
        self._events.append(evt)
        self._flush_now = True
        self.hub.publish(json.dumps({"type": "event", "flight_id": self.flight_id, "t_s": t_s, "kind": kind,
                                     "operator": operator, "data": data}))
        return evt

    def set_sim(self, paused: bool | None, warp: float | None) -> None:
        if not self.source.steps_in_time and (paused is not None or warp is not None):
            raise SourceError(f"a {self.source.name} source runs in real time: no pause or time warp")
        if warp is not None:
            if not MIN_WARP <= warp <= MAX_WARP:
                raise ValueError(f"warp: must be within [{MIN_WARP}, {MAX_WARP}], got {warp}")
            self.warp = float(warp)
        if paused is not None:
            self.paused = bool(paused)

    def load_mission(self, mission_id: int, name: str, waypoints: list, guidance: dict[str, Any]) -> None:
        """The mission the source has just loaded: shown by `status` and kept as the flight's."""
        self.mission = {"id": mission_id, "name": name, "waypoints": waypoints, "guidance": guidance}
        self._flight_changes.update(mission_id=mission_id, mission_name=name)
        self._flush_now = True

    # ----- samples --------------------------------------------------------------------------
    def ingest(self, row: dict[str, Any]) -> None:
        """Broadcast and buffer one sample (the loop does this for produced rows; live sources may too).
        A sample that arrives after session_stop is not the flight's."""
        if self._stop_status is not None:
            return
        clean = clean_row(row)
        self.seq += 1
        if clean["t_s"] is not None:
            self.t_s = clean["t_s"]
        self.last_sample_at = time.monotonic()
        self.hub.publish(json.dumps({"type": "sample", "flight_id": self.flight_id, "seq": self.seq,
                                     "t_wall": time.time(), **clean}))
        self.mode = clean["mode"]
        for warning in self.warnings.check(warning_input(clean, row)):
            self.event("warning", warning)
        clean["seq"] = self.seq
        self._rows.append(clean)

    def _flush(self, final: dict[str, Any] | None = None) -> None:
        if not self.gains_recorded and (gains := self.source.gains()):
            self._flight_changes["gains"], self.gains_recorded = gains, True
        flight = {"sample_count": self.seq, "duration_s": self.t_s, "written_at": datetime.now(timezone.utc),
                  **self._flight_changes}
        self._flight_changes = {}
        if final:
            flight.update(final)
        self.last_write = self.writer.submit(WriteBatch(self.flight_id, self._rows, self._events, flight))
        self._rows, self._events, self._flush_now = [], [], False

    # ----- the loop -------------------------------------------------------------------------
    def _tick(self, ticks_due: int) -> None:
        commands, self._commands = self._commands, []
        for fn, fut in commands:
            try:
                result = fn()
            except Exception as exc:  # handed back to the caller, which answers 4xx
                if not fut.done():
                    fut.set_exception(exc)
            else:
                if not fut.done():
                    fut.set_result(result)
        if self.source.steps_in_time and not self.paused:
            self._step_paced(ticks_due)
        for row in self.source.produce(0):
            self.ingest(row)
        self._drain_events(None)

    def _step_paced(self, ticks_due: int) -> None:
        """Step a paced source through the controller ticks due at this time warp, within the budget."""
        self._credit += ticks_due * self.warp
        limit = MAX_CREDIT_S / self.source.dt_s * self.warp
        if self._credit > limit:
            self.skipped_steps += int(self._credit - limit)
            self._credit -= int(self._credit - limit)
        budget_end = self.clock() + STEP_BUDGET_S
        while self._credit >= 1.0 and self.clock() < budget_end:
            self._credit -= 1.0
            for row in self.source.produce(1):
                self.ingest(row)

    def _drain_events(self, operator: str | None) -> None:
        for evt in self.source.drain_events():
            kind = str(evt.get("kind") or "event")
            self.event(kind, {k: v for k, v in evt.items() if k not in ("kind", "t_s")}, operator,
                       evt.get("t_s"))

    async def _run(self) -> None:
        clock = self.clock
        period = self.source.dt_s
        schedule = TickSchedule(period, clock(), MAX_CATCH_UP_TICKS)
        last_commit = schedule.start
        try:
            while self._stop_status is None:
                deadline = schedule.deadline
                while (delay := deadline - clock()) > EARLY_WAKE_S:  # uvloop's timers may fire early
                    await asyncio.sleep(delay)
                if self._stop_status is not None:  # stopped while waiting: no sample after session_stop
                    break
                now = clock()
                self.jitter_s.append(abs(now - deadline))  # early wake-ups (timer rounding) count too
                due = schedule.take(now)  # deadlines passed (1 unless late)
                self.late_resets = schedule.resets
                self.ticks += 1
                self._tick(due)
                if self._flush_now or now - last_commit >= self.commit_interval_s:
                    self._flush()
                    last_commit = now
        except Exception as exc:  # a source or controller fault ends the flight, recorded, not silently
            log.exception("flight %d stopped by an error", self.flight_id)
            self.event("error", {"message": f"{type(exc).__name__}: {exc}"})
        finally:
            for _, fut in self._commands:
                if not fut.done():
                    fut.set_exception(SourceError("the session has ended"))
            self._flush({"status": self._stop_status or "interrupted", "ended_at": datetime.now(timezone.utc)})
            self.source.close()

    # ----- status ---------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        jitter = list(self.jitter_s)
        age = None if self.last_sample_at is None else time.monotonic() - self.last_sample_at
        return {
            "flight_id": self.flight_id, "source": self.source.name, "source_detail": self.source.detail,
            "started_at": self.started_wall, "running": self.running, "paused": self.paused, "warp": self.warp,
            "t_s": self.t_s, "samples": self.seq, "mode": self.mode, "warnings": list(self.warnings.active.values()),
            "link": {"sample_age_s": age, "healthy": age is not None and age < 1.0, **self.source.link()},
            "loop": {"ticks": self.ticks, "late_resets": self.late_resets, "skipped_steps": self.skipped_steps,
                     "jitter_p50_ms": _ms(percentile(jitter, 0.50)), "jitter_p99_ms": _ms(percentile(jitter, 0.99)),
                     "jitter_max_ms": _ms(max(jitter) if jitter else None)},
            "db": {"rows_written": self.writer.rows_written, "pending_batches": self.writer.pending,
                   "writer_cpu_s": self.writer.cpu_s, "errors": self.writer.errors,
                   "lock_retries": self.writer.lock_retries},
            "ws": self.hub.counters(), "sim": self.source.sim_settings(), "mission": self._mission_status(),
        }

    def _mission_status(self) -> dict[str, Any] | None:
        """The loaded mission with the guidance settings it flies with (the source's, when it has them)."""
        if self.mission is None:
            return None
        return {**self.mission, "guidance": self.source.gains().get("hlc", self.mission["guidance"])}


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else round(seconds * 1000.0, 3)
