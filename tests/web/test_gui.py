"""The browser GUI in Debian's headless chromium against a real server flying the simulator (issue 5 sec 2)."""

from __future__ import annotations

import csv
import io
import re

import pytest
from PIL import Image
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError, expect

from telemetry.columns import COLUMNS
from tests.waiting import wait_until

TABS = ("fly", "tune", "mission", "joystick", "flights")
WRAP180 = "((a) => ((a + 180) % 360 + 360) % 360 - 180)"  # an angle in deg to [-180, 180), in the page


def wait_js(page, expression: str, what: str, timeout_ms: int = 30_000) -> None:
    """Wait until `expression` holds in the page (page.wait_for_function), or fail naming `what`."""
    try:
        page.wait_for_function(expression, timeout=timeout_ms)
    except PlaywrightTimeoutError:
        raise AssertionError(f"waited {timeout_ms / 1000:g} s in the page for {what}: {expression}") from None


def wait_for_link(page, timeout_ms: int = 15000) -> None:
    page.wait_for_function("document.getElementById('link-status').textContent === 'link ok'", timeout=timeout_ms)


def plots_drawn(page) -> None:
    """Every live plot drawn with samples (their time axes span the plot window from then on)."""
    wait_js(page, "window.airshipGs.plots.plots.every((p) => p.version > 0)", "every live plot drawn with samples")


def joystick_badge_over_reads(page, reads: int) -> list[str]:
    """The joystick's badge as each of its next `reads` reads of the inputs (20 a second, each reading
    the gamepads) left it: counted by wrapping navigator.getGamepads."""
    page.evaluate("""() => {
        const badge = document.getElementById('joy-state');
        window.__joyGamepads ??= navigator.getGamepads ? navigator.getGamepads.bind(navigator) : () => [];
        window.__joyReads = [];
        navigator.getGamepads = () => { window.__joyReads.push(badge.textContent); return window.__joyGamepads(); };
    }""")
    wait_js(page, f"window.__joyReads.length > {reads}", f"{reads} reads of the joystick's inputs")
    return page.evaluate(f"window.__joyReads.slice(1, {reads + 1})")  # [0]: as it was before the first


def latest(page, field: str):
    return page.evaluate(f"window.airshipGs.state.latest?.[{field!r}] ?? null")


def stored_gain(server, loop: str, term: str) -> float:
    doc = server.call("GET", "/api/session/gains").json()
    return doc["gains"][loop][term]


def test_every_view_loads_without_console_errors(operator, server):
    page = operator.page
    wait_for_link(page)
    shown = {  # what each view shows once it has loaded what it asks the server for
        "fly": lambda: (plots_drawn(page), expect(page.locator("td[data-r=t_s]")).not_to_have_text("\u2013")),
        "tune": lambda: expect(page.locator("#gains-table input[data-path='height.P']")).to_have_value(
            str(stored_gain(server, "height", "P"))),
        "mission": lambda: expect(page.locator("#missions-table tbody tr")).to_have_count(
            len(server.call("GET", "/api/missions").json())),
        "joystick": lambda: expect(page.locator("#joy-state")).to_have_text("off"),
        "flights": lambda: expect(page.locator("#flights-table tbody tr")).to_have_count(
            len(server.call("GET", "/api/flights").json())),
    }
    for tab in TABS:
        operator.tab(tab)
        expect(page.locator(f"#tab-{tab}")).to_be_visible()
        shown[tab]()
        operator.screenshot(f"view-{tab}")
    assert operator.errors == []


def test_readouts_and_plots_follow_the_simulator(operator, server):
    page = operator.page
    wait_for_link(page)
    height = latest(page, "height_m")
    server.call("PUT", "/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": height + 2}}
                ).raise_for_status()
    page.wait_for_function("window.airshipGs.state.latest?.mode === 'closed_loop'")
    h0 = page.text_content("td[data-r=height_m]")
    t0 = page.text_content("td[data-r=t_s]")
    redraws0 = page.evaluate("window.airshipGs.plots.redraws")
    expect(page.locator("td[data-r=t_s]"), "the time readout did not move").not_to_have_text(t0)
    t1 = page.text_content("td[data-r=t_s]")
    assert float(t1.split()[0]) > float(t0.split()[0])
    page.wait_for_function(f"window.airshipGs.state.latest.height_m > {height + 0.05}", timeout=20000)
    expect(page.locator("td[data-r=height_m]"), "the height readout did not follow the climb").not_to_have_text(h0)
    expect(page.locator("td[data-r=height_d_m]")).to_have_text(re.compile("^" + re.escape(f"{height + 2:.2f}")))
    wait_js(page, f"window.airshipGs.plots.redraws >= {redraws0 + 30}", "30 plot redraws")
    # the plots hold the stream at the full 50 Hz: every sample a point
    wait_js(page, "window.airshipGs.plots.plots[2].plot.data[0].length >= 60", "60 points in the height plot")
    xs = page.evaluate("window.airshipGs.plots.plots[2].plot.data[0]")
    assert len(xs) >= 60
    steps = [b - a for a, b in zip(xs[-50:], xs[-49:])]
    assert max(steps) == pytest.approx(0.02, abs=1e-6)
    heights = page.evaluate("window.airshipGs.plots.plots[2].plot.data[1]")
    assert heights[-1] == pytest.approx(latest(page, "height_m"), abs=0.5)
    operator.screenshot("fly-live")
    assert operator.errors == []


def test_adding_and_dragging_waypoints_changes_the_stored_mission(operator, server):
    page = operator.page
    operator.tab("mission")
    page.click("#btn-mission-new")
    canvas = page.locator("#plan-edit")
    box = canvas.bounding_box()
    # Playwright's click positions are in the canvas' padding box, as is the plan view's geometry
    width, height, border = page.evaluate("[...['clientWidth', 'clientHeight', 'clientLeft'].map((k) => document.getElementById('plan-edit')[k])]")
    clicks = [(width / 2 + dx, height / 2 + dy) for dx, dy in ((-120, 80), (0, -120), (150, 40))]
    for x, y in clicks:
        canvas.click(position={"x": x, "y": y})
    assert page.locator("#wp-table tbody tr").count() == 3
    page.fill("#mission-name", "gui test mission")
    page.dispatch_event("#mission-name", "change")
    page.click("#btn-mission-save")
    page.wait_for_function("document.getElementById('mission-id').textContent.startsWith('id ')")
    mission_id = int(page.text_content("#mission-id").split()[1])
    stored = server.call("GET", f"/api/missions/{mission_id}").json()
    scale = page.evaluate("window.airshipGs.editPlan.scale")
    centre = page.evaluate("window.airshipGs.editPlan.centre")
    expected = [(centre[0] - (y - height / 2) / scale, centre[1] + (x - width / 2) / scale) for x, y in clicks]
    waypoints = stored["waypoints"]
    assert len(waypoints) == 3
    for wp, (n, e) in zip(waypoints, expected):
        assert wp[0] == pytest.approx(n, abs=0.06) and wp[1] == pytest.approx(e, abs=0.06)

    # drag the second waypoint 80 px east and 40 px south
    x, y = box["x"] + border + clicks[1][0], box["y"] + border + clicks[1][1]
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y + 20, steps=4)
    page.mouse.move(x + 80, y + 40, steps=4)
    page.mouse.up()
    assert "unsaved" in page.text_content("#mission-id")
    page.click("#btn-mission-save")
    page.wait_for_function("!document.getElementById('mission-id').textContent.includes('unsaved')")
    moved = server.call("GET", f"/api/missions/{mission_id}").json()
    moved = moved["waypoints"]
    assert moved[1][1] - waypoints[1][1] == pytest.approx(80 / scale, abs=0.1)
    assert moved[1][0] - waypoints[1][0] == pytest.approx(-40 / scale, abs=0.1)
    assert moved[0] == waypoints[0] and moved[2] == waypoints[2]

    # delete the first one with a right click
    x0, y0 = clicks[0]
    canvas.click(position={"x": x0, "y": y0}, button="right")
    assert page.locator("#wp-table tbody tr").count() == 2
    operator.screenshot("mission-edited")
    assert operator.errors == []


def test_an_applied_gain_reaches_the_controller_and_a_rejected_one_says_why(operator, server):
    page = operator.page
    operator.tab("tune")
    field = page.locator("#gains-table input[data-path$='height.P']")
    field.wait_for()
    before = stored_gain(server, "height", "P")
    new = 0.55 if before != 0.55 else 0.6
    field.fill(str(new))
    assert "pending" in field.get_attribute("class")
    assert stored_gain(server, "height", "P") == before, "editing alone must not apply"
    page.click("#btn-gains-apply")
    page.wait_for_function("!document.querySelector(\"#gains-table input[data-path$='height.P']\").classList.contains('pending')")
    assert stored_gain(server, "height", "P") == pytest.approx(new)
    applied = page.text_content("[data-applied-for$='height.P']")
    assert f"{new:.4f}" in applied

    field.fill("99")
    page.click("#btn-gains-apply")
    error = page.locator("#gains-table .field-error")
    error.wait_for()
    assert "range" in error.text_content() or "99" in error.text_content()
    assert "rejected" in field.get_attribute("class")
    assert stored_gain(server, "height", "P") == pytest.approx(new), "a rejected value changed the gains"
    operator.screenshot("tune-rejected")
    assert [e for e in operator.errors if "422" not in e and "400" not in e] == []


def joystick_in_closed_loop(operator, server):
    """The operator's page on the joystick tab, stick enabled, the airship in closed loop."""
    page = operator.page
    wait_for_link(page)
    server.call("PUT", "/api/session/mode", json={"mode": "closed_loop"}).raise_for_status()
    operator.tab("joystick")
    page.check("#joy-enable")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    return page


def test_the_virtual_stick_moves_the_yaw_setpoint(operator, server):
    page = joystick_in_closed_loop(operator, server)
    page.wait_for_function("window.airshipGs.state.latest?.mode === 'closed_loop'")
    yaw0 = latest(page, "yaw_d_deg")
    stick = page.locator("#vstick").bounding_box()
    cx, cy = stick["x"] + stick["width"] / 2, stick["y"] + stick["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + stick["width"] / 2, cy, steps=5)   # full right: yaw at the full-stick rate
    page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
    rate = float(page.input_value("[data-joy=yawRate]"))
    wait_js(page, f"{WRAP180}(window.airshipGs.state.latest.yaw_d_deg - {yaw0}) > {0.5 * rate}",
            f"the stick at full right to turn the yaw setpoint {0.5 * rate:g} deg right (at {rate:g} deg/s)")
    operator.screenshot("joystick-streaming")
    page.mouse.up()
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")

    # a tab that loses focus stops streaming and says so (the browser stops reading the gamepad)
    page.evaluate("window.dispatchEvent(new Event('blur'))")
    page.wait_for_function("document.getElementById('warnings').textContent.includes('tab lost focus')")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'paused: tab not focused'")
    page.evaluate("window.dispatchEvent(new Event('focus'))")
    page.wait_for_function("!document.getElementById('warnings').textContent.includes('tab lost focus')")
    page.uncheck("#joy-enable")
    assert operator.errors == []


def download_csv(page) -> list[list[str]]:
    with page.expect_download() as info:
        page.click("#csv-link")
    path = info.value.path()
    with open(path, newline="") as f:
        return list(csv.reader(io.StringIO(f.read())))


def test_the_csv_download_holds_the_flight_log_columns(operator):
    page = operator.page
    wait_for_link(page)
    operator.tab("flights")
    page.locator("#flights-table tbody tr").first.click()
    page.locator("#csv-columns input").first.wait_for()
    page.click("#btn-cols-all")
    rows = download_csv(page)
    assert tuple(rows[0][: len(COLUMNS)]) == COLUMNS
    assert len(rows) > 10 and all(len(r) == len(rows[0]) for r in rows[1:])

    page.click("#btn-cols-none")
    for name in ("t_s", "height_m", "yaw_deg"):
        page.check(f"#csv-columns input[value={name}]")
    rows = download_csv(page)
    assert rows[0] == ["t_s", "height_m", "yaw_deg"]
    expect(page.locator("#csv-columns input:checked")).to_have_count(3)
    wait_js(page, "window.airshipGs.flights.track.sample !== null", "the flight's plots and track")
    operator.screenshot("flights")
    assert operator.errors == []


def test_without_the_token_the_gui_is_read_only_and_says_so(viewer):
    page = viewer.page
    dialog = page.locator("#token-dialog")
    dialog.wait_for()
    assert dialog.get_attribute("open") is not None, "the token is asked for on the first visit"
    viewer.screenshot("token-dialog")
    page.click("#btn-token-readonly")
    assert "read-only" in page.text_content("#auth-status")
    page.wait_for_function("document.getElementById('warnings').textContent.includes('read-only')")
    for selector in ("#btn-connect", "#btn-stop", "#mode-buttons button", "#btn-gains-apply", "#btn-mission-save", "#joy-enable"):
        for el in page.locator(selector).all():
            assert el.is_disabled(), f"{selector} is usable without the token"
    wait_for_link(page)   # viewing still works
    page.reload()
    viewer.wait_until_wired()   # main.js has run: the dialog is asked for first thing, or not at all
    assert page.locator("#token-dialog").get_attribute("open") is None, "asked for the token twice"
    assert "read-only" in page.text_content("#auth-status")
    viewer.screenshot("read-only")
    assert viewer.errors == []


def test_a_token_entered_once_is_kept(viewer, server):
    page = viewer.page
    page.locator("#token-dialog").wait_for()
    page.fill("#token-input", server.token)
    page.click("#btn-token-save")
    is_operator = "document.getElementById('auth-status').textContent === 'admin'"  # the configured token
    page.wait_for_function(is_operator)  # the dialog's close event comes after the click returns
    page.reload()
    page.wait_for_function(is_operator)
    assert not page.locator("#btn-connect").is_disabled()
    assert viewer.errors == []


def test_a_mission_exported_as_plan_imports_back_and_is_flown(operator, server):
    page = operator.page
    waypoints = [[-20.0, -20.0, -4.0], [20.0, -20.0, -4.0], [20.0, 20.0, -4.0], [-20.0, 20.0, -4.0]]   # Table 4-10
    res = server.call("POST", "/api/missions", json={"name": "table 4-10", "waypoints": waypoints})
    mission_id = res.json()["id"]
    operator.tab("mission")
    page.locator("#missions-table tbody tr", has_text="table 4-10").first.click()
    page.wait_for_function(f"document.getElementById('mission-id').textContent === 'id {mission_id}'")
    assert page.locator("#wp-table tbody tr").count() == 4

    page.select_option("#mission-export-format", "plan")
    page.click("#btn-mission-export")   # no geodetic origin yet: refused, and the GUI says why
    page.wait_for_function("document.getElementById('mission-status').textContent.startsWith('export refused')")
    assert "origin" in page.text_content("#mission-status")
    page.fill("#tile-lat", "45.5017")   # Rutherford Park, Montreal (sec 4.3)
    page.fill("#tile-lon", "-73.5673")
    with page.expect_download() as info:
        page.click("#btn-mission-export")
    plan_path = info.value.path()
    assert info.value.suggested_filename.endswith(".plan")
    page.set_input_files("#mission-import", files=[{"name": "exported.plan", "mimeType": "application/json",
                                                      "buffer": open(plan_path, "rb").read()}])
    page.wait_for_function(f"!['id {mission_id}', 'not saved'].includes(document.getElementById('mission-id').textContent)")
    imported_id = int(page.text_content("#mission-id").split()[1])
    imported = server.call("GET", f"/api/missions/{imported_id}").json()["waypoints"]
    assert len(imported) == 4
    for a, b in zip(imported, waypoints):
        assert a == pytest.approx(b, abs=0.01)

    page.click("#btn-mission-fly")
    page.wait_for_function("window.airshipGs.state.latest?.mode === 'waypoint'", timeout=15000)
    page.wait_for_function(f"window.airshipGs.state.flown?.id === {imported_id}")
    operator.tab("fly")
    page.click("#btn-plan-fit")
    wait_js(page, "!window.airshipGs.livePlan.dirty", "the live plan drawn to fit the mission")
    operator.screenshot("fly-waypoint")
    assert latest(page, "wp_index") == 1
    assert [e for e in operator.errors if "422" not in e] == []


def test_a_preset_loads_as_pending_values_and_setpoints_apply(operator, server):
    page = operator.page
    wait_for_link(page)
    server.call("PUT", "/api/session/mode", json={"mode": "closed_loop"}).raise_for_status()
    operator.tab("tune")
    page.locator("#gains-table input[data-path$='pitch.P']").wait_for()
    page.select_option("#gain-preset", "as_in_8")
    page.click("#btn-preset-load")
    pitch = page.locator("#gains-table input[data-path='pitch.P']")
    assert pitch.input_value() == "0.28" and "pending" in pitch.get_attribute("class")
    assert stored_gain(server, "pitch", "P") != 0.28
    page.click("#btn-gains-apply")
    page.wait_for_function("!document.querySelector(\"#gains-table input[data-path='pitch.P']\").classList.contains('pending')")
    preset = server.call("GET", "/api/session/gains").json()["presets"]["as_in_8"]
    for loop in ("roll", "pitch", "height", "speed"):
        for term in ("P", "I", "D"):
            assert stored_gain(server, loop, term) == pytest.approx(preset[loop][term])

    page.fill("#gains-table input.setpoint[data-path='setpoint.height_m']", "3.5")
    page.fill("#gains-table input.setpoint[data-path='setpoint.yaw_deg']", "45")
    page.click("#btn-setpoints-apply")
    page.wait_for_function("window.airshipGs.state.latest?.height_d_m === 3.5")
    assert latest(page, "yaw_d_deg") == pytest.approx(45)
    page.fill("#gains-table input[data-path='iterm.height']", "1.73")
    page.click("#btn-iterms")
    events = server.call("GET", f"/api/flights/{latest(page, 'flight_id')}").json()["events"]
    assert any(e["kind"] == "gains" for e in events)
    operator.screenshot("tune-preset")
    assert operator.errors == []


def test_dragging_across_a_plot_zooms_every_plot_and_pauses(operator):
    page = operator.page
    wait_for_link(page)
    plots_drawn(page)
    over = page.locator("#plots .u-over").first.bounding_box()
    y = over["y"] + over["height"] / 2
    page.mouse.move(over["x"] + over["width"] * 0.2, y)
    page.mouse.down()
    page.mouse.move(over["x"] + over["width"] * 0.4, y, steps=5)
    page.mouse.up()
    assert page.text_content("#btn-plot-pause") == "Resume"
    ranges = page.evaluate("window.airshipGs.plots.plots.map((p) => [p.plot.scales.x.min, p.plot.scales.x.max])")
    assert all(r == ranges[0] for r in ranges), "the plots did not zoom together"
    assert ranges[0][1] - ranges[0][0] == pytest.approx(0.2 * 60, rel=0.1)
    redraws, frames, version = page.evaluate(
        "[window.airshipGs.plots.redraws, window.airshipGs.frameStats.frames, window.airshipGs.samples.version]")
    wait_js(page, f"window.airshipGs.frameStats.frames >= {frames + 30} && window.airshipGs.samples.version >= {version + 25}",
            "30 frames and 25 samples while paused")   # a live plot would have redrawn on them
    assert page.evaluate("window.airshipGs.plots.redraws") == redraws, "a paused plot kept redrawing"
    page.click("#btn-plot-pause")   # resume: every plot back on the whole window
    page.wait_for_function("window.airshipGs.plots.plots.every((p) => Math.abs(p.plot.scales.x.max - p.plot.scales.x.min - 60) < 1e-6)")
    assert page.evaluate("window.airshipGs.plots.redraws") > redraws
    assert operator.errors == []


GAMEPAD_STUB = """
window.__pad = { id: 'test pad', connected: true, axes: [0, 0, 0, 0], buttons: Array.from({ length: 8 }, () => ({ pressed: false, value: 0 })) };
navigator.getGamepads = () => [window.__pad];
"""


def test_a_gamepad_streams_setpoints_only_with_the_dead_man_held(browser, server):
    from conftest import Page

    server.call("PUT", "/api/session/mode", json={"mode": "closed_loop"}).raise_for_status()
    operator = Page(browser, server, server.token, init_script=GAMEPAD_STUB)
    try:
        page = operator.page
        wait_for_link(page)
        operator.tab("joystick")
        page.check("#joy-enable")
        page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
        page.evaluate("window.__pad.axes[0] = 1; window.__pad.axes[1] = -0.04")   # full yaw; speed within the dead-zone
        shown = joystick_badge_over_reads(page, 10)
        assert shown == ["dead-man released"] * 10, f"streamed without the dead-man: {shown}"
        yaw0 = latest(page, "yaw_d_deg")
        page.evaluate("window.__pad.buttons[0].pressed = true")
        page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
        wait_js(page, f"{WRAP180}(window.airshipGs.state.latest.yaw_d_deg - {yaw0}) > 10",
                "the gamepad's full yaw to turn the yaw setpoint 10 deg")
        assert latest(page, "u_d_mps") == pytest.approx(0, abs=1e-9)
        page.evaluate("window.__pad.buttons[0].pressed = false")
        page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
        page.uncheck("#joy-enable")
        assert operator.errors == []
    finally:
        operator.context.close()


def test_the_keyboard_fallback_needs_space_as_the_dead_man(operator, server):
    page = joystick_in_closed_loop(operator, server)
    page.locator("#vstick").focus()   # keys typed into an input field are not stick commands
    page.keyboard.down("w")
    shown = joystick_badge_over_reads(page, 10)
    assert shown == ["dead-man released"] * 10, f"W streamed without the dead-man: {shown}"
    page.keyboard.down(" ")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
    page.wait_for_function("window.airshipGs.state.latest?.u_d_mps > 1")   # W: full forward speed
    max_speed = float(page.input_value("[data-joy=maxSpeed]"))
    assert latest(page, "u_d_mps") == pytest.approx(max_speed)
    page.keyboard.up(" ")
    page.keyboard.up("w")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    page.uncheck("#joy-enable")
    assert operator.errors == []


def _solid_png(rgb: tuple[int, int, int], size: int = 256) -> bytes:
    """A one-colour PNG (a stand-in map tile)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    rows = b"".join(b"\0" + bytes(rgb) * size for _ in range(size))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def test_map_tiles_from_a_tile_url_are_drawn_under_the_grid(operator):
    import math

    page = operator.page
    requested: list[tuple[int, int, int]] = []
    tile = _solid_png((40, 160, 60))

    def serve_tile(route):
        z, x, y = route.request.url.rstrip(".png").split("/")[-3:]
        requested.append((int(z), int(x), int(y)))
        route.fulfill(status=200, content_type="image/png", body=tile)

    page.route("http://tiles.invalid/**", serve_tile)   # answered here: no network
    operator.tab("mission")
    lat, lon = 45.5017, -73.5673
    page.fill("#tile-lat", str(lat))
    page.fill("#tile-lon", str(lon))
    page.fill("#tile-url", "http://tiles.invalid/{z}/{x}/{y}.png")
    page.dispatch_event("#tile-url", "change")
    page.evaluate("(() => { const v = window.airshipGs.editPlan; v.follow = false; v.centre = [0, 0]; v.scale = 8; v.dirty = true; })()")
    page.wait_for_function("document.getElementById('plan-edit') && window.airshipGs.editPlan.size.w > 0")

    def most_drawn() -> tuple[int, int, int]:
        shot = Image.open(io.BytesIO(page.locator("#plan-edit").screenshot())).convert("RGB")
        return max(shot.getcolors(maxcolors=1 << 24))[1]
    wait_until(lambda: most_drawn() == (40, 160, 60), 15, "the tiles drawn under the grid", interval_s=0.1)
    z = {r[0] for r in requested}
    assert len(z) == 1
    (zoom,) = z
    metres_per_px = 156543.03 * math.cos(math.radians(lat)) / 2 ** zoom
    assert 1 / 8 / 2 < metres_per_px < 1 / 8 * 2, "tiles of the wrong zoom level for 8 px/m"
    n = 2 ** zoom
    origin_tile = (int((lon + 180) / 360 * n), int((1 - math.asinh(math.tan(math.radians(lat))) / math.pi) / 2 * n))
    assert (zoom, *origin_tile) in requested, "the tile under the origin was not asked for"
    operator.screenshot("mission-tiles")
    assert operator.errors == []
