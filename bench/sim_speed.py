"""Simulator speed: simulated seconds per wall-clock second, against JSBSim's c172x in the same run.

Prints, for a 600 s flight at the default rates (50 Hz controller tick, 10 ms RK4 physics step):
  - the model core for one airship (hover trim commands, no controller);
  - `airship-gs simulate` end to end with its CSV written (median of 5 whole processes): the LLC
    step scenario (closed loop) and a manual-mode hover (open loop);
  - JSBSim c172x stepped at 100 Hz for the same simulated time, and the ratios;
  - the batch API: airship-seconds per wall-clock second for N = 1,000 (steady winds drawn per
    airship, then the same with Dryden gusts).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sim.params import load_params
from sim.plant import Airship, AirshipBatch
from sim.trim import hover_trim, thrust_fields
from sim.wind import Wind

FLIGHT_S = 600.0
TICK_S = 0.02


def core_speed(flight_s: float) -> float:
    params = load_params()
    cmd = hover_trim(params)
    ship = Airship(params, initial={"height_m": 20.0, **thrust_fields(cmd)})
    ship.advance(cmd, TICK_S)  # compile outside the timing
    ticks = int(flight_s / TICK_S)
    start = time.perf_counter()
    for _ in range(ticks):
        ship.advance(cmd, TICK_S)
    return flight_s / (time.perf_counter() - start)


def jsbsim_speed(flight_s: float) -> float:
    import jsbsim

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.load_model("c172x")
    fdm.set_dt(0.01)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm.run_ic()
    steps = int(flight_s / 0.01)
    start = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return flight_s / (time.perf_counter() - start)


def closed_loop_scenario(flight_s: float) -> dict:
    return {
        "name": "bench: hover then pitch and yaw steps", "duration_s": flight_s, "seed": 1,
        "initial": {"height_m": 0.0},
        "phases": [
            {"at_s": 0, "mode": "closed_loop",
             "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0, "u_mps": 0, "height_m": 4}},
            {"at_s": 60, "mode": "closed_loop", "setpoints": {"pitch_deg": 10, "yaw_deg": 45, "u_mps": 1}},
        ],
    }


def manual_scenario(flight_s: float) -> dict:
    """A manual-mode hover: the hover trim thrusts held open loop from 20 m."""
    cmd = hover_trim(load_params())
    return {
        "name": "bench: manual hover at the trim thrusts", "duration_s": flight_s, "seed": 1,
        "initial": {"height_m": 20.0, **thrust_fields(cmd)},
        "phases": [{"at_s": 0, "mode": "manual", "thrust_n": [float(f) for f in cmd[:4]],
                    "servo_deg": [float(np.degrees(a)) for a in cmd[4:]]}],
    }


def end_to_end_speed(scenario: dict, runs: int = 5) -> float:
    """`airship-gs simulate SCENARIO --csv` as a whole process, in x real time: the median of
    `runs` runs after a first that warms the caches."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        path.write_text(json.dumps(scenario))
        cmd = [sys.executable, "-m", "cli.main", "simulate", str(path), "--csv", str(Path(tmp) / "o.csv"), "--quiet"]
        subprocess.run(cmd, check=True)  # warm the compile cache
        walls = []
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run(cmd, check=True)
            walls.append(time.perf_counter() - start)
        return scenario["duration_s"] / float(np.median(walls))


def batch_speed(n: int, flight_s: float, gust_sigma_mps: float, chunk_s: float = 5.0) -> float:
    """Airship-seconds per wall second of AirshipBatch.advance for n airships under hover trim
    commands, in calls of chunk_s each (steady winds drawn per airship, optional gusts)."""
    params = load_params()
    cmd = hover_trim(params)
    wind = Wind(np.linspace(0, 2, n), np.linspace(0, 360, n), gust_sigma_mps, n=n, seed=1)
    batch = AirshipBatch(params, wind, initial={"height_m": 20.0, **thrust_fields(cmd)})
    cmds = np.tile(cmd, (n, 1))
    batch.advance(cmds, TICK_S)  # compile outside the timing
    calls = max(1, round(flight_s / chunk_s))
    start = time.perf_counter()
    for _ in range(calls):
        batch.advance(cmds, chunk_s)
    return n * calls * chunk_s / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--flight-s", type=float, default=FLIGHT_S)
    parser.add_argument("--batch-n", type=int, default=1000)
    parser.add_argument("--batch-s", type=float, default=30.0, help="simulated seconds of the batch run")
    args = parser.parse_args()
    core = core_speed(args.flight_s)
    jsb = jsbsim_speed(args.flight_s)
    e2e = end_to_end_speed(closed_loop_scenario(args.flight_s))
    manual = end_to_end_speed(manual_scenario(args.flight_s))
    batch = batch_speed(args.batch_n, args.batch_s, 0.0)
    gusty = batch_speed(args.batch_n, args.batch_s, 0.3)
    print(f"flight: {args.flight_s:.0f} s simulated, 50 Hz tick, 10 ms RK4 step")
    print(f"model core, one airship:       {core:9.0f} x real time  ({core / jsb:5.2f} x JSBSim)")
    print(f"airship-gs simulate + CSV:     {e2e:9.0f} x real time  ({e2e / jsb:5.2f} x JSBSim), closed loop")
    print(f"  the same, manual-mode hover: {manual:9.0f} x real time  ({manual / jsb:5.2f} x JSBSim), open loop")
    print(f"JSBSim c172x at 100 Hz:        {jsb:9.0f} x real time")
    print(f"batch API, N = {args.batch_n}:          {batch:9.0f} airship-seconds per wall second (steady winds)")
    print(f"batch API, N = {args.batch_n}, gusts:   {gusty:9.0f} airship-seconds per wall second (Dryden 0.3 m/s)")


if __name__ == "__main__":
    main()
