"""`airship-gs identify LOG --fit KEY,KEY,... [--preset mk2] [--from S --to S] [--out DIR] [--db URL]`:
model parameters fitted to a flight log (flight.identify): prints each parameter's preset and
fitted value, 95 % interval and verdict, and the residual RMS per channel before and after;
writes DIR/params.json, report.md, before.png and after.png, all or none. Exit status 2 on bad
input (a log it cannot use, an unknown key), with one line naming what is wrong."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flight.outputs import Outputs, UsageError

DEFAULT_OUT = Path("out/identify")


def command(args: argparse.Namespace) -> int:
    from flight.identify import identify, load_log, output_paths
    from validation.report import output_folder

    try:
        db_url = args.db
        if db_url is None and args.log.startswith("flight:"):
            from server.settings import Settings
            db_url = Settings().database_url()
        log = load_log(args.log, db_url)
        folder = output_folder(args.out)
        paths = output_paths(folder)
        with Outputs(*paths.values()) as outputs:
            result = identify(log, args.fit.split(","), args.preset, args.t_from, args.t_to)
            result.write(folder, outputs)
            outputs.commit()
    except UsageError as exc:
        sys.stderr.write(f"airship-gs identify: {exc}\n")
        return 2
    print(result.table())
    for note in result.notes:
        print(f"note: {note}")
    print(f"\n{result.segments} segments of {result.segment_s:g} s in {result.window[0]:g}-{result.window[1]:g} s, "
          f"{result.evaluations} batched evaluations; wrote {paths['params']} and {paths['report']}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("identify", help="fit model parameters to a flight log (output error)")
    parser.add_argument("log", metavar="LOG",
                        help="a flight-log CSV, a MAVLink .tlog, or flight:ID (a stored flight, with --db)")
    parser.add_argument("--fit", required=True, metavar="KEY,KEY,...",
                        help="parameters to fit: keys of mk2-parameters.md, or components as r_cg.z, J.zz")
    parser.add_argument("--preset", default="mk2", help="the parameter set to start from (default mk2)")
    parser.add_argument("--from", dest="t_from", type=float, metavar="S", help="start of the window, s")
    parser.add_argument("--to", dest="t_to", type=float, metavar="S", help="end of the window, s")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help=f"folder for params.json, report.md and the plots (default {DEFAULT_OUT})")
    parser.add_argument("--db", metavar="URL",
                        help="database of the stored flights (default: the server's, AIRSHIP_GS_DB or ./data)")
    parser.set_defaults(func=command)
