"""Flights remember when their log was last written (wall clock), so a flight a crash left active
ends at that time, not at its start plus its simulated (time-warped, paused) duration.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-15
"""
import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("flights") as batch:
        batch.add_column(sa.Column("written_at", UTCDateTime(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("flights") as batch:
        batch.drop_column("written_at")
