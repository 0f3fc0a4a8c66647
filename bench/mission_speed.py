"""Controller-suite speed: the Table 3-2 mission (0.83 m/s wind from the north, dynamic guidance).

Prints, in one run (each command timed as a whole process, the median of REPEATS runs):
  - `airship-gs simulate` of the mission end to end with its CSV, in x real time (and whether
    it and `montecarlo` ran on the kernels built ahead of time, `accel.jit`);
  - JSBSim's c172x stepped at 100 Hz for the same simulated time (the yardstick), and the ratio;
  - `airship-gs montecarlo` of the same mission with N runs, in airship-seconds per wall second:
    of the whole process, and the figure the command itself prints (its flights, from the
    scenario read to the metrics, without Python's start and imports).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import accel.jit
from bench.sim_speed import jsbsim_speed

MISSION = Path(__file__).resolve().parent.parent / "scenarios" / "table-3-2-north-wind.json"


REPEATS = 5


def timed(cmd: list[str]) -> tuple[list[float], list[str]]:
    """Wall times of REPEATS runs of `cmd`, sorted, after one that warms the compile cache; and
    the first line each printed."""
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    times, lines = [], []
    for _ in range(REPEATS):
        start = time.perf_counter()
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        times.append(time.perf_counter() - start)
        lines.append(out.partition("\n")[0])
    return sorted(times), lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=1000)
    args = parser.parse_args()
    mission = json.loads(MISSION.read_text())
    duration = mission["duration_s"]
    cli = [sys.executable, "-m", "cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        simulate, _ = timed([*cli, "simulate", str(MISSION), "--csv", f"{tmp}/m.csv", "--quiet"])
        montecarlo, reports = timed([*cli, "montecarlo", str(MISSION), "--runs", str(args.runs), "--seed", "1",
                            "--wind-speed", "0:1.5", "--wind-from", "0:360", "--gust", "0:0.3", "--quiet"])
    jsb = jsbsim_speed(duration)
    median = REPEATS // 2
    print(f"mission: {mission['name']}, {duration:g} s; medians of {REPEATS} runs (range), whole commands")
    print(f"airship-gs simulate + CSV:  {duration / simulate[median]:9.0f} x real time "
          f"({duration / simulate[-1]:.0f}-{duration / simulate[0]:.0f}; {duration / simulate[median] / jsb:4.2f} x JSBSim)")
    native = ("on: simulate and montecarlo import no numba" if accel.jit.load_native(accel.jit.NATIVE_DIR)
              else "OFF, no current build (make): both load numba")
    print(f"  (ahead-of-time kernels {native})")
    print(f"JSBSim c172x at 100 Hz:     {jsb:9.0f} x real time (in process)")
    work = args.runs * duration
    print(f"montecarlo, N = {args.runs}:     {work / montecarlo[median]:9.0f} airship-seconds per wall second "
          f"({work / montecarlo[-1]:.0f}-{work / montecarlo[0]:.0f}; the whole process)")
    own = sorted(float(re.search(r"\(([\d,]+) airship-seconds", line)[1].replace(",", "")) for line in reports)
    print(f"  as the command reports it: {own[median]:9.0f} ({own[0]:.0f}-{own[-1]:.0f}; without Python's "
          "start and imports)")


if __name__ == "__main__":
    main()
