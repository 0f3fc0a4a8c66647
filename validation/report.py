"""The validation report: fly the cases of shared/spec/validation-cases.md and write DIR/report.md
(case, thesis figure, simulated figure, pass or fail) with one PNG per case in the style of the
thesis' figures and the scenario documents flown."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

from flight.outputs import Outputs, UsageError
from validation.cases import CASES, Case, Outcome, run_case

DEFAULT_OUT = Path("out/validation")


def selected_cases(spec: str | None) -> list[str]:
    """The case ids of a --cases value ("V2,V4"; case-insensitive), all of them when None."""
    if spec is None:
        return list(CASES)
    known = {case_id.lower(): case_id for case_id in CASES}
    chosen: list[str] = []
    for item in (part.strip() for part in spec.split(",")):
        if item.lower() not in known:
            raise UsageError(f"--cases: unknown case {item!r} (known: {', '.join(CASES)})")
        if known[item.lower()] not in chosen:
            chosen.append(known[item.lower()])
    return chosen


def output_folder(path: Path) -> Path:
    """Create the output folder (and its parents); UsageError when that is not possible."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UsageError(f"--out: {path} is not a folder") from None
    except OSError as exc:
        raise UsageError(f"--out: {path}: {exc.strerror}") from None
    return path


def plot_name(case: Case) -> str | None:
    return f"{case.id}.png" if case.panels else None


def scenario_names(case: Case, outcome: Outcome) -> dict[str, str]:
    """File name of each flown scenario document, by run label: V7-dynamic.json, ..."""
    return {label: f"{case.id}-{re.sub(r'[^A-Za-z0-9]+', '-', label).strip('-')}.json"
            for label in outcome.logs}


def write_scenarios(case: Case, outcome: Outcome, folder: Path) -> None:
    """The scenario documents, so that `airship-gs simulate FILE` re-flies any run."""
    for label, name in scenario_names(case, outcome).items():
        (folder / name).write_text(json.dumps(outcome.logs[label].document, indent=2) + "\n")


def remove_stale(folder: Path, results: list[tuple[Case, Outcome]]) -> None:
    """Delete the case files an earlier run left (V3.png, V3-drop.json) that this one did not
    write, so that the folder holds what report.md lists. Other files are left alone."""
    written = {name for case, outcome in results
               for name in (plot_name(case), *scenario_names(case, outcome).values())}
    for case_id in CASES:
        for path in (folder / f"{case_id}.png", *folder.glob(f"{case_id}-*.json")):
            if path.name not in written:
                path.unlink(missing_ok=True)


def write_plot(case: Case, outcome: Outcome, folder: Path) -> None:
    from telemetry.plots import thesis_figure
    name = plot_name(case)
    if name is not None:
        thesis_figure({label: log.columns for label, log in outcome.logs.items()}, case.panels,
                      f"{case.id}: {case.title} (sec {case.section})", folder / name,
                      outcome.waypoints)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def report(results: list[tuple[Case, Outcome]]) -> str:
    """report.md: the summary table, then each case's checks, notes and plot."""
    passed = sum(outcome.passed for _, outcome in results)
    lines = ["# Validation against the thesis", "",
             f"`airship-gs validate`: {passed} of {len(results)} cases pass "
             "(cases: shared/spec/validation-cases.md; thesis: shared/seed/finless-airship-thesis.md).",
             "", "| case | thesis section | thesis figure | simulated figure | result |",
             "|---|---|---|---|---|"]
    for case, outcome in results:
        lines.append(f"| {case.id} {_cell(case.title)} | {_cell(case.section)} | {_cell(case.thesis)} "
                     f"| {_cell(outcome.simulated)} | {'pass' if outcome.passed else '**FAIL**'} |")
    for case, outcome in results:
        lines += ["", f"## {case.id}: {case.title} (sec {case.section})", "",
                  f"Thesis: {case.thesis}.", "", "Checks:"]
        lines += [f"- {check.describe()}" for check in outcome.checks]
        if outcome.notes:
            lines += ["", "Notes:"] + [f"- {note}" for note in outcome.notes]
        files = scenario_names(case, outcome)
        if files:
            lines += ["", "Scenarios (`airship-gs simulate FILE --csv OUT.csv` flies one again): "
                      + ", ".join(f"[{name}]({name})" for name in files.values())]
        if plot_name(case):
            lines += ["", f"![{case.id}]({plot_name(case)})"]
    return "\n".join(lines) + "\n"


def validate(cases: str | None, out: Path) -> bool:
    """Fly the cases of `cases` (a --cases value; all when None) and write the report and its
    files into `out`, printing a line per case; whether every case passed. Bad input raises
    UsageError before anything flies."""
    ids = selected_cases(cases)
    folder = output_folder(out)
    with Outputs(folder / "report.md") as outputs:  # and so the folder can be written
        results = []
        for case_id in ids:
            start = time.perf_counter()
            case, outcome = CASES[case_id], run_case(case_id)
            write_scenarios(case, outcome, folder)
            write_plot(case, outcome, folder)
            results.append((case, outcome))
            print(f"{case.id:8} {'pass' if outcome.passed else 'FAIL'}  {outcome.simulated}  "
                  f"({time.perf_counter() - start:.1f} s)", flush=True)
            for failure in outcome.failures():
                print(f"{'':8} {failure}")
        remove_stale(folder, results)
        outputs[folder / "report.md"].write_text(report(results))
        outputs.commit()
    print(f"{sum(o.passed for _, o in results)} of {len(results)} cases pass; report: "
          f"{folder / 'report.md'}")
    return all(outcome.passed for _, outcome in results)
