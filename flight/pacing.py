"""Real-time pacing: the absolute deadlines of a fixed-period loop (never `sleep(dt)`, so no
drift), shared by the server's runtime session and the SITL vehicle."""

from __future__ import annotations


class TickSchedule:
    """The deadlines start + k * period_s, k = 1, 2, ... `take(now)` hands out the ticks due at
    `now` (the deadlines passed since the last call; at least one). When more than `max_behind`
    are due at once, the loop has stalled: it skips ahead to now with one tick instead of
    stepping them all, and counts that in `resets`."""

    def __init__(self, period_s: float, start: float, max_behind: int) -> None:
        self.period_s, self.start, self.max_behind = period_s, start, max_behind
        self.ticks = 0  # deadlines handed out so far
        self.resets = 0

    @property
    def deadline(self) -> float:
        """The next deadline."""
        return self.start + (self.ticks + 1) * self.period_s

    def take(self, now: float) -> int:
        """The number of ticks due at `now` (at least one), now handed out."""
        due = int((now - self.start) / self.period_s + 1e-9) - self.ticks
        if due > self.max_behind:
            self.resets += 1
            self.ticks += due - 1
            due = 1
        due = max(due, 1)
        self.ticks += due
        return due
