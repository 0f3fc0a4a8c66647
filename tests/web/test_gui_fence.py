"""The mission tab's geofence: drawn in the plan views, edited there (add shapes, drag a vertex,
delete one, a circle's radius), saved with the mission, shown in the live view of the flown mission
with the breach warning (chromium against a real server)."""

from __future__ import annotations

from playwright.sync_api import expect

TO_PAGE = """([n, e]) => {
  const plan = airshipGs.editPlan, c = plan.canvas, r = c.getBoundingClientRect();
  const [x, y] = plan.toScreen(n, e);
  return [r.left + c.clientLeft + x, r.top + c.clientTop + y];
}"""
FENCE = "airshipGs.state.mission.extras.geofence"


def test_the_fence_is_edited_on_the_plan_saved_with_the_mission_and_flown(operator, server):
    page = operator.page
    operator.tab("mission")
    page.click("#btn-mission-new")
    page.click("#btn-wp-add")
    page.click("#btn-wp-add")  # waypoints at N 10 and N 20
    expect(page.locator("#btn-fence-polygon-in")).to_be_disabled()
    page.check("#fence-edit")
    page.click("#btn-fence-polygon-in")
    expect(page.locator("#fence-status")).to_have_text("fence: 1 polygons, 0 circles")
    vertices = page.evaluate(f"{FENCE}.polygons[0].vertices")
    assert len(vertices) == 4

    x, y = page.evaluate(TO_PAGE, vertices[2])  # drag a vertex 8 m north
    x2, y2 = page.evaluate(TO_PAGE, [vertices[2][0] + 8, vertices[2][1]])
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x2, y2, steps=6)
    page.mouse.up()
    moved = page.evaluate(f"{FENCE}.polygons[0].vertices[2]")
    assert abs(moved[0] - vertices[2][0] - 8) <= 0.2 and abs(moved[1] - vertices[2][1]) <= 0.2

    x, y = page.evaluate(TO_PAGE, vertices[0])  # right-click deletes a vertex (4 -> 3)
    page.mouse.click(x, y, button="right")
    assert len(page.evaluate(f"{FENCE}.polygons[0].vertices")) == 3

    page.click("#btn-fence-circle-out")
    expect(page.locator("#fence-status")).to_have_text("fence: 1 polygons, 1 circles")
    page.fill("#fence-radius", "6")
    page.dispatch_event("#fence-radius", "change")
    circle = page.evaluate(f"{FENCE}.circles[0]")
    assert circle["radius_m"] == 6 and circle["inclusion"] is False
    inside = page.evaluate("""([n, e]) => {
      const plan = airshipGs.editPlan, [x, y] = plan.toScreen(n, e), dpr = window.devicePixelRatio || 1;
      plan.render();
      const d = plan.canvas.getContext("2d").getImageData(Math.round((x + 3) * dpr), Math.round((y + 9) * dpr), 1, 1).data;
      return [d[0], d[1], d[2]];
    }""", circle["center"])
    assert inside[0] > inside[1] + 15, inside  # the exclusion circle's red tint is drawn
    operator.screenshot("mission-fence")

    page.click("#btn-mission-save")
    expect(page.locator("#mission-status")).to_contain_text("saved mission")
    mission_id = int(page.text_content("#mission-id").split()[1])
    stored = server.call("GET", f"/api/missions/{mission_id}").json()["geofence"]
    assert stored["polygons"][0]["inclusion"] is True and len(stored["polygons"][0]["vertices"]) == 3
    assert stored["polygons"][0]["vertices"][1] == moved
    assert stored["circles"] == [{"inclusion": False, "center": circle["center"], "radius_m": 6.0}]

    page.click("#btn-mission-fly")  # the live view draws the flown mission's fence
    page.wait_for_function(f"airshipGs.state.flown?.id === {mission_id} "
                           "&& airshipGs.state.flown.extras?.geofence?.circles?.length === 1")
    operator.tab("fly")
    server.call("PUT", "/api/session/sim", json={"time_warp": 5})
    expect(page.locator("#warnings")).to_contain_text("geofence breach", timeout=60_000)  # it starts outside
    server.call("PUT", "/api/session/mode", json={"mode": "idle"})
    server.call("PUT", "/api/session/sim", json={"time_warp": 1})
    assert operator.errors == []
