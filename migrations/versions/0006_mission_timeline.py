"""Missions keep their timeline and their file: per-waypoint leg speeds and holds, a loop, a
geofence, the file's home and items with the conversion report (`missions.extras`, JSON; null for
a mission of waypoints only).

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-23
"""
import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("missions") as batch:
        batch.add_column(sa.Column("extras", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("missions") as batch:
        batch.drop_column("extras")
