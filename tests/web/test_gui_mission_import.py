"""The mission tab shows the conversion report of an imported QGroundControl plan, and a save keeps
the file's timeline (chromium against a real server)."""

from __future__ import annotations

from pathlib import Path

from playwright.sync_api import expect

PLAN = Path(__file__).parents[1] / "fixtures" / "missions" / "qgc-survey-fence.plan"


def test_an_imported_plan_shows_what_each_item_became_and_a_save_keeps_its_timeline(operator, server):
    page = operator.page
    operator.tab("mission")
    page.set_input_files("#mission-import", files=[{"name": PLAN.name, "mimeType": "application/json",
                                                      "buffer": PLAN.read_bytes()}])
    expect(page.locator("#mission-status")).to_contain_text(f"imported {PLAN.name} as mission")
    mission_id = int(page.text_content("#mission-id").split()[1])
    stored = server.call("GET", f"/api/missions/{mission_id}").json()
    rows = page.locator("#mission-report-table tbody tr")
    expect(rows).to_have_count(len(stored["items"]))
    expect(page.locator("#mission-report")).to_be_visible()
    assert rows.nth(0).locator("td").all_text_contents() == [
        "mission.items[0]", "MAV_CMD_NAV_TAKEOFF", "climb to 20.0 m: waypoint 0", ""]
    camera = rows.nth(3)  # after the takeoff, the survey and its first waypoint
    expect(camera.locator("td").nth(0)).to_have_text("mission.items[1].TransectStyleComplexItem.Items[1]")
    expect(camera).to_have_class("not-flown inner")
    expect(camera.locator("td").nth(2)).to_have_text("kept, not flown")
    expect(rows.filter(has_text="rallyPoints").locator("td").nth(2)).to_contain_text("ignored")
    expect(page.locator("#mission-report-summary")).to_have_text("14 items: 8 flown, 6 kept, not flown")
    operator.screenshot("mission-import-report")

    page.fill("#mission-ud", "0.8")   # a change of a setting: saved with the file's items and fence
    page.dispatch_event("#mission-ud", "change")
    page.click("#btn-mission-save")
    expect(page.locator("#mission-status")).to_have_text(f"saved mission {mission_id} (8 waypoints)")
    saved = server.call("GET", f"/api/missions/{mission_id}").json()
    assert saved["u_d_mps"] == 0.8 and saved["items"] == stored["items"] and saved["geofence"] == stored["geofence"]
    assert operator.errors == []
