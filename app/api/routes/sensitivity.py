"""``POST /api/studies/{id}/sensitivity`` and ``POST /api/studies/{id}/what-if``.

Include with ``app.include_router(router)``. ``mountopt sensitivity`` and ``mountopt
what-if`` (docs/sensitivity.md) of one design of a stored study: its nominal design or a
final Pareto design k. The answer is the document the CLI writes (sensitivity.json,
what-if.json). Each runs in the API's compute pool (app/compute.py, shared with
``POST /api/ride``: ``ride_workers`` processes, at most ``max_pending_rides`` jobs at once,
else 429 with ``Retry-After``), never on the threads that serve reads; each request counts
towards the token's submission rate (``submit_rate_limit``). Nothing is stored, so a
read-only token is enough.

Errors: unknown fields, a k the final front does not have, a scale pattern that names no
scattered parameter, a negative scale or too many samples give the app-wide 422 with field
paths; a study of another owner 404; design k of a study whose final front does not exist
yet (still running, failed, cancelled) 409.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field, ValidationError, WithJsonSchema, field_validator

from ...compute import PoolBusy, run_sensitivity, run_what_if
from ...storage import Storage
from ..deps import PrincipalDep, SettingsDep, StorageDep, StudyId
from ..errors import ApiError, SafeJSONResponse, read_json
from ..responses import AUTH
from ..schemas import ErrorResponse, MessageResponse

router = APIRouter(prefix="/api/studies", tags=["sensitivity"])

# The CLI's defaults (app/cli_sensitivity.py). The API's maxima are far below the CLI's
# (65,536 and 100,000): a request is interactive and holds one of the few pool processes,
# so it must end within seconds (about 4 s and 3 s on the shipped study); more samples are
# for `mountopt sensitivity` / `mountopt what-if`.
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
_RETRY = {"Retry-After": {"description": "seconds to wait before retrying", "schema": {"type": "integer"}}}


def _responses(what: str) -> dict[int | str, dict[str, Any]]:
    return {
        **AUTH,
        200: {"description": f"the {what} document, as the CLI writes it (docs/sensitivity.md)"},
        404: {"model": MessageResponse, "description": "no such study (or another owner's)"},
        409: {
            "model": MessageResponse,
            "description": "design k asked of a study whose final Pareto front does not exist yet, or a study "
            "without scatter",
        },
        413: {**_ERROR, "description": "request body too large"},
        422: {**_ERROR, "description": "invalid request, with field paths (design, scales.PATTERN, samples, ...)"},
        429: {
            **_ERROR,
            "description": "too many submissions, or the compute pool is full (Retry-After)",
            "headers": _RETRY,
        },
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


async def _run(request: Request, fn, row, x, options: dict[str, Any]) -> SafeJSONResponse:  # noqa: ANN001
    key = (row.id, str(row.created_at), row.name)
    try:
        outcome, value = await request.app.state.compute.run(fn, key, row.spec, x, options)
    except PoolBusy as exc:
        raise ApiError(
            429,
            [
                f"(compute): {exc.limit} computations (rides, sensitivities, what-ifs) are running or waiting "
                "already, the limit max_pending_rides (MOUNTOPT_MAX_PENDING_RIDES); retry when one has finished"
            ],
            headers={"Retry-After": "10"},
        ) from None
    if outcome == "conflict":
        raise ApiError(409, value)
    if outcome == "errors":
        raise ApiError(422, value)
    return SafeJSONResponse(value)


@router.post(
    "/{study_id:int}/sensitivity",
    response_class=SafeJSONResponse,
    responses=_responses("sensitivity.json"),
    summary="Sobol' indices of a design's metrics with respect to the study's tolerances",
    openapi_extra=_body(SensitivityRequest),
)
async def post_sensitivity(
    study_id: StudyId, request: Request, settings: SettingsDep, storage: StorageDep, principal: PrincipalDep
):
    """``mountopt sensitivity`` of the nominal design or final Pareto design k: per metric the
    first-order and total Sobol' indices (S1, ST) and the half-widths of their 95 % bootstrap
    intervals at the parameter, group and tolerance levels (the sensitivity.json document,
    docs/sensitivity.md). About 4 s at the default 1024 base samples on the shipped study;
    it runs in the compute pool (429 with Retry-After when that is full)."""
    request.app.state.submit_limiter.hit(principal.name)
    body = await _parse(request, settings, SensitivityRequest)
    row, x, source = await run_in_threadpool(_design, storage, study_id, principal.owner, body.design)
    options = {"samples": body.samples, "seed": body.seed, "design_source": source}
    return await _run(request, run_sensitivity, row, x, options)


@router.post(
    "/{study_id:int}/what-if",
    response_class=SafeJSONResponse,
    responses=_responses("what-if.json"),
    summary="A design's MEAN and STDV with chosen tolerances scaled, before and after",
    openapi_extra=_body(WhatIfRequest),
)
async def post_what_if(
    study_id: StudyId, request: Request, settings: SettingsDep, storage: StorageDep, principal: PrincipalDep
):
    """``mountopt what-if`` of the nominal design or final Pareto design k: MEAN and STDV of
    every metric before and after scaling the tolerances ``scales`` names, on the same draws
    (common random numbers), with paired bootstrap intervals (the what-if.json document,
    docs/sensitivity.md). A scale of 1 leaves the metrics bitwise unchanged. It runs in the
    compute pool (429 with Retry-After when that is full)."""
    request.app.state.submit_limiter.hit(principal.name)
    body = await _parse(request, settings, WhatIfRequest)
    row, x, source = await run_in_threadpool(_design, storage, study_id, principal.owner, body.design)
    options = {
        "scales": [[p, s] for p, s in body.scales.items()],
        "samples": body.samples,
        "seed": body.seed,
        "design_source": source,
    }
    return await _run(request, run_what_if, row, x, options)
