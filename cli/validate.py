"""`airship-gs validate [--out DIR] [--cases V2,V4]`: fly the validation cases of
shared/spec/validation-cases.md and write DIR/report.md with a PNG per case and the scenario
documents flown. Exit status 1 when a case fails, 2 on bad input."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flight.outputs import UsageError
from validation.cases import CASES
from validation.report import DEFAULT_OUT, validate


def command(args: argparse.Namespace) -> int:
    try:
        passed = validate(args.cases, args.out)
    except UsageError as exc:
        sys.stderr.write(f"airship-gs validate: {exc}\n")
        return 2
    return 0 if passed else 1


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("validate", help="fly the thesis' validation cases; write report.md and plots")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help=f"folder for report.md and the PNG plots (default {DEFAULT_OUT})")
    parser.add_argument("--cases", help=f"comma-separated subset of {','.join(CASES)} (default: all)")
    parser.set_defaults(func=command)
