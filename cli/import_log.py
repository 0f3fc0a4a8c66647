"""`airship-gs import LOG [--db URL] [--origin LAT,LON,ALT] [--name NAME]`: store a MAVLink .tlog or
a flight-log CSV as a flight of the database (server.imports), as POST /api/flights/import does;
the raw .tlog is kept beside the database (its data folder's tlogs/, AIRSHIP_GS_DATA_DIR).
Prints the flight's id, messages, samples, events and time. Exit status 2 on bad input, with one
line naming what is wrong; nothing is stored then."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def command(args: argparse.Namespace) -> int:
    from server.db.engine import DATABASE_ERRORS, database_problem, make_engine
    from server.db.migrate import upgrade
    from server.imports import ImportRefused, import_log, parse_origin
    from server.settings import command_settings

    def fail(problem: str) -> int:
        sys.stderr.write(f"airship-gs import: error: {problem}\n")
        return 2

    path = Path(args.log)
    if not path.is_file():
        return fail(f"LOG: {args.log}: {'no such file' if not path.exists() else 'not a file'}")
    try:
        settings, url = command_settings(args.db)
    except ValueError as exc:
        return fail(str(exc))
    try:
        origin = parse_origin(args.origin) if args.origin is not None else None
    except ValueError as exc:
        return fail(f"--{exc}")
    origin = origin or settings.origin()
    try:
        engine = make_engine(url)
        upgrade(engine)
        result = import_log(engine, settings.data_dir / "tlogs", path, name=args.name, origin=origin)
        engine.dispose()
    except ImportRefused as exc:
        return fail(str(exc))
    except DATABASE_ERRORS as exc:
        return fail(database_problem(exc, url, "write"))
    print(f"airship-gs: imported {path.name} as flight {result.flight_id} ({result.format}): "
          f"{result.messages} messages, {result.samples} samples, {result.events} events "
          f"in {result.seconds:.2f} s")
    if result.counters:
        c = result.counters
        print(f"link: {c['drops']} frames missing from the sequence, {c['bad_crc']} bad CRC, "
              f"{c['unknown']} of ids outside the dialect, {c['other_system']} of other systems")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("import", help="store a .tlog or flight-log CSV as a flight")
    parser.add_argument("log", metavar="LOG", help="a MAVLink .tlog or a flight-log CSV (with t_s)")
    parser.add_argument("--db", metavar="URL",
                        help="SQLAlchemy URL (default: AIRSHIP_GS_DB or the data folder's SQLite file)")
    parser.add_argument("--origin", metavar="LAT,LON,ALT",
                        help="geodetic origin of the local frame (default: the station's, else the "
                             "vehicle's HOME_POSITION or first GPS fix)")
    parser.add_argument("--name", help="shown with the flight (default: the file's name)")
    parser.set_defaults(func=command)
