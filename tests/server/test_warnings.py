"""Warnings from samples: reported after holding 0.5 s, cleared the same way."""

from __future__ import annotations

from server.runtime.warnings import WarningMonitor


def _sample(t: float, **fields) -> dict:
    base = {"t_s": t, "mode": "closed_loop", "north_m": 0.0, "gps_sats": None,
            "battery_cpu_v": None, "battery_motor_v": None}
    base.update({f"thrust{i}_cmd_n": 1.0 for i in (1, 2, 3, 4)})
    base.update({f"servo{i}_cmd_deg": 0.0 for i in (1, 2, 3, 4)})
    return {**base, **fields}


def test_a_condition_must_hold_before_it_is_reported_and_before_it_clears():
    monitor = WarningMonitor()
    events = []
    for k in range(100):
        t = k * 0.02
        low = 0.2 <= t < 1.2
        blip = abs(t - 1.5) < 1e-9  # one tick only: never reported
        events += [(t, e) for e in monitor.check(_sample(t, battery_motor_v=10.0 if low else 11.5,
                                                          thrust1_cmd_n=10.0 if blip else 1.0))]
    assert [(round(t, 2), e["code"], e["active"]) for t, e in events] == [
        (0.7, "low_battery", True), (1.7, "low_battery", False)]
    assert events[0][1]["message"] == "low battery: motor 10.00 V"


def test_gps_and_servo_rules():
    monitor = WarningMonitor()
    out = []
    for k in range(30):
        out += monitor.check(_sample(k * 0.02, gps_sats=3, servo2_cmd_deg=-90.0))
    assert {e["code"] for e in out} == {"gps_lost", "servo_limit"}
    idle = WarningMonitor()
    assert not [e for k in range(30) for e in idle.check(_sample(k * 0.02, mode="idle", servo1_cmd_deg=90.0))]


def test_event_data_is_made_json_safe():
    import numpy as np

    from server.runtime.session import json_safe

    assert json_safe({"a": np.float64(1.5), "b": [np.int64(3), float("nan")], "c": (np.inf, True), 4: object}) \
        == {"a": 1.5, "b": [3, None], "c": [None, True], "4": str(object)}
