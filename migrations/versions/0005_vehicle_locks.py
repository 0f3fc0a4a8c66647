"""Vehicle locks: which ground-station process runs a vehicle's session now (several processes on
one PostgreSQL database; see server/db/locks.py).

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-23
"""
import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "vehicle_locks",
        sa.Column("vehicle", sa.String(300), primary_key=True),
        sa.Column("flight_id", sa.Integer(), sa.ForeignKey("flights.id", ondelete="SET NULL"), nullable=True),
        sa.Column("host", sa.String(255), nullable=False),
        sa.Column("pid", sa.Integer(), nullable=False),
        sa.Column("url", sa.String(300), nullable=True),
        sa.Column("operator", sa.String(64), nullable=True),
        sa.Column("started_at", UTCDateTime(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("vehicle_locks")
