"""The tests' one way to wait: poll a condition until it holds, or fail saying what was waited for.

A test never sleeps for a fixed time to let something happen: it waits for the thing itself (a
count reached, a state seen, a clock read), with a deadline, so that a slow machine makes it slower
but not wrong, and a condition that never comes fails the test by name.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_until(predicate: Callable[[], T], timeout_s: float, what: str, *, interval_s: float = 0.02) -> T:
    """Call `predicate` until it returns something truthy, and return that; AssertionError naming
    `what` (and the last value seen) when `timeout_s` has passed without it."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"waited {timeout_s:g} s for {what}; last seen: {value!r:.300}")
        time.sleep(interval_s)
