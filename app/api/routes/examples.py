"""/api/examples: the example files shipped in the examples folder (``MOUNTOPT_EXAMPLES_DIR``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException

from ..deps import SettingsDep
from ..schemas import ExamplePublic

router = APIRouter(prefix="/api/examples", tags=["examples"])

MAX_EXAMPLE_BYTES = 16 * 1024 * 1024


def shipped_examples(directory: Path) -> dict[str, dict[str, Any]]:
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
    return {"mountopt.system/1": "system", "mountopt.study/1": "study", "mountopt.measurement/1": "measurement"}.get(
        fmt, "other"
    )


@router.get("", response_model=list[ExamplePublic], summary="The shipped example files")
def list_examples(settings: SettingsDep) -> list[ExamplePublic]:
    return [
        ExamplePublic(file=name, format=doc.get("format"), name=doc.get("name"), kind=_kind(doc.get("format")))
        for name, doc in shipped_examples(settings.examples_path()).items()
    ]


@router.get("/{file}", summary="One shipped example document", responses={404: {"description": "no such example"}})
def get_example(file: str, settings: SettingsDep) -> dict[str, Any]:
    doc = shipped_examples(settings.examples_path()).get(file)
    if doc is None:
        raise HTTPException(404, f"no shipped example {file!r}")
    return doc
