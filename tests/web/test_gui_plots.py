"""Any field, any plot (issue 24, sec 4): plots of chosen columns on the Flights page and in the Fly view,
x-y plots, the layout kept per browser; in headless chromium against a real server."""

from __future__ import annotations

import re

from playwright.sync_api import expect

from telemetry.columns import NUMERIC_COLUMNS
from tests.web.test_gui import wait_js
from tests.web.test_gui_replay import stored_flight  # noqa: F401  (a fixture)


def add_plot(root, kind: str, columns: list[str]) -> None:
    """Choose the kind and the columns one at a time (the order picked: an x-y plot's x first), then Add plot."""
    root.locator(".cp-kind").select_option(kind)
    for i in range(len(columns)):
        root.locator(".cp-columns").select_option(columns[: i + 1])
    root.locator(".cp-add").click()


def test_the_columns_offered_are_the_flight_logs(operator):
    offered = operator.page.evaluate("import('./js/customplots.js').then((m) => m.NUMERIC_COLUMNS)")
    assert offered == list(NUMERIC_COLUMNS)


def test_chosen_columns_are_plotted_on_the_flights_page_and_the_layout_is_kept(operator, server, stored_flight):  # noqa: F811
    page = operator.page
    operator.tab("flights")
    page.locator(f"#flights-table tbody tr[data-id='{stored_flight}']").click()
    expect(page.locator("#flight-title")).to_have_text(re.compile(f"Flight {stored_flight}:"))
    root = page.locator("#flight-custom-plots")
    expect(root.locator(".cp-add")).to_be_disabled()
    expect(root.locator(".cp-reason")).to_have_text("choose one or more columns")
    add_plot(root, "time", ["height_m", "height_d_m", "u_mps"])
    plot = root.locator(".cp-plot[data-kind=time]")
    expect(plot).to_have_count(1)
    expect(plot).to_have_attribute("data-columns", "height_m,height_d_m,u_mps")
    wait_js(page, "Number(document.querySelector('#flight-custom-plots .cp-plot')?.dataset.points) > 0", "the plot's data")
    stored = server.call("GET", f"/api/flights/{stored_flight}/samples",
                         params={"columns": "height_m,height_d_m,u_mps", "max_points": 4000}).json()["data"]
    drawn = page.evaluate("window.airshipGs.flights.custom.plots[0].plot.data")
    assert drawn[0] == stored["t_s"] and drawn[1] == stored["height_m"] and drawn[3] == stored["u_mps"]
    assert page.evaluate("window.airshipGs.flights.custom.plots[0].plot.series.length") == 4  # t and three series
    assert page.evaluate("window.airshipGs.flights.custom.plots[0].plot.cursor.sync.key") == f"flight-{stored_flight}"

    root.locator(".cp-kind").select_option("xy")
    root.locator(".cp-columns").select_option(["east_m"])
    expect(root.locator(".cp-reason")).to_contain_text("two columns")
    add_plot(root, "xy", ["east_m", "north_m"])  # north against east
    xy = root.locator(".cp-plot[data-kind=xy]")
    expect(xy).to_have_count(1)
    expect(xy.locator(".cp-head span")).to_have_text("north_m against east_m")
    wait_js(page, "Number(document.querySelector('#flight-custom-plots .cp-plot[data-kind=xy]')?.dataset.points) > 0",
            "the x-y plot's data")  # adding a plot rebuilds them all, and each reads its data again
    assert page.evaluate("window.airshipGs.flights.custom.plots[1].plot.x") == stored_east(server, stored_flight)
    page.locator("#flight-custom-plots").scroll_into_view_if_needed()
    page.screenshot(path="/tmp/plots.png", full_page=False)

    page.reload()  # the layout is kept in this browser
    operator.wait_until_wired()
    operator.tab("flights")
    page.locator(f"#flights-table tbody tr[data-id='{stored_flight}']").click()
    expect(root.locator(".cp-plot")).to_have_count(2)
    expect(root.locator(".cp-plot").nth(1)).to_have_attribute("data-columns", "east_m,north_m")
    root.locator(".cp-plot").first.locator(".cp-remove").click()
    expect(root.locator(".cp-plot")).to_have_count(1)
    assert page.evaluate("JSON.parse(localStorage.getItem('airship-gs.custom-plots.flights'))") == [
        {"kind": "xy", "columns": ["east_m", "north_m"]}]
    assert operator.errors == []


def stored_east(server, flight_id: int) -> list:
    return server.call("GET", f"/api/flights/{flight_id}/samples",
                       params={"columns": "east_m", "max_points": 4000}).json()["data"]["east_m"]


def test_the_fly_view_adds_plots_of_any_column_live(operator):
    page = operator.page
    root = page.locator("#fly-custom-plots")
    add_plot(root, "time", ["fx_thrust_n", "mz_thrust_nm"])
    expect(root.locator(".cp-plot[data-kind=time]")).to_have_count(1)
    wait_js(page, "Number(document.querySelector('#fly-custom-plots .cp-plot')?.dataset.points) > 10",
            "the live plot of fx_thrust_n and mz_thrust_nm drawn")
    t0 = page.evaluate("window.airshipGs.flyCustom.plots[0].plot.data[0].at(-1)")
    wait_js(page, f"window.airshipGs.flyCustom.plots[0].plot.data[0].at(-1) > {t0}", "the plot to follow the samples")
    assert page.evaluate("window.airshipGs.flyCustom.plots[0].plot.cursor.sync.key") == "airship"  # with the six
    assert operator.errors == []

