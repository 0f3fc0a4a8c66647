"""SQLAlchemy 2 models: missions, flights, their samples (one row per tick, flight-log columns) and events."""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from telemetry.columns import COLUMNS, INTEGER_COLUMNS, TEXT_COLUMNS

FLIGHT_STATUSES = ("active", "completed", "interrupted")


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


class UTCDateTime(sa.TypeDecorator):
    """A timestamp stored in UTC and always read back timezone-aware (SQLite keeps no zone)."""

    impl = sa.DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: sa.Dialect) -> datetime | None:
        return None if value is None else value.astimezone(timezone.utc)

    def process_result_value(self, value: datetime | None, dialect: sa.Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=timezone.utc) if value.tzinfo is None else value.astimezone(timezone.utc)


class Base(DeclarativeBase):
    type_annotation_map = {datetime: UTCDateTime(), float: sa.Float(), dict[str, Any]: sa.JSON(), list[Any]: sa.JSON()}


class Mission(Base):
    """A stored mission: waypoints in local NED metres and the guidance settings that fly them."""

    __tablename__ = "missions"
    __table_args__ = {"sqlite_autoincrement": True}  # a deleted mission's id is not given out again
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(sa.String(200))
    waypoints: Mapped[list[Any]]  # [[north_m, east_m, down_m], ...]
    guidance: Mapped[dict[str, Any]]
    origin: Mapped[dict[str, Any] | None]  # {lat_deg, lon_deg, alt_m} the NED frame is about
    extras: Mapped[dict[str, Any] | None]  # timeline, geofence, the file's home and items (telemetry.missions)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)


class Flight(Base):
    """One vehicle session, from POST /api/session to its end (or an interruption)."""

    __tablename__ = "flights"
    __table_args__ = (sa.CheckConstraint(f"status IN {FLIGHT_STATUSES}", name="flight_status"),
                      {"sqlite_autoincrement": True})  # a deleted flight's id is not given out again
    id: Mapped[int] = mapped_column(primary_key=True)
    started_at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    ended_at: Mapped[datetime | None]
    written_at: Mapped[datetime | None]  # the log's last write (wall clock): a crashed flight ends there
    status: Mapped[str] = mapped_column(sa.String(16), default="active", index=True)
    source: Mapped[str] = mapped_column(sa.String(32))  # "sim", "mavlink"
    source_detail: Mapped[str | None] = mapped_column(sa.String(500))  # e.g. the MAVLink URL
    mission_id: Mapped[int | None] = mapped_column(sa.ForeignKey("missions.id", ondelete="SET NULL"))
    mission_name: Mapped[str | None] = mapped_column(sa.String(200))
    preset: Mapped[str | None] = mapped_column(sa.String(64))
    config: Mapped[dict[str, Any]] = mapped_column(default=dict)  # params, wind, initial, sensors, seed
    gains: Mapped[dict[str, Any]] = mapped_column(default=dict)  # snapshot at the start; changes are events
    sample_count: Mapped[int] = mapped_column(default=0)
    duration_s: Mapped[float] = mapped_column(default=0.0)
    events: Mapped[list[Event]] = relationship(back_populates="flight", order_by="Event.id",
                                               cascade="all, delete-orphan", passive_deletes=True)


class Event(Base):
    """Something that happened in a flight: mode and gain changes (old and new), warnings, who did it."""

    __tablename__ = "events"
    id: Mapped[int] = mapped_column(primary_key=True)
    flight_id: Mapped[int] = mapped_column(sa.ForeignKey("flights.id", ondelete="CASCADE"), index=True)
    t_s: Mapped[float]  # flight time of the tick it happened at
    at: Mapped[datetime] = mapped_column(default=utcnow)
    kind: Mapped[str] = mapped_column(sa.String(32))
    operator: Mapped[str | None] = mapped_column(sa.String(64))  # None when the vehicle or controller raised it
    data: Mapped[dict[str, Any]] = mapped_column(default=dict)
    flight: Mapped[Flight] = relationship(back_populates="events")


class AccessToken(Base):
    """A named token with a role (viewer, operator, admin); only its SHA-256 hash is kept."""

    __tablename__ = "tokens"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(sa.String(64), unique=True)
    role: Mapped[str] = mapped_column(sa.String(16))
    token_hash: Mapped[str] = mapped_column(sa.String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


def _sample_column(name: str) -> sa.Column:
    kind = sa.String(32) if name in TEXT_COLUMNS else sa.Integer() if name in INTEGER_COLUMNS else sa.Float()
    return sa.Column(name, kind, nullable=True)


samples = sa.Table(
    "samples", Base.metadata,
    sa.Column("flight_id", sa.Integer, sa.ForeignKey("flights.id", ondelete="CASCADE"), primary_key=True),
    sa.Column("seq", sa.Integer, primary_key=True, autoincrement=False),
    *(_sample_column(name) for name in COLUMNS),
)


class VehicleLock(Base):
    """Who runs the session of a vehicle now (server/db/locks.py): the holder a second ground station
    names in its 409. A row outlives a crashed holder; the lock itself (PostgreSQL's advisory lock,
    SQLite's file lock) does not, and the next holder overwrites the row."""

    __tablename__ = "vehicle_locks"
    vehicle: Mapped[str] = mapped_column(sa.String(300), primary_key=True)  # "sim", "mavlink udpin:..."
    flight_id: Mapped[int | None] = mapped_column(sa.ForeignKey("flights.id", ondelete="SET NULL"))
    host: Mapped[str] = mapped_column(sa.String(255))
    pid: Mapped[int]
    url: Mapped[str | None] = mapped_column(sa.String(300))  # the holder's own address, when known
    operator: Mapped[str | None] = mapped_column(sa.String(64))  # the token that started it
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
