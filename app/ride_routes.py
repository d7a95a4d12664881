"""``POST /api/ride`` (run a ride scenario) and ``GET /api/ride/examples``.

Include with ``app.include_router(router)``.  The body is a scenario (format
``mountopt.ride/1``, see models/ride/scenario.py) or ``{"example": "ride-....json"}`` naming
a file of ``examples/``.  The response is the run result with a ``table`` (weighted r.m.s.
per case, or quarter-car first-mode peaks), PSDs decimated to at most 500 points and time
histories to at most 2000 points per series; NaN never appears (null instead).  Invalid
scenarios give 422 with ``{"detail": [{"loc": [...], "msg": ...}], "errors": ["path: reason"]}``.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

from fastapi import APIRouter, Body, Depends
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from .api.deps import get_principal

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
_EXAMPLE_RE = re.compile(r"^ride-[A-Za-z0-9._-]+\.json$")

router = APIRouter(prefix="/api/ride", tags=["ride"])


def _unprocessable(errors: list[str]) -> JSONResponse:
    detail = []
    for e in errors:
        path, _, msg = e.partition(": ")
        loc = ["body"] + [int(x) if x.isdigit() else x for x in re.split(r"[.\[\]]+", path) if x]
        detail.append({"loc": loc, "msg": msg or e, "type": "value_error"})
    return JSONResponse(status_code=422, content={"detail": detail, "errors": errors})


def list_examples() -> list[dict]:
    out = []
    for p in sorted(EXAMPLES_DIR.glob("ride-*.json")):
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        out.append({"file": p.name, "name": d.get("name", ""), "model": d.get("model", "full_vehicle"),
                    "cases": len(d.get("cases") or d.get("mounts") if d.get("model") == "quarter_car"
                                 else d.get("cases") or [None])})
    return out


@router.get("/examples")
def get_examples() -> dict:
    """The ride scenario files shipped in ``examples/``."""
    return {"examples": list_examples()}


@router.post("", dependencies=[Depends(get_principal)])
async def post_ride(body: dict = Body(...)):
    """Run a ride scenario and return its results (see module docstring). With auth on it
    needs a token, as every ``/api`` request does (a read-only one is enough: nothing is
    stored)."""
    from models.ride.results import for_display
    from models.ride.scenario import ScenarioError, run_scenario

    if set(body) == {"example"}:
        name = body["example"]
        if not isinstance(name, str) or not _EXAMPLE_RE.match(name) or not (EXAMPLES_DIR / name).is_file():
            return _unprocessable([f"example: no ride example named {name!r} "
                                   f"(see GET /api/ride/examples)"])
        body = json.loads((EXAMPLES_DIR / name).read_text(encoding="utf-8"))
    try:
        result = await run_in_threadpool(run_scenario, body)
    except ScenarioError as exc:
        return _unprocessable(exc.errors)
    except (ValueError, KeyError, TypeError) as exc:
        return _unprocessable([f"(root): {exc}"])
    return for_display(result)
