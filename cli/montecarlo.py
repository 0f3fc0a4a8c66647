"""`airship-gs montecarlo SCENARIO.json --runs N --seed S`: a scenario flown N times in drawn winds."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from flight.outputs import UsageError
from flight.scenario_run import read_scenario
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
    from flight.montecarlo import montecarlo, wind_draws

    try:
        scenario = read_scenario(args.scenario)
        if any(r is not None and r[0] < 0 for r in (args.wind_speed, args.gust)):
            raise UsageError("--wind-speed and --gust must not be negative")
        if args.runs < 1:
            raise UsageError(f"--runs: must be at least 1, got {args.runs}")
        if not 0 <= args.seed <= SEED_MAX:
            raise UsageError(f"--seed: must be 0 to 2**63 - 1, got {args.seed}")
        if not args.gains and (args.summary or args.figure):
            raise UsageError("--summary and --figure are outputs of a gain study: give --gains")
        if args.gains:
            from flight.study import load_gain_sets, study
            flights = load_gain_sets(args.gains, scenario)
        draws = wind_draws(scenario, args.runs, args.seed, args.wind_speed, args.wind_from, args.gust)
        if args.gains:
            study(flights, draws, args.csv, args.summary, args.figure, args.quiet, args.cluster, args.chunk_runs)
        else:
            montecarlo(scenario, draws, args.csv, args.quiet, args.cluster, args.chunk_runs)
    except (UsageError, ValueError) as exc:
        sys.stderr.write(f"airship-gs montecarlo: {exc}\n")
        return 2
    return 0


def cluster_spec(text: str) -> str:
    """A --cluster value (`flight.cluster.check_cluster`)."""
    from flight.cluster import check_cluster
    try:
        return check_cluster(text)
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc).partition(": ")[2]) from None


def chunk_size(text: str) -> int:
    """A --chunk-runs value: a whole number of runs, 1 or more."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number of runs, at least 1, got {text!r}")
    return value


def add_study_options(parser: argparse.ArgumentParser, note: str = "") -> None:
    """--summary, --figure, --cluster, --chunk-runs and --quiet, of `montecarlo` and `study`
    (`note`: when the first two apply, e.g. "with --gains: ")."""
    from flight.montecarlo import CHUNK_RUNS
    parser.add_argument("--summary", type=Path, help=f"{note}write the summary per gain set here (CSV)")
    parser.add_argument("--figure", type=Path,
                        help=f"{note}box plots per metric, one box per gain set (.png, .svg, .pdf)")
    parser.add_argument("--cluster", type=cluster_spec, metavar="local[:WORKERS]|tcp://HOST:PORT",
                        help="fly on dask.distributed: a LocalCluster of worker processes here (one per "
                             "core, or WORKERS), or the workers of a running scheduler (default: threads "
                             "in this process)")
    parser.add_argument("--chunk-runs", type=chunk_size, default=CHUNK_RUNS, metavar="N",
                        help=f"runs per cluster task (default {CHUNK_RUNS})")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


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
    parser.add_argument("--gains", type=Path, nargs="+", metavar="GAINS.json",
                        help="a gain study: fly each gain set (docs/studies.md) over the same winds")
    parser.add_argument("--csv", type=Path, help="write the per-run metrics here (per gain set and run with --gains)")
    add_study_options(parser, note="with --gains: ")
    parser.set_defaults(func=command)
