"""Model-gap runs in the store: ``GapRunStore(storage)`` (table ``gap_runs``, revision 0003).

A run is a job of app/job_storage.py, whose contract it follows: claimed atomically,
written by its worker only, requeued when that worker goes silent and failed after
``MAX_ATTEMPTS`` such attempts. The workflow is deterministic and the stored measurement
holds its system inline, so the report does not depend on who ran it.

What a run has of its own: a ``name``; its input, the ``measurement``; its result, the
``report`` with its ``verdict`` as a column of its own (the list shows it); a page of runs
(:meth:`GapRunStore.page`, ``owner`` seeing only theirs); and :meth:`GapRunStore.delete`,
after which a worker running it loses its claim.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import load_only

from .job_storage import JobStore
from .orm import GapRun
from .states import GapRunStatus
from .storage import NotFound, json_safe


@dataclass(frozen=True)
class ClaimedGapRun:
    id: str
    measurement: dict[str, Any]
    attempts: int


class GapRunStore(JobStore):
    """The model-gap runs of one :class:`~app.storage.Storage`; see the module docstring."""

    model = GapRun
    status = GapRunStatus
    claimed = ClaimedGapRun
    claim_progress = "starting"
    noun, nouns = "model-gap run", "model-gap runs"
    quota_setting = "max_gap_runs_per_owner"

    def create(self, measurement: dict[str, Any], *, name: str, owner: str, max_pending: int | None = None) -> GapRun:
        """A queued run of ``measurement``; QuotaExceeded past ``max_pending`` of ``owner``'s."""
        run: GapRun = self._create(
            owner=owner, max_pending=max_pending, name=name[:200], measurement=json_safe(measurement)
        )
        return run

    def _result_values(self, report: dict[str, Any]) -> dict[str, Any]:
        verdict = report.get("verdict")
        return {"report": json_safe(report), "verdict": None if verdict is None else str(verdict)[:32]}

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
