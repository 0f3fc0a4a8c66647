"""WebSocket fan-out: one bounded queue per client; a slow client loses its oldest messages, never the loop.

`Hub.publish` is called from the 50 Hz loop and never waits: it appends the (already encoded) message
to every client's deque. A client whose queue has been overflowing for longer than `lag_limit_s` is
kicked: its sender is woken (or cancelled when stuck in a send) and the connection closed with a reason.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque

CLOSE_TOO_SLOW = 4008  # application close code: the client did not keep up


class Subscriber:
    """One client's backlog and counters."""

    def __init__(self, maxlen: int, lag_limit_s: float) -> None:
        self.queue: deque[str] = deque(maxlen=maxlen)
        self.wakeup = asyncio.Event()
        self.lag_limit_s = lag_limit_s
        self.sent = 0
        self.dropped = 0
        self.behind_since: float | None = None
        self.kick_reason: str | None = None
        self.sender: asyncio.Task | None = None

    def offer(self, message: str, now: float) -> None:
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1  # the deque drops its oldest on append
            if self.behind_since is None:
                self.behind_since = now
            elif now - self.behind_since > self.lag_limit_s and self.kick_reason is None:
                self.kick(f"too slow: {self.dropped} messages dropped, behind for over {self.lag_limit_s:g} s")
        self.queue.append(message)
        self.wakeup.set()

    def kick(self, reason: str) -> None:
        self.kick_reason = reason
        self.wakeup.set()
        if self.sender is not None and not self.sender.done():
            self.sender.cancel()  # it may be stuck in a send to a client that does not read

    async def pump(self, send) -> None:
        """Send the backlog with `send(text)` until kicked; run as the client's sender task."""
        while self.kick_reason is None:
            await self.wakeup.wait()
            self.wakeup.clear()
            while self.queue and self.kick_reason is None:
                await send(self.queue.popleft())
                self.sent += 1
            if not self.queue:
                self.behind_since = None


class Hub:
    """The set of telemetry subscribers of one server."""

    def __init__(self, maxlen: int = 256, lag_limit_s: float = 3.0) -> None:
        self.maxlen = maxlen
        self.lag_limit_s = lag_limit_s
        self.subscribers: set[Subscriber] = set()
        self.kicked = 0
        self.published = 0
        self.dropped_by_gone = 0  # what clients that have left had dropped

    def subscribe(self) -> Subscriber:
        sub = Subscriber(self.maxlen, self.lag_limit_s)
        self.subscribers.add(sub)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        if sub not in self.subscribers:
            return
        self.subscribers.discard(sub)
        self.dropped_by_gone += sub.dropped
        if sub.kick_reason is not None:
            self.kicked += 1

    def publish(self, message: str) -> None:
        now = time.monotonic()
        self.published += 1
        for sub in self.subscribers:
            sub.offer(message, now)

    def counters(self) -> dict[str, int]:
        return {"clients": len(self.subscribers), "published": self.published, "kicked": self.kicked,
                "dropped": self.dropped_by_gone + sum(s.dropped for s in self.subscribers)}
