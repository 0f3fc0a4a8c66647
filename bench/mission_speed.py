"""Controller-suite speed: the Table 3-2 mission (0.83 m/s wind from the north, dynamic guidance).

Prints, in one run:
  - `airship-gs simulate` of the mission end to end with its CSV, in x real time;
  - JSBSim's c172x stepped at 100 Hz for the same simulated time (the yardstick), and the ratio;
  - `airship-gs montecarlo` of the same mission with N runs, in airship-seconds per wall second.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.sim_speed import jsbsim_speed

MISSION = Path(__file__).resolve().parent.parent / "scenarios" / "table-3-2-north-wind.json"


def timed(cmd: list[str]) -> float:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)  # warm the compile cache
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=1000)
    args = parser.parse_args()
    mission = json.loads(MISSION.read_text())
    duration = mission["duration_s"]
    cli = [sys.executable, "-m", "server.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        simulate = timed([*cli, "simulate", str(MISSION), "--csv", f"{tmp}/m.csv", "--quiet"])
        montecarlo = timed([*cli, "montecarlo", str(MISSION), "--runs", str(args.runs), "--seed", "1",
                            "--wind-speed", "0:1.5", "--wind-from", "0:360", "--gust", "0:0.3", "--quiet"])
    jsb = jsbsim_speed(duration)
    print(f"mission: {mission['name']}, {duration:g} s")
    print(f"airship-gs simulate + CSV:  {duration / simulate:9.0f} x real time ({duration / simulate / jsb:4.2f} x JSBSim)")
    print(f"JSBSim c172x at 100 Hz:     {jsb:9.0f} x real time")
    print(f"montecarlo, N = {args.runs}:     {args.runs * duration / montecarlo:9.0f} airship-seconds per wall second "
          f"(whole command, start-up included)")


if __name__ == "__main__":
    main()
