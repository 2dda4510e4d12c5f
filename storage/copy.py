"""``swarmevo db copy``: a whole database, table by table, from one backend to another (SQLite to PostgreSQL
and back), checked before it is committed.

The source is read in one snapshot (SQLite's WAL read transaction, PostgreSQL's REPEATABLE READ), so a
coordinator that commits meanwhile cannot tear it; a run or analysis RUNNING under a live lease refuses the
copy all the same, because what it writes next would be missing from the copy. The destination is written in
one transaction: its rows are read back and hashed before the commit, and any difference rolls everything
back, so a failed copy leaves the destination as empty as it was.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import JSON, Engine, String, func, null, select, text
from sqlalchemy.exc import SQLAlchemyError

from storage import models as m
from storage.engine import current_revision, head_revision, shown_url
from storage.records import RUNNING, StorageError

BATCH = 2000
"""Rows per INSERT: big enough that a million candidates take seconds, small enough to stay in memory."""


@dataclass(frozen=True)
class TableCopy:
    table: str
    rows: int
    sha256: str
    """Of every row in primary-key order, each value in a canonical form (canonical_row)."""


@dataclass(frozen=True)
class CopyReport:
    source: str
    destination: str
    revision: str
    tables: tuple[TableCopy, ...]

    @property
    def rows(self) -> int:
        return sum(t.rows for t in self.tables)


def tables():
    """The models' tables, parents before children (the foreign keys' order)."""
    return m.Base.metadata.sorted_tables


def canonical_value(value) -> object:
    """A column's value as both backends give it back the same: bytes as hex, times in ISO form, floats by
    their exact bits, JSON documents with sorted keys (SQLite keeps a document's text, PostgreSQL its own)."""
    if isinstance(value, bytes | memoryview):
        return bytes(value).hex()
    if isinstance(value, datetime):
        return value.isoformat()
    if isinstance(value, bool) or value is None or isinstance(value, int | str):
        return value
    if isinstance(value, float):
        return value.hex() if math.isfinite(value) else repr(value)
    if isinstance(value, dict | list):
        return json.dumps(value, sort_keys=True, separators=(",", ":"))
    raise StorageError(f"a value of type {type(value).__name__} has no canonical form")


def canonical_row(row) -> bytes:
    return json.dumps([canonical_value(v) for v in row], separators=(",", ":")).encode()


def _json_columns(table) -> list:
    return [c for c in table.columns if isinstance(c.type, JSON)]


def _ordered(table, dialect: str):
    """Rows in primary-key order, strings by their bytes on both backends (PostgreSQL's default collation
    would sort 'a-b' and 'ab' by the locale's rules, and the hashes would differ for nothing). After the
    columns, for each JSON column whether it is SQL NULL: the driver reads SQL NULL and JSON ``null`` both
    as None, and the copy must keep which one it was."""
    keys = [
        c.collate("C") if dialect == "postgresql" and isinstance(c.type, String) else c
        for c in table.primary_key.columns
    ]
    nulls = [c.is_(None).label(f"{NULL_FLAG}{c.name}") for c in _json_columns(table)]
    return select(table, *nulls).order_by(*keys)


NULL_FLAG = "_sql_null_"


def _insert(dst, table, batch: list[dict]) -> None:
    """``batch`` into ``table``, each JSON column that was SQL NULL in the source written as SQL NULL (a
    plain None would become JSON ``null``): one statement per pattern of such columns."""
    groups: dict[tuple, list[dict]] = {}
    for row in batch:
        nulls = tuple(k[len(NULL_FLAG) :] for k, v in row.items() if k.startswith(NULL_FLAG) and v)
        groups.setdefault(nulls, []).append(
            {k: v for k, v in row.items() if not k.startswith(NULL_FLAG) and k not in nulls}
        )
    for nulls, rows in groups.items():
        dst.execute(table.insert().values({name: null() for name in nulls}) if nulls else table.insert(), rows)


def _hash(conn, table) -> TableCopy:
    digest, rows = hashlib.sha256(), 0
    for row in conn.execution_options(yield_per=BATCH).execute(_ordered(table, conn.dialect.name)):
        digest.update(canonical_row(row))
        digest.update(b"\n")
        rows += 1
    return TableCopy(table.name, rows, digest.hexdigest())


def _refuse_live_writers(conn, now: datetime) -> None:
    for model, what in ((m.Run, "run"), (m.Analysis, "analysis")):
        live = conn.execute(
            select(model.id, model.lease_owner).where((model.status == RUNNING) & (model.lease_expires_at > now))
        ).first()
        if live is not None:
            raise StorageError(
                f"the source is being written: {what} {live.id} is RUNNING under a live lease of "
                f"{live.lease_owner}; stop its coordinator (or wait for the run to end) and copy again"
            )


def _refuse_nonempty(conn, destination: str) -> None:
    for table in tables():
        count = conn.execute(select(func.count()).select_from(table)).scalar_one()
        if count:
            raise StorageError(
                f"the destination {destination} is not empty (its {table.name} table has {count} "
                "rows); copy into a new, empty database"
            )


def _reset_sequences(conn) -> None:
    """PostgreSQL's serial columns go on after the copied ids (SQLite's INTEGER keys take max(id) + 1 anyway)."""
    if conn.dialect.name != "postgresql":
        return
    for table in tables():
        column = table.autoincrement_column
        if column is not None:
            conn.execute(
                text(
                    f"SELECT setval(pg_get_serial_sequence('{table.name}', '{column.name}'), "
                    f"COALESCE(MAX({column.name}), 1), MAX({column.name}) IS NOT NULL) FROM {table.name}"
                )
            )


def require_head(engine: Engine, url: str, what: str) -> str:
    revision, head = current_revision(engine), head_revision()
    if revision != head:
        raise StorageError(
            f"the {what} {shown_url(url)} has schema revision {revision or 'none'}, this swarmevo's "
            f"is {head}; run: swarmevo db upgrade --database-url URL on it first"
        )
    return revision


def copy_all(
    source: Engine, source_url: str, destination: Engine, destination_url: str, now: datetime, log=None
) -> CopyReport:
    """Copy every table of ``source`` into the empty ``destination`` (both at this swarmevo's schema)."""
    src_name, dst_name = shown_url(source_url), shown_url(destination_url)
    revision = require_head(source, source_url, "source")
    require_head(destination, destination_url, "destination")
    try:
        snapshot = (
            source.execution_options(isolation_level="REPEATABLE READ")
            if source.dialect.name == "postgresql"
            else source
        )
        with (
            snapshot.connect() as src,
            src.begin(),
            destination.execution_options(writer=True).connect() as dst,
            dst.begin() as written,
        ):
            _refuse_live_writers(src, now)
            _refuse_nonempty(dst, dst_name)
            copied = []
            for table in tables():
                digest, rows, batch = hashlib.sha256(), 0, []
                for row in src.execution_options(yield_per=BATCH).execute(_ordered(table, src.dialect.name)):
                    digest.update(canonical_row(row))
                    digest.update(b"\n")
                    batch.append(row._asdict())
                    rows += 1
                    if len(batch) == BATCH:
                        _insert(dst, table, batch)
                        batch = []
                if batch:
                    _insert(dst, table, batch)
                copied.append(TableCopy(table.name, rows, digest.hexdigest()))
                if log is not None:
                    log(f"{table.name}: {rows} rows")
            _reset_sequences(dst)
            for want in copied:  # read back through the destination's own driver before anything is committed
                got = _hash(dst, m.Base.metadata.tables[want.table])
                if got != want:
                    written.rollback()
                    raise StorageError(
                        f"the copy of {want.table} differs from its source ({got.rows} rows hashed "
                        f"{got.sha256[:12]}, the source's {want.rows} rows {want.sha256[:12]}); "
                        "nothing was committed"
                    )
    except SQLAlchemyError as exc:
        cause = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        raise StorageError(f"cannot copy {src_name} to {dst_name} ({cause}); nothing was committed") from None
    return CopyReport(src_name, dst_name, revision, tuple(copied))


def content_hashes(engine: Engine) -> tuple[TableCopy, ...]:
    """Every table's rows and hash, for a check that two databases hold the same."""
    with engine.connect() as conn:
        return tuple(_hash(conn, table) for table in tables())
