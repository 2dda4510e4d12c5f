"""Engine and session setup for SQLite (WAL) and PostgreSQL, and the schema version check.

SQLite: every connection sets WAL, ``synchronous=NORMAL``, foreign keys and a busy timeout. The driver's own
transaction handling is switched off so that SQLAlchemy's ``begin`` decides: writers send
``BEGIN IMMEDIATE`` (they take the write lock up front, so two writers queue on the busy timeout instead of
failing half-way with "database is locked"), readers a plain ``BEGIN`` (WAL readers never block).

PostgreSQL (psycopg 3): the busy timeout is the server's ``lock_timeout``; the rows a writer must hold
(a run under its lease, the next run to claim) are locked by ``SELECT … FOR UPDATE`` in the repository, which
SQLite's dialect leaves out (its writers are serialised whole).
"""

from __future__ import annotations

import asyncio
import os
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import create_engine, event, inspect, make_url
from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError, SQLAlchemyError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from sqlalchemy.orm import Session

from storage.records import SchemaOutOfDate, StorageError, StorageUnavailable

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
BUSY_TIMEOUT_MS = 30_000
CONNECT_TIMEOUT_S = 10
IDLE_IN_TRANSACTION_MS = 10_000
"""PostgreSQL ends a session that holds a transaction open this long without a statement, and so frees its row
locks: a coordinator frozen (SIGSTOP, a paused VM) inside a transaction would otherwise keep its run locked,
and ``FOR UPDATE SKIP LOCKED`` would skip it for good, past its lease. Every transaction here sends its
statements back to back; below a lease (30 s by default), so the takeover waits for no more than the lease."""
PROBE_TIMEOUT_S = 5
"""How long a change token's query on PostgreSQL may take before the server counts as unavailable."""
NETWORK_FILESYSTEMS = (
    "nfs",
    "nfs4",
    "cifs",
    "smb3",
    "smbfs",
    "ncpfs",
    "afs",
    "glusterfs",
    "ceph",
    "fuse.sshfs",
    "fuse.glusterfs",
    "fuse.cephfs",
    "9p",
    "lustre",
    "gpfs",
    "beegfs",
)
"""Filesystems on which SQLite's WAL cannot work: it needs shared memory between the processes of one host,
and their locking is unreliable."""


def network_filesystem(path: str | Path, mounts: str | None = None) -> str | None:
    """The type of the network filesystem ``path`` lies on, or None for a local one (``/proc/self/mounts``)."""
    if mounts is None:
        try:
            mounts = Path("/proc/self/mounts").read_text()
        except OSError:
            return None  # not Linux: nothing to tell
    target = str(Path(path).resolve())
    best, fstype = "", None
    for line in mounts.splitlines():
        fields = line.split()
        if len(fields) < 3:
            continue
        point = fields[1].replace("\\040", " ")
        inside = target == point or target.startswith(point.rstrip("/") + "/")
        if inside and len(point) >= len(best):
            best, fstype = point, fields[2]
    return fstype if fstype in NETWORK_FILESYSTEMS else None


def in_memory(url: str) -> bool:
    """Whether ``url`` names an in-memory SQLite database, in any of its forms: ``sqlite://``,
    ``sqlite:///:memory:``, ``sqlite:///file::memory:…`` and any ``file:`` URI with ``mode=memory``."""
    if is_postgres(url):
        return False
    path = url.split("///", 1)[1] if "///" in url else ""
    if not path or path == ":memory:" or path.startswith("file::memory:"):
        return True
    query = path.partition("?")[2].split("&")
    return path.startswith("file:") and ("mode=memory" in query or "vfs=memdb" in query)


def check_database(url: str) -> None:
    """Before a service opens ``url``: a file (not ``:memory:``, not a directory), SQLite if it exists, not
    locked by another process, and intact (``PRAGMA quick_check``). Each failure is one StorageError.

    The file is read through SQLite only, never opened by this process itself: POSIX locks belong to the
    process, so closing any descriptor of the file would drop every lock an open engine holds on it, and
    another process would then take itself for the last user and delete the WAL under the service (SQLite's
    "How To Corrupt An SQLite Database File", 2.2). SQLite's own connections share their locks per file and
    keep a closed one's descriptor until the locks are gone. Call it before any engine of the file exists all
    the same (``services/run/runtime.py``): the check is once per process.
    """
    import sqlite3

    if is_postgres(url):
        return  # a server's database: nothing of it is a file here
    path = url.split("///", 1)[1] if "///" in url else ""
    if in_memory(url):
        raise StorageError(
            f"{url} is an in-memory database, which vanishes with the process and cannot be shared "
            "with the coordinator; give a file, e.g. sqlite:///var/swarmevo.db"
        )
    p = Path(path)
    if p.is_dir():
        raise StorageError(f"the database {path} is a directory; give a file path inside it")
    if p.exists():
        if not p.is_file():
            raise StorageError(f"the database {path} is not a regular file")
        if not os.access(p, os.R_OK):
            raise StorageError(f"cannot read the database {path}: Permission denied")
        if p.stat().st_size == 0:
            return  # an empty file: SQLite makes it a database
        try:
            conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True, timeout=2.0)
            try:
                result = conn.execute("PRAGMA quick_check").fetchone()[0]
            finally:
                conn.close()
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc):
                raise StorageError(f"the database {path} is locked by another process") from None
            raise StorageError(f"cannot read the database {path}: {exc}") from None
        except sqlite3.DatabaseError as exc:
            if "not a database" in str(exc):
                raise StorageError(f"{path} is not a SQLite database (its first bytes say otherwise)") from None
            raise StorageError(f"the database {path} is corrupted ({exc}); restore it from a backup") from None
        if result != "ok":
            raise StorageError(f"the database {path} is corrupted (quick_check: {result}); restore it from a backup")
    elif not os.access(p.parent if p.parent.exists() else Path.cwd(), os.W_OK):
        raise StorageError(f"cannot create the database {path}: its directory is not writable")


def is_postgres(url: str) -> bool:
    return url.startswith(("postgresql://", "postgresql+psycopg://"))


def driver_url(url: str) -> str:
    """``url`` with its driver named: ``postgresql://`` is psycopg 3's here (SQLAlchemy 2.0 would pick
    psycopg2, which is not installed)."""
    return "postgresql+psycopg://" + url[len("postgresql://") :] if url.startswith("postgresql://") else url


def shown_url(url: str) -> str:
    """``url`` as messages and logs may show it: without a password, in the URL or in its query."""
    try:
        u = make_url(url)
    except Exception:  # not a URL at all: show nothing of it that could be a secret
        return "<the database URL>"
    query = {k: v for k, v in u.query.items() if k.lower() != "password"}
    return u.set(query=query).render_as_string(hide_password=True)


def make_engine(url: str, busy_timeout_ms: int = BUSY_TIMEOUT_MS) -> Engine:
    """``busy_timeout_ms``: how long a statement waits for another process's lock before it fails; the
    coordinator waits long (its writes must land), the api short (a request should not hang)."""
    if is_postgres(url):
        # a connection from the pool, and a lock, are waited for as long as SQLite's busy timeout: the
        # settings keep that below half a lease
        return create_engine(
            driver_url(url),
            pool_pre_ping=True,
            pool_size=8,
            max_overflow=24,
            pool_timeout=busy_timeout_ms / 1000,
            connect_args={
                "connect_timeout": CONNECT_TIMEOUT_S,
                "options": f"-c lock_timeout={int(busy_timeout_ms)} "
                f"-c idle_in_transaction_session_timeout={IDLE_IN_TRANSACTION_MS}",
            },
        )
    if not url.startswith("sqlite"):
        raise ValueError(
            f"only SQLite and PostgreSQL (postgresql+psycopg://) database URLs are supported, got {shown_url(url)!r}"
        )
    path = url.split("///", 1)[1] if "///" in url else ""
    if path and path != ":memory:":
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        remote = network_filesystem(Path(path).parent)
        if remote:
            raise StorageError(
                f"the database {path} is on a {remote} network filesystem, where SQLite's WAL "
                "cannot work (it needs shared memory on one host) and locking is unreliable; "
                "put it on a local disk of the host that runs the coordinator and the api"
            )
    engine = create_engine(url, connect_args={"timeout": busy_timeout_ms / 1000, "check_same_thread": False})

    @event.listens_for(engine, "connect")
    def _pragmas(dbapi_conn, _record):
        dbapi_conn.isolation_level = None  # let the begin event below issue BEGIN
        cur = dbapi_conn.cursor()
        mode = cur.execute("PRAGMA journal_mode=WAL").fetchone()[0]
        if mode not in ("wal", "memory"):
            cur.close()
            raise StorageError(
                f"the database {path or url} cannot use WAL (its journal mode stays {mode!r}); "
                "put it on a local disk where this process can create its -wal and -shm files"
            )
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn):
        conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get("writer") else "BEGIN")

    return engine


@contextmanager
def write_session(engine: Engine):
    """A writer's session (on SQLite its transaction starts with BEGIN IMMEDIATE); commits on success, rolls
    back on error."""
    with (
        _unavailable_as_storage_error(),
        Session(engine.execution_options(writer=True), expire_on_commit=False) as session,
    ):
        with session.begin():
            yield session


@contextmanager
def read_session(engine: Engine):
    with _unavailable_as_storage_error(), Session(engine, expire_on_commit=False) as session:
        with session.begin():
            yield session


@contextmanager
def _unavailable_as_storage_error():
    """SQLite's operational failures (a lock held past the busy timeout, an unreadable or vanished file) as
    one StorageUnavailable that names the cause; any other driver error as a StorageError. The transaction
    was rolled back, so nothing half-written stays, and no SQLAlchemy error leaves storage/."""
    try:
        yield
    except (OperationalError, InterfaceError, PoolTimeout) as exc:  # busy, gone, or every connection taken
        cause = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        raise StorageUnavailable(f"the database is unavailable ({cause}); nothing was changed, retry later") from exc
    except DBAPIError as exc:
        if exc.connection_invalidated:
            raise StorageUnavailable("the database connection was lost; nothing was changed, retry later") from exc
        cause = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        raise StorageError(f"the database refused the change ({cause}); nothing was changed") from exc
    except SQLAlchemyError as exc:
        cause = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        raise StorageError(f"the database refused the change ({cause}); nothing was changed") from exc


def alembic_config(url: str) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", driver_url(url).replace("%", "%%"))  # ConfigParser interpolates %
    return cfg


def head_revision() -> str:
    head = ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()
    assert head is not None, "the migrations have a head"
    return head


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def upgrade(url: str) -> str:
    command.upgrade(alembic_config(url), "head")
    return head_revision()


def _schema_state(engine: Engine) -> tuple[str | None, bool]:
    """The schema's revision and whether the database has any table, read in one snapshot: a schema another
    process creates meanwhile (in one transaction: storage/migrations/env.py) is seen whole or not at all,
    never as tables without their revision (which the second of two api replicas started at once on an
    empty database took for a database of another program, and refused)."""
    snapshot = {"isolation_level": "REPEATABLE READ"} if engine.dialect.name == "postgresql" else {}
    with engine.connect().execution_options(**snapshot) as conn, conn.begin():
        return MigrationContext.configure(conn).get_current_revision(), bool(inspect(conn).get_table_names())


def ensure_schema(engine: Engine, url: str, create_if_empty: bool = True) -> None:
    """Refuse to run on an out-of-date schema; an empty database is created at the current revision."""
    current, has_tables = _schema_state(engine)
    head = head_revision()
    if current == head:
        return
    if current is None and create_if_empty and not has_tables:
        upgrade(url)
        return
    raise SchemaOutOfDate(
        f"the database at {shown_url(url)} has schema revision {current or 'none'}, this swarmevo needs {head}; "
        f"run: swarmevo db upgrade --database-url URL"
    )


class ChangeProbe:
    """A token that differs whenever any connection, of this process or another, has committed to the
    database since it was last read. Read it *before* a read, and an answer kept under it is never older than
    the database was at that moment (api/read_cache.py).

    * SQLite: ``PRAGMA data_version`` on a connection of its own (which never writes): it moves with the same
      header that makes a commit visible to readers.
    * PostgreSQL: the current snapshot (``xmin:xmax:in-progress``). A transaction that commits between two
      reads was in progress or not yet begun at the first, and completed at the second, so the snapshot
      differs; and it changes when the commit becomes *visible*. (The WAL position, which moves when the
      commit record is written, moves before that: a read between the two would have been kept as new.)
      Writers of other databases of the server only cost a needless refresh.

    Each token starts with the number of the probe's connection: SQLite's counter is the connection's own
    (a new one starts again at 2), so a token read after a reconnect can never equal one read before it.

    On SQLite the read takes microseconds and never waits, so an event loop may read it (``nonblocking``):
    the probe's connection is SQLite's own, outside the engine's pool (which a busy api can run out of), it
    has no busy timeout, and a database that is busy right then gives no token (the caller reads the
    database instead). On PostgreSQL it is a round trip to the server, over an asynchronous connection of its
    own (``token_async``) or a pool connection held for good (``token``, for a worker thread)."""

    def __init__(self, engine: Engine) -> None:
        self._engine = engine
        self._lock = threading.Lock()
        self._conn: Any = None  # sqlite3's connection, or a pool connection (psycopg's under it)
        self._epoch = self._async_epoch = 0
        """How many connections this probe has opened for ``token`` and for ``token_async``: the token's
        first part (a thread's and a loop's tokens are never compared)."""
        self._async: tuple[asyncio.AbstractEventLoop, asyncio.Lock, Any] | None = None
        """(event loop, asyncio.Lock, psycopg.AsyncConnection or None) on PostgreSQL, once asked."""
        self.nonblocking = engine.dialect.name == "sqlite"

    def token(self) -> str | None:
        with self._lock:
            try:
                if self._conn is None:
                    self._conn = self._connect()
                    self._epoch += 1
                if self.nonblocking:
                    value = self._conn.execute("PRAGMA data_version").fetchone()[0]
                else:
                    value = self._conn.driver_connection.execute("SELECT pg_current_snapshot()::text").fetchone()[0]
                return f"t{self._epoch}:{value}"
            except Exception as exc:  # busy right now, or gone: no token, and the next call reconnects
                self._discard()
                if self.nonblocking and ("locked" in str(exc) or "busy" in str(exc)):
                    return None
                raise StorageUnavailable(f"the database is unavailable ({_first_line(exc)}); retry later") from exc

    def _connect(self):
        if self.nonblocking:
            import sqlite3

            database = self._engine.url.database
            if not database:  # an in-memory engine (refused by the service): no file to ask
                raise StorageUnavailable("the database has no file to probe for changes")
            # SQLite's own connection to the file (never a raw descriptor: storage/engine.py check_database)
            return sqlite3.connect(database, timeout=0, isolation_level=None, check_same_thread=False)
        conn: Any = self._engine.raw_connection()  # held for good: one pool connection less
        conn.driver_connection.autocommit = True  # no transaction left open on it
        return conn

    async def token_async(self) -> str | None:
        """``token`` for an event loop: SQLite's at once, PostgreSQL's over an asynchronous connection of
        its own (a worker thread's hop cost more than the round trip), so a slow server holds up no other
        request. One connection per event loop, opened by one coroutine while the others wait for it;
        psycopg queues the coroutines that share it."""
        if self.nonblocking:
            return self.token()

        loop = asyncio.get_running_loop()
        if self._async is None or self._async[0] is not loop:
            if self._async is not None and self._async[2] is not None:
                self._async[2].pgconn.finish()  # another loop's (a test client's): closed without it
            self._async = (loop, asyncio.Lock(), None)
        conn: Any  # psycopg's AsyncConnection, or None before the first
        _, lock, conn = self._async
        try:
            async with lock:
                conn = self._async[2]
                if conn is None or conn.closed:
                    conn = await asyncio.wait_for(self._open_async(), CONNECT_TIMEOUT_S)
                    self._async_epoch += 1
                    self._async = (loop, lock, conn)
                epoch = self._async_epoch
            cursor = await asyncio.wait_for(conn.execute("SELECT pg_current_snapshot()::text"), PROBE_TIMEOUT_S)
            return f"a{epoch}:{(await cursor.fetchone())[0]}"
        except Exception as exc:  # gone, or no answer in time: the next call reconnects
            ours = self._async is not None and self._async[2] is conn
            if conn is not None and ours:
                self._async = (loop, lock, None)
                try:
                    await conn.close()
                except Exception:
                    pass
            raise StorageUnavailable(f"the database is unavailable ({_first_line(exc)}); retry later") from exc

    async def _open_async(self):
        import psycopg

        _, kwargs = self._engine.dialect.create_connect_args(self._engine.url)
        kwargs.pop("context", None)
        return await psycopg.AsyncConnection.connect(autocommit=True, **kwargs)

    def close(self) -> None:
        with self._lock:
            self._discard()

    def _discard(self) -> None:
        if self._conn is not None:
            try:
                self._conn.close() if self.nonblocking else self._conn.invalidate()
            except Exception:
                pass
            self._conn = None


def _first_line(exc: BaseException) -> str:
    text = str(getattr(exc, "orig", None) or exc)
    return text.splitlines()[0] if text else type(exc).__name__
