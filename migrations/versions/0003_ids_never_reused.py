"""Flight and mission ids are never given out again (SQLite AUTOINCREMENT): after the newest
flight is deleted, the next one no longer takes its number, so `flight-12.csv` and a field note
about flight 12 keep meaning one flight.

The tables are rebuilt (batch "move and copy"); migrations/env.py runs every migration with
foreign keys off, so dropping the old `flights` does not cascade to its samples and events.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15
"""
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None

TABLES = ("missions", "flights")


def _rebuild(autoincrement: bool) -> None:
    if op.get_bind().dialect.name != "sqlite":
        return  # other databases never reuse the ids of their sequences
    for table in TABLES:
        with op.batch_alter_table(table, recreate="always",
                                  table_kwargs={"sqlite_autoincrement": autoincrement}):
            pass


def upgrade() -> None:
    _rebuild(True)


def downgrade() -> None:
    _rebuild(False)
