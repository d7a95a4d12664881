"""HTTP API of the model-gap workflow: ``/api/gap``.

- ``POST /api/gap``: a ``mountopt.measurement/1`` object, or ``{"example": NAME}`` for
  ``examples/measurement-NAME.json``. The measurement is validated at once (422 with field
  paths on bad input) and stored as a queued run; a worker runs it (app/worker.py, model-gap
  runs go before studies). The answer is ``202 {"id", "status", "url"}`` with ``Location``.
- ``GET /api/gap``: the caller's runs, newest first (paged, without reports).
- ``GET /api/gap/examples``: the example measurements.
- ``GET /api/gap/{id}``: ``{"id", "name", "status": queued|running|done|failed,
  "progress", "attempts", times, "report" and "verdict_sentence" (when done), "errors" (when
  failed)}``.
- ``GET /api/gap/{id}/report.html``: the self-contained HTML report (409 until done).
- ``GET /api/gap/{id}/system.json``: the updated system, nominal plus ``effects[]`` (409
  until done).
- ``GET /api/gap/{id}/overlays``: measured against the model before and after, per channel
  and rpm, magnitudes and phases (``solver/gap/report.py`` ``overlay_phasors``; 409 until
  done); read only, for the viewer's charts.
- ``DELETE /api/gap/{id}``: remove the run (a worker running it drops it).

Runs live in the store (table ``gap_runs``): they survive a restart of the API and of the
workers, and a run whose worker is killed is requeued after the stale timeout and run again
(app/gap_storage.py). With auth on, a run belongs to the token that submitted it, exactly
as a study does; the pending limit ``max_gap_runs_per_owner`` (queued or running) is per
owner (429 past it). A system given by file name is looked up in examples/ only (no paths).
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path as PathParam, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import HTMLResponse
from pydantic import BaseModel, Field
from starlette.convertors import Convertor, register_url_convertor

from ..deps import PrincipalDep, SettingsDep, StorageDep, WriterDep
from ..errors import ApiError, SafeJSONResponse, read_json
from ..schemas import ErrorResponse, MessageResponse
from ..responses import AUTH, WRITE
from ...gap_storage import GapRunStore
from ...states import GapRunStatus
from ...storage import QuotaExceeded

router = APIRouter(prefix="/api/gap", tags=["gap"])


class _RunIdConvertor(Convertor):
    """A run id is 24 hex digits (app/gap_storage.py): ``/api/gap/examples`` is no run, so
    its ``OPTIONS`` and 405 answers do not advertise the runs' DELETE."""

    regex = "[0-9a-f]{24}"

    def convert(self, value: str) -> str:
        return value

    def to_string(self, value: str) -> str:
        return value


register_url_convertor("gaprun", _RunIdConvertor())

RunId = Annotated[str, PathParam(pattern="^[0-9a-f]{24}$", description="the run's id (24 hex digits)")]


class GapRunCreated(BaseModel):
    id: str
    status: GapRunStatus
    url: str


class GapRunSummary(BaseModel):
    id: str
    name: str
    owner: str
    status: GapRunStatus
    progress: str
    verdict: str | None
    attempts: int
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None


class GapRunPage(BaseModel):
    items: list[GapRunSummary]
    total: int
    limit: int
    offset: int


class GapRunPublic(GapRunSummary):
    report: dict[str, Any] | None = None
    verdict_sentence: str | None = Field(
        None, description="the report's verdict in words, as report.html leads with it; null until done"
    )
    errors: list[str] | None = None


class OverlaySeries(BaseModel):
    magnitude: list[float] = Field(
        description="|value| per rpm, m/s² or N (a magnitude-only channel's model: sqrt(|m|² + σ²))"
    )
    phase_deg: list[float] | None = Field(
        description="phase per rpm in degrees, (−180, 180]; null for a magnitude-only channel"
    )


class MeasuredSeries(OverlaySeries):
    noise: list[float] = Field(description="1σ of each of the real and imaginary parts per rpm, m/s² or N")


class OverlayChannel(BaseModel):
    channel: str = Field(description="the channel's name in the measurement")
    quantity: Literal["acceleration", "mount_force"]
    body: str | None = Field(description="acceleration: powertrain or chassis")
    location: str | None = Field(description="acceleration: the point or mount")
    direction: str | None = Field(description="acceleration: x, y or z")
    mount: str | None = Field(description="mount_force: the mount")
    axis: str | None = Field(description="mount_force: u, v, w or axial")
    unit: Literal["m/s^2", "N"]
    magnitude_only: bool
    measured: MeasuredSeries
    before: OverlaySeries = Field(description="the nominal model")
    after: OverlaySeries = Field(description="the model with the named effects (the updated system)")


class GapOverlays(BaseModel):
    format: Literal["mountopt.gap-overlays/1"]
    order: int = Field(description="the engine order of the phasors")
    rpm: list[float] = Field(description="engine speeds, rev/min")
    frequency_hz: list[float] = Field(description="the order's frequency at each engine speed, Hz")
    phase_reference: Literal["known", "unknown"]
    channels: list[OverlayChannel]


def example_names(folder: Path) -> list[str]:
    return sorted(p.stem.removeprefix("measurement-") for p in folder.glob("measurement-*.json"))


def _validated(data: Any, folder: Path) -> tuple[dict[str, Any], str]:
    """The measurement to store (an example's file of ``folder`` read in) and its name;
    ApiError(422)."""
    from solver.gap.measurement import MeasurementFileError, parse_measurement

    if isinstance(data, dict) and set(data) == {"example"}:
        name = data["example"]
        names = example_names(folder)
        stem = name.removeprefix("measurement-").removesuffix(".json") if isinstance(name, str) else None
        if stem not in names:
            raise ApiError(422, [f"example: unknown example {name!r} (examples: {', '.join(names) or 'none'})"])
        data = json.loads((folder / f"measurement-{stem}.json").read_text())
    try:
        measurement = parse_measurement(data, allow_paths=False, examples_dir=folder)
    except MeasurementFileError as exc:
        raise ApiError(422, exc.errors) from None
    if isinstance(data.get("system"), str):
        # stored inline, as a study's system is: a rerun after a requeue (or a deploy that
        # changed examples/) runs on the system this submission was checked against
        data = {**data, "system": json.loads(Path(measurement.system_source).read_text(encoding="utf-8"))}
    return data, measurement.name


#: The other body POST /api/gap accepts: a shipped example measurement by name.
GAP_EXAMPLE_REQUEST = {
    "type": "object",
    "title": "GapExampleRequest",
    "properties": {"example": {"type": "string", "description": "an example of GET /api/gap/examples, e.g. nominal"}},
    "required": ["example"],
    "additionalProperties": False,
}

_ERROR = {"model": ErrorResponse}
_MESSAGE = {"model": MessageResponse}
START_RESPONSES = {
    **WRITE,
    202: {"description": "the run is queued; poll Location"},
    413: {**_ERROR, "description": "request body too large"},
    422: {**_ERROR, "description": "invalid measurement, with field paths"},
    429: {
        **_ERROR,
        "description": "too many model-gap runs pending for this owner, or too many submissions (Retry-After)",
    },
}
RUN_RESPONSES = {**AUTH, 404: {**_MESSAGE, "description": "no such run"}}


def _json(schema: str, description: str) -> dict[str, Any]:
    # explicit JSON content: the HTML report's route would document its errors as text/html
    return {
        "description": description,
        "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{schema}"}}},
    }


DONE_RESPONSES = {
    401: _json("MessageResponse", AUTH[401]["description"]),
    404: _json("MessageResponse", "no such run"),
    409: _json("ErrorResponse", "the run has not finished"),
}


@router.get("/examples", summary='Example measurements for POST /api/gap {"example": name}')
def list_examples(settings: SettingsDep) -> dict:
    return {"examples": example_names(settings.examples_path())}


@router.post(
    "",
    status_code=202,
    response_model=GapRunCreated,
    responses=START_RESPONSES,
    summary="Queue a model-gap run on a measurement",
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {
                    "schema": {
                        "oneOf": [
                            {"$ref": "#/components/schemas/MeasurementFile"},
                            {"$ref": "#/components/schemas/GapExampleRequest"},
                        ]
                    }
                }
            },
        }
    },
)
async def start_gap(
    request: Request, response: Response, storage: StorageDep, settings: SettingsDep, principal: WriterDep
) -> GapRunCreated:
    request.app.state.submit_limiter.hit(principal.name)
    data = await read_json(request, settings.max_body_bytes)
    measurement, name = await run_in_threadpool(_validated, data, settings.examples_path())
    try:
        run = await run_in_threadpool(
            GapRunStore(storage).create,
            measurement,
            name=name,
            owner=principal.name,
            max_pending=settings.max_gap_runs_per_owner,
        )
    except QuotaExceeded as exc:
        raise ApiError(429, [f"(owner): {exc} (MOUNTOPT_MAX_GAP_RUNS_PER_OWNER); try again when one has finished"])
    url = f"/api/gap/{run.id}"
    response.headers["Location"] = url
    return GapRunCreated(id=run.id, status=run.status, url=url)


@router.get("", response_model=GapRunPage, responses=AUTH, summary="List model-gap runs, newest first (paged)")
def list_runs(
    storage: StorageDep,
    settings: SettingsDep,
    principal: PrincipalDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> GapRunPage:
    limit = min(limit, settings.max_page_size)
    rows, total = GapRunStore(storage).page(owner=principal.owner, limit=limit, offset=offset)
    return GapRunPage(
        items=[GapRunSummary.model_validate(r, from_attributes=True) for r in rows],
        total=total,
        limit=limit,
        offset=offset,
    )


@router.get(
    "/{run_id:gaprun}",
    response_model=GapRunPublic,
    responses=RUN_RESPONSES,
    summary="Status of a model-gap run, and its report when done",
)
def get_run(run_id: RunId, storage: StorageDep, principal: PrincipalDep) -> GapRunPublic:
    run = GapRunStore(storage).get(run_id, owner=principal.owner)
    from solver.gap.report import verdict_sentence

    public = GapRunPublic.model_validate(run, from_attributes=True)
    public.errors = [f"(top level): {run.error}"] if run.status == GapRunStatus.FAILED and run.error else None
    public.verdict_sentence = verdict_sentence(run.report) if run.report else None
    return public


def _finished(storage, run_id: str, owner: str | None):  # noqa: ANN001
    run = GapRunStore(storage).get(run_id, owner=owner)
    if run.status != GapRunStatus.DONE:
        raise ApiError(409, [f"id: run {run_id} is {run.status}, not done"])
    return run


@router.get(
    "/{run_id:gaprun}/report.html",
    response_class=HTMLResponse,
    responses=DONE_RESPONSES,
    summary="The self-contained HTML report of a finished run",
)
def get_run_html(run_id: RunId, storage: StorageDep, principal: PrincipalDep) -> HTMLResponse:
    from solver.gap.report import render_html

    return HTMLResponse(render_html(_finished(storage, run_id, principal.owner).report))


@router.get(
    "/{run_id:gaprun}/system.json",
    responses=DONE_RESPONSES,
    summary="The updated system of a finished run: the nominal one plus effects[]",
)
def get_run_system(run_id: RunId, storage: StorageDep, principal: PrincipalDep) -> SafeJSONResponse:
    run = _finished(storage, run_id, principal.owner)
    return SafeJSONResponse(
        run.report["updated_system"],
        headers={"Content-Disposition": f'attachment; filename="system-updated-{run_id}.json"'},
    )


@router.get(
    "/{run_id:gaprun}/overlays",
    response_model=GapOverlays,
    responses=DONE_RESPONSES,
    summary="Measured against the model before and after, per channel: magnitudes and phases",
)
def get_run_overlays(
    run_id: RunId, storage: StorageDep, settings: SettingsDep, principal: PrincipalDep
) -> SafeJSONResponse:
    from solver.gap.measurement import parse_measurement
    from solver.gap.report import overlay_phasors

    run = _finished(storage, run_id, principal.owner)
    # the stored measurement holds its system inline: the models are those the run fitted
    measurement = parse_measurement(run.measurement, allow_paths=False, examples_dir=settings.examples_path())
    return SafeJSONResponse(overlay_phasors(measurement, run.report))


@router.delete(
    "/{run_id:gaprun}", status_code=204, responses={**WRITE, **RUN_RESPONSES}, summary="Delete a model-gap run"
)
def delete_run(run_id: RunId, storage: StorageDep, principal: WriterDep) -> Response:
    GapRunStore(storage).delete(run_id, owner=principal.owner)
    return Response(status_code=204)
