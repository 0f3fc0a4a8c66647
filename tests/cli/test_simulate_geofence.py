"""`airship-gs simulate` with a geofence on a waypoint phase: the guidance holds inside it (the
compiled path logs what the tick-by-tick one does), the breach is one line on stderr at its tick
(compiled or tick by tick alike, --quiet too), and a bad fence is refused naming its key."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from control.geofence import fence_breached
from flight.scenario_run import flight_warnings, run
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.csvlog import read_csv
from telemetry.scenario import parse_scenario

FENCE_E_M = 25.0
SCENARIO = {
    "name": "Table 3-2's first legs, fenced at E 25 m", "duration_s": 120, "seed": 1,
    "wind": {"speed_mps": 0.5, "from_deg": 0, "gust": {"model": "dryden", "sigma_mps": 0.1}},
    "initial": {"height_m": 0.0},
    "phases": [
        {"at_s": 0, "mode": "closed_loop",
         "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0, "u_mps": 0, "height_m": 4}},
        {"at_s": 10, "mode": "waypoint", "waypoints": [[0, 0, -4], [0, 40, -6], [40, 40, -3]],
         "geofence": {"polygons": [{"inclusion": True,
                                    "vertices": [[-10, -10], [50, -10], [50, FENCE_E_M], [-10, FENCE_E_M]]}],
                      "circles": [{"inclusion": False, "center": [30, 0], "radius_m": 5}]}},
    ],
}


def simulate(tmp_path, scenario):
    path, out = tmp_path / "scenario.json", tmp_path / "out.csv"
    path.write_text(json.dumps(scenario))
    proc = subprocess.run([sys.executable, "-m", "cli.main", "simulate", str(path), "--csv", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    return proc, out


def test_the_airship_holds_inside_the_fence_where_the_unfenced_one_flies_on(tmp_path):
    proc, out = simulate(tmp_path, SCENARIO)
    assert proc.returncode == 0, proc.stderr
    log = read_csv(out)
    east, u_d = log["east_m"], log["u_d_mps"]
    assert np.nanmax(east) < FENCE_E_M  # held inside
    assert east[-1] > 15.0 and np.all(u_d[-500:] < 0.3)  # hovering near the edge, not back home
    unfenced = {**SCENARIO, "phases": [SCENARIO["phases"][0],
                                       {k: v for k, v in SCENARIO["phases"][1].items() if k != "geofence"}]}
    proc, out = simulate(tmp_path, unfenced)
    assert proc.returncode == 0 and np.nanmax(read_csv(out)["east_m"]) > 35.0


BREACH_LINE = re.compile(r"geofence breach at t=(\d+\.\d+) s \(inclusion polygon 0\): holding at "
                         r"N (-?\d+\.\d) m, E (-?\d+\.\d) m, height (\d+\.\d) m until the mode changes")


@pytest.mark.parametrize("sensors", ["ideal", "sgps"])
def test_the_fenced_flight_logs_and_warns_the_same_compiled_and_tick_by_tick(sensors):
    scenario = parse_scenario({**SCENARIO, "duration_s": 60, "sensors": sensors})
    (compiled, _, flight), (reference, _, ticked) = run(scenario), run(scenario, compiled=False)
    assert compiled.shape == reference.shape and np.array_equal(compiled, reference, equal_nan=True)
    assert np.nanmax(compiled[:, NUMERIC_COLUMNS.index("east_m")]) < FENCE_E_M
    warnings = flight_warnings(flight)
    assert len(warnings) == 1 and warnings == flight_warnings(ticked), (warnings, flight_warnings(ticked))
    t_s = float(BREACH_LINE.fullmatch(warnings[0]).group(1))
    assert t_s > 10.0 and abs(t_s / scenario.dt_s - round(t_s / scenario.dt_s)) < 1e-6  # a tick's time


def test_a_breach_is_one_line_on_stderr_at_its_tick_with_quiet_too(tmp_path):
    proc, out = simulate(tmp_path, SCENARIO)  # --quiet: no progress bar, the warning still
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    found = BREACH_LINE.fullmatch(lines[0])
    assert found, lines[0]
    t_s, north, east, height = map(float, found.groups())
    log = read_csv(out)
    t, n, e = log["t_s"], log["north_m"], log["east_m"]
    fence = parse_scenario(SCENARIO).phases[1].geofence.to_array()
    waypoint = np.flatnonzero(t >= 10.0)  # ideal sensors: the guidance measures the logged state
    outside = [k for k in waypoint if fence_breached(fence, n[k], e[k], log["vn_mps"][k], log["ve_mps"][k])]
    k = outside[0]
    assert t[k] == t_s and t_s % 10.0 != 0.0  # that tick's time, inside a 10 s compiled chunk
    assert (north, east, height) == (round(n[k - 1], 1), round(e[k - 1], 1), round(log["height_m"][k - 1], 1))


@pytest.mark.parametrize(("fence", "message"), [
    ({"polygons": [{"inclusion": True, "vertices": [[0, 0], [1, 1]]}]},
     "phases[1].geofence.polygons[0].vertices: must have at least 3"),
    ({"circles": [{"inclusion": False, "center": [0, 0], "radius_m": -1}]}, "phases[1].geofence.circles[0].radius_m"),
    ({"circle": []}, "phases[1].geofence.circle: unknown key"),
])
def test_a_bad_geofence_is_one_line_on_stderr_and_exit_2(tmp_path, fence, message):
    scenario = {**SCENARIO, "phases": [SCENARIO["phases"][0], {**SCENARIO["phases"][1], "geofence": fence}]}
    proc, out = simulate(tmp_path, scenario)
    assert proc.returncode == 2 and not out.exists()
    assert len(proc.stderr.splitlines()) == 1 and message in proc.stderr, proc.stderr
