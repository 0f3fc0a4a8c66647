"""Importing a .tlog or a flight-log CSV as a stored flight: POST /api/flights/import on a real server
(uvicorn, an SQLite file) and `airship-gs import`; a quadcopter's tlog written with pymavlink."""

from __future__ import annotations

import csv
import io

import pytest

from cli.main import main
from telemetry.mavlink.tlogread import read_tlog
from tests.mavlink.tlogs import sequence_gaps, write_quad_tlog

from .conftest import AUTH


@pytest.fixture(scope="module")
def quad_tlog(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "quad-flight.tlog"
    written = write_quad_tlog(path, seconds=300.0, silent=(150.0, 156.0), bad_crc_every=797)
    log = read_tlog(path)
    written["samples"] = len(log.samples)  # one per ATTITUDE that arrived whole
    written["bad_crc_read"] = log.counters.bad_crc
    assert written["attitude"] - written["dropped"] - written["bad_crc"] <= written["samples"] < written["attitude"]
    return path, written


def _post(api, file_name: str, content: bytes, **form):
    return api.post("/api/flights/import", files={"file": (file_name, content, "application/octet-stream")}, data=form)


def _tlogs(server) -> set[str]:
    folder = server.settings.data_dir / "tlogs"
    return {p.name for p in folder.iterdir()} if folder.is_dir() else set()


@pytest.mark.backends("sqlite", "postgresql")
def test_a_tlog_is_stored_as_a_flight_like_a_live_one(server, api, quad_tlog):
    path, written = quad_tlog
    r = _post(api, path.name, path.read_bytes(), name="field day 3")
    assert r.status_code == 201, r.text
    result = r.json()
    flight_id = result["flight_id"]
    assert result["format"] == "tlog" and result["samples"] == written["samples"]
    counters = result["counters"]  # a frame with a bad CRC is lost: a gap of the frames read
    assert counters["drops"] == sequence_gaps(path) + counters["bad_crc"] and counters["bad_crc"] > 0
    flight = api.get(f"/api/flights/{flight_id}").json()
    assert flight["source"] == "import" and flight["source_detail"] == "field day 3"
    assert flight["status"] == "completed" and flight["sample_count"] == result["samples"]
    assert flight["config"]["import"]["file"] == "quad-flight.tlog"
    assert flight["config"]["import"]["origin_source"] == "first_fix"
    assert flight["duration_s"] == pytest.approx(300.0, abs=0.5)
    kinds = [e["kind"] for e in flight["events"]]
    assert {"import", "link_up", "link_lost", "link_restored", "statustext", "vehicle_mode", "origin"} <= set(kinds)
    modes = [e["data"]["to"] for e in flight["events"] if e["kind"] == "vehicle_mode"]
    assert modes[:3] == ["other:STABILIZE", "other:LOITER", "other:AUTO"]
    warnings = {e["data"]["code"] for e in flight["events"] if e["kind"] == "warning"}
    assert "no_origin" in warnings  # before the GPS fix, as the live station warns
    lost = next(e for e in flight["events"] if e["kind"] == "link_lost")
    assert lost["t_s"] == pytest.approx(152.0, abs=1.0) and lost["data"]["level"] == "warning"
    # the raw log is the flight's link.tlog, byte for byte
    tlog = api.get(f"/api/flights/{flight_id}/link.tlog")
    assert tlog.status_code == 200 and tlog.content == path.read_bytes()
    # the samples: positions only after the fix, within the flight's extent; the tlog's clock
    rows = list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{flight_id}/log.csv").text)))
    assert len(rows) == result["samples"]
    placed = [r for r in rows if r["north_m"]]
    assert placed and all(float(r["t_s"]) >= 20.0 for r in placed)
    assert all(-1.0 < float(r["north_m"]) < 31.0 and -1.0 < float(r["east_m"]) < 21.0 for r in placed)
    assert float(rows[-1]["t_s"]) == pytest.approx(299.75, abs=0.01)


@pytest.mark.backends("sqlite", "postgresql")
def test_a_flight_log_csv_imports_with_its_samples_and_modes(server, api, quad_tlog):
    path, _ = quad_tlog
    first = _post(api, path.name, path.read_bytes()).json()
    text = api.get(f"/api/flights/{first['flight_id']}/log.csv").text
    r = _post(api, "exported.csv", text.encode())
    assert r.status_code == 201, r.text
    again = r.json()
    assert again["format"] == "csv" and again["samples"] == first["samples"] and again["messages"] == 0
    flight = api.get(f"/api/flights/{again['flight_id']}").json()
    assert flight["source_detail"] == "exported.csv"
    assert [e["data"]["to"] for e in flight["events"] if e["kind"] == "vehicle_mode"][:2] == \
        ["other:STABILIZE", "other:LOITER"]
    assert api.get(f"/api/flights/{again['flight_id']}/log.csv").text == text
    assert api.get(f"/api/flights/{again['flight_id']}/link.tlog").status_code == 404


@pytest.mark.parametrize(("name", "content", "field"), [
    ("empty.tlog", b"", "file"),
    ("noise.tlog", bytes(range(7, 250)) * 40, "file"),
    ("text.tlog", b"hello, this is not MAVLink\n" * 100, "file"),
    ("no-time.csv", b"mode,north_m\nidle,1.0\n", "t_s"),
    ("bad-cell.csv", b"t_s,north_m\n0.0,abc\n", "north_m"),
])
def test_bad_files_are_422_naming_the_field_and_store_nothing(server, api, name, content, field):
    before = len(api.get("/api/flights", params={"limit": 1000}).json())
    tlogs = _tlogs(server)
    r = _post(api, name, content)
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith(f"{field}:") and "\n" not in r.json()["detail"]
    assert len(api.get("/api/flights", params={"limit": 1000}).json()) == before
    assert _tlogs(server) == tlogs


def test_import_needs_the_operator_token_and_a_good_origin(server, quad_tlog):
    path, _ = quad_tlog
    with server.client(token=None) as anonymous:
        assert _post(anonymous, path.name, path.read_bytes()).status_code == 401
    with server.client() as api:
        r = _post(api, path.name, path.read_bytes(), origin="91,0,0")
        assert r.status_code == 422 and r.json()["detail"].startswith("origin:")
        r = _post(api, path.name, path.read_bytes(), origin="-35.3632621,149.1652374,584")
        assert r.status_code == 201
        flight = api.get(f"/api/flights/{r.json()['flight_id']}").json()
        assert flight["config"]["import"]["origin_source"] == "configured"
        assert "no_origin" not in {e["data"].get("code") for e in flight["events"] if e["kind"] == "warning"}
    assert AUTH


def test_the_cli_imports_and_refuses_bad_files_with_one_line(tmp_path, monkeypatch, capsys, quad_tlog):
    path, written = quad_tlog
    monkeypatch.setenv("AIRSHIP_GS_DATA_DIR", str(tmp_path / "data"))
    db = f"sqlite:///{(tmp_path / 'gs.sqlite3').as_posix()}"
    assert main(["import", str(path), "--db", db, "--name", "quad", "--origin=-35.36,149.16,584"]) == 0
    out = capsys.readouterr().out
    assert "as flight 1 (tlog)" in out and f"{written['samples']} samples" in out
    assert f"frames missing from the sequence, {written['bad_crc_read']} bad CRC" in out
    assert (tmp_path / "data" / "tlogs" / "flight-1.tlog").read_bytes() == path.read_bytes()
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 1000)
    for argv in (["import", str(junk), "--db", db], ["import", str(tmp_path / "missing.tlog"), "--db", db],
                 ["import", str(path), "--db", db, "--origin", "north"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("airship-gs import: error: ") and err.count("\n") == 1, err
    assert sorted(p.name for p in (tmp_path / "data" / "tlogs").iterdir()) == ["flight-1.tlog"]
