"""Sensitivity and what-if jobs of a stored study's design: ``/api/studies/{id}/sensitivity``
and ``/api/studies/{id}/what-if``.

Include with ``app.include_router(router)``. ``mountopt sensitivity`` and ``mountopt
what-if`` (docs/sensitivity.md) of one design of a stored study, its nominal design or a
final Pareto design k, as queued jobs that the workers compute (app/worker.py; jobs go
before model-gap runs and studies, and a worker running a study takes them between its
generations):

- ``POST /api/studies/{id}/sensitivity`` ``{"design", "samples", "seed"}`` and
  ``POST /api/studies/{id}/what-if`` ``{"design", "scales", "samples", "seed"}``: the request
  is checked at once and stored as a queued job; ``202 {"id", "kind", "status", "url"}``
  with ``Location`` (the job's URL below). Each counts towards the token's submission rate
  (``submit_rate_limit``) and needs a token that may write; an owner has at most
  ``max_analyses_per_owner`` jobs queued or running (429 past it).
- ``GET /api/studies/{id}/sensitivity/{job}`` and ``GET /api/studies/{id}/what-if/{job}``:
  ``{"id", "kind", "study_id", "design", "request", "status": queued|running|done|failed,
  "progress", "queued_before", "attempts", times, "result" (when done: the document the CLI
  writes, sensitivity.json or what-if.json), "errors" (when failed)}``.

Jobs live in the store (table ``analyses``, app/analysis_storage.py): they survive a restart,
a job whose worker is killed is requeued after the stale timeout and computed again, and a
job is deleted with its study.

Errors: unknown fields, a k the final front does not have, a scale pattern that names no
scattered parameter, a negative scale or too many samples give the app-wide 422 with field
paths; a study (or job) of another owner 404; design k of a study whose final front does not
exist yet (still running, failed, cancelled), or a study without scatter, 409.
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field, ValidationError, WithJsonSchema, field_validator

from ...analysis import AnalysisRefused, check, study_key
from ...analysis_storage import AnalysisStore
from ...orm import Analysis
from ...states import AnalysisStatus
from ...storage import QuotaExceeded, Storage
from ..deps import PrincipalDep, SettingsDep, StorageDep, StudyId, WriterDep
from ..errors import ApiError, read_json
from ..responses import AUTH, WRITE
from ..schemas import ErrorResponse, MessageResponse

router = APIRouter(prefix="/api/studies", tags=["sensitivity"])

# The CLI's defaults (app/cli_sensitivity.py). The API's maxima are far below the CLI's
# (65,536 and 100,000): a job is interactive (someone waits on the design page) and holds a
# worker, so it must end within seconds (about 4 s and 3 s on the shipped study); more
# samples are for `mountopt sensitivity` / `mountopt what-if`.
SENSITIVITY_SAMPLES = 1024
SENSITIVITY_MAX_SAMPLES = 1024
WHAT_IF_SAMPLES = 1024
WHAT_IF_MAX_SAMPLES = 16_384
MAX_SCALE = 100.0  # solver/what_if.py MAX_SCALE
MAX_SCALES = 100
SEED_MAX = 2**32 - 1

INT32_MAX = 2**31 - 1
DESIGN_SCHEMA = {
    "anyOf": [{"type": "string", "const": "nominal"}, {"type": "integer", "minimum": 0, "maximum": INT32_MAX}],
    "default": "nominal",
    "description": "'nominal' (the study system's own design-variable values) or k, the index of a design of "
    "the study's final Pareto front (GET /api/studies/{id}/pareto)",
}
Design = Annotated[Any, WithJsonSchema(DESIGN_SCHEMA)]


def _check_design(value: Any) -> str | int:
    """One error at ``design`` (not one per alternative of a union)."""
    if value == "nominal" and isinstance(value, str):
        return value
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= INT32_MAX:
        return value
    raise ValueError(f"must be 'nominal' or a design number k >= 0 of the study's final Pareto front (got {value!r})")


Seed = Annotated[
    int | None,
    Field(
        ge=0,
        le=SEED_MAX,
        strict=True,
        description="random seed of the samples and the bootstrap; null: the study's algorithm.seed",
    ),
]
ScalePattern = Annotated[str, Field(min_length=1, max_length=300)]
Scale = Annotated[float, Field(ge=0, le=MAX_SCALE, allow_inf_nan=False)]


class _DesignRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    design: Design = "nominal"

    @field_validator("design")
    @classmethod
    def _design(cls, value: Any) -> str | int:
        return _check_design(value)


class SensitivityRequest(_DesignRequest):
    """``mountopt sensitivity`` of one design of the study."""

    samples: int = Field(
        default=SENSITIVITY_SAMPLES,
        ge=4,
        le=SENSITIVITY_MAX_SAMPLES,
        strict=True,
        description=f"base samples N of the Saltelli design, a power of 2 from 4 to {SENSITIVITY_MAX_SAMPLES} "
        "(N·(factors + 2) systems per level)",
        json_schema_extra={"enum": [2**k for k in range(2, SENSITIVITY_MAX_SAMPLES.bit_length())]},
    )
    seed: Seed = None

    @field_validator("samples")
    @classmethod
    def _power_of_two(cls, n: int) -> int:
        if n & (n - 1):
            raise ValueError(
                f"must be a power of 2 (the Sobol' points are balanced only for those), e.g. 1024; got {n}"
            )
        return n


class WhatIfRequest(_DesignRequest):
    """``mountopt what-if`` of one design of the study."""

    scales: dict[ScalePattern, Scale] = Field(
        min_length=1,
        max_length=MAX_SCALES,
        description="tolerance scales by pattern, applied in order (a later one overrides an earlier one): a "
        "parameter (mounts.LHM.k0[2]), a group (mounts.LHM.k0), a tolerance as written (mounts.*.k0), a point "
        f"mass or its part (point_masses.powertrain.mass) or a glob; a number from 0 (off) to {MAX_SCALE:g}",
    )
    samples: int = Field(
        default=WHAT_IF_SAMPLES,
        ge=2,
        le=WHAT_IF_MAX_SAMPLES,
        strict=True,
        description="draws, by the study's uncertainty.sampling method; the same draws before and after",
    )
    seed: Seed = None


_ERROR = {"model": ErrorResponse}
_MESSAGE = {"model": MessageResponse}

JobId = Annotated[str, Path(pattern="^[0-9a-f]{24}$", description="the job's id (24 hex digits)")]


class AnalysisCreated(BaseModel):
    id: str
    kind: str = Field(description="sensitivity or what-if")
    status: AnalysisStatus
    url: str = Field(description="the job's URL, to poll (also the Location header)")


class AnalysisJob(BaseModel):
    id: str
    kind: str = Field(description="sensitivity or what-if")
    study_id: int
    design: str | int = Field(description="'nominal' or k, the final Pareto design")
    request: dict[str, Any] = Field(description="samples, seed and (what-if) scales, as submitted")
    status: AnalysisStatus
    progress: str
    queued_before: int | None = Field(description="jobs queued before this one that still wait (while queued)")
    attempts: int
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None
    result: dict[str, Any] | None = Field(
        description="when done: the sensitivity.json or what-if.json document (docs/sensitivity.md)"
    )
    errors: list[str] | None = Field(description="when failed: 'field: reason' lines")


def _submit_responses() -> dict[int | str, dict[str, Any]]:
    return {
        **WRITE,
        202: {"description": "the job is queued; poll Location"},
        404: {**_MESSAGE, "description": "no such study (or another owner's)"},
        409: {
            **_ERROR,
            "description": "design k asked of a study whose final Pareto front does not exist yet, or a study "
            "without scatter",
        },
        413: {**_ERROR, "description": "request body too large"},
        422: {**_ERROR, "description": "invalid request, with field paths (design, scales.PATTERN, samples, ...)"},
        429: {
            **_ERROR,
            "description": "too many submissions, or too many jobs queued or running for this owner (Retry-After)",
            "headers": {
                "Retry-After": {"description": "seconds to wait before retrying", "schema": {"type": "integer"}}
            },
        },
    }


JOB_RESPONSES: dict[int | str, dict[str, Any]] = {
    **AUTH,
    404: {**_MESSAGE, "description": "no such study or job (or another owner's)"},
}


def _body(model: type[BaseModel]) -> dict[str, Any]:
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": model.model_json_schema()}}}}


def _design(storage: Storage, study_id: int, owner: str | None, design: str | int) -> tuple[Any, Any, dict]:
    """The study row, the design's x by path (None: nominal) and its description; 404, 409, 422."""
    from ...storage import NotFound

    row = storage.get_study(study_id, owner=owner)
    if design == "nominal":
        return row, None, {"source": "nominal"}
    front = storage.pareto(study_id, limit=1)
    if not front:
        raise ApiError(
            409,
            [
                f"design: study {study_id} has no final Pareto front yet (status {row.status}); "
                "'nominal' works at any time"
            ],
        )
    try:
        stored = storage.pareto_design(study_id, design)
    except NotFound:
        count = len(storage.pareto(study_id))
        raise ApiError(
            422, [f"design: the final Pareto front of study {study_id} has designs 0..{count - 1}, no design {design}"]
        ) from None
    x = stored.design.get("x") or {}
    return row, x, {"source": "pareto", "study_id": study_id, "k": design}


async def _parse(request: Request, settings, model: type[BaseModel]) -> Any:  # noqa: ANN001
    from models.spec_errors import format_validation_errors

    data = await read_json(request, settings.max_body_bytes)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ApiError(422, format_validation_errors(exc)) from None


def _queue(storage: Storage, settings, kind: str, study_id: int, principal, design: str | int, options: dict):  # noqa: ANN001, ANN202
    """Check the request against the study and store it as a queued job (an Analysis row)
    of the caller (the token's name; auth off: the default owner)."""
    row, x, source = _design(storage, study_id, principal.owner, design)
    try:
        check(kind, study_key(row), row.spec, options)
    except AnalysisRefused as exc:
        raise ApiError(exc.status, exc.errors) from None
    try:
        return AnalysisStore(storage).create(
            kind,
            study_id,
            owner=principal.name,
            design=source,
            x=x,
            options=options,
            max_pending=settings.max_analyses_per_owner,
        )
    except QuotaExceeded as exc:
        raise ApiError(
            429,
            [f"(owner): {exc} (MOUNTOPT_MAX_ANALYSES_PER_OWNER); try again when one has finished"],
            headers={"Retry-After": "5"},
        ) from None


async def _submit(
    kind: str,
    model: type[BaseModel],
    study_id: int,
    request: Request,
    response: Response,
    settings,
    storage,
    principal,  # noqa: ANN001
) -> AnalysisCreated:
    request.app.state.submit_limiter.hit(principal.name)
    body = await _parse(request, settings, model)
    options: dict[str, Any] = {"samples": body.samples, "seed": body.seed}
    if kind == "what-if":
        options["scales"] = [[p, s] for p, s in body.scales.items()]
    job = await run_in_threadpool(_queue, storage, settings, kind, study_id, principal, body.design, options)
    url = f"/api/studies/{study_id}/{kind}/{job.id}"
    response.headers["Location"] = url
    return AnalysisCreated(id=job.id, kind=kind, status=job.status, url=url)


def _public(storage: Storage, job: Analysis) -> AnalysisJob:
    options = job.options or {}
    request: dict[str, Any] = {"samples": options.get("samples"), "seed": options.get("seed")}
    if job.kind == "what-if":
        request["scales"] = {str(p): s for p, s in options.get("scales", [])}
    design = job.design.get("k", "nominal") if job.design.get("source") == "pareto" else "nominal"
    failed = job.status == AnalysisStatus.FAILED
    return AnalysisJob(
        id=job.id,
        kind=job.kind,
        study_id=job.study_id,
        design=design,
        request={"design": design, **request},
        status=AnalysisStatus(job.status),
        progress=job.progress,
        queued_before=AnalysisStore(storage).queued_before(job) if job.status == AnalysisStatus.QUEUED else None,
        attempts=job.attempts,
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
        result=job.result if job.status == AnalysisStatus.DONE else None,
        errors=(job.error or "failed").splitlines() if failed else None,
    )


def _job(storage: Storage, kind: str, study_id: int, job_id: str, owner: str | None) -> AnalysisJob:
    storage.get_study(study_id, owner=owner)  # 404 for a study of another owner, before its jobs
    return _public(storage, AnalysisStore(storage).get(job_id, study_id=study_id, kind=kind, owner=owner))


@router.post(
    "/{study_id:int}/sensitivity",
    status_code=202,
    response_model=AnalysisCreated,
    responses=_submit_responses(),
    summary="Queue the Sobol' indices of a design's metrics with respect to the study's tolerances",
    openapi_extra=_body(SensitivityRequest),
)
async def post_sensitivity(
    study_id: StudyId,
    request: Request,
    response: Response,
    settings: SettingsDep,
    storage: StorageDep,
    principal: WriterDep,
) -> AnalysisCreated:
    """``mountopt sensitivity`` of the nominal design or final Pareto design k, queued: when
    done, the job holds per metric the first-order and total Sobol' indices (S1, ST) and the
    half-widths of their 95 % bootstrap intervals at the parameter, group and tolerance levels
    (the sensitivity.json document, docs/sensitivity.md). About 4 s of a worker at the default
    1024 base samples on the shipped study."""
    return await _submit("sensitivity", SensitivityRequest, study_id, request, response, settings, storage, principal)


@router.get(
    "/{study_id:int}/sensitivity/{job_id}",
    response_model=AnalysisJob,
    responses=JOB_RESPONSES,
    summary="State of a sensitivity job, and its sensitivity.json document when done",
)
def get_sensitivity(study_id: StudyId, job_id: JobId, storage: StorageDep, principal: PrincipalDep) -> AnalysisJob:
    return _job(storage, "sensitivity", study_id, job_id, principal.owner)


@router.post(
    "/{study_id:int}/what-if",
    status_code=202,
    response_model=AnalysisCreated,
    responses=_submit_responses(),
    summary="Queue a design's MEAN and STDV with chosen tolerances scaled, before and after",
    openapi_extra=_body(WhatIfRequest),
)
async def post_what_if(
    study_id: StudyId,
    request: Request,
    response: Response,
    settings: SettingsDep,
    storage: StorageDep,
    principal: WriterDep,
) -> AnalysisCreated:
    """``mountopt what-if`` of the nominal design or final Pareto design k, queued: when done,
    the job holds MEAN and STDV of every metric before and after scaling the tolerances
    ``scales`` names, on the same draws (common random numbers), with paired bootstrap
    intervals (the what-if.json document, docs/sensitivity.md). A scale of 1 leaves the
    metrics bitwise unchanged."""
    return await _submit("what-if", WhatIfRequest, study_id, request, response, settings, storage, principal)


@router.get(
    "/{study_id:int}/what-if/{job_id}",
    response_model=AnalysisJob,
    responses=JOB_RESPONSES,
    summary="State of a what-if job, and its what-if.json document when done",
)
def get_what_if(study_id: StudyId, job_id: JobId, storage: StorageDep, principal: PrincipalDep) -> AnalysisJob:
    return _job(storage, "what-if", study_id, job_id, principal.owner)
