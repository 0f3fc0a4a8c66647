"""Alembic environment: runs on the connection the server hands over, or on the configured URL."""

from alembic import context

from server.db.engine import check_foreign_keys, foreign_keys_off, make_engine
from server.db.models import Base

config = context.config
target_metadata = Base.metadata


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    with make_engine(config.get_main_option("sqlalchemy.url")).connect() as conn:
        _run(conn)


def _run(connection) -> None:
    """The migrations in one transaction, with SQLite's foreign keys off: a batch rebuild drops
    the old table, which must not delete the rows that refer to it."""
    context.configure(connection=connection, target_metadata=target_metadata,
                      render_as_batch=connection.dialect.name == "sqlite")
    with foreign_keys_off(connection), context.begin_transaction():
        context.run_migrations()
        check_foreign_keys(connection)


if context.is_offline_mode():
    context.configure(url=config.get_main_option("sqlalchemy.url"), target_metadata=target_metadata,
                      literal_binds=True)
    with context.begin_transaction():
        context.run_migrations()
else:
    run_migrations_online()
