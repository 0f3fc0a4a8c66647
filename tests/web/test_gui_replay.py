"""Replay of a stored flight in the Fly view (issue 24, sec 3), in headless chromium against a real server."""

from __future__ import annotations

import math
import re

import pytest
import sqlalchemy as sa
from playwright.sync_api import expect

from server.db.engine import make_engine
from server.db.models import Flight, samples
from tests.waiting import wait_until
from tests.web.test_gui import wait_js

SCRUB_TO_S = 12.34  # on the timeline's 0.02 s steps


@pytest.fixture(scope="module")
def stored_flight(server) -> int:
    """A simulator flight of 30 s or more, flown in closed loop at 10x through the REST API and stopped; a live
    one runs on."""
    flight_id = server.start_sim()["flight_id"]
    server.call("PUT", "/api/session/sim", json={"time_warp": 10}).raise_for_status()
    server.call("PUT", "/api/session/mode", json={  # a climb, a turn and a speed: readouts that change
        "mode": "closed_loop", "setpoints": {"height_m": 3.0, "yaw_deg": 40, "u_mps": 0.5}}).raise_for_status()
    wait_until(lambda: server.call("GET", f"/api/flights/{flight_id}").json()["sample_count"] >= 1500, 60,
               "30 s of the simulator's flight stored")
    server.start_sim()  # ends it (completed) and starts the live session the replay runs over
    return flight_id


def stored_at(server, flight_id: int, t: float) -> dict:
    """The stored sample shown at replay time t: the last one at or before it."""
    doc = server.call("GET", f"/api/flights/{flight_id}/samples", params={
        "t_from": t - 1, "t_to": t, "columns": "height_m,yaw_deg,thrust1_n"}).json()
    return {c: doc["data"][c][-1] for c in doc["columns"]}


def test_a_stored_flight_replays_scrubs_and_changes_speed_and_commands_are_off(operator, server, stored_flight):
    page = operator.page
    live_id = server.call("GET", "/api/session").json()["flight_id"]
    operator.tab("flights")
    page.locator(f"#flights-table tbody tr[data-id='{stored_flight}']").click()
    expect(page.locator("#flight-title")).to_have_text(re.compile(f"Flight {stored_flight}:"))
    page.click("#btn-flight-replay")
    expect(page.locator("#tab-fly")).to_be_visible()
    expect(page.locator("#replay-bar")).to_be_visible()
    expect(page.locator("#replay-title")).to_contain_text(f"Replay of flight {stored_flight} (sim")
    expect(page.locator("#replay-note")).to_contain_text(f"live session (flight {live_id}) keeps running")
    expect(page.locator(".fly-plots h3")).to_have_text("Replay plots")
    for control in ("#mode-buttons button[data-mode=manual]", "#btn-stop", "#btn-connect", "#btn-sim-pause", "#joy-enable"):
        expect(page.locator(control)).to_be_disabled()
        expect(page.locator(control)).to_have_attribute("title", re.compile(f"replaying flight {stored_flight}: commands are off"))
    expect(page.locator("td[data-r=t_s]")).to_have_text("0.0 s")  # paused at the start

    # play at 1x, then at 10x: the replay clock runs at the speed chosen
    page.click("#btn-replay-play")
    expect(page.locator("#btn-replay-play")).to_have_text("Pause")
    wait_js(page, "window.airshipGs.replay.t > 0.5", "the replay to play")
    page.select_option("#replay-speed", "10")
    start = page.evaluate("[window.airshipGs.replay.t, performance.now()]")
    wait_js(page, f"window.airshipGs.replay.t > {start[0] + 8}", "8 s of flight replayed")
    t1, now1 = page.evaluate("[window.airshipGs.replay.t, performance.now()]")
    rate = (t1 - start[0]) / ((now1 - start[1]) / 1000)
    assert rate > 4, f"the replay ran at {rate:.1f}x after choosing 10x"
    wait_js(page, "window.airshipGs.plots.plots.every((p) => p.version > 0 && p.plot.data[0].length > 0)",
            "every plot drawn from the replay")
    assert page.evaluate("window.airshipGs.plots.window === window.airshipGs.replay.window")
    page.click("#btn-replay-play")
    expect(page.locator("#btn-replay-play")).to_have_text("Play")

    # scrub: the readouts show the stored sample at the time scrubbed to
    page.evaluate(f"""() => {{ const r = document.getElementById('replay-time');
        r.value = '{SCRUB_TO_S}'; r.dispatchEvent(new Event('input')); }}""")
    wait_js(page, f"Math.abs(window.airshipGs.replay.t - {SCRUB_TO_S}) < 0.011", f"the scrub to {SCRUB_TO_S} s")
    stored = stored_at(server, stored_flight, page.evaluate("window.airshipGs.replay.t"))
    expect(page.locator("td[data-r=t_s]")).to_have_text(f"{stored['t_s']:.1f} s")
    expect(page.locator("td[data-r=height_m]")).to_have_text(f"{stored['height_m']:.2f} m")
    expect(page.locator("td[data-r=yaw_deg]")).to_have_text(f"{stored['yaw_deg']:.1f} deg")
    assert page.evaluate("window.airshipGs.replay.current.thrust1_n") == pytest.approx(stored["thrust1_n"])
    assert stored["height_m"] > 0.3 and abs(stored["yaw_deg"]) > 2  # values that moved: not the initial zeros
    plot_t = page.evaluate("window.airshipGs.replay.window.last('t_s')")
    assert plot_t == pytest.approx(stored["t_s"])  # the plots and trail end at the scrubbed time
    expect(page.locator("#replay-clock")).to_contain_text(f"t {SCRUB_TO_S:.2f} s")

    # a plot added in replay draws the replayed samples of its column, up to the scrubbed time
    root = page.locator("#fly-custom-plots")
    root.locator(".cp-columns").select_option(["fx_thrust_n"])
    root.locator(".cp-add").click()
    wait_js(page, f"window.airshipGs.flyCustom.plots[0]?.plot.data[0].at(-1) === {stored['t_s']}",
            "the added plot drawn from the replay")
    fx = page.evaluate("window.airshipGs.flyCustom.plots[0].plot.data[1].at(-1)")
    assert fx == pytest.approx(page.evaluate("window.airshipGs.replay.current.fx_thrust_n"))

    page.locator("#replay-time").hover()  # scrolled into view, the pointer at its middle
    expect(page.locator("#replay-hover")).to_have_text(re.compile(r"cursor: t \d+\.\d\d s"))
    page.screenshot(path="/tmp/replay.png", full_page=False)

    # back to live: the live session's samples again, the commands as the token allows
    page.click("#btn-replay-exit")
    expect(page.locator("#replay-bar")).to_be_hidden()
    expect(page.locator("#mode-buttons button[data-mode=manual]")).to_be_enabled()
    expect(page.locator("#joy-enable")).to_be_enabled()
    expect(page.locator(".fly-plots h3")).to_have_text("Live plots")
    wait_js(page, f"window.airshipGs.plots.window === window.airshipGs.samples && "
                  f"window.airshipGs.state.latest?.flight_id === {live_id}", "the live view again")
    assert operator.errors == []


@pytest.fixture(scope="module")
def hour_flight(server) -> int:
    """A stored one-hour 50 Hz flight (180,000 samples) written into the server's database."""
    ticks = 3600 * 50
    engine = make_engine(f"sqlite:///{(server.data_dir / 'airship-gs.sqlite3').as_posix()}")
    with engine.begin() as conn:
        flight_id = conn.execute(sa.insert(Flight).values(
            status="completed", source="sim", config={}, gains={}, sample_count=ticks,
            duration_s=ticks * 0.02)).inserted_primary_key[0]
        rows = [{"flight_id": flight_id, "seq": i, "t_s": i * 0.02, "mode": "closed_loop",
                 "height_m": 10 + math.sin(i * 0.02 / 60), "yaw_deg": (i * 0.02) % 360 - 180} for i in range(ticks)]
        for k in range(0, ticks, 20_000):
            conn.execute(samples.insert(), rows[k:k + 20_000])
    engine.dispose()
    return flight_id


def test_an_hour_long_flight_scrubs_without_loading_it_all(operator, server, hour_flight):
    page = operator.page
    operator.tab("flights")
    page.locator(f"#flights-table tbody tr[data-id='{hour_flight}']").click()
    expect(page.locator("#flight-title")).to_have_text(re.compile(f"Flight {hour_flight}:"))
    page.click("#btn-flight-replay")
    expect(page.locator("#replay-title")).to_contain_text(f"Replay of flight {hour_flight}")
    expect(page.locator("#replay-clock")).to_contain_text("of 0.0 to 3600.0 s")
    for t in (3000.0, 1234.56, 3599.98):
        page.evaluate(f"""() => {{ const r = document.getElementById('replay-time');
            r.value = '{t}'; r.dispatchEvent(new Event('input')); }}""")
        stored = stored_at(server, hour_flight, t)
        expect(page.locator("td[data-r=height_m]")).to_have_text(f"{stored['height_m']:.2f} m")
        expect(page.locator("td[data-r=yaw_deg]")).to_have_text(f"{stored['yaw_deg']:.1f} deg")
        held = page.evaluate("window.airshipGs.replay.rows.length")
        assert held <= (125 + 30) * 50 + 2, f"{held} samples held at t {t}: more than the window around it"
    page.evaluate("""() => { const r = document.getElementById('replay-time');
        r.value = '600'; r.dispatchEvent(new Event('input')); }""")
    page.select_option("#replay-speed", "20")
    page.click("#btn-replay-play")
    wait_js(page, "window.airshipGs.replay.t > 640", "40 s of the hour replayed at 20x")
    held = page.evaluate("window.airshipGs.replay.rows.length")
    assert held <= (125 + 90) * 50 + 2, f"{held} samples held while playing at 20x"
    page.click("#btn-replay-exit")
    assert operator.errors == []
