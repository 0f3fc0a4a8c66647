"""Compare flights (issue 24, sec 5): overlaid columns, gain snapshots with the differences marked, the mission
metrics table, and a flight's gains copied to the pending gains; in headless chromium against a real server."""

from __future__ import annotations

import copy
import math
import re

import pytest
import sqlalchemy as sa
from playwright.sync_api import expect

from server.db.engine import make_engine
from server.db.models import Flight
from tests.waiting import wait_until
from tests.web.test_gui import wait_js
from tests.web.test_gui_replay import stored_flight  # noqa: F401  (a fixture)


def flat(doc: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in doc.items():
        path = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(flat(v, path))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[path] = v
    return out


def duration(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


@pytest.fixture(scope="module")
def second_flight(server, stored_flight) -> tuple[int, str, float]:  # noqa: F811
    """Another flight, flown at 10x to other setpoints, whose stored gain snapshot differs in one gain (written
    in the database: the gains a flight starts with are the session's, the same for both here)."""
    flight_id = server.start_sim()["flight_id"]
    server.call("PUT", "/api/session/sim", json={"time_warp": 10}).raise_for_status()
    server.call("PUT", "/api/session/mode", json={
        "mode": "closed_loop", "setpoints": {"height_m": 2.0, "yaw_deg": -30, "u_mps": 0.3}}).raise_for_status()
    wait_until(lambda: server.call("GET", f"/api/flights/{flight_id}").json()["sample_count"] >= 1000, 60,
               "20 s of the second flight stored")
    server.start_sim()
    gains = server.call("GET", f"/api/flights/{flight_id}").json()["gains"]
    path = sorted(p for p in flat(gains) if p.startswith("height."))[0]
    loop, term = path.split(".", 1)
    changed = copy.deepcopy(gains)
    changed[loop][term] = round(changed[loop][term] + 0.125, 6)
    engine = make_engine(f"sqlite:///{(server.data_dir / 'airship-gs.sqlite3').as_posix()}")
    with engine.begin() as conn:
        conn.execute(sa.update(Flight).where(Flight.id == flight_id).values(gains=changed))
    engine.dispose()
    return flight_id, path, changed[loop][term]


def test_two_flights_compared_side_by_side_and_gains_copied_to_pending(operator, server, stored_flight, second_flight):  # noqa: F811
    other, path, other_value = second_flight
    page = operator.page
    operator.tab("flights")
    expect(page.locator("#btn-compare")).to_be_disabled()
    expect(page.locator("#compare-reason")).to_contain_text("pick two or more flights")
    for fid in (stored_flight, other):
        page.locator(f"#flights-table tbody tr[data-id='{fid}'] input.compare-pick").check()
    expect(page.locator("#flight-title")).to_have_text("Select a flight")  # picking does not open a flight
    expect(page.locator("#compare-reason")).to_have_text(f"flights {stored_flight}, {other}")
    page.click("#btn-compare")

    metrics = page.locator("#compare-metrics tbody tr")
    expect(metrics).to_have_count(2)
    for i, fid in enumerate((stored_flight, other)):
        m = server.call("GET", f"/api/flights/{fid}/metrics").json()
        cells = metrics.nth(i).locator("td")
        expect(cells.nth(0)).to_have_text(str(fid))
        expect(cells.nth(3)).to_have_text(duration(m["time_s"]))
        expect(cells.nth(6)).to_have_text(f"{m['energy_ns']:.1f}")
        assert m["energy_ns"] > 10 and m["time_s"] > 19

    diff = page.locator("#compare-gains tbody tr.diff")
    expect(diff).to_have_count(1)  # only the gain changed, marked
    expect(diff).to_have_attribute("data-path", path)
    expect(diff.locator("td").nth(2)).to_have_text(str(other_value))
    assert page.locator("#compare-gains tbody tr").count() == len(flat(server.call(
        "GET", f"/api/flights/{other}").json()["gains"]))

    wait_js(page, "window.airshipGs.compare.plot?.series.length === 3", "both flights' height on one plot")
    aligned = page.evaluate("window.airshipGs.compare.aligned")
    assert aligned[0][0] == 0  # both from their starts
    for series, fid in zip(aligned[1:], (stored_flight, other)):
        heights = server.call("GET", f"/api/flights/{fid}/samples", params={
            "columns": "height_m", "max_points": 3000}).json()["data"]["height_m"]
        assert [v for v in series if v is not None] == heights  # each flight's own samples, overlaid
    page.select_option("#compare-align", "first_waypoint")  # neither flew a mission: said, and at their starts
    expect(page.locator("#compare-plot .u-title")).to_have_text(
        f"height_m, aligned at the first waypoint (at the start: flight {stored_flight}, {other}, no waypoint reached)")
    page.select_option("#compare-align", "start")
    expect(page.locator("#compare-plot .u-title")).to_have_text("height_m, aligned at the flights' starts")
    page.locator("#compare").scroll_into_view_if_needed()
    page.screenshot(path="/tmp/compare.png", full_page=False)

    page.locator(f"#compare-gains button.compare-copy[data-id='{other}']").click()
    expect(page.locator("#tab-tune")).to_be_visible()
    field = page.locator(f"#gains-table input[data-path='{path}']")
    expect(field).to_have_class(re.compile(r"\bpending\b"))
    assert math.isclose(float(field.input_value()), other_value)
    page.click("#btn-gains-revert")  # not applied: the live session keeps its gains
    assert operator.errors == []
