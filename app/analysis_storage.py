"""Sensitivity and what-if jobs in the store: ``AnalysisStore(storage)`` (table ``analyses``,
revision 0005).

Contract (a model-gap run's, app/gap_storage.py, with a study and a kind)
--------------------------------------------------------------------------

Status
    ``queued -> running -> done | failed``, and nothing else, except ``running -> queued``
    by :meth:`AnalysisStore.requeue_stale` when the heartbeat is older than the stale
    timeout (the worker was killed): the next claimer computes the job again from the
    start. A job is deterministic (its seed is stored, or the study's ``algorithm.seed``), so
    the document does not depend on who ran it. A job whose worker went silent
    ``MAX_ATTEMPTS`` times is failed instead of requeued, so it cannot take the workers
    down in a loop.

    - ``queued -> running`` only by :meth:`AnalysisStore.claim`, atomic as a study's claim
      (``UPDATE ... RETURNING`` in ``BEGIN IMMEDIATE`` on SQLite, ``FOR UPDATE SKIP LOCKED``
      on PostgreSQL): two workers never run the same job.
    - Every write of a running job (:meth:`beat`, :meth:`finish`, :meth:`fail`) is one
      guarded ``UPDATE ... WHERE status = 'running' AND worker_id = ?``; a worker that lost
      the job gets :class:`~app.storage.LostClaim`.

    An illegal move raises :class:`~app.storage.IllegalTransition` (LostClaim is one).

Study and design
    A job belongs to one study (``study_id``; deleted with it: its worker then loses the
    claim) and names the design it is of: ``{"source": "nominal"}`` or ``{"source":
    "pareto", "study_id", "k"}``, whose variables ``x`` are copied in when it is created.

Owners and quotas
    A job's ``owner`` is the API token's name; :meth:`create` refuses (QuotaExceeded) when
    the owner has ``max_pending`` jobs queued or running (count and insert serialised per
    owner, as a study's quota is). :meth:`get` with ``owner`` sees only that owner's jobs
    (None: every job, auth off).

Ids are 24 random hex digits, so a job's address cannot be guessed.
"""

from __future__ import annotations

import datetime as dt
import secrets
from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, select

from .analysis import KINDS
from .orm import Analysis, utcnow
from .states import AnalysisStatus
from .storage import NotFound, QuotaExceeded, Storage, json_safe

PROGRESS_CHARS = 500
MAX_ATTEMPTS = 3


@dataclass(frozen=True)
class ClaimedAnalysis:
    id: str
    kind: str
    study_id: int
    design: dict[str, Any]
    x: dict[str, float] | None
    options: dict[str, Any]
    attempts: int


class AnalysisStore:
    """The sensitivity and what-if jobs of one :class:`~app.storage.Storage`; see the module
    docstring."""

    def __init__(self, storage: Storage):
        self.storage = storage

    def create(
        self,
        kind: str,
        study_id: int,
        *,
        owner: str,
        design: dict[str, Any],
        x: dict[str, float] | None,
        options: dict[str, Any],
        max_pending: int | None = None,
    ) -> Analysis:
        """A queued job of ``kind`` ("sensitivity", "what-if") of study ``study_id``'s design;
        QuotaExceeded past ``max_pending`` queued or running jobs of ``owner``."""
        if kind not in KINDS:
            raise ValueError(f"kind: must be one of {', '.join(KINDS)} (got {kind!r})")
        with self.storage.session() as s:
            if max_pending is not None:
                self.storage.lock_owner(s, owner)
                pending = s.scalar(
                    select(func.count())
                    .select_from(Analysis)
                    .where(
                        Analysis.owner == owner,
                        Analysis.status.in_((AnalysisStatus.QUEUED, AnalysisStatus.RUNNING)),
                    )
                )
                if pending >= max_pending:
                    raise QuotaExceeded(
                        f"owner {owner!r} already has {pending} sensitivity or what-if jobs queued or running "
                        f"(limit max_analyses_per_owner = {max_pending})",
                        max_pending,
                    )
            job = Analysis(
                id=secrets.token_hex(12),
                kind=kind,
                study_id=study_id,
                owner=owner,
                design=json_safe(design),
                x=None if x is None else json_safe(x),
                options=json_safe(options),
                status=AnalysisStatus.QUEUED,
                progress="queued",
                attempts=0,
                created_at=utcnow(),
            )
            s.add(job)
            s.flush()
            return job

    def get(self, job_id: str, *, study_id: int | None = None, kind: str | None = None, owner: str | None = None):
        """The whole row; NotFound if missing, or of another study, kind or (when ``owner``
        is given) owner. Returns an :class:`~app.orm.Analysis`."""
        with self.storage.session(write=False) as s:
            job = s.get(Analysis, job_id)
            if (
                job is None
                or (study_id is not None and job.study_id != study_id)
                or (kind is not None and job.kind != kind)
                or (owner is not None and job.owner != owner)
            ):
                raise NotFound(
                    f"no {kind or 'analysis'} job {job_id!r}" + ("" if study_id is None else f" of study {study_id}")
                )
            return job

    def queued_before(self, job: Analysis) -> int:
        """How many jobs were queued before ``job`` and wait still (its place in the queue)."""
        with self.storage.session(write=False) as s:
            return int(
                s.scalar(
                    select(func.count())
                    .select_from(Analysis)
                    .where(Analysis.status == AnalysisStatus.QUEUED, Analysis.created_at < job.created_at)
                )
                or 0
            )

    # ------------------------------------------------------------------ the worker's side

    def claim(self, worker_id: str) -> ClaimedAnalysis | None:
        """queued -> running for the oldest queued job, or None."""
        row = self.storage.claim_oldest(
            Analysis,
            worker_id,
            (
                Analysis.id,
                Analysis.kind,
                Analysis.study_id,
                Analysis.design,
                Analysis.x,
                Analysis.options,
                Analysis.attempts,
            ),
            progress="computing",
        )
        if row is None:
            return None
        return ClaimedAnalysis(
            id=row.id,
            kind=row.kind,
            study_id=row.study_id,
            design=row.design,
            x=row.x,
            options=row.options,
            attempts=row.attempts,
        )

    def beat(self, job_id: str, worker_id: str, progress: str | None = None) -> None:
        """Refresh the heartbeat (and the progress message). LostClaim if no longer ours."""
        values: dict[str, Any] = {"heartbeat_at": utcnow()}
        if progress is not None:
            values["progress"] = progress[:PROGRESS_CHARS]
        with self.storage.session() as s:
            self.storage.guarded_update(s, Analysis, job_id, worker_id, **values)

    def finish(self, job_id: str, worker_id: str, document: dict[str, Any]) -> None:
        """running -> done with the document."""
        now = utcnow()
        with self.storage.session() as s:
            self.storage.guarded_update(
                s,
                Analysis,
                job_id,
                worker_id,
                status=AnalysisStatus.DONE,
                progress="done",
                result=json_safe(document),
                heartbeat_at=now,
                finished_at=now,
                error=None,
            )

    def fail(self, job_id: str, worker_id: str, error: str) -> None:
        """running -> failed with the error message (one ``field: reason`` a line)."""
        with self.storage.session() as s:
            self.storage.guarded_update(
                s,
                Analysis,
                job_id,
                worker_id,
                status=AnalysisStatus.FAILED,
                progress="failed",
                error=error[:10_000],
                finished_at=utcnow(),
            )

    def requeue_stale(self, timeout_s: float, *, now: dt.datetime | None = None) -> list[str]:
        """running -> queued for every job whose heartbeat is older than ``timeout_s``; those
        that have had ``MAX_ATTEMPTS`` already -> failed. Returns the requeued ids."""
        now = now or utcnow()
        given_up = dict(
            status=AnalysisStatus.FAILED,
            progress="failed",
            finished_at=now,
            error=f"its worker stopped answering in each of {MAX_ATTEMPTS} attempts (killed, or "
            "out of memory?); not run again",
        )
        return self.storage.requeue_stale_rows(
            Analysis,
            timeout_s,
            now,
            max_attempts=MAX_ATTEMPTS,
            given_up=given_up,
            progress="queued (its worker went silent)",
        )
