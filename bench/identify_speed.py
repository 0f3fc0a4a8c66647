"""Identification speed: `airship-gs identify` of 4 parameters (C_d, m22, k_omega, r_cg.z) from a
200 s flight log, timed as a whole process (Python's start, imports, reading the CSV, the fit,
the report and its plots), the median of REPEATS runs after one that warms numba's cache.
Target: under 30 s on the project's 2-core machine.

The log is simulated (`airship-gs simulate`, dgps sensors) with the parameters moved from the
Mk-II's (C_d x1.3, m22 x0.8, k_omega x0.7, r_cg.z 0.04 m) through pitch steps, speed steps,
yaw-rate steps of 40 and 80 deg/s, the frozen-thrust Munk test and a drop.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 3
FIT = "C_d,m22,k_omega,r_cg.z"


def closed_loop(at_s: float, **setpoints: float) -> dict:
    return {"at_s": at_s, "mode": "closed_loop", "setpoints": setpoints}


SCENARIO = {
    "name": "identification manoeuvres, 200 s", "duration_s": 200, "sensors": "dgps", "seed": 3,
    "params": {"C_d": 0.67 * 1.3, "m22": 4.672 * 0.8, "k_omega": 4.42 * 0.7, "r_cg": [0.027, 0.0, 0.04]},
    "initial": {"height_m": 8},
    "phases": [closed_loop(0, roll_deg=0, pitch_deg=0, yaw_deg=0, u_mps=0, height_m=8),
               closed_loop(10, pitch_deg=10), closed_loop(20, pitch_deg=-5),
               closed_loop(30, pitch_deg=0, u_mps=1.0), closed_loop(45, u_mps=0.3),
               closed_loop(55, yaw_rate_dps=40), closed_loop(75, yaw_rate_dps=80),
               closed_loop(90, yaw_rate_dps=0), closed_loop(100, u_mps=1.0),
               {"at_s": 115, "mode": "frozen", "average_s": 5.0},
               closed_loop(127, roll_deg=0, pitch_deg=0, u_mps=0, height_m=12, yaw_rate_dps=0),
               closed_loop(150, pitch_deg=8), closed_loop(160, pitch_deg=0, u_mps=0.6),
               closed_loop(170, u_mps=0),
               {"at_s": 185, "mode": "manual", "thrust_n": [0] * 4, "servo_deg": [0] * 4}],
}


def main() -> None:
    cli = [sys.executable, "-m", "cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        scenario, log = Path(tmp) / "scenario.json", Path(tmp) / "log.csv"
        scenario.write_text(json.dumps(SCENARIO))
        subprocess.run([*cli, "simulate", str(scenario), "--csv", str(log), "--quiet"], check=True)
        command = [*cli, "identify", str(log), "--fit", FIT, "--out", f"{tmp}/out"]
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)  # warms numba's cache
        times, out = [], ""
        for _ in range(REPEATS):
            start = time.perf_counter()
            out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
            times.append(time.perf_counter() - start)
    times.sort()
    print(f"airship-gs identify, 4 parameters ({FIT}) from a 200 s log: {times[REPEATS // 2]:.1f} s wall clock, "
          f"whole process (median of {REPEATS}, range {times[0]:.1f}-{times[-1]:.1f} s; target < 30 s)")
    print(out.rstrip().splitlines()[-1])


if __name__ == "__main__":
    main()
