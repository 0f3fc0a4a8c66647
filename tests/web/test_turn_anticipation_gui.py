"""The GUI's guidance settings carry turn_anticipation (issue 22 sec 2): shown with its applied
value among the HLC settings, applied to the controller, and a value outside [0, 1] refused with
the server's reason."""

from __future__ import annotations

import re

from playwright.sync_api import expect

FIELD = "#gains-other input[data-path='hlc.turn_anticipation']"


def applied(server) -> float:
    return server.call("GET", "/api/session/gains").json()["gains"]["hlc"]["turn_anticipation"]


def test_turn_anticipation_is_a_guidance_setting_of_the_tune_view(operator, server):
    page = operator.page
    operator.tab("tune")
    field = page.locator(FIELD)
    expect(field).to_have_value(str(applied(server)).removesuffix(".0"))
    new = 0.5 if applied(server) != 0.5 else 1
    field.fill(str(new))
    page.click("#btn-gains-apply")
    expect(field).not_to_have_class(re.compile(r"\bpending\b"))  # applied
    assert applied(server) == new
    field.fill("1.5")
    page.click("#btn-gains-apply")
    error = page.locator("#gains-other .field-error")
    expect(error).to_have_text("Input should be less than or equal to 1")  # the server's reason
    assert "rejected" in field.get_attribute("class") and applied(server) == new
    assert [e for e in operator.errors if "422" not in e and "400" not in e] == []
