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

    from server.db.engine import make_engine, url_problem
    from server.db.migrate import upgrade
    from server.settings import Settings

    settings = Settings(**({"db": args.db} if args.db else {}))
    url = settings.database_url()
    if problem := url_problem(url):
        sys.stderr.write(f"airship-gs db upgrade: error: {problem}\n")
        return 2
    engine = make_engine(url)
    upgrade(engine)
    engine.dispose()
    print(f"airship-gs: database {engine.url.render_as_string(hide_password=True)} is up to date")
    return 0
