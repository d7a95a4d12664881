"""Sensitivity and what-if jobs of a stored study's design: the checks made when one is
submitted (the API) and the computation a worker runs (app/worker.py).

``kind`` is ``"sensitivity"`` (``mountopt sensitivity``: Sobol' indices, solver/sensitivity.py)
or ``"what-if"`` (``mountopt what-if``: tolerances scaled on common random numbers,
solver/what_if.py); the result is the document the CLI writes (sensitivity.json,
what-if.json, docs/sensitivity.md). ``options`` are the request's: ``samples``, ``seed`` and,
for a what-if, ``scales`` as ``[pattern, scale]`` pairs in order. ``x`` is the design's
variables by path, None for the study system's nominal design.

A request the study cannot answer raises :class:`AnalysisRefused` with the HTTP status it
means (422: a scale pattern that names no scattered parameter, too many samples; 409: a
study without scatter) and ``"field: reason"`` lines; :func:`check` finds these in a few
milliseconds, before the job is queued.
"""

from __future__ import annotations

import threading
from typing import Any

KINDS = ("sensitivity", "what-if")
NO_SCATTER = "uncertainty: the study has no scatter (no parameters, no point masses)"
# A scale pattern's '*' become nested wildcards of one regular expression
# (models/layout.py): matching 7, 8, 9 '**' against one parameter name took 0.05, 0.3,
# 1.6 s, about 5 times as long per '**' more, so a request could hold the API's thread
# (the check) or a worker for hours. Real patterns have one or two.
MAX_WILDCARDS = 4


class AnalysisRefused(Exception):
    """The study cannot answer the request: ``status`` 409 or 422 and the ``errors`` lines."""

    def __init__(self, status: int, errors: list[str]):
        super().__init__("; ".join(errors))
        self.status, self.errors = status, errors


# Studies loaded in this process, by the API's study key (id, created_at, name): a stored spec
# never changes, and loading one (system, layout, scatter) costs more than the checks.
_STUDIES: dict[tuple, Any] = {}
_STUDIES_MAX = 8
_LOCK = threading.Lock()


def study_key(row: Any) -> tuple:
    """The cache key of a stored study row: an id is never reused, and the rest is cheap."""
    return (row.id, str(row.created_at), row.name)


def _study(key: tuple, spec: dict[str, Any]):  # noqa: ANN202 - a solver.study.Study
    with _LOCK:
        study = _STUDIES.pop(key, None)
    if study is None:
        from solver.study import load_study

        study = load_study(spec, stored=True)  # accepted earlier: as it was accepted
    with _LOCK:
        _STUDIES[key] = study
        while len(_STUDIES) > _STUDIES_MAX:
            _STUDIES.pop(next(iter(_STUDIES)))
    return study


def _check(kind: str, study: Any, options: dict[str, Any]) -> None:
    from solver.sensitivity import MAX_SYSTEMS, DesignError, level_groups, saltelli_rows, scatter_factors
    from solver.what_if import scale_vector

    factors = scatter_factors(study)
    if not factors:
        raise AnalysisRefused(409, [NO_SCATTER])
    if kind == "sensitivity":
        samples = options["samples"]
        rows = saltelli_rows(len(factors), level_groups(factors), samples)
        if rows > MAX_SYSTEMS:
            raise AnalysisRefused(
                422, [f"samples: {samples:,} base samples need {rows:,} systems here; the limit is {MAX_SYSTEMS:,}"]
            )
        return
    errors = []
    for pattern, value in options["scales"]:
        if str(pattern).count("*") > MAX_WILDCARDS:
            errors.append(
                f"scales.{pattern}: at most {MAX_WILDCARDS} '*' in a pattern (more take too long to match); name "
                "the tolerance, group or parameter instead, e.g. mounts.*.k0 or mounts.LHM.k0"
            )
            continue
        try:
            scale_vector(factors, [(str(pattern), float(value))])
        except DesignError as exc:
            errors += [f"scales.{pattern}: {line.removeprefix(str(pattern) + ': ')}" for line in exc.errors]
    if errors:
        raise AnalysisRefused(422, errors)


def check(kind: str, key: tuple, spec: dict[str, Any], options: dict[str, Any]) -> None:
    """AnalysisRefused if the study (``spec``, cached under ``key``) cannot answer the request."""
    _check(kind, _study(key, spec), options)


def run(
    kind: str, key: tuple, spec: dict[str, Any], x: dict[str, float] | None, options: dict[str, Any], design: dict
) -> dict[str, Any]:
    """The document of one job: sensitivity.json or what-if.json of the design ``x`` (None:
    nominal), whose ``design`` block names ``design`` as its source. AnalysisRefused as
    :func:`check`, or for a design the study has no room for (``design: ...``)."""
    from solver.sensitivity import DesignError, design_from_values, design_sensitivity
    from solver.what_if import what_if

    study = _study(key, spec)
    _check(kind, study, options)
    try:
        vector = None if x is None else design_from_values(study, x)
        if kind == "sensitivity":
            result = design_sensitivity(
                study, vector, base_samples=options["samples"], seed=options.get("seed"), design_source=design
            )
        else:
            scales = [(str(p), float(v)) for p, v in options["scales"]]
            result = what_if(
                study, scales, vector, samples=options["samples"], seed=options.get("seed"), design_source=design
            )
    except DesignError as exc:
        raise AnalysisRefused(422, [f"design: {line}" for line in exc.errors]) from None
    except ValueError as exc:
        raise AnalysisRefused(422, [f"samples: {exc}"]) from None
    return result.to_dict()
