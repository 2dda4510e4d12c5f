"""SQLAlchemy 2.x models. The storage logic lives in repository.py; these are only tables."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, BigInteger, Boolean, DateTime, Float, ForeignKey, Index, Integer, LargeBinary, String, Text
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column


class Base(DeclarativeBase):
    pass


WIDE = BigInteger().with_variant(Integer, "sqlite")
"""A 64-bit integer: PostgreSQL's bigint (revision 0005); on SQLite the INTEGER that revision 0001 made,
64 bits whatever its declared type."""
NAME_WIDE = String(400).with_variant(String(8), "sqlite")
"""A fitness name: varchar(400) on PostgreSQL (revision 0006); on SQLite the VARCHAR(8) that revision 0001
declared, which SQLite does not enforce."""


class Run(Base):
    __tablename__ = "runs"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    spec: Mapped[dict] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16), index=True)
    reason: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime)
    updated_at: Mapped[datetime] = mapped_column(DateTime)
    started_at: Mapped[datetime | None] = mapped_column(DateTime)
    lease_owner: Mapped[str | None] = mapped_column(String(100))
    lease_expires_at: Mapped[datetime | None] = mapped_column(DateTime)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    stage: Mapped[str | None] = mapped_column(String(32))
    generations_done: Mapped[int] = mapped_column(Integer, default=0)
    generations_total: Mapped[int] = mapped_column(Integer)
    evaluations_done: Mapped[int] = mapped_column(Integer, default=0)
    world_steps_done: Mapped[int] = mapped_column(WIDE, default=0)
    world_steps_total: Mapped[int] = mapped_column(WIDE)
    """A paper-sized run takes more than 2**31 world steps."""
    best_fitness: Mapped[float | None] = mapped_column(Float)
    mean_fitness: Mapped[float | None] = mapped_column(Float)
    evals_per_second: Mapped[float | None] = mapped_column(Float)


class Stage(Base):
    __tablename__ = "stages"
    run_id: Mapped[str] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    name: Mapped[str] = mapped_column(String(32), primary_key=True)
    status: Mapped[str] = mapped_column(String(16))
    generations_done: Mapped[int] = mapped_column(Integer, default=0)
    cache_key: Mapped[str | None] = mapped_column(String(64), index=True)
    """SHA-256 of what fixes the stage's outcome (services/run/stage_cache.py); None before revision 0003."""
    cached_from: Mapped[str | None] = mapped_column(String(36))
    """The run whose stage of the same key this one was copied from; None for a stage evolved here."""


class Generation(Base):
    __tablename__ = "generations"
    run_id: Mapped[str] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    stage: Mapped[str] = mapped_column(String(32), primary_key=True)
    index: Mapped[int] = mapped_column(Integer, primary_key=True)
    seq: Mapped[int] = mapped_column(Integer)
    strategy: Mapped[str] = mapped_column(String(32))
    """The evolution strategy that wrote ``state`` (services/es)."""
    state: Mapped[bytes] = mapped_column(LargeBinary)
    """The strategy's state after this generation: an opaque, versioned document."""
    metrics: Mapped[dict] = mapped_column(JSON)
    committed_at: Mapped[datetime] = mapped_column(DateTime)
    __table_args__ = (Index("ix_generations_run_seq", "run_id", "seq", unique=True),)


class Candidate(Base):
    __tablename__ = "candidates"
    run_id: Mapped[str] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    stage: Mapped[str] = mapped_column(String(32), primary_key=True)
    generation: Mapped[int] = mapped_column(Integer, primary_key=True)
    """-1: the held-out re-evaluation of the stage's final candidates."""
    index: Mapped[int] = mapped_column(Integer, primary_key=True)
    genome: Mapped[bytes] = mapped_column(LargeBinary)
    """Little-endian float64."""
    sigma: Mapped[float] = mapped_column(Float)
    fitness: Mapped[float | None] = mapped_column(Float)
    episodes: Mapped[list | None] = mapped_column(JSON)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    error: Mapped[str | None] = mapped_column(Text)


class Artefact(Base):
    __tablename__ = "artefacts"
    sha256: Mapped[str] = mapped_column(String(64), primary_key=True)
    document: Mapped[str] = mapped_column(Text)


class Champion(Base):
    __tablename__ = "champions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    run_id: Mapped[str] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    stage: Mapped[str] = mapped_column(String(32))
    experiment: Mapped[str] = mapped_column(String(32), index=True)
    fitness_function: Mapped[str] = mapped_column(NAME_WIDE)
    """F1, F2, F_ex … or a document's weighted sum (``sum:coverage=0.1,…``)."""
    final_fitness: Mapped[str] = mapped_column(NAME_WIDE)
    heldout_fitness: Mapped[float] = mapped_column(Float)
    heldout: Mapped[dict] = mapped_column(JSON)
    artefact_sha256: Mapped[str] = mapped_column(ForeignKey("artefacts.sha256"))
    created_at: Mapped[datetime] = mapped_column(DateTime)
    __table_args__ = (Index("ix_champions_run_stage", "run_id", "stage", unique=True),)


class Analysis(Base):
    __tablename__ = "analyses"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    spec: Mapped[dict] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16), index=True)
    reason: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime)
    updated_at: Mapped[datetime] = mapped_column(DateTime)
    started_at: Mapped[datetime | None] = mapped_column(DateTime)
    lease_owner: Mapped[str | None] = mapped_column(String(100))
    lease_expires_at: Mapped[datetime | None] = mapped_column(DateTime)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    cells_done: Mapped[int] = mapped_column(Integer, default=0)
    cells_total: Mapped[int] = mapped_column(Integer)
    world_steps_done: Mapped[int] = mapped_column(BigInteger, default=0)
    world_steps_total: Mapped[int] = mapped_column(BigInteger)
    summary: Mapped[dict | None] = mapped_column(JSON)


class AnalysisCell(Base):
    __tablename__ = "analysis_cells"
    analysis_id: Mapped[str] = mapped_column(ForeignKey("analyses.id", ondelete="CASCADE"), primary_key=True)
    champion: Mapped[int] = mapped_column(Integer, primary_key=True)
    condition: Mapped[str] = mapped_column(String(200), primary_key=True)
    episodes: Mapped[list] = mapped_column(JSON)
    seconds: Mapped[float] = mapped_column(Float)
    seq: Mapped[int] = mapped_column(Integer)
    committed_at: Mapped[datetime] = mapped_column(DateTime)
    __table_args__ = (Index("ix_analysis_cells_seq", "analysis_id", "seq", unique=True),)
