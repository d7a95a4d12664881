"""The states of stored work and the outcomes of a worker's run, as enums.

Values are the strings stored in the ``status`` columns (checked there by a constraint) and
sent by the API, so a ``StrEnum`` member compares equal to its stored string.

Study: ``queued → running → succeeded | failed | cancelled``; a running study whose worker
stops sending heartbeats goes back to ``queued`` (the reaper), and a queued one may be
cancelled at once. Model-gap run: ``queued → running → done | failed``, requeued the same way.
Analysis (a sensitivity or what-if job of a study's design): the same states as a model-gap
run, requeued the same way.
"""

from __future__ import annotations

from enum import StrEnum


class StudyStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


#: A study in one of these states is never run again.
TERMINAL = (StudyStatus.SUCCEEDED, StudyStatus.FAILED, StudyStatus.CANCELLED)


class GapRunStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"


class AnalysisStatus(StrEnum):
    """A sensitivity or what-if job (app/analysis_storage.py)."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"


class RunOutcome(StrEnum):
    """What a worker's run of one claimed study, model-gap run or analysis ended in."""

    SUCCEEDED = "succeeded"  # a study ran to its end and its result is stored
    DONE = "done"  # a model-gap run's report (an analysis's document) is stored
    CANCELLED = "cancelled"  # the study was cancelled while it ran
    FAILED = "failed"  # the input or the computation failed: the error is stored
    LOST = "lost"  # the claim was taken over (reaped as stale): nothing was written
    RELEASED = "released"  # the worker is stopping: the study is queued again at once
    ABANDONED = "abandoned"  # the database stayed away: left running, requeued when stale
