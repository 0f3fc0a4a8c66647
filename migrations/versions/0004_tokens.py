"""Access tokens with roles (viewer, operator, admin), kept as SHA-256 hashes: the token itself is
shown once, by `airship-gs token create`, and never stored.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-23
"""
import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "tokens",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("name", sa.String(64), nullable=False, unique=True),
        sa.Column("role", sa.String(16), nullable=False),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", UTCDateTime(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("tokens")
