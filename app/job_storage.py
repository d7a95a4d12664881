"""The queue of stored jobs a worker claims: :class:`JobStore`, one contract for every kind of
job. Model-gap runs (app/gap_storage.py, table ``gap_runs``) and sensitivity and what-if jobs
(app/analysis_storage.py, table ``analyses``) are its kinds; each names its table, its status
enum, what a claimer reads and where the result goes, and adds what it alone has.

Contract (a study's, app/storage.py, without generations, checkpoints or cancel)
---------------------------------------------------------------------------------

Sessions
    Every method is one transaction of :meth:`~app.storage.Storage.session`; rows come back
    detached with their columns loaded.

Status
    ``queued -> running -> done | failed`` (the kind's status enum, app/states.py), and
    nothing else, except ``running -> queued`` by :meth:`JobStore.requeue_stale` when the
    heartbeat is older than the stale timeout (the worker was killed): the next claimer runs
    the job again from the start. A job is deterministic (its input is stored whole, its seed
    with it), so the result does not depend on who ran it. A job whose worker went silent
    ``MAX_ATTEMPTS`` times (one that kills its worker, e.g. out of memory) is failed instead
    of requeued, so it cannot take the workers down in a loop.

    - ``queued -> running`` only by :meth:`JobStore.claim`, atomic as a study's claim
      (``UPDATE ... RETURNING`` in ``BEGIN IMMEDIATE`` on SQLite, ``FOR UPDATE SKIP LOCKED``
      on PostgreSQL): two workers never run the same job.
    - Every write of a running job (:meth:`~JobStore.beat`, :meth:`~JobStore.finish`,
      :meth:`~JobStore.fail`) is one guarded ``UPDATE ... WHERE status = 'running' AND
      worker_id = ?``; a worker that lost the job (requeued, or the row deleted) gets
      :class:`~app.storage.LostClaim` and must drop it without writing.

    An illegal move raises :class:`~app.storage.IllegalTransition` (LostClaim is one).

Owners and quotas
    A job's ``owner`` is the API token's name; creating one refuses (QuotaExceeded) when the
    owner has ``max_pending`` jobs of that kind queued or running (count and insert
    serialised per owner, as a study's quota is). :meth:`JobStore.get` with ``owner`` sees
    only that owner's jobs (None: every job, auth off).

Ids are 24 random hex digits, so a job's address cannot be guessed.
"""

from __future__ import annotations

import datetime as dt
import secrets
from dataclasses import fields
from typing import Any, ClassVar

from sqlalchemy import func, select

from .orm import utcnow
from .storage import NotFound, QuotaExceeded, Storage

PROGRESS_CHARS = 500  # the width of the ``progress`` column
ERROR_CHARS = 10_000
MAX_ATTEMPTS = 3  # claims of a job whose worker went silent each time, before it is failed


class JobStore:
    """The jobs of one kind in one :class:`~app.storage.Storage`; see the module docstring.

    A kind is a subclass that sets the class attributes below and :meth:`_result_values`,
    and adds its own ``create`` (the columns of its input) on top of :meth:`_create`.
    """

    #: The ORM class (app/orm.py) of the kind's table: ``id``, ``owner``, ``status``,
    #: ``progress``, ``error``, ``worker_id``, ``heartbeat_at``, ``attempts``, ``created_at``,
    #: ``started_at`` and ``finished_at`` columns, the rest the kind's own.
    model: ClassVar[Any]
    #: The kind's status enum (app/states.py), with QUEUED, RUNNING, DONE and FAILED.
    status: ClassVar[Any]
    #: The frozen dataclass a claimer gets; its fields name the columns the claim reads.
    claimed: ClassVar[type]
    #: ``progress`` of a job just claimed.
    claim_progress: ClassVar[str]
    #: One job and several in messages ("model-gap run", "model-gap runs").
    noun: ClassVar[str]
    nouns: ClassVar[str]
    #: The setting a refused create names (its value is ``max_pending``).
    quota_setting: ClassVar[str]

    def __init__(self, storage: Storage):
        self.storage = storage

    def _result_values(self, result: dict[str, Any]) -> dict[str, Any]:
        """The columns :meth:`finish` writes for the job's ``result`` (JSON-safe)."""
        raise NotImplementedError

    def not_found(self, job_id: str, **match: Any) -> str:
        """The message of :meth:`get`'s NotFound."""
        return f"no {self.noun} {job_id!r}"

    # ------------------------------------------------------------------ the API's side

    def _create(self, *, owner: str, max_pending: int | None, **columns: Any) -> Any:
        """Insert a queued job of ``owner`` with the kind's ``columns``; QuotaExceeded when the
        owner has ``max_pending`` queued or running already. Returns the row."""
        model, status = self.model, self.status
        with self.storage.session() as s:
            if max_pending is not None:
                self.storage.lock_owner(s, owner)
                pending = s.scalar(
                    select(func.count())
                    .select_from(model)
                    .where(model.owner == owner, model.status.in_((status.QUEUED, status.RUNNING)))
                )
                if pending >= max_pending:
                    raise QuotaExceeded(
                        f"owner {owner!r} already has {pending} {self.nouns} queued or running "
                        f"(limit {self.quota_setting} = {max_pending})",
                        max_pending,
                    )
            job = model(
                id=secrets.token_hex(12),
                owner=owner,
                status=status.QUEUED,
                progress="queued",
                attempts=0,
                created_at=utcnow(),
                **columns,
            )
            s.add(job)
            s.flush()
            return job

    def get(self, job_id: str, *, owner: str | None = None, **match: Any) -> Any:
        """The whole row; NotFound if missing, or another owner's (when ``owner`` is given),
        or if a column named in ``match`` holds another value (a None value matches any)."""
        wanted = {"owner": owner, **match}
        with self.storage.session(write=False) as s:
            job = s.get(self.model, job_id)
            if job is None or any(
                value is not None and getattr(job, column) != value for column, value in wanted.items()
            ):
                raise NotFound(self.not_found(job_id, **match))
            return job

    def queued_before(self, job: Any) -> int:
        """How many jobs were queued before ``job`` and wait still (its place in the queue)."""
        model = self.model
        with self.storage.session(write=False) as s:
            return int(
                s.scalar(
                    select(func.count())
                    .select_from(model)
                    .where(model.status == self.status.QUEUED, model.created_at < job.created_at)
                )
                or 0
            )

    # ------------------------------------------------------------------ the worker's side

    def claim(self, worker_id: str) -> Any:
        """queued -> running for the oldest queued job: a :attr:`claimed`, or None."""
        columns = tuple(getattr(self.model, f.name) for f in fields(self.claimed))
        row = self.storage.claim_oldest(self.model, worker_id, columns, progress=self.claim_progress)
        return None if row is None else self.claimed(**row._mapping)

    def beat(self, job_id: str, worker_id: str, progress: str | None = None) -> None:
        """Refresh the heartbeat (and the progress message). LostClaim if no longer ours."""
        values: dict[str, Any] = {"heartbeat_at": utcnow()}
        if progress is not None:
            values["progress"] = progress[:PROGRESS_CHARS]
        self._write(job_id, worker_id, **values)

    def finish(self, job_id: str, worker_id: str, result: dict[str, Any]) -> None:
        """running -> done with the result (the kind's :meth:`_result_values`)."""
        now = utcnow()
        values = self._result_values(result)
        self._write(
            job_id,
            worker_id,
            status=self.status.DONE,
            progress="done",
            heartbeat_at=now,
            finished_at=now,
            error=None,
            **values,
        )

    def fail(self, job_id: str, worker_id: str, error: str) -> None:
        """running -> failed with the error message."""
        self._write(
            job_id,
            worker_id,
            status=self.status.FAILED,
            progress="failed",
            error=error[:ERROR_CHARS],
            finished_at=utcnow(),
        )

    def _write(self, job_id: str, worker_id: str, **values: Any) -> None:
        """One guarded UPDATE of the running job that ``worker_id`` holds, or LostClaim."""
        with self.storage.session() as s:
            self.storage.guarded_update(s, self.model, job_id, worker_id, **values)

    def requeue_stale(self, timeout_s: float, *, now: dt.datetime | None = None) -> list[str]:
        """running -> queued for every job whose heartbeat is older than ``timeout_s``; those
        that have had ``MAX_ATTEMPTS`` already -> failed. Returns the requeued ids."""
        now = now or utcnow()
        given_up = dict(
            status=self.status.FAILED,
            progress="failed",
            finished_at=now,
            error=f"its worker stopped answering in each of {MAX_ATTEMPTS} attempts (killed, or "
            "out of memory?); not run again",
        )
        return self.storage.requeue_stale_rows(
            self.model,
            timeout_s,
            now,
            max_attempts=MAX_ATTEMPTS,
            given_up=given_up,
            progress="queued (its worker went silent)",
        )
