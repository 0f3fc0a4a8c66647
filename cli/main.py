"""The `airship-gs` command line: one sub-command per module of `cli`, each a call into `flight`,
`validation` or `server`."""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import signal
import sys

# Our linear algebra is 3x3 and 6x6: OpenBLAS's worker threads would only spin after each call
# and take CPU from the simulator's own threads (about 5 % of a Monte Carlo run). Set before
# numpy is imported; an explicit setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# Sub-command name -> the module that defines it with `register(subparsers)` (setting `func`).
# Only the invoked command's module is imported, so a headless run does not load the server.
COMMANDS = {
    "simulate": "cli.simulate",
    "montecarlo": "cli.montecarlo",
    "study": "cli.study",
    "serve": "cli.serve",
    "db": "cli.db",
    "sitl": "cli.sitl",
    "validate": "cli.validate",
    "identify": "cli.identify",
    "import": "cli.import_log",
    "token": "cli.token",
}

# Short-lived batch commands run without Python's cyclic garbage collector: they make little
# cyclic garbage, and its passes over the many objects numba creates while importing and loading
# its cached kernels cost about 70 ms of a 0.75 s `simulate` run. They also leave without the
# collections Python's finalisation runs over every object still alive (about 60 ms of a
# Monte Carlo run): `gc.freeze()` puts those out of the collector's sight.
BATCH_COMMANDS = {"simulate", "montecarlo", "validate", "identify"}


class _Parser(argparse.ArgumentParser):
    """argparse with the project's rule for bad input: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # pragma: no cover - exercised through the CLI
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every sub-command, or just `only`."""
    parser = _Parser(prog="airship-gs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, module in COMMANDS.items():
        if only in (None, name):
            importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; without `argv` it is the process's own (sys.argv), and a batch command
    then changes the garbage collector as BATCH_COMMANDS says."""
    own = argv is None
    argv = sys.argv[1:] if own else argv
    only = argv[0] if argv and argv[0] in COMMANDS else None
    batch = own and only in BATCH_COMMANDS
    if batch:
        gc.disable()
    interrupted = f"airship-gs{f' {only}' if only else ''}: interrupted\n"
    # While the command's modules load, nothing is written yet and Ctrl-C ends the process at
    # once: a KeyboardInterrupt inside an import can surface as another error (numpy's
    # ImportError) or end Python by SIGINT at exit, with a traceback. Not if SIGINT is ignored.
    def stop_at_once(*_) -> None:
        os.write(2, interrupted.encode())
        os._exit(130)

    loading = own and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if loading:
        signal.signal(signal.SIGINT, stop_at_once)
    try:
        parser = build_parser(only)
        if loading:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        args = parser.parse_args(argv)
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, not at exit, where a closed pipe could no longer be caught
        return code
    except BrokenPipeError:  # `airship-gs ... | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 141  # what a shell reports for a command ended by SIGPIPE
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback; outputs are written whole or not at all
        sys.stderr.write(interrupted)
        return 130  # what a shell reports for a command ended by SIGINT
    finally:
        if batch:
            gc.freeze()


if __name__ == "__main__":
    raise SystemExit(main())
