"""Alembic environment: runs migrations against the URL in the config (set by storage.engine).

SQLite's engine here is a plain one, without the service's pragmas: with foreign keys on, a batch
migration's copy-and-drop of a table would cascade into its children. On PostgreSQL the migrations take an
advisory lock first, so that two processes starting on an empty database (an api and a coordinator) do not
both create it: the second waits, then finds it done.
"""

from alembic import context
from sqlalchemy import create_engine, text

from storage.models import Base

MIGRATION_LOCK = 7_270_411  # any constant: the key of the advisory lock the migrations hold

config = context.config
url = config.get_main_option("sqlalchemy.url")
assert url, "storage/engine.py alembic_config sets sqlalchemy.url"
postgres = url.startswith("postgresql")
connectable = create_engine(url, connect_args={"connect_timeout": 10} if postgres else {})
with connectable.connect() as connection:
    context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
    with context.begin_transaction():
        if postgres:
            connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": MIGRATION_LOCK})
        context.run_migrations()
