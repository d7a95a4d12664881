"""Sensitivity and what-if jobs in the store: ``AnalysisStore(storage)`` (table ``analyses``,
revision 0005).

A job is a job of app/job_storage.py, whose contract it follows: claimed atomically,
written by its worker only, requeued when that worker goes silent and failed after
``MAX_ATTEMPTS`` such attempts. A job is deterministic (its seed is stored, or the study's
``algorithm.seed``), so the document does not depend on who ran it.

What a job has of its own: a ``kind`` (app/analysis.py ``KINDS``); a study (``study_id``;
the job is deleted with it, and its worker then loses the claim); the design it is of,
``{"source": "nominal"}`` or ``{"source": "pareto", "study_id", "k"}``, whose variables
``x`` are copied in when it is created, and the request's ``options``; its result, the
``result`` document. :meth:`AnalysisStore.get` may also ask for the study and the kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .analysis import KINDS
from .job_storage import JobStore
from .orm import Analysis
from .states import AnalysisStatus
from .storage import json_safe


@dataclass(frozen=True)
class ClaimedAnalysis:
    id: str
    kind: str
    study_id: int
    design: dict[str, Any]
    x: dict[str, float] | None
    options: dict[str, Any]
    attempts: int


class AnalysisStore(JobStore):
    """The sensitivity and what-if jobs of one :class:`~app.storage.Storage`; see the module
    docstring."""

    model = Analysis
    status = AnalysisStatus
    claimed = ClaimedAnalysis
    claim_progress = "computing"
    noun, nouns = "analysis job", "sensitivity or what-if jobs"
    quota_setting = "max_analyses_per_owner"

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
        job: Analysis = self._create(
            owner=owner,
            max_pending=max_pending,
            kind=kind,
            study_id=study_id,
            design=json_safe(design),
            x=None if x is None else json_safe(x),
            options=json_safe(options),
        )
        return job

    def _result_values(self, document: dict[str, Any]) -> dict[str, Any]:
        return {"result": json_safe(document)}

    def not_found(self, job_id: str, *, study_id: int | None = None, kind: str | None = None, **_: Any) -> str:
        return f"no {kind or 'analysis'} job {job_id!r}" + ("" if study_id is None else f" of study {study_id}")
