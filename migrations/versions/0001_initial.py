"""Initial schema: missions, flights, samples (the flight-log columns of 2024), events.

Revision ID: 0001
Revises:
Create Date: 2024-01-01
"""
import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None

# The flight-log columns as they stood at this revision (a migration is a snapshot: later columns
# arrive in later revisions). All REAL except these.
SAMPLE_COLUMNS = """t_s mode north_m east_m down_m height_m u_mps v_mps w_mps vn_mps ve_mps vd_mps
roll_deg pitch_deg yaw_deg p_dps q_dps r_dps roll_d_deg pitch_d_deg yaw_d_deg u_d_mps height_d_m
yaw_rate_d_dps thrust1_n thrust2_n thrust3_n thrust4_n thrust1_cmd_n thrust2_cmd_n thrust3_cmd_n
thrust4_cmd_n servo1_deg servo2_deg servo3_deg servo4_deg servo1_cmd_deg servo2_cmd_deg servo3_cmd_deg
servo4_cmd_deg fx_thrust_n fz_thrust_n mx_thrust_nm my_thrust_nm mz_thrust_nm wind_n_mps wind_e_mps
wind_d_mps airspeed_mps xtrack_m vtrack_m wp_index battery_cpu_v battery_motor_v gps_sats""".split()
TEXT = {"mode"}
INTEGER = {"wp_index", "gps_sats"}


def _sample_type(name: str) -> sa.types.TypeEngine:
    return sa.String(32) if name in TEXT else sa.Integer() if name in INTEGER else sa.Float()


def upgrade() -> None:
    op.create_table(
        "missions",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("waypoints", sa.JSON(), nullable=False),
        sa.Column("guidance", sa.JSON(), nullable=False),
        sa.Column("origin", sa.JSON(), nullable=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.Column("updated_at", UTCDateTime(), nullable=False),
    )
    op.create_table(
        "flights",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("started_at", UTCDateTime(), nullable=False),
        sa.Column("ended_at", UTCDateTime(), nullable=True),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("source", sa.String(32), nullable=False),
        sa.Column("source_detail", sa.String(500), nullable=True),
        sa.Column("mission_id", sa.Integer(), sa.ForeignKey("missions.id", ondelete="SET NULL"), nullable=True),
        sa.Column("mission_name", sa.String(200), nullable=True),
        sa.Column("preset", sa.String(64), nullable=True),
        sa.Column("config", sa.JSON(), nullable=False),
        sa.Column("gains", sa.JSON(), nullable=False),
        sa.Column("sample_count", sa.Integer(), nullable=False),
        sa.Column("duration_s", sa.Float(), nullable=False),
        sa.CheckConstraint("status IN ('active', 'completed', 'interrupted')", name="flight_status"),
    )
    op.create_index("ix_flights_started_at", "flights", ["started_at"])
    op.create_index("ix_flights_status", "flights", ["status"])
    op.create_table(
        "events",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("flight_id", sa.Integer(), sa.ForeignKey("flights.id", ondelete="CASCADE"), nullable=False),
        sa.Column("t_s", sa.Float(), nullable=False),
        sa.Column("at", UTCDateTime(), nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("operator", sa.String(64), nullable=True),
        sa.Column("data", sa.JSON(), nullable=False),
    )
    op.create_index("ix_events_flight_id", "events", ["flight_id"])
    op.create_table(
        "samples",
        sa.Column("flight_id", sa.Integer(), sa.ForeignKey("flights.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("seq", sa.Integer(), primary_key=True, autoincrement=False),
        *(sa.Column(name, _sample_type(name), nullable=True) for name in SAMPLE_COLUMNS),
    )


def downgrade() -> None:
    op.drop_table("samples")
    op.drop_table("events")
    op.drop_table("flights")
    op.drop_table("missions")
