"""Saved parameter presets (flight.presets): `<data_dir>/presets/NAME.json` flown by name from a
scenario (`simulate`, `montecarlo`) and `sitl --preset`, refused in one line naming what is wrong."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from flight import presets
from flight.presets import PresetError
from telemetry.csvlog import read_csv

SHORT = {"name": "short hover", "duration_s": 3, "initial": {"height_m": 3.0},
         "phases": [{"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 3, "u_mps": 1.0}}]}


def cli(tmp_path, *args, data_dir=None):
    env = {**os.environ, "AIRSHIP_GS_DATA_DIR": str(data_dir or tmp_path / "data")}
    return subprocess.run([sys.executable, "-m", "cli.main", *args], capture_output=True, text=True,
                          timeout=120, env=env, cwd=os.getcwd())


def write_scenario(tmp_path, scenario, name="scenario.json"):
    path = tmp_path / name
    path.write_text(json.dumps(scenario))
    return str(path)


def test_a_scenario_flies_a_saved_preset_as_its_base_and_params_with_the_scenarios_own_on_top(tmp_path):
    folder = tmp_path / "data" / "presets"
    presets.save("dome", {"C_d": 0.9, "k_omega": 3.0}, base="flight-2012-04-15", folder=folder)
    saved = cli(tmp_path, "simulate", write_scenario(tmp_path, {**SHORT, "preset": "dome",
                                                                 "params": {"k_omega": 5.0}}),
                "--csv", str(tmp_path / "saved.csv"), "--quiet")
    assert saved.returncode == 0, saved.stderr
    inline = cli(tmp_path, "simulate", write_scenario(tmp_path, {
        **SHORT, "preset": "flight-2012-04-15", "params": {"C_d": 0.9, "k_omega": 5.0}}, "inline.json"),
        "--csv", str(tmp_path / "inline.csv"), "--quiet")
    assert inline.returncode == 0, inline.stderr
    assert (tmp_path / "saved.csv").read_text() == (tmp_path / "inline.csv").read_text()
    mk2 = cli(tmp_path, "simulate", write_scenario(tmp_path, SHORT, "mk2.json"), "--csv",
              str(tmp_path / "mk2.csv"), "--quiet")
    assert mk2.returncode == 0, mk2.stderr
    assert read_csv(tmp_path / "mk2.csv")["u_mps"][-1] != read_csv(tmp_path / "saved.csv")["u_mps"][-1]


def test_identifys_params_json_is_a_preset_as_it_is(tmp_path):
    folder = tmp_path / "presets"
    folder.mkdir()
    (folder / "fitted.json").write_text(json.dumps({"mass": 6.09, "volume": 4.47, "C_d": 0.7}))  # on mk2
    params = presets.load("fitted", folder=folder)
    assert (params.mass, params.volume, params.C_d) == (6.09, 4.47, 0.7)
    assert presets.resolve("fitted", {"C_d": 0.8}, folder) == ("mk2", {"mass": 6.09, "volume": 4.47, "C_d": 0.8})
    assert [p.name for p in presets.list_presets(folder)] == ["mk2", "flight-2012-04-12", "flight-2012-04-15",
                                                               "fitted"]


def test_bad_presets_are_named_in_one_line(tmp_path):
    folder = tmp_path / "data" / "presets"
    folder.mkdir(parents=True)
    (folder / "broken.json").write_text("{\"params\": ")
    (folder / "negative.json").write_text(json.dumps({"params": {"C_d": -1}}))
    (folder / "based.json").write_text(json.dumps({"base": "mk9", "params": {}}))
    (folder / "mk2.json").write_text(json.dumps({"params": {"C_d": 5}}))  # a built-in name: never read
    assert presets.load("mk2", folder=folder).C_d == 0.67
    assert set(presets.problems(folder)) == {"broken", "negative", "based"}
    assert [p.name for p in presets.list_presets(folder) if not p.builtin] == []
    for name, said in (("broken", "broken.json: line 1"), ("negative", "params.C_d: must not be negative"),
                       ("based", "base must be a built-in preset"), ("nothing", "unknown preset 'nothing'"),
                       ("../data/presets/broken", "unknown preset")):
        with pytest.raises(PresetError, match="^preset: ") as caught:
            presets.get(name, folder)
        assert said in str(caught.value)
    for name in ("", "a b", "x" * 65, "../up", "mk2", "flight-2012-04-12"):
        with pytest.raises(PresetError, match="^name: "):
            presets.save(name, {}, folder=folder)
    with pytest.raises(PresetError, match="^params.m22: "):
        presets.save("ok", {"m22": float("nan")}, folder=folder)
    with pytest.raises(PresetError, match="^base: "):
        presets.save("ok", {}, base="mk3", folder=folder)
    assert not (folder / "ok.json").exists() and sorted(p.name for p in folder.iterdir()) == [
        "based.json", "broken.json", "mk2.json", "negative.json"]  # no temporary left behind

    proc = cli(tmp_path, "simulate", write_scenario(tmp_path, {**SHORT, "preset": "nothing"}), "--csv",
               str(tmp_path / "out.csv"))
    assert proc.returncode == 2 and not (tmp_path / "out.csv").exists()
    line, = proc.stderr.splitlines()
    assert line.startswith("airship-gs simulate: preset: unknown preset 'nothing' (built-in: mk2, ")
    proc = cli(tmp_path, "montecarlo", write_scenario(tmp_path, {**SHORT, "preset": "negative"}), "--runs", "1")
    assert proc.returncode == 2
    line, = proc.stderr.splitlines()
    assert "negative.json: params.C_d: must not be negative" in line
    proc = cli(tmp_path, "sitl", "--preset", "broken", "--duration", "1")
    assert proc.returncode == 2 and "broken.json" in proc.stderr and len(proc.stderr.splitlines()) == 1


def test_montecarlo_flies_a_saved_preset(tmp_path):
    presets.save("light", {"C_d": 0.5}, folder=tmp_path / "data" / "presets")
    proc = cli(tmp_path, "montecarlo", write_scenario(tmp_path, {**SHORT, "preset": "light"}), "--runs", "2",
               "--quiet", "--csv", str(tmp_path / "runs.csv"))
    assert proc.returncode == 0, proc.stderr
    assert len((tmp_path / "runs.csv").read_text().splitlines()) == 3


def test_sitl_flies_a_saved_preset(tmp_path):
    presets.save("heavy", {"mass": 6.6}, folder=tmp_path / "data" / "presets")
    proc = cli(tmp_path, "sitl", "--preset", "heavy", "--mavlink", "udpout:127.0.0.1:9", "--duration", "0.2")
    assert proc.returncode == 0, proc.stderr
    assert "SITL stopped" in proc.stdout
