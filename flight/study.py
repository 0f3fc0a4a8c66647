"""Gain studies: gain sets compared over the same drawn winds (`airship-gs study STUDY.json`,
`airship-gs montecarlo SCENARIO --gains A.json B.json`). The study file's format is in
docs/studies.md. Every gain set flies the same N runs (run i: the same wind, gusts and sensor
noise), here or on a cluster (`flight.montecarlo.fly_sets`); the output is the metrics per
(gain set, run), a summary per gain set (a table, and CSV) and box plots per metric.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from control.gains import PRESETS, GainSet
from flight.montecarlo import CHUNK_RUNS, METRICS, GainSetFlight, WindDraws, fly_sets, scenario_gains, wind_draws
from flight.outputs import Outputs, UsageError
from flight.scenario_run import read_scenario
from telemetry.documents import GuidanceSettings, StrictModel, describe_validation_error, loads_json, rule_error
from telemetry.scenario import SEED_MAX, MonteCarloRanges, Scenario, ScenarioError, parse_scenario

MAX_RUNS = 10_000_000
# The metrics a summary gives the median and the 95th percentile of (time: of the completed runs).
SUMMARY_METRICS = METRICS[1:]


class GuidanceOverride(GuidanceSettings):
    """Guidance settings a gain set flies every waypoint phase with, over the phase's own: the
    law, u_d_mps, switch_radius_m, and `hlc` (merged into the phase's)."""

    guidance: Literal["dynamic", "ghost"] | None = None
    hlc: dict[str, float] = {}


class GainSetSpec(StrictModel):
    """One gain set: a Table 3-1 preset (None: the scenario's gains), overrides of its gains and
    filters (`GainSet.updated`), and guidance settings."""

    name: Annotated[str, Field(min_length=1)]
    preset: Literal[tuple(PRESETS)] | None = None  # type: ignore[valid-type]
    gains: dict[str, Any] = {}
    guidance: GuidanceOverride = GuidanceOverride()

    @field_validator("gains")
    @classmethod
    def _valid_gains(cls, gains: dict[str, Any]) -> dict[str, Any]:
        try:
            GainSet.preset().updated(gains)
        except ValueError as exc:  # its message is "loop.term: problem"
            raise PydanticCustomError("gains", "{problem}", {"problem": str(exc)}) from None
        return gains

    def flight(self, scenario: Scenario) -> GainSetFlight:
        """`scenario` flown with this gain set; a guidance setting the scenario's controller
        refuses is ScenarioError naming the phase's key."""
        gains = (GainSet.preset(self.preset) if self.preset else scenario_gains(scenario)).updated(self.gains)
        update = self.guidance.model_dump(exclude_none=True, exclude={"hlc"})
        if update or self.guidance.hlc:
            document = scenario.model_dump()
            for phase in document["phases"]:
                if phase["mode"] == "waypoint":
                    phase.update(update, hlc={**phase["hlc"], **self.guidance.hlc})
            scenario = parse_scenario(document)
        return GainSetFlight(self.name, scenario, gains)


class Study(StrictModel):
    """A study file: the scenario (a path, relative to the study file), the runs, the seed of
    their wind draws, the wind ranges (left out: the scenario's montecarlo ranges, else its
    wind) and the gain sets."""

    scenario: str
    runs: Annotated[int, Field(ge=1, le=MAX_RUNS)] = 100
    seed: Annotated[int, Field(ge=0, le=SEED_MAX)] = 0
    wind: MonteCarloRanges = MonteCarloRanges()
    gain_sets: Annotated[list[GainSetSpec], Field(min_length=1)]

    @model_validator(mode="after")
    def _unique_names(self) -> Study:
        names = [s.name for s in self.gain_sets]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise rule_error(f"gain_sets[{i}].name", f"{name!r} is given twice")
        return self


def _validated(model: type[StrictModel], path: Path, defaults: dict[str, Any] | None = None) -> Any:
    """The JSON document at `path` as `model`; UsageError (one line naming the key) if it is not."""
    try:
        document = loads_json(path.read_bytes())
    except OSError as exc:
        raise UsageError(f"{path}: {exc.strerror}") from None
    except ValueError as exc:
        raise UsageError(f"{path}: {exc}") from None
    if isinstance(document, dict) and defaults:
        document = {**defaults, **document}
    try:
        return model.model_validate(document)
    except ValidationError as exc:
        raise UsageError(f"{path}: {describe_validation_error(exc)}") from None


def gain_set_flights(specs: list[GainSetSpec], scenario: Scenario) -> list[GainSetFlight]:
    """Each gain set's flight of `scenario`; UsageError naming the set if the scenario refuses it."""
    flights = []
    for i, spec in enumerate(specs):
        try:
            flights.append(spec.flight(scenario))
        except ScenarioError as exc:
            raise UsageError(f"gain_sets[{i}] ({spec.name}): {exc}") from None
    return flights


def load_study(path: Path) -> tuple[list[GainSetFlight], WindDraws]:
    """A study file's gain-set flights and wind draws (UsageError if it is bad)."""
    study = _validated(Study, path)
    scenario = read_scenario(str(path.parent / study.scenario))
    wind = study.wind
    draws = wind_draws(scenario, study.runs, study.seed, wind.wind_speed_mps, wind.wind_from_deg,
                       wind.gust_sigma_mps)
    return gain_set_flights(study.gain_sets, scenario), draws


def load_gain_sets(paths: list[Path], scenario: Scenario) -> list[GainSetFlight]:
    """Gain-set files (each one gain set; its name defaults to the file's stem) on `scenario`."""
    specs = [_validated(GainSetSpec, path, {"name": path.stem}) for path in paths]
    names = [s.name for s in specs]
    if len(set(names)) < len(names):
        raise UsageError(f"--gains: two gain sets named {next(n for n in names if names.count(n) > 1)!r}")
    return gain_set_flights(specs, scenario)


def summary(metrics: np.ndarray) -> dict[str, float]:
    """One gain set's summary: runs, completed, completion rate, and the median and 95th
    percentile of each metric (over the runs that have it: time over the completed ones)."""
    out = {"runs": float(len(metrics)), "completed": float((metrics[:, 0] == 1).sum())}
    out["completion_rate"] = out["completed"] / out["runs"]
    for j, name in enumerate(SUMMARY_METRICS, start=1):
        col = metrics[:, j][~np.isnan(metrics[:, j])]
        median, p95 = np.percentile(col, [50, 95]) if col.size else (math.nan, math.nan)
        out[f"{name}_median"], out[f"{name}_p95"] = float(median), float(p95)
    return out


def _number(value: float) -> str:
    return f"{value:.10g}"


def write_runs(path: Path, flights: list[GainSetFlight], draws: WindDraws, metrics: list[np.ndarray]) -> None:
    """The metrics per (gain set, run) as CSV."""
    with path.open("w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(["gain_set", "run", "wind_speed_mps", "wind_from_deg", "gust_sigma_mps", *METRICS])
        for flight, table in zip(flights, metrics):
            for i, row in enumerate(table):
                out.writerow([flight.name, i, *map(_number, (draws.speed_mps[i], draws.from_deg[i],
                                                             draws.gust_sigma_mps[i], *row))])


def write_summary(path: Path, names: list[str], summaries: list[dict[str, float]]) -> None:
    """The summaries, one row per gain set, as CSV."""
    with path.open("w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(["gain_set", *summaries[0]])
        for name, row in zip(names, summaries):
            out.writerow([name, *map(_number, row.values())])


def summary_table(names: list[str], summaries: list[dict[str, float]]) -> str:
    """The summaries as a text table: one row per statistic, one column per gain set."""
    width = max(12, *(len(n) for n in names))
    lines = [f"{'':28s}" + "".join(f"{n:>{width + 2}s}" for n in names)]
    for key in summaries[0]:
        cells = "".join(f"{row[key]:>{width + 2}.{0 if key in ('runs', 'completed') else 3}f}" for row in summaries)
        lines.append(f"{key:28s}{cells}")
    return "\n".join(lines)


def write_figure(path: Path, fmt: str, names: list[str], metrics: list[np.ndarray]) -> None:
    """Box plots per metric, one box per gain set (`fmt`: the image format, e.g. png)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SUMMARY_METRICS), figsize=(3.2 * len(SUMMARY_METRICS), 4.2))
    for j, (ax, name) in enumerate(zip(axes, SUMMARY_METRICS), start=1):
        ax.boxplot([m[:, j][~np.isnan(m[:, j])] for m in metrics], tick_labels=names, whis=(5, 95))
        ax.set_title(name, fontsize=10)
        ax.tick_params(axis="x", labelrotation=20)
    fig.suptitle(f"{len(metrics[0])} runs per gain set (whiskers: 5th and 95th percentiles)")
    fig.tight_layout()
    fig.savefig(path, format=fmt, dpi=110)
    plt.close(fig)


def study(flights: list[GainSetFlight], draws: WindDraws, runs_csv: Path | None, summary_csv: Path | None,
          figure: Path | None, quiet: bool, cluster: str | None = None, chunk_runs: int = CHUNK_RUNS) -> None:
    """Fly the gain sets (`fly_sets`), write the outputs asked for (all or none) and print the
    summary table."""
    fmt = figure.suffix.lstrip(".").lower() if figure else "png"
    if figure is not None:
        import matplotlib.figure
        if fmt not in matplotlib.figure.Figure().canvas.get_supported_filetypes():
            raise UsageError(f"--figure: unknown image format {fmt!r} (e.g. .png, .svg, .pdf)")
    with Outputs(runs_csv, summary_csv, figure) as outputs:
        metrics = fly_sets(flights, draws, cluster, chunk_runs, quiet)
        names = [f.name for f in flights]
        summaries = [summary(m) for m in metrics]
        if runs_csv is not None:
            write_runs(outputs[runs_csv], flights, draws, metrics)
        if summary_csv is not None:
            write_summary(outputs[summary_csv], names, summaries)
        if figure is not None:
            write_figure(outputs[figure], fmt, names, metrics)
        outputs.commit()
    print(f"{len(draws)} runs of {flights[0].scenario.duration_s:g} s per gain set")
    print(summary_table(names, summaries))
