"""`airship-gs validate`: the report and plots of a subset of cases, through the real CLI."""

import json
import subprocess
import sys

import pytest

from cli.main import main
from validation.cases import CASES, Check, Outcome
from validation.report import report, selected_cases

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def validate(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "cli.main", "validate", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_subset_writes_report_table_and_thesis_style_plots(tmp_path):
    out = tmp_path / "nested" / "validation"
    proc = validate("--out", str(out), "--cases", "v2,V10")
    report_md = (out / "report.md").read_text()
    rows = [line for line in report_md.splitlines() if line.startswith("| V")]
    assert [row.split()[1] for row in rows] == ["V2", "V10"]
    assert "| case | thesis section | thesis figure | simulated figure | result |" in report_md
    for case_id in ("V2", "V10"):
        assert (out / f"{case_id}.png").read_bytes()[:8] == PNG_SIGNATURE
        assert f"![{case_id}]({case_id}.png)" in report_md
    assert "6.91 N" in report_md  # the thesis' figure beside the simulated one
    scenario = json.loads((out / "V2-hover.json").read_text())
    assert scenario["preset"] == "flight-2012-04-15" and "[V2-hover.json](V2-hover.json)" in report_md
    all_pass = all(row.rstrip().endswith("| pass |") for row in rows)
    assert proc.returncode == (0 if all_pass else 1), proc.stdout + proc.stderr
    assert "of 2 cases pass" in proc.stdout


def test_unknown_case_is_rejected_with_one_line_and_exit_2(tmp_path, capsys):
    assert main(["validate", "--out", str(tmp_path / "v"), "--cases", "V2,V99"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "V99" in err and "known: V1" in err
    assert not (tmp_path / "v").exists()  # nothing was flown or written


def test_out_that_is_a_file_is_rejected(tmp_path, capsys):
    target = tmp_path / "report"
    target.write_text("not a folder")
    assert main(["validate", "--out", str(target), "--cases", "V10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("airship-gs validate: --out:") and err.count("\n") == 1
    assert target.read_text() == "not a folder"


def test_selected_cases_defaults_to_every_case_and_keeps_order():
    assert selected_cases(None) == list(CASES)
    assert selected_cases("v10, V2,V10") == ["V10", "V2"]


def test_report_marks_a_failing_case():
    case = CASES["V10"]
    good = Outcome("fine", [Check("a", 1.0, 0.0, 2.0)], {})
    bad = Outcome("off", [Check("a", 3.0, 0.0, 2.0, "N")], {})
    text = report([(case, good), (case, bad)])
    assert "1 of 2 cases pass" in text
    assert text.count("| **FAIL** |") == 1
    assert "a: 3 N (band 0 .. 2 N): FAIL" in text


@pytest.mark.parametrize("value, passed", [(float("nan"), False), (2.0, True), (2.0001, False)])
def test_check_band_is_inclusive_and_nan_fails(value, passed):
    assert Check("x", value, 0.0, 2.0).passed is passed
