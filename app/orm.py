"""The tables of the store (SQLAlchemy 2 typed ``Mapped[]`` models).

- ``studies``: one row per submitted study: its spec (the study with its system inlined),
  status (queued, running, succeeded, failed, cancelled), progress, error, owning worker,
  heartbeat, cancel request, owner and times.
- ``generations``: one record per finished generation (the solver's GenerationRecord as
  JSON, with hypervolume, feasible count, evaluations and elapsed time as columns).
- ``pareto_designs``: the final front of a succeeded study.
- ``checkpoints``: the latest solver checkpoint of each study (one row per study).
- ``design_details``: cached full evaluations of Pareto designs.
- ``api_tokens``: hashed bearer tokens.
- ``gap_runs``: model-gap runs (``POST /api/gap``): the measurement, status (queued,
  running, done, failed), progress message, owning worker, heartbeat, and the report or
  the error (revision 0003).
- ``deleted_studies``: the ids of deleted studies, never given to another (revision 0004).
- ``analyses``: sensitivity and what-if jobs of a study's design (``POST
  /api/studies/{id}/sensitivity``, ``/what-if``): kind, design, request, status (queued,
  running, done, failed), owning worker, heartbeat, and the document or the error; deleted
  with their study (revision 0005).

Datetimes are timezone-aware UTC in Python on every backend.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    CheckConstraint,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from .states import AnalysisStatus, GapRunStatus, StudyStatus

NAMING = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc)


class UTCDateTime(TypeDecorator):
    """A timezone-aware UTC datetime; SQLite (which keeps no zone) stores naive UTC."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: dt.datetime | None, dialect) -> dt.datetime | None:  # noqa: ANN001
        if value is None:
            return None
        if value.tzinfo is None:
            value = value.replace(tzinfo=dt.timezone.utc)
        value = value.astimezone(dt.timezone.utc)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: dt.datetime | None, dialect) -> dt.datetime | None:  # noqa: ANN001
        if value is None:
            return None
        return value.replace(tzinfo=dt.timezone.utc) if value.tzinfo is None else value.astimezone(dt.timezone.utc)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)
    type_annotation_map = {dt.datetime: UTCDateTime(), dict[str, Any]: JSON(), list[Any]: JSON()}


class Study(Base):
    __tablename__ = "studies"
    __table_args__ = (
        CheckConstraint(f"status IN ({', '.join(repr(str(v)) for v in StudyStatus)})", name="status"),
        Index("ix_studies_status_created", "status", "created_at"),
        Index("ix_studies_owner_status", "owner", "status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(200))
    owner: Mapped[str] = mapped_column(String(200), default="local")
    spec: Mapped[dict[str, Any]]
    status: Mapped[str] = mapped_column(String(16), default=StudyStatus.QUEUED)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    generations_total: Mapped[int] = mapped_column(Integer, default=0)
    generations_done: Mapped[int] = mapped_column(Integer, default=0)
    n_evals: Mapped[int] = mapped_column(Integer, default=0)
    hypervolume: Mapped[float | None] = mapped_column(Float)
    error: Mapped[str | None] = mapped_column(Text)
    worker_id: Mapped[str | None] = mapped_column(String(200))
    heartbeat_at: Mapped[dt.datetime | None]
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[dt.datetime] = mapped_column(default=utcnow, onupdate=utcnow)
    started_at: Mapped[dt.datetime | None]
    finished_at: Mapped[dt.datetime | None]

    generations: Mapped[list["Generation"]] = relationship(
        back_populates="study", cascade="all, delete-orphan", passive_deletes=True, order_by="Generation.generation"
    )
    pareto: Mapped[list["ParetoDesign"]] = relationship(
        cascade="all, delete-orphan", passive_deletes=True, order_by="ParetoDesign.k"
    )
    checkpoint: Mapped["Checkpoint | None"] = relationship(cascade="all, delete-orphan", passive_deletes=True)


class Generation(Base):
    __tablename__ = "generations"
    __table_args__ = (UniqueConstraint("study_id", "generation"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    generation: Mapped[int] = mapped_column(Integer)
    n_evals: Mapped[int] = mapped_column(Integer, default=0)
    elapsed_s: Mapped[float] = mapped_column(Float, default=0.0)
    hypervolume: Mapped[float | None] = mapped_column(Float)
    feasible: Mapped[int] = mapped_column(Integer, default=0)
    record: Mapped[dict[str, Any]]
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)

    study: Mapped[Study] = relationship(back_populates="generations")


class ParetoDesign(Base):
    __tablename__ = "pareto_designs"
    __table_args__ = (UniqueConstraint("study_id", "k"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    k: Mapped[int] = mapped_column(Integer)
    feasible: Mapped[bool] = mapped_column(Boolean, default=True)
    design: Mapped[dict[str, Any]]  # ParetoDesign.to_dict(): x, objectives, constraints, reevaluated


class Checkpoint(Base):
    __tablename__ = "checkpoints"

    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), primary_key=True)
    generation: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow, onupdate=utcnow)


class DesignDetail(Base):
    __tablename__ = "design_details"

    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), primary_key=True)
    k: Mapped[int] = mapped_column(Integer, primary_key=True)
    detail: Mapped[dict[str, Any]]
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class DeletedStudy(Base):
    """The id of a deleted study (revision 0004): an id is never given to another study, so a
    bookmark or a shared link of a deleted study says so instead of opening a newer one."""

    __tablename__ = "deleted_studies"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    owner: Mapped[str] = mapped_column(String(200))
    deleted_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class ApiToken(Base):
    """A bearer token; only its SHA-256 is stored (revision 0002)."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    read_only: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    last_used_at: Mapped[dt.datetime | None]


class GapRun(Base):
    """One model-gap run; a worker claims it like a study (app/gap_storage.py)."""

    __tablename__ = "gap_runs"
    __table_args__ = (
        CheckConstraint(f"status IN ({', '.join(repr(str(v)) for v in GapRunStatus)})", name="status"),
        Index("ix_gap_runs_status_created", "status", "created_at"),
        Index("ix_gap_runs_owner_created", "owner", "created_at"),
    )

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    owner: Mapped[str] = mapped_column(String(200), default="local")
    measurement: Mapped[dict[str, Any]]
    status: Mapped[str] = mapped_column(String(16), default=GapRunStatus.QUEUED)
    progress: Mapped[str] = mapped_column(String(500), default="queued")
    verdict: Mapped[str | None] = mapped_column(String(32))
    report: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    worker_id: Mapped[str | None] = mapped_column(String(200))
    heartbeat_at: Mapped[dt.datetime | None]
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    started_at: Mapped[dt.datetime | None]
    finished_at: Mapped[dt.datetime | None]


class Analysis(Base):
    """One sensitivity or what-if job of a study's design; a worker claims it like a model-gap
    run (app/analysis_storage.py)."""

    __tablename__ = "analyses"
    __table_args__ = (
        CheckConstraint(f"status IN ({', '.join(repr(str(v)) for v in AnalysisStatus)})", name="status"),
        CheckConstraint("kind IN ('sensitivity', 'what-if')", name="kind"),
        Index("ix_analyses_status_created", "status", "created_at"),
        Index("ix_analyses_owner_status", "owner", "status"),
        Index("ix_analyses_study_id", "study_id"),
    )

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    owner: Mapped[str] = mapped_column(String(200), default="local")
    design: Mapped[dict[str, Any]]  # {"source": "nominal"} or {"source": "pareto", "study_id", "k"}
    x: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # a Pareto design's variables by path
    options: Mapped[dict[str, Any]]  # samples, seed and (what-if) scales as [pattern, scale] pairs
    status: Mapped[str] = mapped_column(String(16), default=AnalysisStatus.QUEUED)
    progress: Mapped[str] = mapped_column(String(500), default="queued")
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    worker_id: Mapped[str | None] = mapped_column(String(200))
    heartbeat_at: Mapped[dt.datetime | None]
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    started_at: Mapped[dt.datetime | None]
    finished_at: Mapped[dt.datetime | None]
