"""The Flights page's Calibrate panel in Debian's headless chromium against a real server: a stored
flight calibrated (progress, table, before/after plots) and its result saved as a preset that the
session form then offers."""

from __future__ import annotations

import re

import pytest
from conftest import Page
from playwright.sync_api import expect

from bench.gui_harness import GuiServer
from server.db.engine import make_engine
from tests.server.test_calibrate import SPEED_STEPS, store_flight

CALIBRATION_MS = 300_000  # a fresh clone compiles the identification's kernels on the first job


@pytest.fixture(scope="module")
def calib_server(tmp_path_factory):
    """A server of its own (no session running) with one stored flight, flown headless."""
    with GuiServer(tmp_path_factory.mktemp("gui-calibrate")) as srv:
        engine = make_engine(f"sqlite:///{(srv.data_dir / 'airship-gs.sqlite3').as_posix()}")
        srv.flight_id = store_flight(engine, SPEED_STEPS, preset="mk2")
        engine.dispose()
        yield srv


@pytest.fixture
def page(browser, calib_server):
    page = Page(browser, calib_server, calib_server.token)
    yield page
    page.context.close()


def test_a_stored_flight_is_calibrated_and_saved_as_a_preset_the_session_form_offers(page, calib_server):
    p = page.page
    page.tab("flights")
    row = p.locator(f"#flights-table tbody tr[data-id='{calib_server.flight_id}']")
    row.click()
    expect(p.locator("#flight-title")).to_have_text(re.compile(f"Flight {calib_server.flight_id}"))
    expect(p.locator("#calib-keys input[value='C_d']")).to_be_checked()  # the default choice
    for key in ("m22", "k_omega", "r_cg.z", "J.zz", "tau_thrust"):
        expect(p.locator(f"#calib-keys input[value='{key}']")).not_to_be_checked()
    p.fill("#calib-from", "20")
    p.fill("#calib-to", "10")
    expect(p.locator("#btn-calibrate")).to_be_disabled()
    expect(p.locator("#calib-status")).to_contain_text("from must be before to")
    p.fill("#calib-from", "2")
    p.fill("#calib-to", "30")
    expect(p.locator("#btn-calibrate")).to_be_enabled()
    p.click("#btn-calibrate")
    expect(p.locator("#calib-progress")).to_be_visible()  # the job's progress, until it is done
    table = p.locator("#calib-table")
    expect(table).to_be_visible(timeout=CALIBRATION_MS)
    expect(p.locator("#calib-progress")).to_be_hidden()
    c_d = table.locator("tbody tr[data-key='C_d'] td")
    expect(c_d).to_have_count(5)  # key, preset, fitted, interval, verdict
    expect(c_d.nth(1)).to_have_text("0.67")  # the Mk-II's
    expect(c_d.nth(2)).to_have_text(re.compile(r"^\d"))
    expect(c_d.nth(3)).to_contain_text("\u2026")
    expect(c_d.nth(4)).not_to_be_empty()
    plot = p.locator("#calib-plots img").first
    expect(plot).to_be_visible()
    p.wait_for_function("[...document.querySelectorAll('#calib-plots img')].every((i) => i.complete && i.naturalWidth > 0)")
    page.screenshot("calibrate")

    expect(p.locator("#calib-save-row")).to_be_visible()
    p.fill("#calib-name", "bad name")
    expect(p.locator("#btn-calib-save")).to_be_disabled()
    p.fill("#calib-name", "gui-fit")
    p.click("#btn-calib-save")
    expect(p.locator("#calib-saved")).to_contain_text("saved as preset gui-fit")
    expect(p.locator("#sim-preset option[value='gui-fit']")).to_have_count(1)
    for builtin in ("mk2", "flight-2012-04-12", "flight-2012-04-15"):
        expect(p.locator(f"#sim-preset option[value='{builtin}']")).to_have_count(1)
    saved = {x["name"]: x for x in calib_server.call("GET", "/api/presets").json()["presets"]}["gui-fit"]
    assert "C_d" in saved["params"] and saved["base"] == "mk2"
    assert f"flight {calib_server.flight_id}" in saved["note"]

    # a fresh page lists it too (from GET /api/presets at start)
    again = Page(page.page.context.browser, calib_server, calib_server.token)
    try:
        expect(again.page.locator("#sim-preset option[value='gui-fit']")).to_have_count(1)
        assert again.errors == []
    finally:
        again.context.close()
    assert page.errors == []
