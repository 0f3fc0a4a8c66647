"""`airship-gs token create|list|revoke`: named access tokens with roles (the logic is server/tokens.py)."""

from __future__ import annotations

import argparse

DB_HELP = "SQLAlchemy URL (default: AIRSHIP_GS_DB or the data folder's SQLite file)"


def register(sub: argparse._SubParsersAction) -> None:
    from server.tokens import ROLES

    p = sub.add_parser("token", help="access tokens with roles (viewer, operator, admin)")
    actions = p.add_subparsers(dest="token_command", required=True, parser_class=type(p))
    create = actions.add_parser("create", help="make a token and print it (once: only its hash is kept)")
    create.add_argument("--name", required=True, help="who holds it (named in the event log)")
    create.add_argument("--role", required=True, choices=ROLES)
    listing = actions.add_parser("list", help="the tokens' names, roles and creation times")
    revoke = actions.add_parser("revoke", help="delete a token: it stops working at once")
    revoke.add_argument("name")
    for action in (create, listing, revoke):
        action.add_argument("--db", help=DB_HELP)
    create.set_defaults(func=run_create)
    listing.set_defaults(func=run_list)
    revoke.set_defaults(func=run_revoke)


def _with_db(args: argparse.Namespace, what, verb: str) -> int:
    import sys

    from server.db.engine import DATABASE_ERRORS, database_problem, make_engine, make_sessionmaker
    from server.db.migrate import upgrade
    from server.settings import command_settings
    from server.tokens import TokenError

    def fail(problem: str) -> int:
        sys.stderr.write(f"airship-gs token {verb}: error: {problem}\n")
        return 2

    try:
        _, url = command_settings(args.db)
    except ValueError as exc:
        return fail(str(exc))
    try:
        engine = make_engine(url)
        try:
            upgrade(engine)
            with make_sessionmaker(engine)() as db:
                what(db)
        finally:
            engine.dispose()
    except TokenError as exc:
        return fail(str(exc))
    except DATABASE_ERRORS as exc:
        return fail(database_problem(exc, url, "open"))
    return 0


def run_create(args: argparse.Namespace) -> int:
    from server.tokens import create_token

    return _with_db(args, lambda db: print(create_token(db, args.name, args.role)), "create")


def run_list(args: argparse.Namespace) -> int:
    from server.tokens import list_tokens

    def show(db) -> None:
        print("name\trole\tcreated")
        for row in list_tokens(db):
            print(f"{row.name}\t{row.role}\t{row.created_at:%Y-%m-%d %H:%M:%S}Z")
    return _with_db(args, show, "list")


def run_revoke(args: argparse.Namespace) -> int:
    from server.tokens import revoke_token

    def revoke(db) -> None:
        revoke_token(db, args.name)
        print(f"airship-gs: token {args.name!r} revoked")
    return _with_db(args, revoke, "revoke")
