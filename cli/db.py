"""`airship-gs db upgrade`: apply the Alembic migrations to the database."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("db", help="database maintenance")
    actions = p.add_subparsers(dest="db_command", required=True, parser_class=type(p))
    up = actions.add_parser("upgrade", help="apply every pending migration")
    up.add_argument("--db", help="SQLAlchemy URL (default: AIRSHIP_GS_DB or the data folder's SQLite file)")
    up.set_defaults(func=run_upgrade)


def run_upgrade(args: argparse.Namespace) -> int:
    import sys

    from server.db.engine import DATABASE_ERRORS, database_problem, make_engine, without_password
    from server.db.migrate import upgrade
    from server.settings import command_settings

    def fail(problem: str) -> int:
        sys.stderr.write(f"airship-gs db upgrade: error: {problem}\n")
        return 2

    try:
        _, url = command_settings(args.db)
    except ValueError as exc:
        return fail(str(exc))
    shown = without_password(url)
    try:
        engine = make_engine(url)
        upgrade(engine)
        engine.dispose()
    except DATABASE_ERRORS as exc:
        return fail(database_problem(exc, url, "upgrade"))
    print(f"airship-gs: database {shown} is up to date")
    return 0
