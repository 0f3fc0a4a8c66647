"""The GUI in the situations an operator meets in flight: blank fields, the yaw-rate loop, a restarted
session, the joystick keys, refused setpoints, a paused simulator, a deleted mission, the CSV download."""

from __future__ import annotations

import contextlib
import io

import pytest
from conftest import Page
from playwright.sync_api import expect
from test_gui import WRAP180, latest, plots_drawn, wait_for_link, wait_js

GAINS_FIELD = "#gains-table input[data-path='{}']"
SETPOINT = "#gains-table input.setpoint[data-path='setpoint.{}']"


def closed_loop(server, page) -> None:
    server.call("PUT", "/api/session/mode", json={"mode": "closed_loop"}).raise_for_status()
    page.wait_for_function("window.airshipGs.state.latest?.mode === 'closed_loop'")


def closed_loop_page(operator, server):
    """The operator's page, once the link is up and the session flies in closed loop."""
    wait_for_link(operator.page)
    closed_loop(server, operator.page)
    return operator.page


def server_mode(server) -> str | None:
    return server.call("GET", "/api/session").json().get("mode")


def test_a_blank_manual_thrust_is_refused_and_an_edited_one_stays_pending(operator, server):
    page = closed_loop_page(operator, server)
    operator.tab("tune")
    page.fill("#manual-thrust", "")
    mode_requests: list[str] = []
    page.on("request", lambda r: "/api/session/mode" in r.url and mode_requests.append(r.method))
    page.click("#mode-buttons button[data-mode=manual]")
    page.wait_for_function("document.getElementById('toast').textContent.includes('Constant thrust level (manual)')")
    assert "rejected" in page.get_attribute("#manual-thrust", "class")
    with page.expect_request(lambda r: r.method == "GET" and r.url.endswith("/api/session")):
        pass   # the page's next status poll (once a second) comes after anything the click sent
    assert mode_requests == [], "a blank thrust was sent"
    assert server_mode(server) == "closed_loop", "a blank thrust was sent"

    page.fill("#manual-thrust", "1.5")
    assert "rejected" not in page.get_attribute("#manual-thrust", "class")
    page.click("#mode-buttons button[data-mode=manual]")
    page.wait_for_function("window.airshipGs.state.latest?.mode === 'manual'")
    page.wait_for_function("window.airshipGs.state.latest?.thrust1_cmd_n === 1.5")
    assert "pending" not in page.get_attribute("#manual-thrust", "class")
    page.fill("#manual-thrust", "1.8")   # in manual mode an edit is pending until Manual applies it
    page.wait_for_function("document.getElementById('manual-thrust').classList.contains('pending')")
    assert "press Manual" in page.text_content("#manual-note")
    assert latest(page, "thrust1_cmd_n") == 1.5
    page.click("#mode-buttons button[data-mode=manual]")
    page.wait_for_function("window.airshipGs.state.latest?.thrust1_cmd_n === 1.8")
    page.wait_for_function("!document.getElementById('manual-thrust').classList.contains('pending')")
    assert page.text_content("#manual-note") == ""
    page.fill("#manual-thrust", "1.7")
    closed_loop(server, page)
    page.wait_for_function("!document.getElementById('manual-thrust').classList.contains('pending')")   # not pending outside manual
    assert operator.errors == []


def test_the_yaw_rate_loop_shows_and_gives_way_to_yaw_hold(operator, server):
    page = closed_loop_page(operator, server)
    operator.tab("tune")
    rate_field = page.locator(SETPOINT.format("yaw_rate_dps"))
    rate_field.fill("10")
    page.click("#btn-setpoints-apply")
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === 10")
    assert latest(page, "yaw_d_deg") is None, "a yaw setpoint shown as held in the yaw-rate loop"
    # the panel's next pass over the setpoints (4 a second) shows the rate tracked, and keeps the field
    expect(page.locator("[data-applied-for='setpoint.yaw_rate_dps']")).to_have_text("now 10.00 deg/s")
    assert rate_field.input_value() == "10" and "pending" not in rate_field.get_attribute("class")
    operator.tab("fly")
    page.wait_for_function("document.getElementById('yaw-loop').textContent === 'yaw rate'")
    assert page.text_content("td[data-r=yaw_rate_d_dps]") == "10.0 deg/s"
    assert page.text_content("td[data-r=yaw_d_deg]") == "\u2013"

    operator.tab("tune")   # clearing the yaw-rate field and applying: back to yaw hold
    rate_field.fill("")
    assert "pending" in rate_field.get_attribute("class")
    page.click("#btn-setpoints-apply")
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === null")
    page.wait_for_function("Number.isFinite(window.airshipGs.state.latest?.yaw_d_deg)")
    operator.tab("fly")
    page.wait_for_function("document.getElementById('yaw-loop').textContent === 'yaw hold'")

    operator.tab("tune")   # a yaw setpoint leaves the yaw-rate loop too
    rate_field.fill("-8")
    page.click("#btn-setpoints-apply")
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === -8")
    page.fill(SETPOINT.format("yaw_deg"), "30")
    page.click("#btn-setpoints-apply")
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === null")
    assert latest(page, "yaw_d_deg") == pytest.approx(30)
    expect(page.locator("[data-applied-for='setpoint.yaw_rate_dps']")).to_have_text("now: yaw hold (blank)")
    assert rate_field.input_value() == ""

    # the joystick's A/D steer the yaw even when the yaw-rate loop was running
    server.call("PUT", "/api/session/setpoints", json={"yaw_rate_dps": 10}).raise_for_status()
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === 10")
    operator.tab("joystick")
    page.check("#joy-enable")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    page.locator("#vstick").focus()
    page.keyboard.down(" ")
    page.keyboard.down("a")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
    page.wait_for_function("window.airshipGs.state.latest?.yaw_rate_d_dps === null")
    yaw0 = latest(page, "yaw_d_deg")
    wait_js(page, f"{WRAP180}(window.airshipGs.state.latest.yaw_d_deg - {yaw0}) < -5",
            "A to turn the yaw setpoint 5 deg left")
    page.keyboard.up("a")
    page.keyboard.up(" ")
    page.uncheck("#joy-enable")
    assert operator.errors == []


def test_stop_then_connect_shows_no_old_mode_and_the_new_sessions_gains(operator, server):
    page = closed_loop_page(operator, server)
    operator.tab("tune")
    height_p = page.locator(GAINS_FIELD.format("height.P"))
    height_p.wait_for()
    new = 0.55 if server.call("GET", "/api/session/gains").json()["gains"]["height"]["P"] != 0.55 else 0.6
    height_p.fill(str(new))
    page.click("#btn-gains-apply")
    page.wait_for_function(f"document.querySelector(\"[data-applied-for='height.P']\").textContent.includes('{new:.4f}')")
    assert page.text_content("#gains-status").startswith("applied")
    page.fill(GAINS_FIELD.format("pitch.P"), "0.31")   # pending when the session ends
    old_flight = latest(page, "flight_id")

    page.click("#btn-stop")
    page.wait_for_function("document.getElementById('link-status').textContent === 'no session'")
    assert page.text_content("#current-mode") == "-", "the stopped session's mode is still shown"
    assert page.text_content("#active-controller") == ""

    page.click("#btn-connect")
    page.wait_for_function(f"window.airshipGs.state.session?.flight_id > {old_flight}")
    fresh = server.call("GET", "/api/session/gains").json()["gains"]["height"]["P"]
    assert fresh != new
    page.wait_for_function(
        f"document.querySelector(\"[data-applied-for='height.P']\").textContent === 'applied {fresh:.4f}'")
    assert float(height_p.input_value()) == pytest.approx(fresh)
    assert page.locator("#tab-tune input.pending").count() == 0, "the old session's pending edits were kept"
    assert page.text_content("#gains-status") == ""
    wait_for_link(page)
    assert operator.errors == []


def test_the_joystick_keys_work_right_after_ticking_the_switch(operator, server):
    page = closed_loop_page(operator, server)
    operator.tab("joystick")
    page.click("#joy-enable")   # the checkbox has the focus now
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    page.keyboard.down(" ")
    page.keyboard.down("w")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
    page.wait_for_function("window.airshipGs.state.latest?.u_d_mps > 1")
    page.keyboard.up("w")
    page.keyboard.up(" ")
    assert page.is_checked("#joy-enable"), "Space toggled the switch"
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    page.click("#joy-enable")
    page.keyboard.press(" ")   # nor does it switch streaming on
    assert not page.is_checked("#joy-enable")
    assert operator.errors == []


def test_the_joystick_badge_shows_refused_setpoints(operator, server):
    page = operator.page
    wait_for_link(page)
    server.call("PUT", "/api/session/mode", json={"mode": "idle"}).raise_for_status()   # setpoints are refused
    operator.tab("joystick")
    page.check("#joy-enable")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'dead-man released'")
    page.locator("#vstick").focus()
    page.keyboard.down(" ")
    page.wait_for_function("document.getElementById('joy-state').textContent === 'refused by the server'")
    assert "bad" in page.get_attribute("#joy-state", "class")
    assert "closed_loop" in page.get_attribute("#joy-state", "title")
    closed_loop(server, page)
    page.wait_for_function("document.getElementById('joy-state').textContent === 'streaming'")
    page.keyboard.up(" ")
    page.uncheck("#joy-enable")
    assert operator.errors == []


def test_a_paused_simulator_says_paused_and_raises_no_link_alarm(operator):
    page = operator.page
    wait_for_link(page)
    page.click("#btn-sim-pause")
    page.wait_for_function("document.getElementById('link-status').textContent === 'paused'")
    # the badge's pass (4 a second) with no sample for 1.5 s, past the 1 s that is a lost link
    wait_js(page, "parseFloat(document.getElementById('link-age').textContent.split(' ')[2]) >= 1.5",
            "the link badge with no sample for 1.5 s")
    assert page.text_content("#link-status") == "paused"
    now = page.evaluate("import('/js/warnings.js').then((m) => m.currentWarnings().map((w) => w.text))")
    assert not any("link lost" in w for w in now) and any("paused" in w for w in now), now
    warnings = page.text_content("#warnings")
    assert "link lost" not in warnings and "paused" in warnings
    page.click("#btn-sim-resume")
    wait_for_link(page)
    assert operator.errors == []


def test_the_first_click_on_the_mission_canvas_lands_where_aimed_at_1366x768(operator):
    page = operator.page
    page.set_viewport_size({"width": 1366, "height": 768})
    operator.tab("mission")
    page.click("#btn-mission-new")
    page.evaluate("window.scrollTo(0, 0)")
    box = page.locator("#plan-edit").bounding_box()
    x, y = box["x"] + box["width"] / 2 + 80, box["y"] + box["height"] / 2 + 40
    assert y < 768
    aimed = page.evaluate(f"window.airshipGs.editPlan.toWorld({x - box['x'] - 1}, {y - box['y'] - 1})")
    page.mouse.click(x, y)
    waypoint = page.evaluate("window.airshipGs.state.mission.waypoints[0]")
    assert waypoint[0] == pytest.approx(aimed[0], abs=0.11) and waypoint[1] == pytest.approx(aimed[1], abs=0.11)
    assert operator.errors == []


def test_a_deleted_mission_is_saved_again_as_a_new_one(operator, server):
    page = operator.page
    mission_id = server.call("POST", "/api/missions", json={
        "name": "to be deleted", "waypoints": [[0, 0, -3], [10, 0, -3]]}).json()["id"]
    operator.tab("mission")
    row = page.locator("#missions-table tbody tr", has_text="to be deleted").first
    row.click()
    page.wait_for_function(f"document.getElementById('mission-id').textContent === 'id {mission_id}'")
    row.locator("button", has_text="Delete").click()
    page.wait_for_function("document.getElementById('mission-id').textContent === 'not saved'")
    assert "new mission" in page.text_content("#mission-status")
    page.click("#btn-mission-save")
    page.wait_for_function("document.getElementById('mission-status').textContent.startsWith('saved mission')")
    new_id = int(page.text_content("#mission-id").split()[1])   # (SQLite may hand out the freed id again)
    assert server.call("GET", f"/api/missions/{new_id}").json()["waypoints"] == [[0, 0, -3], [10, 0, -3]]
    assert operator.errors == []


def test_the_csv_download_is_disabled_with_a_reason_when_it_would_be_wrong(operator):
    page = operator.page
    wait_for_link(page)
    operator.tab("flights")
    link = page.locator("#csv-link")
    assert link.get_attribute("href") is None and page.text_content("#csv-reason") == "choose a flight"
    page.locator("#flights-table tbody tr").first.click()
    page.locator("#csv-columns input").first.wait_for()
    assert link.get_attribute("href") and page.text_content("#csv-reason") == ""
    page.click("#btn-cols-none")
    assert link.get_attribute("href") is None and "column" in page.text_content("#csv-reason")
    assert "disabled" in link.get_attribute("class")
    page.check("#csv-columns input[value=t_s]")
    assert "columns=t_s" in link.get_attribute("href")
    page.fill("#csv-from", "10")
    page.fill("#csv-to", "5")
    assert link.get_attribute("href") is None and "time range" in page.text_content("#csv-reason")
    page.fill("#csv-to", "20")
    assert "t_from=10" in link.get_attribute("href") and "t_to=20" in link.get_attribute("href")
    assert operator.errors == []


def test_a_wrong_token_is_refused_before_any_command(browser, server):
    page = Page(browser, server, "not-the-token")
    try:
        page.page.wait_for_function("document.getElementById('auth-status').textContent === 'token refused'")
        assert page.page.locator("#token-dialog").get_attribute("open") is not None
        assert page.page.is_disabled("#btn-connect")
    finally:
        page.context.close()


def test_the_right_token_is_shown_as_verified_with_its_role(operator):
    operator.page.wait_for_function("document.getElementById('auth-status').textContent === 'admin'")
    assert "ok" in operator.page.get_attribute("#auth-status", "class")
    assert "admin role" in operator.page.get_attribute("#auth-status", "title")


def test_a_viewers_token_leaves_the_gui_read_only_and_says_why(browser, server):
    from cli.main import main

    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main(["token", "create", "--role", "viewer", "--name", "eve",
                     "--db", f"sqlite:///{server.data_dir / 'airship-gs.sqlite3'}"]) == 0
    page = Page(browser, server, out.getvalue().strip())
    try:
        page.page.wait_for_function("document.getElementById('auth-status').textContent === 'viewer'")
        for selector in ("#btn-connect", "#btn-stop", "[data-mode=closed_loop]", "#btn-gains-apply"):
            assert page.page.is_disabled(selector), selector
            assert "viewer role" in page.page.get_attribute(selector, "title"), selector
        assert "operator role" in page.page.get_attribute("#auth-status", "title")
        assert page.page.locator("#token-dialog").get_attribute("open") is None  # the token is kept
        assert page.errors == []
    finally:
        page.context.close()


def test_a_double_click_after_zooming_returns_the_plots_to_live(operator):
    page = operator.page
    wait_for_link(page)
    plots_drawn(page)
    over = page.locator("#plots .u-over").nth(2).bounding_box()
    y = over["y"] + over["height"] / 2
    page.mouse.move(over["x"] + over["width"] * 0.2, y)
    page.mouse.down()
    page.mouse.move(over["x"] + over["width"] * 0.4, y, steps=5)
    page.mouse.up()
    assert page.evaluate("window.airshipGs.plots.paused")
    page.mouse.dblclick(over["x"] + over["width"] * 0.5, y)
    assert not page.evaluate("window.airshipGs.plots.paused")
    assert page.text_content("#btn-plot-pause") == "Pause"
    page.wait_for_function("window.airshipGs.plots.plots.every((p) => Math.abs(p.plot.scales.x.max - p.plot.scales.x.min - 60) < 1e-6)")
    assert operator.errors == []


def test_a_blank_u_d_is_not_stored_as_zero(operator):
    page = operator.page
    operator.tab("mission")
    page.click("#btn-mission-new")
    page.click("#btn-wp-add")
    page.click("#btn-wp-add")
    page.fill("#mission-ud", "")
    page.dispatch_event("#mission-ud", "change")
    assert "rejected" in page.get_attribute("#mission-ud", "class")
    assert page.evaluate("window.airshipGs.state.mission.u_d_mps") == 1
    page.click("#btn-mission-save")
    page.wait_for_function("document.getElementById('toast').textContent.startsWith('u_d')")
    assert page.text_content("#mission-id") == "not saved"
    page.fill("#mission-ud", "0.8")
    page.click("#btn-mission-save")
    page.wait_for_function("document.getElementById('mission-id').textContent.startsWith('id ')")
    assert page.evaluate("window.airshipGs.state.mission.u_d_mps") == 0.8
    assert "rejected" not in page.get_attribute("#mission-ud", "class")
    assert operator.errors == []


def test_the_top_bar_stays_in_view_at_1366x768(operator):
    page = operator.page
    page.set_viewport_size({"width": 1366, "height": 768})
    wait_for_link(page)
    page.mouse.move(600, 500)
    page.mouse.wheel(0, 600)
    page.wait_for_function("window.scrollY > 100")
    stop = page.locator("#btn-stop").bounding_box()
    assert 0 <= stop["y"] < 100, "the Stop button scrolled away"
    assert page.text_content("td[data-r=wind_e_mps]").endswith("m/s")


def test_a_reload_mid_mission_shows_the_running_session_and_its_mission(browser, server):
    server.start_sim(preset="flight-2012-04-12", sensors="sgps")
    try:
        waypoints = [[0.0, 0.0, -3.0], [15.0, 0.0, -3.0], [15.0, 15.0, -3.0]]
        mission_id = server.call("POST", "/api/missions", json={
            "name": "ghost reload", "waypoints": waypoints, "guidance": "ghost", "u_d_mps": 0.7}).json()["id"]
        server.call("POST", "/api/session/mission", json={"mission_id": mission_id}).raise_for_status()
        server.call("PUT", "/api/session/sim", json={
            "time_warp": 2, "wind": {"speed_mps": 1.5, "from_deg": 90}}).raise_for_status()
        gui = Page(browser, server, server.token)   # a page opened (or reloaded) mid-mission
        try:
            page = gui.page
            page.wait_for_function(f"window.airshipGs.state.flown?.id === {mission_id}")
            assert page.evaluate("window.airshipGs.state.flown.waypoints") == waypoints
            assert page.evaluate("window.airshipGs.state.flown.guidance") == "ghost"
            page.wait_for_function("document.getElementById('active-controller').textContent.includes('ghost-vehicle')")
            assert page.input_value("#sim-warp") == "2"
            assert page.input_value("#sim-preset") == "flight-2012-04-12"
            assert page.input_value("#sim-sensors") == "sgps"
            assert float(page.input_value("#sim-wind-speed")) == 1.5 and float(page.input_value("#sim-wind-from")) == 90

            gui.tab("flights")   # the flight flies the mission loaded after its start
            flight_id = server.call("GET", "/api/session").json()["flight_id"]
            row = page.locator(f"#flights-table tbody tr[data-id='{flight_id}']")
            row.wait_for()
            assert "ghost reload" in row.text_content()
            row.click()
            page.wait_for_function("document.getElementById('flight-meta').textContent.includes('mission: ghost reload')")
            page.wait_for_function("(window.airshipGs.flights?.track.mission?.waypoints.length ?? 0) === 3")
            assert gui.errors == []
        finally:
            gui.context.close()
    finally:
        server.start_sim()
