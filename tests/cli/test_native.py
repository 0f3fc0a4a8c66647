"""The kernels built ahead of time (accel.native_build, run by `make`): `simulate` and `montecarlo`
fly on them without importing numba, bit for bit as numba's JIT flies, and nothing stale or
mistyped reaches them."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import accel.jit
from accel import native_build
from flight.native import exports
from sim.plant import measure_truth

ROOT = Path(__file__).resolve().parents[2]
MISSION = ROOT / "scenarios" / "table-3-2-north-wind.json"
RUN = ("import sys\n"
       "from cli.main import main\n"
       "code = main(sys.argv[1:])\n"
       "print('numba imported' if 'numba' in sys.modules else 'numba not imported')\n"
       "sys.exit(code)\n")


def first_difference(a: str, b: str) -> str | None:
    """The first line where two CSV texts differ, both ways (None if they are equal): pytest's
    own diff of two 5 MB strings takes many minutes."""
    for number, (x, y) in enumerate(zip(a.splitlines(), b.splitlines()), start=1):
        if x != y:
            return f"line {number}:\n{x}\n{y}"
    return None if len(a) == len(b) else "one is longer"


def run(native: bool, *args: str) -> str:
    """The last line of an `airship-gs` command's output: whether it imported numba."""
    env = {**os.environ, "AIRSHIP_GS_NATIVE": "1" if native else "0"}
    proc = subprocess.run([sys.executable, "-c", RUN, *args], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


def simulate(scenario: Path, out: Path, native: bool) -> str:
    return run(native, "simulate", str(scenario), "--csv", str(out), "--quiet")


def test_the_build_is_current():
    exports = accel.jit.load_native(accel.jit.NATIVE_DIR)
    assert measure_truth.name in exports, "build/native is missing or stale: run make"


def test_simulate_flies_without_numba_bit_for_bit_as_numba(tmp_path):
    """The Table 3-2 mission with 0.3 m/s gusts added."""
    scenario = json.loads(MISSION.read_text())
    scenario["wind"]["gust"] = {"model": "dryden", "sigma_mps": 0.3}
    gusty = tmp_path / "gusty.json"
    gusty.write_text(json.dumps(scenario))
    assert simulate(gusty, tmp_path / "native.csv", native=True) == "numba not imported"
    assert simulate(gusty, tmp_path / "jit.csv", native=False) == "numba imported"
    native, jit = (tmp_path / "native.csv").read_text(), (tmp_path / "jit.csv").read_text()
    assert native.count("\n") == 10_002  # header and 200 s at 50 Hz
    assert first_difference(native, jit) is None


def test_montecarlo_flies_without_numba_bit_for_bit_as_numba(tmp_path):
    """Its groups of airships fly in threads on the exports (which release the GIL), gusts
    drawn by the exported wind kernels."""
    def montecarlo(out: Path, native: bool) -> str:
        return run(native, "montecarlo", str(MISSION), "--runs", "40", "--seed", "3", "--gust", "0:0.3",
                   "--wind-speed", "0:1.5", "--wind-from", "0:360", "--csv", str(out), "--quiet")
    assert montecarlo(tmp_path / "native.csv", native=True) == "numba not imported"
    assert montecarlo(tmp_path / "jit.csv", native=False) == "numba imported"
    native, jit = (tmp_path / "native.csv").read_text(), (tmp_path / "jit.csv").read_text()
    assert native.count("\n") == 41 and first_difference(native, jit) is None


def test_a_build_older_than_its_sources_is_not_used(tmp_path):
    shutil.copytree(accel.jit.NATIVE_DIR, tmp_path / "native")
    assert accel.jit.load_native(tmp_path / "native") and native_build.is_current(tmp_path / "native")
    manifest_path = tmp_path / "native" / accel.jit.MANIFEST
    manifest = json.loads(manifest_path.read_text())
    manifest["digest"] = accel.jit.source_digest(manifest["sources"][1:])  # as if a file had changed
    manifest_path.write_text(json.dumps(manifest))
    assert accel.jit.load_native(tmp_path / "native") == {}
    assert not native_build.is_current(tmp_path / "native")  # make rebuilds it


def test_arguments_the_export_was_not_built_for_go_to_numba():
    native = accel.jit.load_native(accel.jit.NATIVE_DIR)[measure_truth.name]
    x = np.zeros((13, 2))
    x[:, 0] = [1, 2, -3, np.cos(0.3), 0, 0, np.sin(0.3), 1, 0, 0, 0, 0, 0.1]
    out = np.empty(12)
    readonly = np.zeros(13)
    readonly.flags.writeable = False
    assert native.accepts((x[:, 0].copy(), out))
    assert not native.accepts((x[:, 0], out))                      # a strided column
    assert not native.accepts((x[:, 0].astype(np.float32), out))  # another dtype
    assert not native.accepts((readonly, out))
    assert not native.accepts((x[:, 0].copy(),))
    measure_truth(x[:, 0], out)  # the strided column: numba's dispatcher runs it
    assert out[:3].tolist() == [1, 2, -3]
    assert out[8] == pytest.approx(0.6)  # yaw of the quaternion (cos 0.3, 0, 0, sin 0.3)


def test_where_nothing_can_be_built_numba_runs_everything(tmp_path, monkeypatch, capsys):
    def no_compiler(table, directory):
        raise OSError("no C compiler")
    monkeypatch.setattr(native_build, "compile_module", no_compiler)
    manifest = native_build.build(exports(), tmp_path)
    assert manifest["exports"] == {} and accel.jit.load_native(tmp_path) == {}
    assert "nothing built ahead of time (OSError: no C compiler)" in capsys.readouterr().err
