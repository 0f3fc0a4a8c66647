"""The real-time schedule of the runtime session and the SITL, on an injected clock."""

from flight.pacing import TickSchedule


def test_ticks_due_follow_the_absolute_deadlines_without_drift():
    s = TickSchedule(0.02, start=100.0, max_behind=50)
    assert s.deadline == 100.02
    assert s.take(100.021) == 1 and s.deadline == 100.04
    assert s.take(100.0405) == 1  # late by half a millisecond: the next deadline stays on the grid
    assert abs(s.deadline - 100.06) < 1e-12
    assert s.take(100.09) == 2  # two deadlines passed: both ticks are due
    assert s.take(100.0901) == 1  # early (woken before the deadline): still one tick, never none
    assert s.resets == 0


def test_a_stall_longer_than_max_behind_skips_ahead_and_is_counted():
    s = TickSchedule(0.02, start=0.0, max_behind=50)
    assert s.take(0.5) == 25  # half a second behind: caught up
    assert s.take(2.0) == 1 and s.resets == 1  # 1.5 s behind: skipped to now
    assert abs(s.deadline - 2.02) < 1e-12
