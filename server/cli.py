"""The `airship-gs` command line: one sub-command per module in `server.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module defines `register(subparsers)`, which adds its sub-command(s) and sets `func`.
COMMAND_MODULES = (
    "server.commands.simulate",
    "server.commands.montecarlo",
    "server.commands.serve",
    "server.commands.db",
    "server.commands.sitl",
)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's rule for bad input: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # pragma: no cover - exercised through the CLI
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="airship-gs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
