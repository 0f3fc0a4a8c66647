"""The runtime: the vehicle sessions of one server (one at a time now; keyed by flight so more can follow)."""

from __future__ import annotations

import asyncio
import gc
from concurrent.futures import Future
from typing import Any

from sqlalchemy.orm import Session as DBSession, sessionmaker

from server.db.locks import HeldLock, VehicleBusy, VehicleLocks
from server.db.migrate import mark_interrupted
from server.db.models import Flight, Mission
from server.db.writer import SampleWriter
from server.runtime.hub import Hub
from server.runtime.session import Session
from server.sources.base import SourceSpec


class SessionConflict(Exception):
    """Starting or stopping is not possible now (409)."""


def vehicle_of(request: Any) -> str:
    """What one process at a time may fly (server/db/locks.py): the simulator is one vehicle, "sim",
    for every station on the database; a live vehicle is its MAVLink URL (and system id, if given)."""
    if request.source != "mavlink":
        return request.source
    system = f" system {request.vehicle_system}" if request.vehicle_system is not None else ""
    return f"mavlink {request.url}{system}"


class Runtime:
    def __init__(self, sessions_db: sessionmaker[DBSession], writer: SampleWriter, hub: Hub,
                 sources: dict[str, SourceSpec], *, commit_interval_s: float = 0.5, max_sessions: int = 1) -> None:
        self.db = sessions_db
        self.writer = writer
        self.hub = hub
        self.sources = sources
        self.commit_interval_s = commit_interval_s
        self.max_sessions = max_sessions
        self.sessions: dict[int, Session] = {}
        self.vehicle_locks = VehicleLocks(sessions_db.kw["bind"])
        self._held: dict[int, HeldLock] = {}  # by flight: the vehicle each running session holds
        self._lock = asyncio.Lock()
        self._warm: dict[str, asyncio.Future] = {}
        self._frozen: asyncio.Task | None = None

    def warm_up(self) -> None:
        """Start each source's warm-up (e.g. numba compilation) in a thread, before anyone asks for it;
        then freeze what start-up made (`_freeze_when_warm`)."""
        loop = asyncio.get_running_loop()
        for name, spec in self.sources.items():
            if spec.warm_up is not None:
                self._warm[name] = loop.run_in_executor(None, spec.warm_up)
        self._frozen = loop.create_task(self._freeze_when_warm())

    async def _freeze_when_warm(self) -> None:
        """The modules and kernels of start-up are never garbage: gc.freeze() keeps their 240,000
        objects out of the collector's full passes, which took 120-145 ms over them (2-3 ms
        without) and stalled the 50 Hz loop while they ran."""
        await asyncio.gather(*self._warm.values(), return_exceptions=True)
        gc.freeze()

    def warmed_up(self) -> bool:
        """Every source's warm-up has finished (the first session starts without waiting)."""
        return all(f.done() for f in self._warm.values())

    def current(self) -> Session | None:
        """The running session (the newest, when several are allowed); an ended one's vehicle is released."""
        self.sessions = {k: s for k, s in self.sessions.items() if s.running}
        for flight_id in self._held.keys() - self.sessions.keys():
            self._held.pop(flight_id).release()
        return next(reversed(self.sessions.values()), None)

    async def start(self, request: Any, operator: str | None, url: str | None = None) -> Session:
        """Take the vehicle, build the source, create the flight row and start the loop. ValueError:
        bad request (422); SessionConflict: this or another process (`url`: this one's address)
        runs it (409)."""
        spec = self.sources[request.source]
        async with self._lock:
            self.current()
            if len(self.sessions) >= self.max_sessions:
                raise SessionConflict("a session is already active: stop it with DELETE /api/session first")
            if spec.name in self._warm:
                await self._warm[spec.name]
            mission = await asyncio.to_thread(self._mission, getattr(request, "mission_id", None))
            try:
                held = await asyncio.to_thread(self.vehicle_locks.acquire, vehicle_of(request), operator, url)
            except VehicleBusy as exc:
                raise SessionConflict(str(exc)) from None
            try:
                await asyncio.to_thread(mark_interrupted, self.vehicle_locks.engine)  # a dead holder's flight
                source = await asyncio.to_thread(spec.create, request)
            except BaseException:
                await asyncio.to_thread(held.release)
                raise
            try:
                if mission is not None:  # a live vehicle's upload is awaited: refused, nothing starts
                    upload = source.load_mission(mission.waypoints, mission.guidance, mission.extras)
                    if isinstance(upload, Future):
                        await asyncio.wrap_future(upload)
                flight_id = await asyncio.to_thread(self._create_flight, spec, request, source, mission, held)
            except BaseException:
                source.close()
                await asyncio.to_thread(held.release)
                raise
            self._held[flight_id] = held
            session = Session(flight_id, source, self.hub, self.writer, self.commit_interval_s)
            session.gains_recorded = bool(source.gains())  # a vehicle heard later: at its first write
            if mission is not None:
                session.load_mission(mission.id, mission.name, mission.waypoints, mission.guidance)
            self.sessions[flight_id] = session
            if hasattr(source, "attach"):  # a live source pushes its samples to the session
                source.attach(session)
            session.event("session_start", {"source": source.name, "detail": source.detail,
                                            "mission_id": None if mission is None else mission.id}, operator)
            session.start()
            return session

    async def stop(self, operator: str | None, status: str = "completed", reason: str = "stopped") -> int:
        session = self.current()
        if session is None:
            raise SessionConflict("no active session")
        await session.stop(status, operator, reason)
        self.sessions.pop(session.flight_id, None)
        self.current()  # its vehicle released
        return session.flight_id

    async def shutdown(self) -> None:
        """Server stopping: end every running flight as `interrupted`, with all its samples committed."""
        for session in list(self.sessions.values()):
            if session.running:
                await session.stop("interrupted", None, "server shut down")
        self.sessions.clear()
        self.current()  # every vehicle released

    # ----- database helpers (run in a thread) ---------------------------------------------------
    def _mission(self, mission_id: int | None) -> Mission | None:
        if mission_id is None:
            return None
        with self.db() as db:
            mission = db.get(Mission, mission_id)
        if mission is None:
            raise LookupError(f"mission_id: no mission {mission_id}")
        return mission

    def _create_flight(self, spec: SourceSpec, request: Any, source: Any, mission: Mission | None,
                       held: HeldLock) -> int:
        with self.db() as db, db.begin():
            flight = Flight(status="active", source=source.name, source_detail=source.detail,
                            mission_id=None if mission is None else mission.id,
                            mission_name=None if mission is None else mission.name,
                            preset=getattr(request, "preset", None), config=spec.config(request),
                            gains=source.gains())
            db.add(flight)
            db.flush()
            held.set_flight(db, flight.id)
            return flight.id

    def flight_ids(self) -> set[int]:
        """The flights flying now: this process's, and those of other processes on the database."""
        return {k for k, s in self.sessions.items() if s.running} | self.vehicle_locks.live_flights()

