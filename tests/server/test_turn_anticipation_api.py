"""`PUT /api/session/gains` carries the guidance setting `hlc.turn_anticipation` (issue 22
sec 2): accepted in [0, 1], refused outside it naming the key, and flown with stored missions
(they fly the operator's guidance settings with their own on top)."""

from __future__ import annotations


def test_turn_anticipation_is_set_range_checked_and_kept_for_missions(api, sim):
    assert api.get("/api/session/gains").json()["gains"]["hlc"]["turn_anticipation"] == 0.0
    r = api.put("/api/session/gains", json={"hlc": {"turn_anticipation": 0.5}})
    assert r.status_code == 200, r.text
    assert r.json()["gains"]["hlc"]["turn_anticipation"] == 0.5
    for bad in (1.5, -0.1, "1", True):
        r = api.put("/api/session/gains", json={"hlc": {"turn_anticipation": bad}})
        assert r.status_code == 422 and "hlc.turn_anticipation" in r.json()["detail"], (bad, r.text)
    assert api.get("/api/session/gains").json()["gains"]["hlc"]["turn_anticipation"] == 0.5  # kept
    mission = api.post("/api/missions", json={"name": "anticipated", "waypoints": [[0, 0, -2], [12, 0, -2]],
                                              "u_d_mps": 0.8}).json()["id"]
    assert api.post("/api/session/mission", json={"mission_id": mission}).status_code == 200
    flown = api.get("/api/session/gains").json()["gains"]["hlc"]
    assert (flown["turn_anticipation"], flown["u_d_mps"]) == (0.5, 0.8)
    assert api.put("/api/session/gains", json={"hlc": {"turn_anticipation": 1}}).status_code == 200
