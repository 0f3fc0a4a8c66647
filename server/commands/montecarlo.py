"""`airship-gs montecarlo SCENARIO.json --runs N --seed S`: a scenario flown N times in drawn winds."""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

from server.commands.simulate import Outputs, UsageError, read_scenario
from telemetry.scenario import SEED_MAX

# argparse takes a word starting with "-" for an option unless it is a plain negative number:
# here one starting with "-" and a digit is a value too, e.g. the range in `--wind-from -90:90`
NEGATIVE_VALUE = re.compile(r"^-\.?\d")


def value_range(text: str) -> tuple[float, float]:
    """'LO:HI' (or a single value) as a (lo, hi) pair."""
    parts = text.split(":")
    try:
        lo, hi = (float(parts[0]), float(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or not (np.isfinite(lo) and np.isfinite(hi)) or hi < lo:
        raise argparse.ArgumentTypeError(f"expected LO:HI with LO <= HI, got {text!r}")
    return lo, hi


def command(args: argparse.Namespace) -> int:
    from server.montecarlo import METRICS, WindDraws, fly_montecarlo

    try:
        scenario = read_scenario(args.scenario)
        if any(r is not None and r[0] < 0 for r in (args.wind_speed, args.gust)):
            raise UsageError("--wind-speed and --gust must not be negative")
        if args.runs < 1:
            raise UsageError(f"--runs: must be at least 1, got {args.runs}")
        if not 0 <= args.seed <= SEED_MAX:
            raise UsageError(f"--seed: must be 0 to 2**63 - 1, got {args.seed}")
        outputs = Outputs(args.csv)
    except UsageError as exc:
        sys.stderr.write(f"airship-gs montecarlo: {exc}\n")
        return 2
    with outputs:
        wind, ranges = scenario.wind, scenario.montecarlo
        sigma = wind.gust.sigma_mps if wind.gust else 0.0
        speed = args.wind_speed or ranges.wind_speed_mps or (wind.speed_mps, wind.speed_mps)
        from_deg = args.wind_from or ranges.wind_from_deg or (wind.from_deg, wind.from_deg)
        gust = args.gust or ranges.gust_sigma_mps or (sigma, sigma)
        draws = WindDraws.uniform(args.runs, args.seed, speed, from_deg, gust)
        bar = None
        if not args.quiet:
            from tqdm import tqdm
            bar = tqdm(total=round(scenario.duration_s), unit="sim-s", file=sys.stderr, leave=False)

        def progress(seconds: float) -> None:
            if bar is not None:
                bar.update(round(seconds) - bar.n)

        start = time.perf_counter()
        try:
            metrics = fly_montecarlo(scenario, draws, progress)
        except ValueError as exc:
            sys.stderr.write(f"airship-gs montecarlo: {exc}\n")
            return 2
        finally:
            if bar is not None:
                bar.close()  # the bar's line cleared, on an interrupt too
        wall = time.perf_counter() - start
        table = np.column_stack([np.arange(args.runs), draws.speed_mps, draws.from_deg, draws.gust_sigma_mps,
                                 metrics])
        header = ("run", "wind_speed_mps", "wind_from_deg", "gust_sigma_mps", *METRICS)
        if args.csv is not None:
            np.savetxt(outputs[args.csv], table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        outputs.commit()
    done = metrics[:, 0] == 1
    print(f"{args.runs} runs of {scenario.duration_s:g} s in {wall:.2f} s "
          f"({args.runs * scenario.duration_s / wall:,.0f} airship-seconds per second)")
    print(f"mission completed: {done.sum()} of {args.runs}")
    for j, name in enumerate(METRICS[1:], start=1):
        col = metrics[:, j][~np.isnan(metrics[:, j])]
        if col.size:
            print(f"  {name:22s} mean {col.mean():9.3f}   p95 {np.percentile(col, 95):9.3f}   max {col.max():9.3f}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("montecarlo", help="fly a scenario N times under randomly drawn winds")
    parser.add_argument("scenario", help="scenario JSON file, or - for stdin")
    parser.add_argument("--runs", type=int, default=100, help="number of flights (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the wind draws")
    parser._negative_number_matcher = NEGATIVE_VALUE  # noqa: SLF001 - see NEGATIVE_VALUE
    parser.add_argument("--wind-speed", type=value_range, metavar="LO:HI",
                        help="steady wind speed range, m/s (default: the scenario's montecarlo "
                             "range, else its wind)")
    parser.add_argument("--wind-from", type=value_range, metavar="LO:HI",
                        help="wind from-direction range, deg, e.g. -90:90 (default: as for --wind-speed)")
    parser.add_argument("--gust", type=value_range, metavar="LO:HI",
                        help="Dryden gust intensity range, m/s (default: as for --wind-speed)")
    parser.add_argument("--csv", type=Path, help="write the per-run metrics here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=command)
