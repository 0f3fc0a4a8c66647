"""The route's timeline in the guidance: per-leg speeds, holds at waypoints, the loop, and the
geofence failsafe, with their events (control.guidance, control.guidance_runner)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_testkit import meas

from control.controller import FlightController
from control.geofence import fence_rows
from control.guidance import GuidanceConfig, checked_waypoints, guidance_array
from control.guidance_runner import GuidanceRunner
from control.layout import GS_HOVER, S_U, W_HOLD, W_NEXT, W_SPEED

DT = 0.02
TICKS = 4000  # 80 s of a compiled flight
SQUARE = [[0.0, 0.0, -4.0], [0.0, 20.0, -4.0], [20.0, 20.0, -4.0], [20.0, 0.0, -4.0]]


def at(north, east, vn=0.0, ve=0.0):
    return meas(height=4.0, north=north, east=east, vn=vn, ve=ve, yaw=math.atan2(ve, vn) if vn or ve else 0.0)


def fly(runner, points, ticks_each=1):
    """Step the runner at each measurement; (u_d per step, events with the step number)."""
    speeds, events = [], []
    for k, m in enumerate(points):
        for _ in range(ticks_each):
            speeds.append(runner.step(m, DT)["u_mps"])
        events += [{**e, "step": k} for e in runner.drain_events()]
    return speeds, events


def test_the_route_without_a_timeline_is_the_waypoints_in_order_and_is_checked():
    route = checked_waypoints(SQUARE)
    assert route.shape == (4, 6)
    assert np.isnan(route[:, W_SPEED]).all() and not route[:, W_HOLD].any()
    assert list(route[:, W_NEXT]) == [1, 2, 3, -1]
    looped = checked_waypoints(SQUARE, [0.5, None, 2.0, None], [0, 5, 0, 0], loop_to=0)
    assert list(looped[:, W_NEXT]) == [1, 2, 3, 0] and looped[0, W_SPEED] == 0.5 and looped[1, W_HOLD] == 5
    assert np.array_equal(checked_waypoints(looped), looped, equal_nan=True)  # a route is read back as it is
    for kwargs, message in [({"leg_speeds_mps": [1.0]}, "leg_speeds_mps: need one value per waypoint"),
                            ({"leg_speeds_mps": [1, 0, 1, 1]}, r"leg_speeds_mps\[1\]: 0 is out of range"),
                            ({"leg_speeds_mps": [1, 9, 1, 1]}, r"leg_speeds_mps\[1\]: 9"),
                            ({"holds_s": [0, -1, 0, 0]}, r"holds_s\[1\]"),
                            ({"holds_s": [0, math.nan, 0, 0]}, r"holds_s\[1\]: must be a finite number"),
                            ({"loop_to": 3}, "loop_to: must be a waypoint index from 0 to 2"),
                            ({"loop_to": True}, "loop_to")]:
        with pytest.raises(ValueError, match=message):
            checked_waypoints(SQUARE, **kwargs)


def test_each_leg_flies_its_own_speed_and_the_missions_where_none_is_given():
    runner = GuidanceRunner(SQUARE, GuidanceConfig(u_d_mps=1.0), leg_speeds_mps=[0.4, None, 2.5, None])
    speeds, events = fly(runner, [at(0, 5, ve=1), at(0, 19, ve=1), at(10, 20, vn=1), at(19, 20, vn=1),
                                  at(20, 10)])
    assert speeds == [0.4, 1.0, 1.0, 2.5, 2.5]
    assert [e["index"] for e in events if e["type"] == "waypoint_reached"] == [1, 2]


def test_a_hold_hovers_at_its_waypoint_for_its_time_then_flies_on():
    runner = GuidanceRunner(SQUARE, holds_s=[0, 3.0, 0, 0])
    _, events = fly(runner, [at(0, 19, ve=1)])  # within the switch radius of waypoint 1
    assert [e["type"] for e in events] == ["waypoint_reached", "hold_start"]
    assert events[1] == {"type": "hold_start", "index": 1, "hold_s": 3.0, "step": 0}
    assert runner.target == 1 and not runner.done
    hovering, events = fly(runner, [at(0, 20)] * 149)  # 2.98 s after the tick that arrived
    assert set(hovering) == {0.0} and events == []
    speeds, events = fly(runner, [at(0, 20)])
    assert [e["type"] for e in events] == ["hold_end"] and events[0]["held_s"] == 3.0
    assert runner.target == 2 and speeds[-1] > 0.0  # on the wayline 1 -> 2 again


def test_a_loop_flies_back_to_its_waypoint_for_ever_and_never_completes():
    runner = GuidanceRunner(SQUARE[:3], loop_to=0)
    lap = [at(0, 19, ve=1), at(19, 20, vn=1), at(1, 1, vn=-1)]
    _, events = fly(runner, lap * 3)
    kinds = [(e["type"], e.get("index", e.get("to"))) for e in events]
    assert kinds[:5] == [("waypoint_reached", 1), ("waypoint_reached", 2), ("loop_back", 0),
                         ("waypoint_reached", 0), ("waypoint_reached", 1)]
    assert sum(k == ("loop_back", 0) for k in kinds) == 3 and not runner.done
    assert "mission_complete" not in {e["type"] for e in events}


def test_a_hold_at_the_last_waypoint_of_a_loop_ends_with_the_loop_back():
    runner = GuidanceRunner(SQUARE[:3], holds_s=[0, 0, 0.1], loop_to=1)
    _, events = fly(runner, [at(0, 19, ve=1), at(19, 20, vn=1)] + [at(20, 20)] * 6)
    assert [e["type"] for e in events] == ["waypoint_reached", "waypoint_reached", "hold_start", "hold_end",
                                           "loop_back"]
    assert runner.target == 1


def test_a_hold_at_the_end_completes_the_mission_when_it_is_over():
    runner = GuidanceRunner(SQUARE[:2], holds_s=[0, 0.1])
    _, events = fly(runner, [at(0, 19, ve=1)] + [at(0, 20)] * 6)
    assert [e["type"] for e in events] == ["waypoint_reached", "hold_start", "hold_end", "mission_complete"]
    assert runner.done


def test_a_geofence_breach_holds_at_the_last_position_inside_until_the_mode_changes():
    fence = fence_rows([(True, [[-5, -5], [-5, 12], [25, 12], [25, -5]])], [])  # cuts the first leg at E 12
    fc = FlightController()
    fc.waypoint(SQUARE, t=0.0, fence=fence)
    fc.drain_events()
    t = 0.0
    for east in np.arange(0.0, 11.0, 0.02):  # 1 m/s east: breached when 3 s (the look-ahead) from the edge
        t += DT
        fc.tick(at(0.0, float(east), ve=1.0), t)
        events = fc.drain_events()
        if events:
            break
    assert [e["type"] for e in events] == ["geofence_breach"]
    breach = events[0]
    assert breach["fence"] == "inclusion polygon 0" and breach["hold_at"][1] == pytest.approx(9.0, abs=0.03)
    assert "geofence breach (inclusion polygon 0)" in breach["message"]
    for _ in range(100):  # it stays holding, blown past the hold point or not
        t += DT
        fc.tick(at(0.0, 10.0), t)
    assert fc.kernel_state().gstate[GS_HOVER] == 1.0 and fc.kernel_state().setp[S_U] == 0.0
    assert fc.drain_events() == [] and not fc.status()["mission_complete"]
    fc.waypoint(SQUARE, t=t)  # the operator changes mode (here: the mission again, without a fence)
    fc.tick(at(0.0, 10.0, ve=1.0), t + DT)
    assert fc.kernel_state().gstate[GS_HOVER] == 0.0


def test_a_breach_names_the_exclusion_area_ahead():
    fence = fence_rows([], [(True, [0.0, 0.0], 100.0), (False, [0.0, 15.0], 3.0)])
    runner = GuidanceRunner(SQUARE, fence=fence)
    _, events = fly(runner, [at(0, 5, ve=1), at(0, 9.5, ve=1)])
    assert [e["type"] for e in events] == ["geofence_breach"]
    assert events[0]["fence"] == "exclusion circle 1" and events[0]["step"] == 1 and runner.breach


def test_no_fence_and_an_empty_fence_give_the_settings_array_alone():
    cfg = GuidanceConfig()
    assert np.array_equal(guidance_array(cfg), cfg.to_array())
    assert np.array_equal(guidance_array(cfg, np.zeros((0, 5))), cfg.to_array())
    with pytest.raises(ValueError, match="fence"):
        guidance_array(cfg, np.zeros((2, 4)))


def test_a_timed_looping_fenced_route_flies_the_same_compiled_and_tick_by_tick():
    """The compiled group flight (flight.compiled.fly_group) runs the same kernel: holds, legs, the
    loop and the fence give the very log of the tick-by-tick flight, and the holds happen."""
    from flight.compiled import LOG_FIELDS
    from flight.flight import Flight
    from telemetry.geofence import parse_geofence

    fence = parse_geofence({"circles": [{"inclusion": True, "center": [10.0, 10.0], "radius_m": 60.0},
                                        {"inclusion": False, "center": [30.0, 30.0], "radius_m": 2.0}]})
    route = {"waypoints": [[0, 0, -3], [0, 12, -3], [12, 12, -3]], "leg_speeds_mps": [0.6, None, 0.8],
             "holds_s": [0, 4.0, 0], "loop_to": 0, "geofence": fence}
    logs = []
    for compiled in (True, False):
        flight = Flight(initial={"height_m": 3.0}, wind_speed_mps=0.3, wind_from_deg=40)
        flight.command("waypoint", **route)
        if compiled:
            logs.append(flight.fly_compiled(TICKS))
            continue
        rows = [flight.step() for _ in range(TICKS)]
        logs.append(np.array([[math.nan if r.get(f) is None else r[f] for f in LOG_FIELDS] for r in rows]))
    compiled, ticked = logs
    assert np.array_equal(compiled, ticked, equal_nan=True)
    u_d, target = compiled[:, LOG_FIELDS.index("u_d_mps")], compiled[:, LOG_FIELDS.index("wp_index")]
    assert {0.6, 0.8} <= set(np.round(u_d[u_d > 0], 6)) and np.any(u_d == 0.0)  # the legs' speeds and a hold
    changes = [int(t) for k, t in enumerate(target) if k == 0 or t != target[k - 1]]
    assert changes[:4] == [1, 2, 0, 1]  # round the loop


def test_mission_options_map_a_missions_timeline_settings_and_fence_to_the_waypoint_mode():
    from flight.modes import command_mode, mission_options
    from telemetry.missions import parse_mission

    mission = parse_mission({"name": "m", "waypoints": SQUARE, "guidance": "ghost", "u_d_mps": 0.7,
                             "leg_speeds_mps": [None, 1.5, None, None], "holds_s": [0, 2, 0, 0], "loop_to": 1,
                             "geofence": {"circles": [{"inclusion": True, "center": [10, 10], "radius_m": 40}]}})
    options = mission_options(mission, GuidanceConfig(kp_chi=0.3))
    assert options["guidance"] == GuidanceConfig(kp_chi=0.3, law="ghost", u_d_mps=0.7)  # the mission's on the base
    assert options["leg_speeds_mps"] == [None, 1.5, None, None] and options["loop_to"] == 1
    fc = FlightController()
    command_mode(fc, "waypoint", 0.0, **options)
    state = fc.kernel_state()
    assert list(state.waypoints[:, W_NEXT]) == [1, 2, 3, 1] and state.waypoints[1, W_SPEED] == 1.5
    assert state.waypoints[1, W_HOLD] == 2.0 and state.gcfg.size == GuidanceConfig().to_array().size + 5
    bare = mission_options(parse_mission({"name": "m", "waypoints": SQUARE, "geofence": {}}))
    assert bare["geofence"] is None and bare["holds_s"] is None and bare["guidance"] == GuidanceConfig()
