"""/api/studies: submit, list, inspect, export, cancel and delete studies.

Bounds: the body size (413), the study size and the queued studies per token (422), the
submission rate per token (429 with Retry-After). The generations, the CSV export and the
JSON export are streamed from the store a page at a time, never built in memory whole.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
import math
import threading
from collections import OrderedDict
from collections.abc import Iterator
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from ...states import StudyStatus
from ...storage import NotFound, Storage, json_safe
from ..deps import DesignI, DesignK, GenerationN, StudyId, PrincipalDep, SettingsDep, StorageDep, WriterDep
from models.text import utf8

from ..errors import ApiError, SafeJSONResponse, dumps, read_json
from ..responses import AUTH, ERRORS, NOT_FOUND, WRITE
from ..schemas import (
    StudyValidated,
    CancelPublic,
    ErrorResponse,
    GenerationPublic,
    GenerationSummary,
    MessageResponse,
    ParetoDesignPublic,
    ParetoExport,
    ParetoPublic,
    StudyCreated,
    StudyListItem,
    StudyListPage,
    StudyPublic,
    StudySummary,
)

router = APIRouter(prefix="/api/studies", tags=["studies"])


# ------------------------------------------------------------------ loaded studies


def _row_key(row) -> tuple:  # noqa: ANN001
    """A study row's identity across databases and apps in one process: ids alone repeat
    (a test's second database, or SQLite reusing the id of a deleted last row)."""
    return (row.id, row.created_at, row.name)


class _StudyCache:
    """Loaded solver Study objects by study row (specs never change once stored)."""

    def __init__(self, size: int = 64):
        self.size, self.items, self.lock = size, OrderedDict(), threading.Lock()

    def get(self, row):  # noqa: ANN001
        key = _row_key(row)
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                return self.items[key]
        from solver.study import load_study

        study = load_study(row.spec, stored=True)  # accepted earlier: as it was accepted
        with self.lock:
            self.items[key] = study
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return study


_studies = _StudyCache()


class _ResponseCache:
    """Rendered JSON bodies of study views, keyed by the study row's state.

    The key is (view, study id, updated_at, status): every write to a study (a generation,
    a heartbeat, the final front, a cancel request) moves ``updated_at``, so a cached body
    is exactly what would be rendered now. Under read load this turns a study's detail and
    Pareto views into one primary-key query plus a copy. Bounded in entries and bytes.
    """

    def __init__(self, entries: int = 256, max_bytes: int = 64 * 1024 * 1024):
        self.entries, self.max_bytes = entries, max_bytes
        self.items: OrderedDict[tuple, bytes] = OrderedDict()
        self.size = 0
        self.lock = threading.Lock()

    def get(self, key: tuple) -> bytes | None:
        with self.lock:
            body = self.items.get(key)
            if body is not None:
                self.items.move_to_end(key)
            return body

    def put(self, key: tuple, body: bytes) -> None:
        if len(body) > self.max_bytes // 8:
            return
        with self.lock:
            old = self.items.pop(key, None)
            self.size -= len(old) if old is not None else 0
            self.items[key] = body
            self.size += len(body)
            while self.items and (len(self.items) > self.entries or self.size > self.max_bytes):
                _, dropped = self.items.popitem(last=False)
                self.size -= len(dropped)


_responses = _ResponseCache()


def _render(model) -> bytes:  # noqa: ANN001
    return dumps(model.model_dump(mode="json"))


def _cached(view: str, row, build) -> Response:  # noqa: ANN001
    key = (view, *_row_key(row), row.updated_at, row.status)
    body = _responses.get(key)
    if body is None:
        body = _render(build())
        _responses.put(key, body)
    return Response(content=body, media_type="application/json")


def _names(row) -> dict[str, Any]:  # noqa: ANN001
    spec = row.spec
    try:
        study = _studies.get(row)
    except Exception:  # noqa: BLE001 - a spec stored by an older solver: show what we can
        return {
            "objective_names": [],
            "constraint_names": [],
            "variable_paths": [v.get("path", "") for v in spec.get("design_variables", [])],
            "population": spec.get("algorithm", {}).get("population"),
            "samples": spec.get("uncertainty", {}).get("samples"),
            "algorithm": spec.get("algorithm", {}).get("name"),
        }
    return {
        "objective_names": list(study.objective_names),
        "constraint_names": list(study.constraint_names),
        "variable_paths": list(study.variable_paths),
        "population": study.population,
        "samples": study.samples,
        "algorithm": study.spec.algorithm.label,
    }


def _eta(row, history: list[dict[str, Any]], algorithm: dict[str, Any] | None = None) -> float | None:
    """Seconds left: the generations to go × the mean time of the last five. With a
    surrogate (inner search or pre-screening) generation 0 is no measure: it is the initial
    population alone, without the surrogate's work that every later generation does, so the
    estimate waits for a generation after it."""
    if row.status != StudyStatus.RUNNING or not history:
        return None
    remaining = max(0, row.generations_total - row.generations_done)
    if algorithm is None:
        algorithm = (row.spec or {}).get("algorithm", {}) if isinstance(row.spec, dict) else {}
    assisted = bool(algorithm.get("surrogate_generations")) or (algorithm.get("prescreen") or 1) > 1
    times = [h["created_at"] for h in history[-6:]]
    gaps = [(b - a).total_seconds() for a, b in zip(times, times[1:])]
    if not gaps and row.started_at is not None and not assisted:
        gaps = [(times[0] - row.started_at).total_seconds()]
    if not gaps:
        return None
    per = max(0.0, sum(gaps) / len(gaps))
    return remaining * per


def _submission_limits(study, settings) -> list[str]:
    from solver.study import evaluation_count

    count = evaluation_count(study.spec)
    total = count["physics"] + count["screen"] + count["surrogate"]
    if total <= settings.max_study_evaluations:
        return []
    limit = (
        f"exceeds the limit max_study_evaluations = {settings.max_study_evaluations:,} (MOUNTOPT_MAX_STUDY_EVALUATIONS)"
    )
    physics = (
        f"population × samples × generations = {study.population} × {study.samples} × "
        f"{study.generations} = {count['physics']:,} system evaluations"
    )
    if count["screen"]:
        physics += f" and up to {count['screen']:,} screened at the nominal parameters (algorithm.nominal_screen)"
    if not count["surrogate"]:
        return [f"algorithm.population: {physics} {limit}"]
    field = "algorithm.surrogate_generations" if study.spec.algorithm.surrogate_generations else "algorithm.prescreen"
    # the default search of a study that names none is the surrogate's: say how to go without it
    plain = "; surrogate_generations 0 runs plain NSGA-II" if field == "algorithm.surrogate_generations" else ""
    return [
        f"{field}: {physics}, plus {count['surrogate']:,} designs the surrogate predicts "
        f"(its inner search or pre-screening), = {total:,} evaluations {limit}{plain}"
    ]


def load_submission(data: Any, settings) -> Any:
    """Validate a submitted study; ApiError(422) with field paths."""
    if not isinstance(data, dict):
        raise ApiError(422, [f"(top level): must be a JSON object (got {type(data).__name__})"])
    from solver.study import StudyFileError, load_study

    try:
        study = load_study(data, base_dir=settings.examples_path(), allow_paths=False)
    except StudyFileError as exc:
        raise ApiError(422, exc.errors or ["(top level): invalid study"]) from None
    except (ValueError, TypeError, OverflowError) as exc:  # a check that tripped over odd input
        raise ApiError(422, [f"(top level): invalid study ({type(exc).__name__}: {exc})"]) from None
    errors = _submission_limits(study, settings)
    if errors:
        raise ApiError(422, errors)
    return study


# ------------------------------------------------------------------------ endpoints


def _study_body_schema() -> dict[str, Any]:
    return {"$ref": "#/components/schemas/StudySpec"}


@router.post(
    "",
    status_code=201,
    response_model=StudyCreated,
    responses=ERRORS,
    summary="Submit a study (system inline, or a shipped example's file name)",
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": _study_body_schema()}}}
    },
)
async def create_study(
    request: Request, response: Response, storage: StorageDep, settings: SettingsDep, principal: WriterDep
) -> StudyCreated:
    request.app.state.submit_limiter.hit(principal.name)
    data = await read_json(request, settings.max_body_bytes)
    study = await run_in_threadpool(load_submission, data, settings)
    row = await run_in_threadpool(
        storage.create_study,
        study.to_json(),
        name=study.name,
        owner=principal.name,
        generations_total=study.generations,
        max_queued=settings.max_queued_per_owner,
    )
    url = f"/api/studies/{row.id}"
    response.headers["Location"] = url
    return StudyCreated(id=row.id, name=row.name, status=row.status, url=url)


@router.post(
    "/validate",
    response_model=StudyValidated,
    responses=ERRORS,
    summary="Check a study as a submission would, without creating it",
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": _study_body_schema()}}}
    },
)
async def validate_study(request: Request, settings: SettingsDep, principal: PrincipalDep) -> StudyValidated:
    data = await read_json(request, settings.max_body_bytes)
    study = await run_in_threadpool(load_submission, data, settings)
    return StudyValidated(
        name=study.name,
        variables=len(study.variable_paths),
        objectives=study.objective_names,
        constraints=study.constraint_names,
        population=study.population,
        generations=study.generations,
        samples=study.samples,
    )


def _list_item(storage: Storage, row, algorithms: dict[int, dict[str, Any]]) -> StudyListItem:  # noqa: ANN001
    # Only a running study has an ETA, so only its generation times (and algorithm) are read.
    eta = (
        _eta(row, storage.generation_summaries(row.id), algorithms.get(row.id, {}))
        if row.status == StudyStatus.RUNNING
        else None
    )
    return StudyListItem(**StudySummary.model_validate(row).model_dump(), eta_s=eta)


@router.get("", response_model=StudyListPage, responses=AUTH, summary="List studies, newest first (paged)")
def list_studies(
    storage: StorageDep,
    settings: SettingsDep,
    principal: PrincipalDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    status: StudyStatus | None = None,
) -> StudyListPage:
    limit = min(limit, settings.max_page_size)
    rows, total = storage.list_studies(
        owner=principal.owner, status=status, limit=limit, offset=offset, with_spec=False
    )
    algorithms = storage.algorithms([r.id for r in rows if r.status == StudyStatus.RUNNING])
    return StudyListPage(
        items=[_list_item(storage, r, algorithms) for r in rows], total=total, limit=limit, offset=offset
    )


@router.get(
    "/{study_id:int}",
    response_model=StudyPublic,
    responses=NOT_FOUND,
    summary="Status, progress, hypervolume history and ETA of one study",
)
def get_study(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> Response:
    row = storage.get_study(study_id, owner=principal.owner)

    def build() -> StudyPublic:
        history = storage.generation_summaries(study_id)
        base = StudySummary.model_validate(row).model_dump()
        return StudyPublic(
            **base,
            worker_id=row.worker_id,
            heartbeat_at=row.heartbeat_at,
            **_names(row),
            history=[GenerationSummary(**h) for h in history],
            eta_s=_eta(row, history),
        )

    return _cached("study", row, build)


@router.get("/{study_id:int}/spec", responses=NOT_FOUND, summary="The stored study document (system inlined)")
def get_spec(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> dict[str, Any]:
    return storage.get_study(study_id, owner=principal.owner).spec


def _json_array(items: Iterator[Any]) -> Iterator[bytes]:
    """A JSON array written item by item (strict JSON: non-finite floats as null)."""
    yield b"["
    first = True
    for item in items:
        yield (b"" if first else b",") + dumps(item)
        first = False
    yield b"]"


def _generation_items(storage: Storage, study_id: int, offset: int, limit: int, summary: bool) -> Iterator[dict]:
    if summary:
        for r in storage.generation_summaries(study_id)[offset : offset + limit]:
            yield GenerationSummary(**r).model_dump(mode="json")
        return
    for g in storage.iter_generations(study_id, offset=offset, limit=limit):
        yield GenerationPublic(
            generation=g.generation,
            hypervolume=g.hypervolume,
            feasible=g.feasible,
            n_evals=g.n_evals,
            elapsed_s=g.elapsed_s,
            created_at=g.created_at,
            record=g.record,
        ).model_dump(mode="json")


@router.get(
    "/{study_id:int}/generations",
    response_model=list[GenerationPublic],
    responses=NOT_FOUND,
    summary="The stored generations (with the populations unless summary=true), streamed",
)
def get_generations(
    study_id: StudyId,
    storage: StorageDep,
    principal: PrincipalDep,
    summary: bool = False,
    limit: Annotated[int, Query(ge=1, le=100_000)] = 100_000,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> StreamingResponse:
    storage.get_study(study_id, owner=principal.owner)
    return StreamingResponse(
        _json_array(_generation_items(storage, study_id, offset, limit, summary)), media_type="application/json"
    )


def _live_front(record: dict[str, Any], names: dict[str, Any]) -> list[ParetoDesignPublic]:
    X, F, G, rank = (record.get(k) or [] for k in ("X", "F", "G", "rank"))
    out = []
    for i, r in enumerate(rank):
        if r != 0 or i >= len(X) or i >= len(F):
            continue
        g = G[i] if i < len(G) and G[i] is not None else []
        feasible = all(v is not None and v <= 0 for v in g)
        out.append(
            ParetoDesignPublic(
                k=i,
                feasible=feasible,
                x=dict(zip(names["variable_paths"], X[i] or [])),
                objectives=dict(zip(names["objective_names"], F[i] or [])),
                constraints={f"g:{n}": v for n, v in zip(names["constraint_names"], g)},
            )
        )
    return out


def _public_design(d) -> ParetoDesignPublic:  # noqa: ANN001
    return ParetoDesignPublic(
        k=d.k,
        feasible=d.feasible,
        x=d.design.get("x") or {},
        objectives=d.design.get("objectives") or {},
        constraints=d.design.get("constraints") or {},
        reevaluated=d.design.get("reevaluated") or {},
    )


@router.get(
    "/{study_id:int}/pareto",
    response_model=ParetoPublic,
    responses=NOT_FOUND,
    summary="The Pareto front (final, or the latest generation's while running)",
)
def get_pareto(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> Response:
    row = storage.get_study(study_id, owner=principal.owner)
    return _cached("pareto", row, lambda: _pareto(storage, row))


def _pareto(storage: Storage, row) -> ParetoPublic:  # noqa: ANN001
    names = _names(row)
    common = dict(
        study_id=row.id,
        status=row.status,
        objective_names=names["objective_names"],
        constraint_names=names["constraint_names"],
        variable_paths=names["variable_paths"],
    )
    final = storage.pareto(row.id)
    if final:
        return ParetoPublic(
            **common,
            source="final",
            generation=row.generations_done or None,
            designs=[_public_design(d) for d in final],
        )
    last = storage.latest_generation(row.id)
    if last is None:
        return ParetoPublic(**common, source="none", generation=None, designs=[])
    return ParetoPublic(
        **common, source="latest_generation", generation=last.generation, designs=_live_front(last.record or {}, names)
    )


def _sample_validity(failed_share: Any, samples: int | None) -> dict[str, Any] | None:
    """How many of the optimisation's samples of a design evaluated: the viewer shows the
    penalties of a design without valid samples as failed, not as results."""
    if not isinstance(failed_share, (int, float)) or not math.isfinite(failed_share) or not samples:
        return None
    share = min(max(float(failed_share), 0.0), 1.0)
    return {"total": samples, "valid": int(round((1.0 - share) * samples)), "failed_share": share}


def _pareto_x(study, design, study_id: int, k: int) -> list[float]:  # noqa: ANN001
    x_by_path = design.design.get("x") or {}
    x = [x_by_path.get(p) for p in study.variable_paths]
    if any(v is None for v in x):
        raise NotFound(f"Pareto design {k} of study {study_id} has no complete design vector")
    return x


@router.get(
    "/{study_id:int}/designs/{k:int}",
    responses=NOT_FOUND,
    summary="Full evaluation of Pareto design k: modes, energy table, TRA, load cases, sweep, Monte Carlo cloud",
)
def get_design(study_id: StudyId, k: DesignK, storage: StorageDep, principal: PrincipalDep) -> dict[str, Any]:
    row = storage.get_study(study_id, owner=principal.owner)
    design = storage.pareto_design(study_id, k)
    study = _studies.get(row)
    x = _pareto_x(study, design, study_id, k)
    failed = (design.design.get("constraints") or {}).get("failed_share")
    # Not cached with the detail: details stored before these fields lack them.
    extra = {
        "samples": _sample_validity(failed, study.samples),
        "system_file": _system_file_status(study, x, row, *_pareto_file(study_id, k)),
    }
    cached = storage.design_detail(study_id, k)
    if cached is not None:
        return {**cached, **extra}
    from solver.details import design_detail

    detail = json_safe(
        {
            "study_id": study_id,
            "k": k,
            "feasible": design.feasible,
            "objectives": design.design.get("objectives"),
            "reevaluated": design.design.get("reevaluated"),
            **design_detail(study, x),
        }
    )
    storage.put_design_detail(study_id, k, detail)
    return {**detail, **extra}


def _population_design(storage: Storage, row, g: int, i: int) -> tuple[Any, dict[str, Any]]:  # noqa: ANN001
    """The loaded study and the stored record of design i of generation g."""
    record = storage.generation(row.id, g).record
    population = record.get("X") or []
    if i >= len(population):
        raise NotFound(f"generation {g} of study {row.id} has {len(population)} designs, no design {i}")
    return _studies.get(row), record


@router.get(
    "/{study_id:int}/generations/{g:int}/designs/{i:int}",
    responses=NOT_FOUND,
    summary="Full evaluation of any stored design: design i of the population of generation g",
)
def get_population_design(
    study_id: StudyId, g: GenerationN, i: DesignI, storage: StorageDep, principal: PrincipalDep
) -> dict[str, Any]:
    row = storage.get_study(study_id, owner=principal.owner)
    study, record = _population_design(storage, row, g, i)
    from solver.details import design_detail

    constraints = record["G"][i]
    # The solver appends the failed-sample share to the constraints (solver/robust.py).
    failed = constraints[-1] if len(constraints) == len(study.constraint_names) + 1 else None
    return json_safe(
        {
            "study_id": study_id,
            "generation": g,
            "index": i,
            "feasible": all(v <= 0.0 for v in constraints),
            "objectives": dict(zip(study.objective_names, record["F"][i])),
            "samples": _sample_validity(failed, study.samples),
            "system_file": _system_file_status(study, record["X"][i], row, *_population_file(study_id, g, i)),
            **design_detail(study, record["X"][i]),
        }
    )


# ------------------------------------------------------------------ system files of designs


def _pareto_file(study_id: int, k: int) -> tuple[str, str, str]:
    """What the file holds, its address and its download name."""
    return (
        f"Pareto design {k}",
        f"/api/studies/{study_id}/designs/{k}/system.json",
        f"study-{study_id}-design-{k}-system.json",
    )


def _population_file(study_id: int, g: int, i: int) -> tuple[str, str, str]:
    return (
        f"design {i} of generation {g}",
        f"/api/studies/{study_id}/generations/{g}/designs/{i}/system.json",
        f"study-{study_id}-gen-{g}-design-{i}-system.json",
    )


SYSTEM_FILE = {
    **NOT_FOUND,
    200: {"content": {"application/json": {}}, "description": "a mountopt.system/1 document (attachment)"},
    409: {
        "model": ErrorResponse,
        "description": "the design is no valid system file: the system's field paths and reasons "
        "(e.g. a load case without equilibrium)",
    },
}


def _system_document(study, x: list[float], row, what: str) -> dict[str, Any]:  # noqa: ANN001
    """The study's system with design x applied; SystemFileError when no file may hold it."""
    from solver.details import design_system

    name = f"{study.system.name} · {what} of study {row.id}"
    if len(name) > 200:  # the system file's limit on a name
        name = f"{what} of study {row.id}"[:200]
    notes = (
        f"The system of study {row.id} ({row.name}) with the {len(study.variable_paths)} design variables of "
        f"its {what} applied; written by mountopt."
    )
    return design_system(study, x, name=name, notes=notes)


def _system_file(study, x: list[float], row, what: str, filename: str) -> SafeJSONResponse:  # noqa: ANN001
    """The design's system file as a download (docs/viewer.md)."""
    from models.system import SystemFileError

    try:
        document = _system_document(study, x, row, what)
    except SystemFileError as exc:
        raise ApiError(409, exc.errors) from None  # paths in the system file, as mountopt evaluate names them
    return SafeJSONResponse(document, headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def _system_file_status(study, x: list[float], row, what: str, path: str, filename: str) -> dict[str, Any]:  # noqa: ANN001
    """Whether the design page can offer the system file: its address, or why not (the
    page then says so instead of offering a download that would be an error)."""
    from models.system import SystemFileError

    try:
        _system_document(study, x, row, what)
    except SystemFileError as exc:
        return {"path": path, "filename": filename, "errors": list(exc.errors)}
    return {"path": path, "filename": filename, "errors": []}


@router.get(
    "/{study_id:int}/designs/{k:int}/system.json",
    response_class=SafeJSONResponse,
    responses=SYSTEM_FILE,
    summary="Pareto design k as a mountopt.system/1 file: the study's system with its design variables",
)
def get_design_system(study_id: StudyId, k: DesignK, storage: StorageDep, principal: PrincipalDep) -> SafeJSONResponse:
    row = storage.get_study(study_id, owner=principal.owner)
    design = storage.pareto_design(study_id, k)
    study = _studies.get(row)
    return _system_file(study, _pareto_x(study, design, study_id, k), row, *_pareto_file(study_id, k)[::2])


@router.get(
    "/{study_id:int}/generations/{g:int}/designs/{i:int}/system.json",
    response_class=SafeJSONResponse,
    responses=SYSTEM_FILE,
    summary="Design i of generation g as a mountopt.system/1 file: the study's system with its design variables",
)
def get_population_design_system(
    study_id: StudyId, g: GenerationN, i: DesignI, storage: StorageDep, principal: PrincipalDep
) -> SafeJSONResponse:
    row = storage.get_study(study_id, owner=principal.owner)
    study, record = _population_design(storage, row, g, i)
    return _system_file(study, record["X"][i], row, *_population_file(study_id, g, i)[::2])


MAX_ARCHIVED = 50
_DESIGN_TOKEN = r"(k\d{1,9}|g\d{1,9}i\d{1,9})"
DesignTokens = Annotated[
    str,
    Query(
        min_length=2,
        max_length=1000,
        pattern=rf"^{_DESIGN_TOKEN}(,{_DESIGN_TOKEN}){{0,{MAX_ARCHIVED - 1}}}$",
        description=f"the designs, comma-separated, at most {MAX_ARCHIVED}: k<Pareto design> or "
        "g<generation>i<design> (the compare page's references), e.g. k3,k5,g2i4",
    ),
]


@router.get(
    "/{study_id:int}/systems.zip",
    responses={**SYSTEM_FILE, 200: {"content": {"application/zip": {}}}},
    response_class=Response,
    summary="The system files of the named designs, in one ZIP archive",
)
def get_systems_archive(
    study_id: StudyId, designs: DesignTokens, storage: StorageDep, principal: PrincipalDep
) -> Response:
    """Each design's ``mountopt.system/1`` file (as GET .../system.json gives it, under its
    download name) in one archive: the viewer's "system files of the chosen"."""
    import zipfile

    from models.system import SystemFileError

    row = storage.get_study(study_id, owner=principal.owner)
    study = _studies.get(row)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for token in dict.fromkeys(designs.split(",")):  # each once, in order
            if token.startswith("k"):
                k = int(token[1:])
                x = _pareto_x(study, storage.pareto_design(study_id, k), study_id, k)
                what, _, filename = _pareto_file(study_id, k)
            else:
                g, i = (int(n) for n in token[1:].split("i"))
                x = _population_design(storage, row, g, i)[1]["X"][i]
                what, _, filename = _population_file(study_id, g, i)
            try:
                document = _system_document(study, x, row, what)
            except SystemFileError as exc:
                raise ApiError(409, [f"designs: {token}: {line}" for line in exc.errors]) from None
            archive.writestr(filename, dumps(document))
    return Response(
        buffer.getvalue(),
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="study-{study_id}-systems.zip"'},
    )


def _csv_rows(storage: Storage, study_id: int, names: dict[str, Any]) -> Iterator[bytes]:
    """The Pareto table of ``mountopt study run``'s pareto.csv (solver.outputs), streamed."""
    from solver.outputs import pareto_header, pareto_row

    buf = io.StringIO()
    writer = csv.writer(buf)

    def flush() -> bytes:
        text = buf.getvalue()
        buf.seek(0)
        buf.truncate()
        return utf8(text)

    first = storage.pareto(study_id, limit=1)
    d0 = first[0].design if first else {}
    columns = (
        names["variable_paths"],
        names["objective_names"] or list((d0.get("objectives") or {}).keys()),
        list((d0.get("reevaluated") or {}).keys()),
        list((d0.get("constraints") or {}).keys()) or names["constraint_names"],
    )  # with failed_share
    writer.writerow(pareto_header(*columns))
    yield flush()
    offset = 0
    while True:
        page = storage.pareto(study_id, limit=200, offset=offset)
        if not page:
            break
        for d in page:
            writer.writerow(pareto_row(d.k, d.feasible, d.design, *columns))
        yield flush()
        offset += len(page)


def _attachment(study_id: int, ext: str) -> dict[str, str]:
    """Content-Disposition of an export: study-<id>-pareto-<UTC date>.<ext>."""
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%d")
    return {"Content-Disposition": f'attachment; filename="study-{study_id}-pareto-{stamp}.{ext}"'}


@router.get(
    "/{study_id:int}/export.csv",
    responses={**NOT_FOUND, 200: {"content": {"text/csv": {}}}},
    response_class=StreamingResponse,
    summary="The final Pareto front as CSV (streamed)",
)
def export_csv(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> StreamingResponse:
    row = storage.get_study(study_id, owner=principal.owner)
    return StreamingResponse(
        _csv_rows(storage, study_id, _names(row)),
        media_type="text/csv; charset=utf-8",
        headers=_attachment(study_id, "csv"),
    )


def _export_json(storage: Storage, row, names: dict[str, Any]) -> Iterator[bytes]:  # noqa: ANN001
    head = {
        "study_id": row.id,
        "name": row.name,
        "status": row.status,
        **{k: names[k] for k in ("objective_names", "constraint_names", "variable_paths")},
    }
    text = json.dumps(json_safe(head), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    yield utf8(text[:-1]) + b',"designs":'
    yield from _json_array(_public_design(d).model_dump(mode="json") for d in storage.iter_pareto(row.id))
    yield b"}"


@router.get(
    "/{study_id:int}/export.json",
    response_model=ParetoExport,
    responses=NOT_FOUND,
    summary="The final Pareto front as one JSON document (streamed)",
)
def export_json(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> StreamingResponse:
    row = storage.get_study(study_id, owner=principal.owner)
    return StreamingResponse(
        _export_json(storage, row, _names(row)), media_type="application/json", headers=_attachment(study_id, "json")
    )


@router.post(
    "/{study_id:int}/cancel",
    status_code=202,
    response_model=CancelPublic,
    responses={**NOT_FOUND, **WRITE, 409: {"model": MessageResponse, "description": "already finished"}},
    summary="Cancel: at once if queued, between generations if running",
)
def cancel_study(study_id: StudyId, storage: StorageDep, principal: WriterDep) -> CancelPublic:
    status = storage.request_cancel(study_id, owner=principal.owner)
    return CancelPublic(id=study_id, status=status, cancel_requested=True)


@router.delete(
    "/{study_id:int}", status_code=204, responses={**NOT_FOUND, **WRITE}, summary="Delete a study and its results"
)
def delete_study(study_id: StudyId, storage: StorageDep, principal: WriterDep) -> Response:
    storage.delete_study(study_id, owner=principal.owner)
    return Response(status_code=204)
