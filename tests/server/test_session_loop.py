"""The runtime session's 50 Hz loop on a fake clock: pause, time warp and a late loop step the flight
by the loop's own time, exactly, and the test never waits for that time to pass (the live server's
test_pause_resume_and_time_warp checks the same over REST)."""

from __future__ import annotations

import asyncio
from concurrent.futures import Future
from typing import Any

import pytest

from server.runtime.hub import Hub
from server.runtime.session import MAX_CATCH_UP_TICKS, Session

DT = 0.02


class FakeClock:
    """The loop's clock: it moves only when the test advances it (by whole periods, without drift)."""

    def __init__(self) -> None:
        self.periods = 0
        self.read = asyncio.Event()  # set once the loop has read it (it has taken its start time)

    def __call__(self) -> float:
        self.read.set()
        return 1000.0 + self.periods * DT

    def advance(self, periods: int = 1) -> None:
        self.periods += periods


class PacedSource:
    """A simulator stand-in: a row per controller tick stepped, on the 20 ms grid; each loop tick's
    closing produce(0) is announced on `ticks`."""

    name, detail, dt_s, steps_in_time = "stand-in", None, DT, True

    def __init__(self) -> None:
        self.steps = 0
        self.ticks: asyncio.Queue[int] = asyncio.Queue()

    def produce(self, steps: int) -> list[dict[str, Any]]:
        if steps == 0:
            self.ticks.put_nowait(self.steps)
        rows = []
        for _ in range(steps):
            rows.append({"t_s": round(self.steps * DT, 9), "mode": "idle", "north_m": 0.0, "east_m": 0.0})
            self.steps += 1
        return rows

    def drain_events(self) -> list[dict[str, Any]]:
        return []

    def gains(self) -> dict[str, Any]:
        return {}

    def link(self) -> dict[str, Any]:
        return {}

    def sim_settings(self) -> None:
        return None

    def close(self) -> None:
        pass


class RecordingWriter:
    """The database writer's place: keeps the batches, each committed at once."""

    rows_written = pending = errors = lock_retries = 0
    cpu_s = 0.0

    def __init__(self) -> None:
        self.batches: list[Any] = []

    def submit(self, batch: Any) -> Future:
        self.batches.append(batch)
        done: Future = Future()
        done.set_result(len(batch.samples))
        return done


async def _within(awaitable, what: str, timeout_s: float = 5.0):
    try:
        return await asyncio.wait_for(awaitable, timeout_s)
    except TimeoutError:
        raise AssertionError(f"waited {timeout_s:g} s for {what}") from None


class Loop:
    """A session on the fake clock, and the means to let its time pass tick by tick."""

    def __init__(self) -> None:
        self.clock = FakeClock()
        self.source = PacedSource()
        self.writer = RecordingWriter()
        self.session = Session(1, self.source, Hub(), self.writer, clock=self.clock)

    async def start(self) -> None:
        self.session.start()
        await _within(self.clock.read.wait(), "the loop to take its start time")

    async def tick(self, periods: int = 1) -> int:
        """Advance the clock by `periods` and wait for the loop's tick at that time; the steps so far."""
        self.clock.advance(periods)
        return await _within(self.source.ticks.get(), f"the loop's tick {periods} period(s) later")

    async def ticks(self, n: int) -> None:
        for _ in range(n):
            await self.tick()

    async def stop(self) -> None:
        stopping = asyncio.create_task(self.session.stop())
        self.clock.advance()  # it stops at its next deadline
        await _within(stopping, "the session to stop")


def test_paused_the_loop_ticks_without_stepping_and_a_time_warp_steps_that_many_ticks_each():
    async def scenario():
        loop = Loop()
        session = loop.session
        session.set_sim(paused=True, warp=None)
        await loop.start()
        await loop.ticks(25)
        assert (session.ticks, session.seq, loop.source.steps) == (25, 0, 0)  # paused: no samples

        session.set_sim(paused=False, warp=5)
        await loop.ticks(10)
        assert (session.ticks, session.seq) == (35, 50)  # 1 s of flight in 0.2 s of the loop
        assert session.t_s == pytest.approx(49 * DT)

        session.set_sim(paused=None, warp=0.5)
        await loop.ticks(10)
        assert session.seq == 55  # a tick every other tick
        session.set_sim(paused=None, warp=1)
        await loop.ticks(3)
        assert session.seq == 58
        await loop.stop()
        rows = [r for batch in loop.writer.batches for r in batch.samples]
        assert [r["seq"] for r in rows] == list(range(1, 59))  # every sample committed, in order
        assert loop.writer.batches[-1].flight["status"] == "completed"

    asyncio.run(scenario())


def test_a_late_loop_steps_the_ticks_it_missed_and_skips_ahead_after_a_second():
    async def scenario():
        loop = Loop()
        session = loop.session
        await loop.start()
        await loop.ticks(2)
        assert await loop.tick(3) == 5  # woken 3 periods on: the 3 ticks due, in one loop tick
        assert (session.ticks, session.late_resets) == (3, 0)
        assert await loop.tick(MAX_CATCH_UP_TICKS + 10) == 6  # over a second behind: one tick, counted
        assert (session.ticks, session.late_resets) == (4, 1)
        assert await loop.tick() == 7  # and on the grid again from there
        await loop.stop()

    asyncio.run(scenario())
