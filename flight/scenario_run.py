"""A headless flight: a scenario document flown from its first phase to its end, and its outputs."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from control.guidance_runner import breach_message
from flight.compiled import CHUNK_S, LOG_FIELDS
from flight.flight import Flight
from flight.modes import phase_options
from flight.outputs import Outputs, UsageError
from flight.presets import PresetError, expand_scenario
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.csvlog import write_csv
from telemetry.documents import loads_json
from telemetry.scenario import Scenario, ScenarioError, parse_scenario

PROGRESS_AFTER_S = float(os.environ.get("AIRSHIP_GS_PROGRESS_AFTER_S", "2.0"))  # show the bar after this
LOG_COLUMNS = [NUMERIC_COLUMNS.index(name) for name in LOG_FIELDS]
GPS_SATS = NUMERIC_COLUMNS.index("gps_sats")


def read_scenario(source: str, presets: Path | None = None) -> Scenario:
    """The scenario at `source` (a path, or - for stdin), validated; its `preset` may be a saved
    one of the folder `presets` (`flight.presets.default_folder()` when None)."""
    if source == "-" and sys.stdin is None:
        raise UsageError("-: standard input is closed")
    try:  # bytes: the JSON parser names text that is not UTF-8
        text = sys.stdin.buffer.read() if source == "-" else Path(source).read_bytes()
    except OSError as exc:
        raise UsageError(f"{source}: {exc.strerror}") from None
    try:
        document = loads_json(text)
    except ValueError as exc:  # what load_scenario says of it
        raise UsageError(str(exc)) from None
    try:
        return parse_scenario(expand_scenario(document, presets))
    except (ScenarioError, PresetError) as exc:
        raise UsageError(str(exc)) from None


def flight_for(scenario: Scenario) -> Flight:
    """The Flight a scenario describes (before its first phase is applied)."""
    gust = scenario.wind.gust
    return Flight(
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


def run(scenario: Scenario, quiet: bool = True, compiled: bool = True) -> tuple[np.ndarray, list[str], Flight]:
    """Fly `scenario`: the numeric log (ticks x NUMERIC_COLUMNS, NaN = blank), modes, the flight.
    Every mode flies in compiled chunks; `compiled=False` flies tick by tick as the live server
    does (the same log: tests/cli/test_compiled_path.py)."""
    flight = flight_for(scenario)
    dt = scenario.dt_s
    ticks = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    values = np.full((ticks, len(NUMERIC_COLUMNS)), np.nan)
    modes: list[str] = []
    bounds = [round(phase.at_s / dt) for phase in scenario.phases] + [ticks]
    chunk = max(1, int(CHUNK_S / dt)) if compiled else 1
    progress = Progress(ticks, quiet)
    try:
        for index, phase in enumerate(scenario.phases):
            flight.command(phase.mode, **phase_options(phase))
            for k in range(bounds[index], bounds[index + 1], chunk):
                n = min(bounds[index + 1] - k, chunk)
                if compiled:
                    values[k:k + n, LOG_COLUMNS] = flight.fly_compiled(n)
                    values[k:k + n, GPS_SATS] = flight.sensors.satellites or np.nan
                else:
                    row = flight.step()
                    values[k] = [np.nan if row[c] is None else row[c] for c in NUMERIC_COLUMNS]
                modes.extend([phase.mode] * n)
                progress.update(k + n)
    finally:
        progress.close()  # the bar's line cleared, on an interrupt too
    return values, modes, flight


def flight_warnings(flight: Flight) -> list[str]:
    """The warnings of a flown run, one line each: its geofence breaches (the guidance holds),
    each at its tick's time, compiled or tick by tick alike. Drains the controller's events."""
    return [breach_message(e["fence"], e["hold_at"], e["t"]) for e in flight.controller.drain_events()
            if e["type"] == "geofence_breach"]


def simulate(scenario: Scenario, csv: Path | None, plot: Path | None, quiet: bool) -> None:
    """Fly `scenario` and write its flight log as CSV and an overview plot, all or none (the
    paths are reserved before it flies: a bad one raises UsageError). Its warnings are lines on
    stderr, with `quiet` too (it hides the progress bar only)."""
    with Outputs(csv, plot) as outputs:
        values, modes, flight = run(scenario, quiet=quiet)
        for line in flight_warnings(flight):
            print(line, file=sys.stderr)
        columns = {name: values[:, j] for j, name in enumerate(NUMERIC_COLUMNS)}
        if csv is not None:
            write_csv(outputs[csv], columns, modes)
        if plot is not None:
            from telemetry.plots import flight_overview
            waylines = next((np.array(p.waypoints) for p in scenario.phases if p.mode == "waypoint"), None)
            flight_overview(columns, scenario.name or "flight", outputs[plot], waylines)
        outputs.commit()
