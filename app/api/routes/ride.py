"""``POST /api/ride`` (run a ride scenario) and ``GET /api/ride/examples``.

Include with ``app.include_router(router)``.  The body is a scenario (format
``mountopt.ride/1``, see models/ride/scenario.py) or ``{"example": "ride-....json"}`` naming
a file of the examples folder (``MOUNTOPT_EXAMPLES_DIR``).  The response is the run result
with a ``table`` (weighted r.m.s. per case, or quarter-car first-mode peaks), PSDs decimated
to at most 500 points and time histories to at most 2000 points per series; NaN never
appears (null instead).  The body is read strictly (NaN and Infinity refused with their
path); invalid scenarios (unknown fields included: the pydantic models of models/ride/scenario.py) give the app-wide
422 ``{"detail": [{"path", "msg"}], "errors": ["path: reason"]}``.  A ride runs in a pool of
processes of its own (app/compute.py: ``ride_workers``, at most ``max_pending_rides`` at
once, else 429), never on the threads that serve the API; a scenario costlier than
``max_ride_steps`` time steps is refused, and each request counts towards the token's
submission rate (``submit_rate_limit``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from fastapi import APIRouter, Request

from ..deps import PrincipalDep, SettingsDep
from ..errors import ApiError, SafeJSONResponse, read_json
from ..schemas import ErrorResponse
from models.ride.scenario import json_schema as ride_request_schema

from ...compute import PoolBusy, run_ride
from ..responses import AUTH

_EXAMPLE_RE = re.compile(r"^ride-[A-Za-z0-9._-]+\.json$")

router = APIRouter(prefix="/api/ride", tags=["ride"])


def list_examples(directory: Path) -> list[dict]:
    out = []
    for p in sorted(directory.glob("ride-*.json")):
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        out.append(
            {
                "file": p.name,
                "name": d.get("name", ""),
                "model": d.get("model", "full_vehicle"),
                "cases": len(
                    d.get("cases") or d.get("mounts") if d.get("model") == "quarter_car" else d.get("cases") or [None]
                ),
            }
        )
    return out


@router.get("/examples")
def get_examples(settings: SettingsDep) -> dict:
    """The ride scenario files shipped in the examples folder."""
    return {"examples": list_examples(settings.examples_path())}


_ERROR = {"model": ErrorResponse}
RIDE_RESPONSES = {
    **AUTH,
    200: {"description": "the run's results"},
    413: {**_ERROR, "description": "request body too large"},
    422: {**_ERROR, "description": "invalid or too costly scenario, with field paths"},
    429: {**_ERROR, "description": "too many submissions, or too many rides running (Retry-After)"},
}


@router.post(
    "",
    response_class=SafeJSONResponse,
    responses=RIDE_RESPONSES,
    summary="Run a ride scenario",
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": ride_request_schema()}}}
    },
)
async def post_ride(request: Request, settings: SettingsDep, principal: PrincipalDep):
    """Run a ride scenario and return its results (it runs in a process pool of its own).

    The body is a ``mountopt.ride/1`` scenario (the 10-DOF full vehicle of seeds 001/002, or
    ``"model": "quarter_car"``, seed 000; examples: ``GET /api/ride/examples``) or
    ``{"example": "ride-....json"}``. The result has a ``table`` (weighted r.m.s. per case, or
    the quarter car's first-mode peaks), PSDs of at most 500 points and time histories of at
    most 2000 points per series; null where a value is not finite. A scenario costlier than
    ``max_ride_steps`` time steps (``MOUNTOPT_MAX_RIDE_STEPS``) is refused with 422: run it
    with ``mountopt ride``. With auth on it needs a token, as every ``/api`` request does (a
    read-only one is enough: nothing is stored)."""
    request.app.state.submit_limiter.hit(principal.name)
    body = await read_json(request, settings.max_body_bytes)
    if isinstance(body, dict) and set(body) == {"example"}:
        name, folder = body["example"], settings.examples_path()
        if not isinstance(name, str) or not _EXAMPLE_RE.match(name) or not (folder / name).is_file():
            raise ApiError(422, [f"example: no ride example named {name!r} (see GET /api/ride/examples)"])
        body = json.loads((folder / name).read_text(encoding="utf-8"))
    try:
        outcome, value = await request.app.state.compute.run(run_ride, body, settings.max_ride_steps)
    except PoolBusy as exc:
        raise ApiError(
            429,
            [
                f"(rides): {exc.limit} rides are running or waiting already, the limit "
                "max_pending_rides (MOUNTOPT_MAX_PENDING_RIDES); retry when one has finished"
            ],
            headers={"Retry-After": "10"},
        ) from None
    if outcome == "errors":
        raise ApiError(422, value)
    return SafeJSONResponse(value)
