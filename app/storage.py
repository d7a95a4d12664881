"""The storage layer: every read and write of the store goes through :class:`Storage`.

Contract
--------

Sessions
    One SQLAlchemy session per transaction, from the :meth:`Storage.session` context
    manager: it commits when the block ends, rolls back on an exception, and is closed
    either way. Objects come back detached (``expire_on_commit=False``) with their column
    attributes loaded; relationships are not loaded. Nothing holds a session between
    calls, so a Storage is safe to share between threads (the API's threadpool, worker and
    heartbeat threads) and processes each make their own.

    On SQLite every write transaction starts with ``BEGIN IMMEDIATE`` (the write lock is
    taken up front, so concurrent writers queue on the busy timeout instead of failing
    with a lock upgrade); reads use a deferred ``BEGIN``. A claim or a stale requeue first
    looks in a read transaction and writes only when it found a row, so idle workers polling
    an empty queue take no write lock.

Study status
    ``queued -> running -> succeeded | failed | cancelled``, and nothing else, except:

    - ``queued -> running`` only by :meth:`Storage.claim`, which is atomic: on SQLite an
      ``UPDATE ... RETURNING`` inside ``BEGIN IMMEDIATE``; on PostgreSQL
      ``SELECT ... FOR UPDATE SKIP LOCKED`` then an update in the same transaction. Two
      claimers never get the same study.
    - ``running -> succeeded | failed | cancelled`` and every write of a running study's
      results (:meth:`record_generation`, :meth:`heartbeat`, :meth:`finish`, :meth:`fail`,
      :meth:`finish_cancelled`) only by the worker that holds the claim. Each is one guarded
      ``UPDATE ... WHERE id = ? AND status = 'running' AND worker_id = ?``; a worker that
      lost its claim (requeued as stale, or the study deleted) gets :class:`LostClaim` and
      must drop the study without writing anything.
    - ``queued -> cancelled`` by :meth:`request_cancel`. For a running study it only sets
      ``cancel_requested``; the worker honours it between generations (it sees it in the
      result of :meth:`record_generation` and through :meth:`heartbeat`) and ends the study
      as cancelled.
    - ``running -> queued`` by the owning worker's :meth:`release` (graceful shutdown), and
      by :meth:`requeue_stale` when the heartbeat is older than the
      stale timeout (the worker died or hangs). Generations and the checkpoint are kept, so
      the next claimer resumes from the last checkpoint. Any worker or the API may call it.

    An illegal move raises :class:`IllegalTransition` (a :class:`StorageError`).

Generations
    :meth:`record_generation` writes the generation record, the study's progress and the
    new checkpoint in one transaction: after a crash the checkpoint and the last stored
    generation always agree. Re-recording a generation (after a resume) replaces it.

Reading results
    :meth:`iter_generations` and :meth:`iter_pareto` yield rows a page at a time, each page
    read in its own short transaction (keyset pagination on generation / k), so a streamed
    export holds neither a session nor the whole result. :meth:`latest_generation` reads
    only the newest record.

Deleting
    :meth:`delete_study` removes the study and everything it owns in one transaction and
    keeps its id in ``deleted_studies``: no later study gets that id (SQLite would hand out
    the largest id again; new ids are allocated past the deleted ones there), and reading it
    says when it was deleted.

Owners and quotas
    A study's ``owner`` is the name of the API token that submitted it (``default_owner``,
    ``local``, with auth off). ``create_study(max_queued=)`` counts that owner's queued
    studies, so the queued quota is per token. The count and the insert are serialised per
    owner (:meth:`lock_owner`), so simultaneous submissions never pass the quota together.

Tokens
    :meth:`create_token` returns a new ``mt_...`` token once and stores only its SHA-256
    (:func:`hash_token`); names are unique (:class:`TokenNameTaken`). :meth:`find_token`
    is a read (``last_used_at`` is refreshed at most once a minute). :meth:`revoke_token`
    deletes the row; the token's studies stay with its name.

JSON
    Non-finite floats (NaN, ±inf) are stored as null (:func:`json_safe`): PostgreSQL's JSON
    type has no NaN, and the API must send valid JSON.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import math
import secrets
import zlib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Engine, delete, func, select, text, update
from sqlalchemy.exc import DBAPIError, IntegrityError, OperationalError
from sqlalchemy.orm import Session, defer, sessionmaker

from models.text import name_problem

from .states import TERMINAL, StudyStatus
from .orm import ApiToken, Checkpoint, DeletedStudy, DesignDetail, Generation, ParetoDesign, Study, utcnow


class StorageError(RuntimeError):
    """Base class of the storage layer's refusals."""


class NotFound(StorageError):
    """No such study."""


class IllegalTransition(StorageError):
    """A status change the contract does not allow (see the module docstring)."""


class LostClaim(IllegalTransition):
    """The caller is not (or no longer) the worker running this study."""


class QuotaExceeded(StorageError):
    """An owner has too many queued studies."""

    def __init__(self, message: str, limit: int):
        super().__init__(message)
        self.limit = limit


def _not_found(s: Session, study_id: int, owner: str | None) -> NotFound:
    """NotFound for a missing study, saying when it was deleted (to its owner only: others
    learn no more of another owner's studies than that there is none)."""
    gone = s.get(DeletedStudy, study_id)
    if gone is not None and (owner is None or gone.owner == owner):
        return NotFound(f"study {study_id} was deleted on {gone.deleted_at:%Y-%m-%d %H:%M} UTC")
    return NotFound(f"no study {study_id}")


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (tuples become lists)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy scalars and arrays
        return json_safe(value.tolist())
    return value


TOKEN_PREFIX = "mt_"
TOKEN_TOUCH_S = 60.0


def token_name_error(name: str) -> str | None:
    """Why ``name`` (stripped) cannot name a token, or None: 1 to 200 characters and no control
    characters (a newline or tab would break `token list`, one tab-separated token a line, and
    the logs)."""
    if not name or len(name) > 200:
        return "a token name must be 1 to 200 characters"
    return name_problem(name)


class TokenNameTaken(StorageError):
    """An API token of that name exists already."""


def hash_token(token: str) -> str:
    """SHA-256 hex of a bearer token: what ``api_tokens.token_hash`` stores.

    Tokens are 256 random bits, so a fast hash is enough (there is nothing to brute-force);
    the raw token is never stored.
    """
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).hexdigest()


@dataclass(frozen=True)
class Claimed:
    """What a worker gets from :meth:`Storage.claim`."""

    id: int
    name: str
    spec: dict[str, Any]
    attempts: int


@dataclass(frozen=True)
class CheckpointData:
    generation: int
    data: bytes


class Storage:
    """The store on one engine; see the module docstring for the contract."""

    def __init__(self, engine: Engine):
        self.engine = engine
        self.sqlite = engine.dialect.name == "sqlite"
        self._read = sessionmaker(engine, expire_on_commit=False)
        write_bind = engine.execution_options(sqlite_begin="IMMEDIATE") if self.sqlite else engine
        self._write = sessionmaker(write_bind, expire_on_commit=False)

    @contextmanager
    def session(self, *, write: bool = True) -> Iterator[Session]:
        """One transaction: commit at the end of the block, roll back on an exception."""
        with (self._write if write else self._read)() as session:
            with session.begin():
                yield session

    def _any(self, query: Any) -> bool:
        """Whether ``query`` finds a row, in a read transaction. An idle worker's claim and
        requeue look first, so that polling an empty queue never takes SQLite's write lock
        (the write that follows re-checks under the lock)."""
        with self.session(write=False) as s:
            return s.scalar(query) is not None

    def dispose(self) -> None:
        self.engine.dispose()

    # ------------------------------------------------------------------------- studies

    def create_study(
        self, spec: dict[str, Any], *, name: str, owner: str, generations_total: int, max_queued: int | None = None
    ) -> Study:
        """Insert a queued study; QuotaExceeded if ``owner`` already has ``max_queued`` queued."""
        with self.session() as s:
            if max_queued is not None:
                self.lock_owner(s, owner)
                queued = s.scalar(
                    select(func.count())
                    .select_from(Study)
                    .where(Study.owner == owner, Study.status == StudyStatus.QUEUED)
                )
                if queued >= max_queued:
                    raise QuotaExceeded(
                        f"owner {owner!r} already has {queued} queued studies "
                        f"(limit max_queued_per_owner = {max_queued})",
                        max_queued,
                    )
            study = Study(
                name=name[:200],
                owner=owner,
                spec=json_safe(spec),
                status=StudyStatus.QUEUED,
                generations_total=int(generations_total),
                progress=0.0,
                generations_done=0,
                n_evals=0,
                cancel_requested=False,
                attempts=0,
            )
            if self.sqlite:  # past every id ever given (BEGIN IMMEDIATE: no writer in between)
                study.id = 1 + max(
                    s.scalar(select(func.max(Study.id))) or 0, s.scalar(select(func.max(DeletedStudy.id))) or 0
                )
            s.add(study)
            s.flush()
            return study

    def get_study(self, study_id: int, *, owner: str | None = None) -> Study:
        """The study row (NotFound if missing, or owned by someone else when ``owner`` is given)."""
        with self.session(write=False) as s:
            study = s.get(Study, study_id)
            if study is None or (owner is not None and study.owner != owner):
                raise _not_found(s, study_id, owner)
            return study

    def list_studies(
        self,
        *,
        owner: str | None = None,
        status: str | None = None,
        limit: int = 50,
        offset: int = 0,
        with_spec: bool = True,
    ) -> tuple[list[Study], int]:
        """A page of studies, newest first, and the total count. ``with_spec=False`` leaves
        the spec out (the API's list: reading a row's ``spec`` then raises)."""
        with self.session(write=False) as s:
            where = []
            if owner is not None:
                where.append(Study.owner == owner)
            if status is not None:
                where.append(Study.status == status)
            total = s.scalar(select(func.count()).select_from(Study).where(*where))
            # the spec is the study with its system inline, tens of kB of JSON a row: decoding
            # it was most of the API list's time (which reads a running row's algorithm alone)
            query = select(Study).options(defer(Study.spec)) if not with_spec else select(Study)
            rows = s.scalars(query.where(*where).order_by(Study.id.desc()).limit(limit).offset(offset)).all()
            return list(rows), int(total or 0)

    def algorithms(self, study_ids: Sequence[int]) -> dict[int, dict[str, Any]]:
        """The ``algorithm`` object of each study's spec."""
        if not study_ids:
            return {}
        with self.session(write=False) as s:
            rows = s.execute(select(Study.id, Study.spec["algorithm"]).where(Study.id.in_(list(study_ids))))
            return {int(i): (a if isinstance(a, dict) else {}) for i, a in rows}

    def count_studies(self) -> int:
        with self.session(write=False) as s:
            return int(s.scalar(select(func.count()).select_from(Study)) or 0)

    def delete_study(self, study_id: int, *, owner: str | None = None) -> None:
        """Delete a study and everything it owns. A worker running it loses its claim."""
        with self.session() as s:
            # The study row first, locked (PostgreSQL), as record_generation takes it: one lock
            # order, so a delete during a generation write waits instead of deadlocking.
            study = s.scalar(select(Study).where(Study.id == study_id).with_for_update())
            if study is None or (owner is not None and study.owner != owner):
                raise _not_found(s, study_id, owner)
            for table in (Generation, ParetoDesign, Checkpoint, DesignDetail):
                s.execute(delete(table).where(table.study_id == study_id))
            s.execute(delete(Study).where(Study.id == study_id))
            s.add(DeletedStudy(id=study_id, owner=study.owner, deleted_at=utcnow()))

    def request_cancel(self, study_id: int, *, owner: str | None = None) -> str:
        """Cancel: a queued study becomes cancelled at once; a running one gets the flag.

        Returns the status after the call. IllegalTransition for a finished study.
        """
        with self.session() as s:
            study = s.get(Study, study_id)
            if study is None or (owner is not None and study.owner != owner):
                raise _not_found(s, study_id, owner)
            if study.status == StudyStatus.QUEUED:
                now = utcnow()
                study.status, study.finished_at, study.cancel_requested = StudyStatus.CANCELLED, now, True
                return StudyStatus.CANCELLED
            if study.status == StudyStatus.RUNNING:
                study.cancel_requested = True
                return StudyStatus.RUNNING
            raise IllegalTransition(f"study {study_id} is already {study.status}")

    def lock_owner(self, s: Session, owner: str) -> None:
        """Serialise this transaction with every other one that locks ``owner`` (a quota's
        count and insert). SQLite: already so (BEGIN IMMEDIATE takes the write lock first);
        PostgreSQL: a transaction-scoped advisory lock on the owner's CRC-32 (a collision of
        two owners only makes them wait for each other)."""
        if not self.sqlite:
            s.execute(select(func.pg_advisory_xact_lock(zlib.crc32(owner.encode("utf-8", "surrogatepass")))))

    # -------------------------------------------------------------------------- claims

    def claim(self, worker_id: str) -> Claimed | None:
        """Atomically move the oldest queued study to running for ``worker_id`` (or None)."""
        row = self.claim_oldest(
            Study, worker_id, (Study.id, Study.name, Study.spec, Study.attempts), updated_at=utcnow()
        )
        return None if row is None else Claimed(id=row.id, name=row.name, spec=row.spec, attempts=row.attempts)

    def claim_oldest(self, model: Any, worker_id: str, returning: tuple[Any, ...], **extra: Any) -> Any:
        """queued -> running for the oldest queued row of ``model`` (studies, gap runs); the
        returned columns of that row, or None when nothing is queued."""
        now = utcnow()
        values = dict(
            status=StudyStatus.RUNNING,
            worker_id=worker_id,
            heartbeat_at=now,
            started_at=func.coalesce(model.started_at, now),
            attempts=model.attempts + 1,
            **extra,
        )
        oldest = (
            select(model.id).where(model.status == StudyStatus.QUEUED).order_by(model.created_at, model.id).limit(1)
        )
        if not self._any(oldest):
            return None
        with self.session() as s:
            if self.sqlite:
                # BEGIN IMMEDIATE (the write session) + UPDATE ... RETURNING: one statement.
                target = oldest.scalar_subquery()
            else:
                target = s.scalar(oldest.with_for_update(skip_locked=True))
                if target is None:
                    return None
            return s.execute(
                update(model)
                .where(model.id == target, model.status == StudyStatus.QUEUED)
                .values(**values)
                .returning(*returning)
                .execution_options(synchronize_session=False)
            ).first()

    def _guarded(self, s: Session, study_id: int, worker_id: str, /, **values: Any) -> None:
        """UPDATE the running study owned by worker_id, or raise LostClaim."""
        values.setdefault("updated_at", utcnow())
        self.guarded_update(s, Study, study_id, worker_id, **values)

    @staticmethod
    def guarded_update(s: Session, model: Any, row_id: Any, worker_id: str, /, **values: Any) -> None:
        """UPDATE the running row of ``model`` that worker_id holds, or raise LostClaim."""
        result = s.execute(
            update(model)
            .where(model.id == row_id, model.status == StudyStatus.RUNNING, model.worker_id == worker_id)
            .values(**values)
            .execution_options(synchronize_session=False)
        )
        if result.rowcount != 1:
            raise LostClaim(f"{model.__tablename__} {row_id} is not running on worker {worker_id}")

    def heartbeat(self, study_id: int, worker_id: str) -> bool:
        """Refresh the heartbeat; returns cancel_requested. LostClaim if no longer ours."""
        with self.session() as s:
            self._guarded(s, study_id, worker_id, heartbeat_at=utcnow())
            return bool(s.scalar(select(Study.cancel_requested).where(Study.id == study_id)))

    def cancel_requested(self, study_id: int) -> bool:
        with self.session(write=False) as s:
            return bool(s.scalar(select(Study.cancel_requested).where(Study.id == study_id)))

    def record_generation(
        self, study_id: int, worker_id: str, record: dict[str, Any], checkpoint: bytes | None
    ) -> bool:
        """Store one generation, the progress and the checkpoint in one transaction.

        ``record`` is GenerationRecord.to_dict(). Returns cancel_requested. LostClaim if the
        study is no longer running on ``worker_id`` (then nothing is written).
        """
        gen = int(record["generation"])
        now = utcnow()
        with self.session() as s:
            # The guarded update first: it takes the row (and on PostgreSQL its lock).
            self._guarded(s, study_id, worker_id, heartbeat_at=now)
            study = s.scalar(select(Study).where(Study.id == study_id))
            s.execute(delete(Generation).where(Generation.study_id == study_id, Generation.generation >= gen))
            hv = record.get("hypervolume")
            s.add(
                Generation(
                    study_id=study_id,
                    generation=gen,
                    n_evals=int(record.get("n_evals") or 0),
                    elapsed_s=float(record.get("elapsed_s") or 0.0),
                    hypervolume=hv if isinstance(hv, (int, float)) and math.isfinite(hv) else None,
                    feasible=int(record.get("feasible") or 0),
                    record=json_safe(record),
                    created_at=now,
                )
            )
            s.flush()
            done = int(s.scalar(select(func.count()).select_from(Generation).where(Generation.study_id == study_id)))
            total = max(1, study.generations_total)
            # A record's n_evals counts the run's evaluations so far (cumulative), and this
            # generation is now the newest one stored.
            s.execute(
                update(Study)
                .where(Study.id == study_id)
                .values(
                    generations_done=done,
                    progress=min(1.0, done / total),
                    n_evals=int(record.get("n_evals") or 0),
                    hypervolume=hv if isinstance(hv, (int, float)) and math.isfinite(hv) else None,
                )
                .execution_options(synchronize_session=False)
            )
            if checkpoint is not None:
                existing = s.get(Checkpoint, study_id)
                if existing is None:
                    s.add(Checkpoint(study_id=study_id, generation=gen, data=bytes(checkpoint), created_at=now))
                else:
                    existing.generation, existing.data, existing.created_at = gen, bytes(checkpoint), now
            return bool(study.cancel_requested)

    def latest_checkpoint(self, study_id: int) -> CheckpointData | None:
        with self.session(write=False) as s:
            row = s.get(Checkpoint, study_id)
            return None if row is None else CheckpointData(row.generation, bytes(row.data))

    def finish(self, study_id: int, worker_id: str, pareto: Sequence[dict[str, Any]]) -> None:
        """running -> succeeded with the final front (ParetoDesign.to_dict() items)."""
        with self.session() as s:
            now = utcnow()
            self._guarded(
                s,
                study_id,
                worker_id,
                status=StudyStatus.SUCCEEDED,
                progress=1.0,
                finished_at=now,
                heartbeat_at=now,
                error=None,
            )
            s.execute(delete(ParetoDesign).where(ParetoDesign.study_id == study_id))
            for k, design in enumerate(pareto):
                design = json_safe(dict(design))
                s.add(
                    ParetoDesign(
                        study_id=study_id,
                        k=int(design.get("index", k)),
                        feasible=bool(design.get("feasible", True)),
                        design=design,
                    )
                )

    def fail(self, study_id: int, worker_id: str, error: str) -> None:
        """running -> failed with the error message."""
        with self.session() as s:
            self._guarded(s, study_id, worker_id, status=StudyStatus.FAILED, error=error[:10_000], finished_at=utcnow())

    def finish_cancelled(self, study_id: int, worker_id: str) -> None:
        """running -> cancelled (the worker honoured cancel_requested)."""
        with self.session() as s:
            self._guarded(s, study_id, worker_id, status=StudyStatus.CANCELLED, finished_at=utcnow())

    def release(self, study_id: int, worker_id: str) -> None:
        """running -> queued by the owning worker (graceful shutdown); checkpoints kept."""
        with self.session() as s:
            self._guarded(s, study_id, worker_id, status=StudyStatus.QUEUED, worker_id=None)

    def requeue_stale(self, timeout_s: float, *, now: dt.datetime | None = None) -> list[int]:
        """running -> queued for every study whose heartbeat is older than ``timeout_s``."""
        return self.requeue_stale_rows(Study, timeout_s, now, updated_at=utcnow())

    def requeue_stale_rows(
        self,
        model: Any,
        timeout_s: float,
        now: dt.datetime | None,
        *,
        max_attempts: int | None = None,
        given_up: dict[str, Any] | None = None,
        **extra: Any,
    ) -> list[Any]:
        """running -> queued (with ``extra``) for the rows of ``model`` whose heartbeat is older
        than ``timeout_s``; with ``max_attempts``, those that had that many attempts get the
        values ``given_up`` instead (in the same transaction). Returns the requeued ids."""
        now = now or utcnow()
        cutoff = now - dt.timedelta(seconds=timeout_s)
        if not self._any(
            select(model.id).where(model.status == StudyStatus.RUNNING, model.heartbeat_at < cutoff).limit(1)
        ):
            return []
        with self.session() as s:
            if max_attempts is not None:
                s.execute(
                    update(model)
                    .where(
                        model.status == StudyStatus.RUNNING, model.heartbeat_at < cutoff, model.attempts >= max_attempts
                    )
                    .values(worker_id=None, **(given_up or {}))
                    .execution_options(synchronize_session=False)
                )
            stale = select(model.id).where(model.status == StudyStatus.RUNNING, model.heartbeat_at < cutoff)
            if not self.sqlite:
                stale = stale.with_for_update(skip_locked=True)
            ids = list(s.scalars(stale))
            if ids:
                s.execute(
                    update(model)
                    .where(model.id.in_(ids), model.status == StudyStatus.RUNNING)
                    .values(status=StudyStatus.QUEUED, worker_id=None, **extra)
                    .execution_options(synchronize_session=False)
                )
            return ids

    # ------------------------------------------------------------------------- results

    def generations(self, study_id: int) -> list[Generation]:
        with self.session(write=False) as s:
            return list(
                s.scalars(select(Generation).where(Generation.study_id == study_id).order_by(Generation.generation))
            )

    def generation(self, study_id: int, generation: int) -> Generation:
        """One stored generation (with its record); NotFound if it is not stored."""
        with self.session(write=False) as s:
            row = s.scalar(
                select(Generation).where(Generation.study_id == study_id, Generation.generation == generation)
            )
            if row is None:
                raise NotFound(f"study {study_id} has no stored generation {generation}")
            return row

    def latest_generation(self, study_id: int) -> Generation | None:
        """The newest stored generation (with its record), or None."""
        with self.session(write=False) as s:
            return s.scalar(
                select(Generation)
                .where(Generation.study_id == study_id)
                .order_by(Generation.generation.desc())
                .limit(1)
            )

    def iter_generations(
        self, study_id: int, *, offset: int = 0, limit: int | None = None, batch: int = 20
    ) -> Iterator[Generation]:
        """The stored generations in order, read ``batch`` at a time, each batch in its own
        short transaction (for streaming: no session is held between batches)."""
        after, skipped, sent = None, 0, 0
        while limit is None or sent < limit:
            with self.session(write=False) as s:
                q = select(Generation).where(Generation.study_id == study_id)
                if after is not None:
                    q = q.where(Generation.generation > after)
                q = q.order_by(Generation.generation)
                if skipped < offset:
                    q = q.offset(offset)
                    skipped = offset
                rows = list(s.scalars(q.limit(batch)))
            if not rows:
                return
            for row in rows:
                if limit is not None and sent >= limit:
                    return
                yield row
                sent += 1
            after = rows[-1].generation

    def iter_pareto(self, study_id: int, *, batch: int = 200) -> Iterator[ParetoDesign]:
        """The final front in k order, ``batch`` rows per short transaction."""
        after = None
        while True:
            with self.session(write=False) as s:
                q = select(ParetoDesign).where(ParetoDesign.study_id == study_id)
                if after is not None:
                    q = q.where(ParetoDesign.k > after)
                rows = list(s.scalars(q.order_by(ParetoDesign.k).limit(batch)))
            if not rows:
                return
            yield from rows
            after = rows[-1].k

    def has_pareto(self, study_id: int) -> bool:
        with self.session(write=False) as s:
            return s.scalar(select(ParetoDesign.id).where(ParetoDesign.study_id == study_id).limit(1)) is not None

    def generation_summaries(self, study_id: int) -> list[dict[str, Any]]:
        """generation, hypervolume, feasible, n_evals, elapsed_s, created_at (no populations)."""
        with self.session(write=False) as s:
            rows = s.execute(
                select(
                    Generation.generation,
                    Generation.hypervolume,
                    Generation.feasible,
                    Generation.n_evals,
                    Generation.elapsed_s,
                    Generation.created_at,
                )
                .where(Generation.study_id == study_id)
                .order_by(Generation.generation)
            )
            return [dict(r._mapping) for r in rows]

    def pareto(self, study_id: int, *, limit: int | None = None, offset: int = 0) -> list[ParetoDesign]:
        with self.session(write=False) as s:
            q = select(ParetoDesign).where(ParetoDesign.study_id == study_id).order_by(ParetoDesign.k).offset(offset)
            if limit is not None:
                q = q.limit(limit)
            return list(s.scalars(q))

    def pareto_design(self, study_id: int, k: int) -> ParetoDesign:
        with self.session(write=False) as s:
            row = s.scalar(select(ParetoDesign).where(ParetoDesign.study_id == study_id, ParetoDesign.k == k))
            if row is None:
                raise NotFound(f"study {study_id} has no Pareto design {k}")
            return row

    def design_detail(self, study_id: int, k: int) -> dict[str, Any] | None:
        with self.session(write=False) as s:
            row = s.get(DesignDetail, (study_id, k))
            return None if row is None else row.detail

    def put_design_detail(self, study_id: int, k: int, detail: dict[str, Any]) -> None:
        with self.session() as s:
            if s.get(Study, study_id) is None:
                return
            row = s.get(DesignDetail, (study_id, k))
            if row is None:
                s.add(DesignDetail(study_id=study_id, k=k, detail=json_safe(detail)))
            else:
                row.detail = json_safe(detail)

    # -------------------------------------------------------------------------- tokens

    def create_token(self, name: str, *, read_only: bool = False) -> str:
        """A new bearer token (returned once, stored as its SHA-256 only).

        TokenNameTaken if a token of that name exists (revoke it first to rotate).
        """
        name = name.strip()
        if (problem := token_name_error(name)) is not None:
            raise ValueError(problem)
        token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        try:
            with self.session() as s:
                if s.scalar(select(ApiToken.id).where(ApiToken.name == name)) is not None:
                    raise TokenNameTaken(f"a token named {name!r} exists; revoke it first to replace it")
                s.add(ApiToken(name=name, token_hash=hash_token(token), read_only=read_only))
        except IntegrityError:  # a concurrent create of the same name
            raise TokenNameTaken(f"a token named {name!r} exists; revoke it first to replace it") from None
        return token

    def find_token(self, token: str) -> ApiToken | None:
        """The token row for a raw bearer token, or None. ``last_used_at`` is refreshed at
        most once a minute (a read per request, not a write)."""
        if not token or len(token) > 512:
            return None
        digest = hash_token(token)
        with self.session(write=False) as s:
            row = s.scalar(select(ApiToken).where(ApiToken.token_hash == digest))
        if row is None:
            return None
        now = utcnow()
        if row.last_used_at is None or (now - row.last_used_at).total_seconds() > TOKEN_TOUCH_S:
            try:
                with self.session() as s:
                    s.execute(
                        update(ApiToken)
                        .where(ApiToken.id == row.id)
                        .values(last_used_at=now)
                        .execution_options(synchronize_session=False)
                    )
                row.last_used_at = now
            except OperationalError:  # a busy database must not refuse a valid token
                pass
        return row

    def list_tokens(self) -> list[ApiToken]:
        with self.session(write=False) as s:
            return list(s.scalars(select(ApiToken).order_by(ApiToken.name)))

    def revoke_token(self, name: str) -> bool:
        """Delete the token called ``name`` (its studies stay, owned by that name)."""
        with self.session() as s:
            return s.execute(delete(ApiToken).where(ApiToken.name == name)).rowcount > 0

    # -------------------------------------------------------------------------- health

    def ping(self) -> None:
        with self.session(write=False) as s:
            s.execute(select(1))

    def write_problem(self) -> str | None:
        """Why the store cannot be written (read-only file, read-only server), or None: a
        write of nothing, rolled back. Another error (the database is down) is raised."""
        try:
            with self._write() as session:
                transaction = session.begin()
                try:
                    session.execute(text("UPDATE alembic_version SET version_num = version_num"))
                finally:
                    transaction.rollback()
        except DBAPIError as exc:
            if (reason := read_only_reason(exc)) is not None:
                return reason
            raise
        return None


#: What the drivers say when the database can be read but never written.
_READ_ONLY = ("readonly database", "read-only transaction", "read-only file system", "read only file system")


def read_only_reason(exc: BaseException) -> str | None:
    """The driver's reason when ``exc`` says the database cannot be written at all (a
    read-only or immutable file, a read-only server or transaction); None for other errors
    (the database is down, a lock timed out), which a retry may cure."""
    text_ = str(getattr(exc, "orig", None) or exc).strip().splitlines()
    first = text_[0] if text_ else ""
    low = first.lower()
    if any(marker in low for marker in _READ_ONLY):
        return first[:300]
    return None


def terminal(status: str) -> bool:
    return status in TERMINAL
