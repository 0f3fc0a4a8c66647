"""Flights over REST: newest first, filters by status and date, delete (not while flying)."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

import sqlalchemy as sa

from server.db.models import Event, samples


def test_list_filters_and_delete(server, api):
    ids = []
    for _ in range(2):
        ids.append(api.post("/api/session", json={"source": "sim"}).json()["flight_id"])
        assert api.delete(f"/api/flights/{ids[-1]}").status_code == 409  # flying
        api.delete("/api/session")
    listed = [f["id"] for f in api.get("/api/flights").json()]
    assert listed[:2] == ids[::-1]  # newest first
    assert {f["status"] for f in api.get("/api/flights", params={"status": "completed"}).json()} == {"completed"}
    started = datetime.fromisoformat(api.get(f"/api/flights/{ids[1]}").json()["started_at"])
    since = api.get("/api/flights", params={"since": started.isoformat()}).json()
    assert [f["id"] for f in since] == [ids[1]]
    until = api.get("/api/flights", params={"until": started.isoformat()}).json()
    assert ids[1] not in [f["id"] for f in until] and ids[0] in [f["id"] for f in until]
    future = (datetime.now(timezone.utc) + timedelta(days=1)).isoformat()
    assert api.get("/api/flights", params={"since": future}).json() == []
    assert api.get("/api/flights", params={"limit": 1}).json()[0]["id"] == ids[1]

    assert api.delete(f"/api/flights/{ids[0]}").status_code == 204
    assert api.get(f"/api/flights/{ids[0]}").status_code == 404
    engine = server.app.state.engine
    with engine.connect() as conn:  # samples and events went with it (foreign keys, cascade)
        assert conn.scalar(sa.select(sa.func.count()).where(samples.c.flight_id == ids[0])) == 0
        assert conn.scalar(sa.select(sa.func.count()).select_from(Event).where(Event.flight_id == ids[0])) == 0
        assert conn.scalar(sa.select(sa.func.count()).where(samples.c.flight_id == ids[1])) > 0
