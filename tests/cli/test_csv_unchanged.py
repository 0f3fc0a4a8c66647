"""`simulate` writes the Table 3-2 mission's CSV byte for byte as the fixture records it (its
SHA-256, with every 500th line kept so that a change shows where it starts)."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = json.loads((ROOT / "tests" / "fixtures" / "table-3-2-simulate-csv.json").read_text())


def test_the_table_3_2_mission_csv_is_byte_identical_to_the_fixture(tmp_path):
    out = tmp_path / "mission.csv"
    subprocess.run([sys.executable, "-m", "cli.main", "simulate", str(ROOT / FIXTURE["scenario"]),
                    "--csv", str(out), "--quiet"], check=True, timeout=300)
    text = out.read_bytes()
    lines = text.decode().splitlines(keepends=True)
    changed = [i for i, line in FIXTURE["sampled"].items() if int(i) >= len(lines) or lines[int(i)] != line]
    assert (len(text), len(lines), changed[:1]) == (FIXTURE["bytes"], FIXTURE["lines"], [])
    assert hashlib.sha256(text).hexdigest() == FIXTURE["sha256"]
