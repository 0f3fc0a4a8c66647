"""The database: SQLAlchemy 2 models, engine set-up (SQLite WAL + foreign keys), migrations, the sample writer."""
