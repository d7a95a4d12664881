"""Routes of the browser viewer that are not plain files in ``app/web/``.

``GET /viewer/studies/{id}/population`` serves a study's stored designs as binary columns
(the charts of the study page need every design of every generation; JSON is 3× slower).

``GET /vendor/plotly.min.js`` serves the Plotly.js bundle that ships inside the installed
``plotly`` Python package (``plotly/package_data/plotly.min.js``), so the viewer needs no CDN
and no build step. The file is immutable for one installed plotly version, hence a long cache
lifetime; the version is part of the ETag.

Include :data:`router` in the app *before* the static mount at ``/``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import APIRouter, HTTPException, Response
from fastapi.responses import FileResponse

from ..deps import PrincipalDep, StorageDep
from ..deps import StudyId

router = APIRouter(tags=["viewer"])

CACHE_CONTROL = "public, max-age=31536000, immutable"


@lru_cache(maxsize=1)
def plotly_js_path() -> Path | None:
    """The plotly.min.js of the installed plotly package, or None when it is missing."""
    try:
        from importlib.resources import files

        candidate = Path(str(files("plotly") / "package_data" / "plotly.min.js"))
    except Exception:  # noqa: BLE001 - plotly not installed or not a regular package
        try:
            import plotly

            candidate = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
        except Exception:  # noqa: BLE001
            return None
    return candidate if candidate.is_file() else None


@router.get("/vendor/plotly.min.js", include_in_schema=False)
def plotly_js() -> FileResponse:
    """Plotly.js from the installed plotly package (long-cached)."""
    path = plotly_js_path()
    if path is None:
        raise HTTPException(404, "plotly.min.js not found: install the plotly Python package")
    return FileResponse(path, media_type="text/javascript; charset=utf-8", headers={"Cache-Control": CACHE_CONTROL})


# ------------------------------------------------------------------ study populations

POPULATION_MEDIA_TYPE = "application/vnd.mountopt.population+octet-stream"


def _matrix(rows: list[Any], n: int) -> np.ndarray:
    """(n, width) floats of the first n rows of a record field (null, missing → NaN)."""
    rows = list(rows[:n]) + [[]] * (n - len(rows))
    try:
        out = np.array(rows, dtype=float)  # the usual case: rectangular, one conversion
        if out.ndim == 2:
            return out
    except (TypeError, ValueError):
        pass
    out = np.full((n, max((len(r) for r in rows if r), default=0)), np.nan)
    for i, row in enumerate(rows):  # ragged rows: older or partial records only
        if row:
            out[i, : len(row)] = np.array(row, dtype=float)
    return out


def _stacked(blocks: list[np.ndarray]) -> np.ndarray:
    """The blocks one below the other, each padded with NaN to the widest."""
    width = max((b.shape[1] for b in blocks), default=0)
    return (
        np.vstack([np.pad(b, ((0, 0), (0, width - b.shape[1])), constant_values=np.nan) for b in blocks])
        if blocks
        else np.zeros((0, 0))
    )


def population_columns(generations: list[Any]) -> tuple[bytes, dict[str, int]]:
    """Every stored design of every generation as little-endian float64 columns.

    Column order: generation, index in its population, feasible (1/0), rank, the
    ``n_obj`` objectives (F), the ``n_var`` variables (X), then the ``n_con`` constraint
    values (G; feasible when all g <= 0), the widths being those of the stored records.
    Missing values are NaN.
    """
    heads, F, X, G = [], [], [], []
    for g in generations:
        record = g.record or {}
        f = record.get("F") or []
        n = len(f)
        ranks = [r if r is not None else -1 for r in (record.get("rank") or [])[:n]]
        heads.append(
            np.column_stack(
                [np.full(n, g.generation), np.arange(n), np.full(n, np.nan), ranks + [-1] * (n - len(ranks))]
            )
        )
        F.append(_matrix(f, n))
        X.append(_matrix(record.get("X") or [], n))
        G.append(_matrix(record.get("G") or [], n))
    head, Fm, Xm, Gm = (_stacked(blocks) for blocks in (heads, F, X, G))
    n = len(head)
    if n:
        with np.errstate(invalid="ignore"):
            head[:, 2] = np.all(Gm <= 0.0, axis=1) if Gm.shape[1] else 1.0
    cols = np.hstack([head, Fm, Xm, Gm]).T if n else np.zeros((0, 0))
    layout = {"n": n, "objectives": Fm.shape[1], "variables": Xm.shape[1], "constraints": Gm.shape[1]}
    return np.ascontiguousarray(cols, dtype="<f8").tobytes(), layout


@router.get("/viewer/studies/{study_id}/population", include_in_schema=False)
def study_population(study_id: StudyId, storage: StorageDep, principal: PrincipalDep) -> Response:
    """The stored generations of a study as binary columns for the viewer (a compact form of
    ``GET /api/studies/{id}/generations``: 10,000 designs in about 0.1 s instead of 1 s, docs/viewer.md).

    The layout is in the ``X-Mountopt-Layout`` header, e.g. ``n=10000;objectives=6;
    variables=30;constraints=5``; see :func:`population_columns` for the column order.
    """
    storage.get_study(study_id, owner=principal.owner)  # 404 for unknown (or others') studies
    body, layout = population_columns(storage.generations(study_id))
    header = ";".join(f"{k}={v}" for k, v in layout.items())
    return Response(
        body, media_type=POPULATION_MEDIA_TYPE, headers={"X-Mountopt-Layout": header, "Cache-Control": "no-store"}
    )
