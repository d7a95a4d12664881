"""POST /api/evaluate: one system evaluated at once, in the request (a few milliseconds)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from ...storage import json_safe
from ..deps import PrincipalDep, SettingsDep
from ..errors import ApiError, read_json
from ..schemas import ErrorResponse, EvaluatePublic, EvaluateRequest, EvaluateSettings
from .examples import shipped_examples

router = APIRouter(prefix="/api", tags=["evaluate"])


SYSTEM_FORMAT = "mountopt.system/1"


def _evaluate(data: Any, settings) -> EvaluatePublic:  # noqa: ANN001
    from models.checks import parse_and_check
    from models.evaluate import EvaluationSettings, evaluate
    from models.layout import batch_from_spec
    from models.summary import evaluation_dict
    from models.spec_errors import format_validation_errors
    from models.system import SystemFileError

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
            doc = shipped_examples(settings.examples_path()).get(system)
            if doc is None or doc.get("format") != SYSTEM_FORMAT:
                names = [
                    n for n, d in shipped_examples(settings.examples_path()).items() if d.get("format") == SYSTEM_FORMAT
                ]
                raise ApiError(422, [f"system: no shipped system example {system!r} (there are: {', '.join(names)})"])
            system = doc
    try:
        spec = parse_and_check(system)
    except SystemFileError as exc:
        raise ApiError(422, [prefix + e if not e.startswith("(") else e for e in exc.errors]) from None
    batch = batch_from_spec(spec)
    ev = evaluate(batch, EvaluationSettings(ev_settings.tra_frequency_hz, tuple(ev_settings.sweep_rpm)))
    return EvaluatePublic(name=spec.name, settings=ev_settings, evaluation=json_safe(evaluation_dict(batch, ev)))


@router.post(
    "/evaluate",
    response_model=EvaluatePublic,
    summary="Evaluate one system at once",
    responses={422: {"model": ErrorResponse}, 413: {"model": ErrorResponse}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {
                    "schema": {
                        "oneOf": [
                            {"$ref": "#/components/schemas/EvaluateRequest"},
                            {"$ref": "#/components/schemas/SystemSpec"},
                        ]
                    }
                }
            },
        }
    },
)
async def evaluate_system(request: Request, settings: SettingsDep, _principal: PrincipalDep) -> EvaluatePublic:
    data = await read_json(request, settings.max_body_bytes)
    return await run_in_threadpool(_evaluate, data, settings)
