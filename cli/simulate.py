"""`airship-gs simulate SCENARIO.json --csv OUT.csv [--plot OUT.png] [--quiet]`: a headless flight."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flight.outputs import UsageError
from flight.scenario_run import read_scenario, simulate


def command(args: argparse.Namespace) -> int:
    try:
        simulate(read_scenario(args.scenario), args.csv, args.plot, args.quiet)
    except UsageError as exc:
        sys.stderr.write(f"airship-gs simulate: {exc}\n")
        return 2
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("simulate", help="fly a scenario headless and write its log as CSV")
    parser.add_argument("scenario", help="scenario JSON file (shared/spec/scenario-format.md), or - for stdin")
    parser.add_argument("--csv", type=Path, help="write the flight log here (flight-log columns)")
    parser.add_argument("--plot", type=Path, help="write an overview plot (PNG) here")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (warnings, e.g. a geofence breach, are still printed)")
    parser.set_defaults(func=command)
