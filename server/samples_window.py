"""A window of a flight's samples as columns, for the GUI's replay and plots (GET /api/flights/{id}/samples),
and a flight's mission metrics (GET /api/flights/{id}/metrics).

Up to `max_points` samples in the window are returned as stored. Beyond, the window is cut into
`max_points // 2` equal time buckets and each bucket gives two rows, computed by the database (the samples
never come to Python): at the bucket's first time, every numeric column's minimum in the bucket, and at
its last time, every maximum. A peak of one tick anywhere in an hour at 50 Hz is in the answer, so a
plot of it draws the same envelope as the full log. Text columns (mode) carry the bucket's first
sample's value in both rows.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa

from server.csv_export import csv_query, in_window
from server.db.models import samples
from telemetry.columns import TEXT_COLUMNS

MAX_POINTS = 100_000


def _bucket(dialect: str, x: sa.ColumnElement, last: int) -> sa.ColumnElement:
    """min(floor(x), last) for x >= 0: SQLite's CAST truncates and its min() takes two values;
    PostgreSQL's CAST rounds and that min() is least()."""
    if dialect == "postgresql":
        return sa.func.least(sa.cast(sa.func.trunc(x), sa.Integer), last)
    return sa.func.min(sa.cast(x, sa.Integer), last)


def samples_window(engine: sa.Engine, flight_id: int, columns: Sequence[str], t_from: float | None = None,
                   t_to: float | None = None, max_points: int = 2000) -> dict:
    """{columns, count (samples in the window), decimated, bucket_s, data: {column: [values]}}."""
    names = ["t_s", *(c for c in columns if c != "t_s")]
    with engine.connect() as conn:
        count, t_lo, t_hi = conn.execute(in_window(
            sa.select(sa.func.count(), sa.func.min(samples.c.t_s), sa.func.max(samples.c.t_s)),
            flight_id, t_from, t_to)).one()
        doc = {"flight_id": flight_id, "columns": names, "count": count, "t_min": t_lo, "t_max": t_hi,
               "decimated": False, "bucket_s": None}
        if count <= max_points or t_hi <= t_lo:
            rows = conn.execute(csv_query(flight_id, names, t_from, t_to).limit(max_points)).all()
            doc["data"] = {c: [r[i] for r in rows] for i, c in enumerate(names)}
            return doc
        buckets = max_points // 2
        width = (t_hi - t_lo) / buckets
        key = _bucket(engine.dialect.name, (samples.c.t_s - t_lo) / width, buckets - 1).label("k")
        numeric = [c for c in names if c not in TEXT_COLUMNS and c != "t_s"]
        grouped = in_window(sa.select(
            key, sa.func.min(samples.c.seq).label("first_seq"),
            sa.func.min(samples.c.t_s).label("t_lo"), sa.func.max(samples.c.t_s).label("t_hi"),
            *(sa.func.min(samples.c[c]).label(f"lo_{c}") for c in numeric),
            *(sa.func.max(samples.c[c]).label(f"hi_{c}") for c in numeric),
        ), flight_id, t_from, t_to).group_by(key).subquery()
        first = samples.alias("first")
        text = [c for c in names if c in TEXT_COLUMNS]
        query = (sa.select(grouped, *(first.c[c].label(f"text_{c}") for c in text))
                 .join(first, sa.and_(first.c.flight_id == flight_id, first.c.seq == grouped.c.first_seq))
                 .order_by(grouped.c.k))
        data: dict[str, list] = {c: [] for c in names}
        for row in conn.execute(query).mappings():
            ends = ("lo", "hi") if row["t_hi"] > row["t_lo"] else ("lo",)
            for end in ends:
                data["t_s"].append(row[f"t_{end}"])
                for c in numeric:
                    data[c].append(row[f"{end}_{c}"])
                for c in text:
                    data[c].append(row[f"text_{c}"])
        doc.update(decimated=True, bucket_s=width, data=data)
        return doc


CAPTURE_M = 1.0  # as flight.compiled: the cross-track error counts once a wayline is captured within this


def flight_metrics(engine: sa.Engine, flight_id: int) -> dict:
    """A stored flight's mission metrics, as Monte Carlo's (flight.montecarlo): its time, the largest and RMS
    cross-track error after the first wayline is captured (both track errors within CAPTURE_M on a wayline
    past the first waypoint), and the energy, the integral of the summed thrust commands, N s; and when it
    first flew to a waypoint past the first (wp_index 1: the first wayline), where comparisons align."""
    s = samples.c
    with engine.connect() as conn:
        count, t_lo, t_hi = conn.execute(in_window(
            sa.select(sa.func.count(), sa.func.min(s.t_s), sa.func.max(s.t_s)), flight_id, None, None)).one()
        first_waypoint = conn.scalar(in_window(sa.select(sa.func.min(s.t_s)), flight_id, None, None).where(
            s.wp_index >= 1))
        captured_at = conn.scalar(in_window(sa.select(sa.func.min(s.t_s)), flight_id, None, None).where(
            s.wp_index >= 1, sa.func.abs(s.xtrack_m) < CAPTURE_M, sa.func.abs(s.vtrack_m) < CAPTURE_M))
        xt_max = xt_rms = None
        if captured_at is not None:
            n, largest, sum2 = conn.execute(in_window(sa.select(
                sa.func.count(s.xtrack_m), sa.func.max(sa.func.abs(s.xtrack_m)), sa.func.sum(s.xtrack_m * s.xtrack_m)),
                flight_id, captured_at, None)).one()
            if n:
                xt_max, xt_rms = largest, (sum2 / n) ** 0.5
        thrust = sum(sa.func.coalesce(s[f"thrust{i}_cmd_n"], 0.0) for i in (1, 2, 3, 4))
        ticks = in_window(sa.select(
            thrust.label("thrust"), (sa.func.lead(s.t_s).over(order_by=s.seq) - s.t_s).label("dt")),
            flight_id, None, None).subquery()
        energy = conn.scalar(sa.select(sa.func.sum(ticks.c.thrust * ticks.c.dt)))
    return {"flight_id": flight_id, "samples": count, "time_s": None if t_lo is None else t_hi - t_lo,
            "first_waypoint_s": first_waypoint, "captured_at_s": captured_at, "xtrack_max_m": xt_max, "xtrack_rms_m": xt_rms,
            "energy_ns": energy or 0.0}
