"""`airship-gs simulate SCENARIO.json --csv OUT.csv [--plot OUT.png] [--quiet]`: a headless flight."""

from __future__ import annotations

import argparse
import errno
import math
import os
import signal
import stat
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from server.compiled_flight import CHUNK_S, LOG_FIELDS
from server.flight import SimFlight
from server.phases import apply_phase
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.csvlog import write_csv
from telemetry.scenario import Scenario, ScenarioError, load_scenario

PROGRESS_AFTER_S = float(os.environ.get("AIRSHIP_GS_PROGRESS_AFTER_S", "2.0"))  # show the bar after this
LOG_COLUMNS = [NUMERIC_COLUMNS.index(name) for name in LOG_FIELDS]
GPS_SATS = NUMERIC_COLUMNS.index("gps_sats")


class UsageError(Exception):
    """Bad input: the CLI prints the message as one line and exits with status 2."""


def read_scenario(source: str) -> Scenario:
    """The scenario at `source` (a path, or - for stdin), validated."""
    if source == "-" and sys.stdin is None:
        raise UsageError("-: standard input is closed")
    try:  # bytes: the JSON parser names text that is not UTF-8
        text = sys.stdin.buffer.read() if source == "-" else Path(source).read_bytes()
    except OSError as exc:
        raise UsageError(f"{source}: {exc.strerror}") from None
    try:
        return load_scenario(text)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def flight_for(scenario: Scenario) -> SimFlight:
    """The SimFlight a scenario describes (before its first phase is applied)."""
    gust = scenario.wind.gust
    return SimFlight(
        preset=scenario.preset, params=scenario.params,
        gains=scenario.gain_updates(),
        wind_speed_mps=scenario.wind.speed_mps, wind_from_deg=scenario.wind.from_deg,
        gust_sigma_mps=gust.sigma_mps if gust else 0.0, sensors=scenario.sensors,
        seed=scenario.seed, initial=scenario.initial.given(), dt=scenario.dt_s)


class Progress:
    """A progress bar on stderr, shown only once a run has taken more than a couple of seconds."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.total, self.quiet, self.start, self.bar = total, quiet, time.perf_counter(), None

    def update(self, done: int) -> None:
        if self.quiet:
            return
        if self.bar is None and time.perf_counter() - self.start > PROGRESS_AFTER_S:
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, unit="tick", file=sys.stderr, leave=False)
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def compiled_phase(scenario: Scenario, index: int) -> bool:
    """Whether a phase can fly in compiled code, its entry tick included: a closed-loop phase
    that no frozen phase follows (the frozen mode averages the logged commands)."""
    following = scenario.phases[index + 1].mode if index + 1 < len(scenario.phases) else None
    return scenario.phases[index].mode in ("closed_loop", "waypoint") and following != "frozen"


def run(scenario: Scenario, quiet: bool = True) -> tuple[np.ndarray, list[str], SimFlight]:
    """Fly `scenario`: the numeric log (ticks x NUMERIC_COLUMNS, NaN = blank), modes, the flight."""
    flight = flight_for(scenario)
    dt = scenario.dt_s
    ticks = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    values = np.full((ticks, len(NUMERIC_COLUMNS)), np.nan)
    modes: list[str] = []
    bounds = [round(phase.at_s / dt) for phase in scenario.phases] + [ticks]
    chunk = max(1, int(CHUNK_S / dt))
    progress = Progress(ticks, quiet)
    try:
        for index, phase in enumerate(scenario.phases):
            apply_phase(flight.controller, phase, flight.t)
            k, end = bounds[index], bounds[index + 1]
            fast = compiled_phase(scenario, index)
            while k < end:
                if fast:
                    n = min(end - k, chunk)
                    values[k:k + n, LOG_COLUMNS] = flight.fly_compiled(n)
                    values[k:k + n, GPS_SATS] = flight.sensors.satellites or np.nan
                    modes.extend([phase.mode] * n)
                else:
                    n = 1
                    row = flight.step()
                    modes.append(row["mode"])
                    values[k] = [np.nan if row[c] is None else row[c] for c in NUMERIC_COLUMNS]
                k += n
                progress.update(k)
    finally:
        progress.close()  # the bar's line cleared, on an interrupt too
    return values, modes, flight


class Outputs:
    """Output files, written all or none. Each is reserved before the flight, so that a path
    that cannot be written is bad input (UsageError) before anything flies: a regular file (or
    the file a symlink points to) as a temporary beside it, which `commit` moves into place
    together with the others, and the end of the `with` block deletes if it was not; a device
    or a FIFO (/dev/null, a pipe) is written directly. New files get the mode open() gives
    them (0666 less the umask), a replaced one keeps its mode."""

    def __init__(self, *paths: Path | None) -> None:
        self._files: dict[Path, tuple[Path, Path | None]] = {}  # path -> (target, temporary)
        try:
            for path in paths:
                if path is not None:
                    self._reserve(path)
        except BaseException:
            self._discard()
            raise

    def _reserve(self, path: Path) -> None:
        try:
            mode = os.stat(path).st_mode  # through symlinks
        except FileNotFoundError:
            mode = None
        except OSError as exc:
            raise UsageError(f"{path}: {exc.strerror}") from None
        if mode is not None and stat.S_ISDIR(mode):
            raise UsageError(f"{path}: is a folder")
        if mode is not None and not os.access(path, os.W_OK):
            raise UsageError(f"{path}: {os.strerror(errno.EACCES)}")
        special = mode is not None and not stat.S_ISREG(mode)  # a device or a FIFO: written in place
        target = path if special else Path(os.path.realpath(path))
        if any(target == other for other, _ in self._files.values()):
            raise UsageError(f"{path}: given for two outputs")
        self._files[path] = (target, None if special else self._temporary(path, target))

    @staticmethod
    def _temporary(path: Path, target: Path) -> Path:
        if not target.parent.is_dir():
            raise UsageError(f"{path}: the folder does not exist")
        try:
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        except OSError as exc:
            raise UsageError(f"{path}: {exc.strerror}") from None
        os.close(fd)
        return Path(tmp)

    def __getitem__(self, path: Path) -> Path:
        """Where to write the output given as `path`."""
        target, tmp = self._files[path]
        return tmp or target

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, *_) -> None:
        self._discard()

    def commit(self) -> None:
        """Move every output into place (a Ctrl-C meanwhile is ignored: all of them, not some)."""
        umask = os.umask(0)
        os.umask(umask)
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            for target, tmp in self._files.values():
                if tmp is not None:
                    try:
                        os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
                    except FileNotFoundError:
                        os.chmod(tmp, 0o666 & ~umask)
                    os.replace(tmp, target)
            self._files.clear()
        finally:
            signal.signal(signal.SIGINT, handler)

    def _discard(self) -> None:
        for _, tmp in self._files.values():
            if tmp is not None:
                tmp.unlink(missing_ok=True)


def command(args: argparse.Namespace) -> int:
    try:
        scenario = read_scenario(args.scenario)
        outputs = Outputs(args.csv, args.plot)
    except UsageError as exc:
        sys.stderr.write(f"airship-gs simulate: {exc}\n")
        return 2
    with outputs:
        values, modes, _ = run(scenario, quiet=args.quiet)
        columns = {name: values[:, j] for j, name in enumerate(NUMERIC_COLUMNS)}
        if args.csv is not None:
            write_csv(outputs[args.csv], columns, modes)
        if args.plot is not None:
            from telemetry.plots import flight_overview
            waylines = next((np.array(p.waypoints) for p in scenario.phases if p.mode == "waypoint"), None)
            flight_overview(columns, scenario.name or "flight", outputs[args.plot], waylines)
        outputs.commit()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("simulate", help="fly a scenario headless and write its log as CSV")
    parser.add_argument("scenario", help="scenario JSON file (shared/spec/scenario-format.md), or - for stdin")
    parser.add_argument("--csv", type=Path, help="write the flight log here (flight-log columns)")
    parser.add_argument("--plot", type=Path, help="write an overview plot (PNG) here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=command)
