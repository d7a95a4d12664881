"""/api/evaluate, /api/examples and /healthz."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError
from sqlalchemy import func, select

from ..db import current_revision
from ..orm import Study
from ..storage import json_safe
from .deps import PrincipalDep, SessionDep, SettingsDep, StorageDep
from .errors import READ_ONLY_ADVICE, ApiError, SafeJSONResponse, read_json
from .schemas import ErrorResponse, MessageResponse, EvaluatePublic, EvaluateRequest, EvaluateSettings, ExamplePublic, HealthPublic

evaluate_router = APIRouter(prefix="/api", tags=["evaluate"])
examples_router = APIRouter(prefix="/api/examples", tags=["examples"])
health_router = APIRouter(tags=["health"])

SYSTEM_FORMAT = "mountopt.system/1"
MAX_EXAMPLE_BYTES = 16 * 1024 * 1024


def _examples(directory: Path) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    if not directory.is_dir():
        return out
    for path in sorted(directory.glob("*.json")):
        try:
            if path.stat().st_size > MAX_EXAMPLE_BYTES:
                continue
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict):
            out[path.name] = doc
    return out


def _kind(fmt: Any) -> str:
    return {"mountopt.system/1": "system", "mountopt.study/1": "study",
            "mountopt.measurement/1": "measurement"}.get(fmt, "other")


@examples_router.get("", response_model=list[ExamplePublic], summary="The shipped example files")
def list_examples(settings: SettingsDep) -> list[ExamplePublic]:
    return [ExamplePublic(file=name, format=doc.get("format"), name=doc.get("name"), kind=_kind(doc.get("format")))
            for name, doc in _examples(settings.examples_path()).items()]


@examples_router.get("/{file}", summary="One shipped example document",
                     responses={404: {"description": "no such example"}})
def get_example(file: str, settings: SettingsDep) -> dict[str, Any]:
    doc = _examples(settings.examples_path()).get(file)
    if doc is None:
        raise HTTPException(404, f"no shipped example {file!r}")
    return doc


def _evaluate(data: Any, settings) -> EvaluatePublic:  # noqa: ANN001
    from models.checks import parse_and_check
    from models.evaluate import EvaluationSettings, evaluate
    from models.layout import batch_from_spec
    from models.summary import evaluation_dict
    from models.system import SystemFileError, format_validation_errors

    if not isinstance(data, dict):
        raise ApiError(422, [f"(top level): must be a JSON object (got {type(data).__name__})"])
    prefix = ""
    if data.get("format") == SYSTEM_FORMAT or "powertrain" in data:
        system, ev_settings = data, EvaluateSettings()
    else:
        try:
            request = EvaluateRequest.model_validate(data)
        except ValidationError as exc:
            raise ApiError(422, format_validation_errors(exc)) from None
        system, ev_settings, prefix = request.system, request.settings, "system."
        if isinstance(system, str):
            doc = _examples(settings.examples_path()).get(system)
            if doc is None or doc.get("format") != SYSTEM_FORMAT:
                names = [n for n, d in _examples(settings.examples_path()).items() if d.get("format") == SYSTEM_FORMAT]
                raise ApiError(422, [f"system: no shipped system example {system!r} (there are: {', '.join(names)})"])
            system = doc
    try:
        spec = parse_and_check(system)
    except SystemFileError as exc:
        raise ApiError(422, [prefix + e if not e.startswith("(") else e for e in exc.errors]) from None
    batch = batch_from_spec(spec)
    ev = evaluate(batch, EvaluationSettings(ev_settings.tra_frequency_hz, tuple(ev_settings.sweep_rpm)))
    return EvaluatePublic(name=spec.name, settings=ev_settings, evaluation=json_safe(evaluation_dict(batch, ev)))


@evaluate_router.post("/evaluate", response_model=EvaluatePublic, summary="Evaluate one system at once",
                      responses={422: {"model": ErrorResponse}, 413: {"model": ErrorResponse}},
                      openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": {
                          "oneOf": [{"$ref": "#/components/schemas/EvaluateRequest"},
                                    {"type": "object", "description": "a bare mountopt.system/1 document"}]}}}}})
async def evaluate_system(request: Request, settings: SettingsDep, _principal: PrincipalDep) -> EvaluatePublic:
    data = await read_json(request, settings.max_body_bytes)
    return await run_in_threadpool(_evaluate, data, settings)


@health_router.get("/healthz", response_model=HealthPublic, summary="Liveness and database health",
                   responses={503: {"model": MessageResponse,
                                    "description": "the database is unreachable, or cannot be written (the reason)"}})
def healthz(storage: StorageDep, session: SessionDep) -> HealthPublic | SafeJSONResponse:
    if (reason := storage.write_problem()) is not None:
        return SafeJSONResponse({"detail": READ_ONLY_ADVICE.format(reason=reason)}, status_code=503)
    counts = dict(session.execute(select(Study.status, func.count()).group_by(Study.status)).all())
    return HealthPublic(status="ok", database=storage.engine.dialect.name, revision=current_revision(storage.engine),
                        queued=int(counts.get("queued", 0)), running=int(counts.get("running", 0)))
