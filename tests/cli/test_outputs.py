"""Output files of the batch commands: every path checked before the flight, all outputs
written or none (an interrupt included), symlinks written through, special files written in
place, new files with the usual mode."""

import json
import os
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

SHORT = {"duration_s": 3, "phases": [{"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 2}}]}
UNWRITABLE = Path("/sys/airship-gs-test.out")  # a file no one may create, root included


def simulate_cmd(tmp_path, *args, importtime=False):
    """The command line of `simulate` flying SHORT (written to tmp_path/s.json), and that path."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SHORT))
    return [sys.executable, *(["-X", "importtime"] if importtime else []), "-m", "cli.main", "simulate",
            str(path), "--quiet", *map(str, args)], path


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def refused(proc, name) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and str(name) in lines[0], proc.stderr


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs /sys")
def test_every_output_path_is_checked_before_the_flight(tmp_path):
    folder, good = tmp_path / "folder", tmp_path / "good.csv"
    folder.mkdir()
    for args, bad in [(("--csv", folder), folder), (("--plot", folder), folder),
                      (("--csv", UNWRITABLE), UNWRITABLE), (("--csv", good, "--plot", UNWRITABLE), UNWRITABLE),
                      (("--csv", good, "--plot", good), good)]:
        cmd, scenario = simulate_cmd(tmp_path, *args)
        refused(run(cmd), bad)
        assert sorted(tmp_path.iterdir()) == [folder, scenario] and not any(folder.iterdir())
    refused(run([sys.executable, "-m", "cli.main", "montecarlo", str(scenario), "--runs", "2",
                 "--csv", str(folder)]), folder)
    refused(run([sys.executable, "-m", "cli.main", "validate", "--cases", "V2", "--out", "/sys"]), "/sys")


def test_new_files_get_the_usual_mode_and_symlinks_are_written_through(tmp_path):
    csv, real, link = tmp_path / "out.csv", tmp_path / "real.png", tmp_path / "link.png"
    real.write_bytes(b"old")
    real.chmod(0o640)
    link.symlink_to(real)
    cmd, _ = simulate_cmd(tmp_path, "--csv", csv, "--plot", link)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, preexec_fn=lambda: os.umask(0o022))
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE(csv.stat().st_mode) == 0o644  # 0666 less the umask, as open() makes it
    assert link.is_symlink() and real.read_bytes()[:4] == b"\x89PNG"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640  # a replaced file keeps its mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.png", "out.csv", "real.png", "s.json"]


def test_a_fifo_is_written_in_place(tmp_path):
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    cmd, _ = simulate_cmd(tmp_path, "--csv", fifo)
    proc = run(cmd)
    reader.join(timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # not replaced by a regular file
    assert received and received[0].startswith(b"t_s,")


def interrupt_when(cmd, mark: str) -> tuple[int, str]:
    """Run `cmd` (with -X importtime) and send SIGINT once stderr names module `mark`."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = ""
    while mark not in seen:
        line = proc.stderr.readline()
        assert line, seen
        seen = line
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    return proc.returncode, err


@pytest.mark.parametrize("mark", [
    "numpy",  # while the command's modules are imported
    "telemetry.plots",  # the CSV's rows in hand, while the plot is drawn
])
def test_interrupted_it_says_so_in_one_line_and_writes_nothing(tmp_path, mark):
    csv, png = tmp_path / "out.csv", tmp_path / "out.png"
    cmd, _ = simulate_cmd(tmp_path, "--csv", csv, "--plot", png, importtime=True)
    code, err = interrupt_when(cmd, mark)
    assert code == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "airship-gs simulate: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_validate_removes_only_the_case_files_of_an_earlier_run(tmp_path):
    stale = ["V3.png", "V3-drop.json", "V2-renamed.json"]
    kept = ["notes.txt", "V3.csv", "V3.json"]
    for name in stale + kept:
        (tmp_path / name).write_text("earlier")
    proc = run([sys.executable, "-m", "cli.main", "validate", "--cases", "V2", "--out", str(tmp_path)])
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["V2.png", "V2-hover.json", "report.md", *kept])
    assert stat.S_IMODE((tmp_path / "report.md").stat().st_mode) == 0o666 & ~current_umask()


def current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
