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

from tests.flight.test_identify import excited_scenario

REPEATS = 3
FIT = "C_d,m22,k_omega,r_cg.z"


SCENARIO = excited_scenario("dgps", seed=3)  # the identification tests' 200 s of manoeuvres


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
