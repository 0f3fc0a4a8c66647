"""`airship-gs study STUDY.json`: gain sets compared over the same drawn winds (docs/studies.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.montecarlo import add_study_options
from flight.outputs import UsageError


def command(args: argparse.Namespace) -> int:
    from flight.study import load_study, study

    try:
        flights, draws = load_study(args.study)
        study(flights, draws, args.csv, args.summary, args.figure, args.quiet, args.cluster, args.chunk_runs)
    except (UsageError, ValueError) as exc:
        sys.stderr.write(f"airship-gs study: {exc}\n")
        return 2
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("study", help="compare gain sets over the same drawn winds")
    parser.add_argument("study", type=Path, help="study JSON file (docs/studies.md)")
    parser.add_argument("--csv", type=Path, help="write the metrics per gain set and run here")
    add_study_options(parser)
    parser.set_defaults(func=command)
