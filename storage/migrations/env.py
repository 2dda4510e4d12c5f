"""Alembic environment: runs migrations against the URL in the config (set by storage.engine).

SQLite's engine here is a plain one, without the service's pragmas: with foreign keys on, a batch
migration's copy-and-drop of a table would cascade into its children.

Every upgrade is one transaction that holds the database's write lock from its start, so that two processes
starting on an empty database (two api replicas, an api and a coordinator) do not both create it: the
second waits, then finds it done, and no process ever sees the tables without their revision. On
PostgreSQL the lock is an advisory one; on SQLite it is ``BEGIN IMMEDIATE`` (Python's sqlite3
opens no transaction for DDL, and Alembic runs SQLite's migrations without one).
"""

from alembic import context
from sqlalchemy import create_engine, event, text

from storage.models import Base

MIGRATION_LOCK = 7_270_411  # any constant: the key of the advisory lock the migrations hold

config = context.config
url = config.get_main_option("sqlalchemy.url")
assert url, "storage/engine.py alembic_config sets sqlalchemy.url"
postgres = url.startswith("postgresql")
SQLITE_LOCK_WAIT_S = 300  # how long an upgrade waits for another process's write (a long upgrade of a big file)

if postgres:
    connectable = create_engine(url, connect_args={"connect_timeout": 10})
else:
    connectable = create_engine(url, connect_args={"timeout": SQLITE_LOCK_WAIT_S, "isolation_level": None})

    @event.listens_for(connectable, "begin")
    def _begin_immediate(conn):
        conn.exec_driver_sql("BEGIN IMMEDIATE")


with connectable.connect() as connection:
    context.configure(
        connection=connection, target_metadata=Base.metadata, render_as_batch=True, transactional_ddl=True
    )
    with context.begin_transaction():
        if postgres:
            connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": MIGRATION_LOCK})
        context.run_migrations()
connectable.dispose()  # its connections are closed now, not when the process exits
