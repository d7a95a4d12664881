"""/healthz: liveness and database health (503 with the reason when it cannot be written)."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import func, select

from ...db import current_revision
from ...orm import Study
from ...states import StudyStatus
from ..deps import SessionDep, StorageDep
from ..errors import READ_ONLY_ADVICE, SafeJSONResponse
from ..schemas import HealthPublic, MessageResponse

router = APIRouter(tags=["health"])


@router.get(
    "/healthz",
    response_model=HealthPublic,
    summary="Liveness and database health",
    responses={
        503: {"model": MessageResponse, "description": "the database is unreachable, or cannot be written (the reason)"}
    },
)
def healthz(storage: StorageDep, session: SessionDep) -> HealthPublic | SafeJSONResponse:
    if (reason := storage.write_problem()) is not None:
        return SafeJSONResponse({"detail": READ_ONLY_ADVICE.format(reason=reason)}, status_code=503)
    counts = dict(session.execute(select(Study.status, func.count()).group_by(Study.status)).all())
    return HealthPublic(
        status="ok",
        database=storage.engine.dialect.name,
        revision=current_revision(storage.engine),
        queued=int(counts.get(StudyStatus.QUEUED, 0)),
        running=int(counts.get(StudyStatus.RUNNING, 0)),
    )
