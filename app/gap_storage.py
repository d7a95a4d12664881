"""Model-gap runs in the store: ``GapRunStore(storage)`` (table ``gap_runs``, revision 0003).

Contract (the same as a study's, app/storage.py, without generations or cancel)
--------------------------------------------------------------------------------

Status
    ``queued -> running -> done | failed``, and nothing else, except ``running -> queued``
    by :meth:`GapRunStore.requeue_stale` when the heartbeat is older than the stale timeout
    (the worker was killed): the next claimer runs the measurement again from the start.
    The workflow is deterministic and the stored measurement holds its system inline, so
    the report does not depend on who ran it. A run whose worker went silent
    ``MAX_ATTEMPTS`` times (a measurement that kills its worker, e.g. out of memory) is
    failed instead of requeued, so it cannot take the workers down in a loop.

    - ``queued -> running`` only by :meth:`GapRunStore.claim`, atomic as a study's claim
      (``UPDATE ... RETURNING`` in ``BEGIN IMMEDIATE`` on SQLite, ``FOR UPDATE SKIP LOCKED``
      on PostgreSQL): two workers never run the same measurement.
    - Every write of a running run (:meth:`beat`, :meth:`finish`, :meth:`fail`) is one guarded ``UPDATE ... WHERE status = 'running' AND worker_id
      = ?``; a worker that lost the run gets :class:`~app.storage.LostClaim`.

Owners and quotas
    A run's ``owner`` is the API token's name; :meth:`create` refuses (QuotaExceeded) when
    the owner has ``max_pending`` runs queued or running (count and insert serialised per
    owner, as a study's quota is). :meth:`get` and :meth:`page` with
    ``owner`` see only that owner's runs (None: every run, auth off).

Ids are 24 random hex digits, so a run's address cannot be guessed.
"""

from __future__ import annotations

import datetime as dt
import secrets
from dataclasses import dataclass
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import load_only

from .orm import GapRun, utcnow
from .states import GapRunStatus
from .storage import NotFound, QuotaExceeded, Storage, json_safe

PROGRESS_CHARS = 500
MAX_ATTEMPTS = 3


@dataclass(frozen=True)
class ClaimedGapRun:
    id: str
    measurement: dict[str, Any]
    attempts: int


class GapRunStore:
    """The gap runs of one :class:`~app.storage.Storage`; see the module docstring."""

    def __init__(self, storage: Storage):
        self.storage = storage

    def create(self, measurement: dict[str, Any], *, name: str, owner: str, max_pending: int | None = None) -> GapRun:
        with self.storage.session() as s:
            if max_pending is not None:
                self.storage.lock_owner(s, owner)
                pending = s.scalar(
                    select(func.count())
                    .select_from(GapRun)
                    .where(GapRun.owner == owner, GapRun.status.in_((GapRunStatus.QUEUED, GapRunStatus.RUNNING)))
                )
                if pending >= max_pending:
                    raise QuotaExceeded(
                        f"owner {owner!r} already has {pending} model-gap runs queued or running "
                        f"(limit max_gap_runs_per_owner = {max_pending})",
                        max_pending,
                    )
            run = GapRun(
                id=secrets.token_hex(12),
                name=name[:200],
                owner=owner,
                measurement=json_safe(measurement),
                status=GapRunStatus.QUEUED,
                progress="queued",
                attempts=0,
                created_at=utcnow(),
            )
            s.add(run)
            s.flush()
            return run

    def get(self, run_id: str, *, owner: str | None = None) -> GapRun:
        """The whole row (NotFound if missing, or another owner's when ``owner`` is given)."""
        with self.storage.session(write=False) as s:
            run = s.get(GapRun, run_id)
            if run is None or (owner is not None and run.owner != owner):
                raise NotFound(f"no model-gap run {run_id!r}")
            return run

    def page(self, *, owner: str | None = None, limit: int = 50, offset: int = 0) -> tuple[list[GapRun], int]:
        """A page of runs, newest first, without their measurements and reports; and the total."""
        where = [] if owner is None else [GapRun.owner == owner]
        with self.storage.session(write=False) as s:
            total = s.scalar(select(func.count()).select_from(GapRun).where(*where))
            cols = (
                GapRun.id,
                GapRun.name,
                GapRun.owner,
                GapRun.status,
                GapRun.progress,
                GapRun.verdict,
                GapRun.attempts,
                GapRun.created_at,
                GapRun.started_at,
                GapRun.finished_at,
            )
            rows = s.scalars(
                select(GapRun)
                .options(load_only(*cols))
                .where(*where)
                .order_by(GapRun.created_at.desc(), GapRun.id)
                .limit(limit)
                .offset(offset)
            ).all()
            return list(rows), int(total or 0)

    def delete(self, run_id: str, *, owner: str | None = None) -> None:
        """Delete a run; a worker running it loses its claim."""
        with self.storage.session() as s:
            where = [GapRun.id == run_id] + ([] if owner is None else [GapRun.owner == owner])
            if s.execute(delete(GapRun).where(*where)).rowcount != 1:
                raise NotFound(f"no model-gap run {run_id!r}")

    # ------------------------------------------------------------------ the worker's side

    def claim(self, worker_id: str) -> ClaimedGapRun | None:
        row = self.storage.claim_oldest(
            GapRun, worker_id, (GapRun.id, GapRun.measurement, GapRun.attempts), progress="starting"
        )
        return None if row is None else ClaimedGapRun(id=row.id, measurement=row.measurement, attempts=row.attempts)

    def beat(self, run_id: str, worker_id: str, progress: str | None = None) -> None:
        """Refresh the heartbeat (and the progress message). LostClaim if no longer ours."""
        values: dict[str, Any] = {"heartbeat_at": utcnow()}
        if progress is not None:
            values["progress"] = progress[:PROGRESS_CHARS]
        with self.storage.session() as s:
            self.storage.guarded_update(s, GapRun, run_id, worker_id, **values)

    def finish(self, run_id: str, worker_id: str, report: dict[str, Any]) -> None:
        """running -> done with the report."""
        now = utcnow()
        verdict = report.get("verdict")
        with self.storage.session() as s:
            self.storage.guarded_update(
                s,
                GapRun,
                run_id,
                worker_id,
                status=GapRunStatus.DONE,
                progress="done",
                report=json_safe(report),
                verdict=None if verdict is None else str(verdict)[:32],
                heartbeat_at=now,
                finished_at=now,
                error=None,
            )

    def fail(self, run_id: str, worker_id: str, error: str) -> None:
        """running -> failed with the error message."""
        with self.storage.session() as s:
            self.storage.guarded_update(
                s,
                GapRun,
                run_id,
                worker_id,
                status=GapRunStatus.FAILED,
                progress="failed",
                error=error[:10_000],
                finished_at=utcnow(),
            )

    def requeue_stale(self, timeout_s: float, *, now: dt.datetime | None = None) -> list[str]:
        """running -> queued for every run whose heartbeat is older than ``timeout_s``; those
        that have had ``MAX_ATTEMPTS`` already -> failed. Returns the requeued ids."""
        now = now or utcnow()
        given_up = dict(
            status=GapRunStatus.FAILED,
            progress="failed",
            finished_at=now,
            error=f"its worker stopped answering in each of {MAX_ATTEMPTS} attempts (killed, or "
            "out of memory?); not run again",
        )
        return self.storage.requeue_stale_rows(
            GapRun,
            timeout_s,
            now,
            max_attempts=MAX_ATTEMPTS,
            given_up=given_up,
            progress="queued (its worker went silent)",
        )
