"""Gain studies (flight.study): `airship-gs study STUDY.json` and `montecarlo --gains`, each gain
set over the same winds, the per-(gain set, run) CSV, the summary and the figure; bad study
files are one line naming the key, and nothing is written."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from flight.montecarlo import METRICS, WindDraws, fly_montecarlo
from flight.scenario_run import read_scenario
from flight.study import GainSetSpec, load_study
from telemetry.scenario import parse_scenario
from tests.scenarios import SHORT_SQUARE

WIND = {"wind_speed_mps": [0, 0.8], "wind_from_deg": [0, 360], "gust_sigma_mps": [0, 0.2]}
SETS = [{"name": "Table 3-1", "preset": "retuned"}, {"name": "as in [8]", "preset": "as_in_8"},
        {"name": "slower", "guidance": {"u_d_mps": 0.5}, "gains": {"height": {"P": 1.0}, "filters": {"height_hz": 2}}}]


def airship_gs(*args):
    return subprocess.run([sys.executable, "-m", "cli.main", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def write_study(tmp_path, **changes):
    (tmp_path / "s.json").write_text(json.dumps(SHORT_SQUARE))
    path = tmp_path / "study.json"
    path.write_text(json.dumps({"scenario": "s.json", "runs": 6, "seed": 8, "wind": WIND, "gain_sets": SETS,
                                **changes}))
    return path


def rows(path):
    with path.open() as f:
        return list(csv.DictReader(f))


def test_a_study_flies_each_gain_set_over_the_same_winds(tmp_path):
    """Every gain set flies the same 6 winds; the Table 3-1 set's metrics are the scenario's own
    Monte Carlo, the others differ from it (the guidance setting slows the mission); the summary
    is the per-run table's median and 95th percentile, and the figure a PNG."""
    study = write_study(tmp_path)
    runs, summary, figure = tmp_path / "runs.csv", tmp_path / "summary.csv", tmp_path / "box.png"
    proc = airship_gs("study", study, "--csv", runs, "--summary", summary, "--figure", figure, "--quiet")
    assert proc.returncode == 0, proc.stderr
    table = rows(runs)
    assert [(r["gain_set"], int(r["run"])) for r in table] == [(s["name"], i) for s in SETS for i in range(6)]
    winds = {name: [(r["wind_speed_mps"], r["wind_from_deg"], r["gust_sigma_mps"]) for r in table
                    if r["gain_set"] == name] for name in ("Table 3-1", "as in [8]", "slower")}
    assert winds["Table 3-1"] == winds["as in [8]"] == winds["slower"]
    metric = {name: np.array([[float(r[m]) for m in METRICS] for r in table if r["gain_set"] == name])
              for name in winds}
    draws = WindDraws.uniform(6, 8, *(tuple(WIND[k]) for k in WIND))
    own = fly_montecarlo(parse_scenario(SHORT_SQUARE), draws)
    assert np.allclose(metric["Table 3-1"], own, rtol=1e-9, equal_nan=True)
    assert not np.allclose(metric["as in [8]"], own, equal_nan=True)
    done = metric["slower"][:, 0] == 1
    assert done.any() and np.all(metric["slower"][done, 1] > own[done, 1])  # u_d 0.5 m/s rather than 1
    stats = {r["gain_set"]: r for r in rows(summary)}
    assert list(stats) == ["Table 3-1", "as in [8]", "slower"]
    for name, m in metric.items():
        xt = m[:, METRICS.index("xtrack_max_m")]
        assert float(stats[name]["completion_rate"]) == pytest.approx(np.mean(m[:, 0] == 1))
        assert float(stats[name]["xtrack_max_m_median"]) == pytest.approx(np.median(xt))
        assert float(stats[name]["xtrack_max_m_p95"]) == pytest.approx(np.percentile(xt, 95))
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "completion_rate" in proc.stdout and "as in [8]" in proc.stdout.splitlines()[1]


def test_montecarlo_gains_files_are_the_same_study(tmp_path):
    """`montecarlo SCENARIO --gains A.json B.json` with the study's runs, seed and winds writes the
    study's CSV; a gain-set file's name defaults to its stem."""
    study = write_study(tmp_path, gain_sets=SETS[:2])
    by_file, by_study = tmp_path / "gains.csv", tmp_path / "study.csv"
    assert airship_gs("study", study, "--csv", by_study, "--quiet").returncode == 0
    (tmp_path / "Table 3-1.json").write_text(json.dumps({"preset": "retuned"}))
    (tmp_path / "b.json").write_text(json.dumps(SETS[1]))
    proc = airship_gs("montecarlo", tmp_path / "s.json", "--runs", 6, "--seed", 8, "--wind-speed", "0:0.8",
                      "--wind-from", "0:360", "--gust", "0:0.2", "--gains", tmp_path / "Table 3-1.json",
                      tmp_path / "b.json", "--csv", by_file, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert by_file.read_text() == by_study.read_text()


@pytest.mark.parametrize(("change", "message"), [
    ({"runs": 6, "gain_set": []}, "gain_set: unknown key"),
    ({"gain_sets": [{"name": "a", "gain": {}}]}, "gain_sets[0].gain: unknown key"),
    ({"gain_sets": [{"name": "a", "gains": {"height": {"P": 99}}}]}, "gain_sets[0].gains: height.P: 99 is out of range"),
    ({"gain_sets": [{"name": "a", "gains": {"heigth": {"P": 1}}}]}, "gain_sets[0].gains: heigth: unknown loop"),
    ({"gain_sets": [{"name": "a", "preset": "as_in_9"}]}, "gain_sets[0].preset"),
    ({"gain_sets": [{"name": "a"}, {"name": "a"}]}, "gain_sets[1].name: 'a' is given twice"),
    ({"gain_sets": [{"name": "a", "guidance": {"hlc": {"kp_chi": 9}}}]}, "gain_sets[0] (a): phases[1].hlc.kp_chi"),
    ({"gain_sets": [{"name": "a", "guidance": {"u_d_mps": -1}}]}, "gain_sets[0].guidance.u_d_mps"),
    ({"gain_sets": []}, "gain_sets: "),
    ({"runs": 0}, "runs: "),
    ({"scenario": "missing.json"}, "missing.json: No such file"),
    ({"wind": {"wind_speed_mps": [1, 0]}}, "wind.wind_speed_mps"),
])
def test_a_bad_study_file_is_one_line_naming_the_key_and_writes_nothing(tmp_path, capsys, change, message):
    study, out = write_study(tmp_path, **change), tmp_path / "runs.csv"
    assert main(["study", str(study), "--csv", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists()


def test_bad_outputs_and_options_exit_2_before_flying(tmp_path):
    study = write_study(tmp_path)
    proc = airship_gs("study", study, "--figure", tmp_path / "box.xyz")
    assert proc.returncode == 2 and "--figure: unknown image format 'xyz'" in proc.stderr
    proc = airship_gs("study", study, "--csv", tmp_path / "no" / "runs.csv")
    assert proc.returncode == 2 and "the folder does not exist" in proc.stderr
    proc = airship_gs("study", study, "--chunk-runs", "0")
    assert proc.returncode == 2 and "--chunk-runs: must be a whole number of runs, at least 1" in proc.stderr
    proc = airship_gs("montecarlo", tmp_path / "s.json", "--summary", tmp_path / "x.csv")
    assert proc.returncode == 2 and "give --gains" in proc.stderr
    (tmp_path / "a.json").write_text(json.dumps({"name": "x"}))
    proc = airship_gs("montecarlo", tmp_path / "s.json", "--gains", tmp_path / "a.json", tmp_path / "a.json")
    assert proc.returncode == 2 and "two gain sets named 'x'" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "s.json", "study.json"]


def test_a_gain_set_without_a_preset_starts_from_the_scenarios_gains():
    scenario = parse_scenario({**SHORT_SQUARE, "gains": {"roll": {"P": 0.04}}})
    own = GainSetSpec(name="own", gains={"pitch": {"D": 0.2}}).flight(scenario).gains
    preset = GainSetSpec(name="preset", preset="as_in_8").flight(scenario).gains
    assert (own.gain("roll", "P"), own.gain("pitch", "D"), own.gain("pitch", "P")) == (0.04, 0.2, 0.05)
    assert (preset.gain("roll", "P"), preset.gain("pitch", "P")) == (0.05, 0.28)


def test_the_shipped_study_compares_table_3_1_with_the_gains_as_in_8_over_1000_winds():
    repo = Path(__file__).resolve().parents[2]
    sets, draws = load_study(repo / "studies" / "table-3-1-vs-as-in-8.json")
    assert [s.name for s in sets] == ["Table 3-1", "as in [8]"] and len(draws.speed_mps) == 1000
    assert sets[0].scenario.name == sets[1].scenario.name == read_scenario(
        str(repo / "scenarios" / "table-3-2-north-wind.json")).name
    assert sets[0].gains.gain("pitch", "P") != sets[1].gains.gain("pitch", "P") == 0.28
