"""Files of a finished run: pareto.csv, pareto.json, history.json and summary.txt."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from .runner import StudyResult
from .study import Study


def finite(value: Any) -> Any:
    """JSON-safe copy: non-finite floats become None (JSON has no NaN or Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def atomic_write(path: Path, data: bytes | str) -> None:
    """Write via a temporary file and rename, so a killed run never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def pareto_header(paths: list[str], objectives: list[str], reevaluated: list[str], constraints: list[str]) -> list[str]:
    """The columns of a Pareto table, the same in ``pareto.csv`` and ``GET .../export.csv``:
    ``k``, ``feasible`` (1 or 0), the variables, the objectives, their 200-sample re-estimates
    and the constrained statistics (named after their constraint, holding the statistic's
    value) with the failed-sample share."""
    return [
        "k",
        "feasible",
        *paths,
        *objectives,
        *[f"reevaluated:{n}" for n in reevaluated],
        *[f"constraint:{n}" for n in constraints],
    ]


def pareto_row(
    k: int,
    feasible: bool,
    design: dict[str, Any],
    paths: list[str],
    objectives: list[str],
    reevaluated: list[str],
    constraints: list[str],
) -> list[Any]:
    """One design's row of :func:`pareto_header` (``design``: its ``x``, ``objectives``,
    ``reevaluated`` and ``constraints`` by name); a missing or non-finite value is empty."""
    x, o, r, c = (design.get(key) or {} for key in ("x", "objectives", "reevaluated", "constraints"))
    cell = lambda v: "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v  # noqa: E731
    return [
        k,
        int(feasible),
        *[cell(x.get(n)) for n in paths],
        *[cell(o.get(n)) for n in objectives],
        *[cell(r.get(n)) for n in reevaluated],
        *[cell(c.get(n)) for n in constraints],
    ]


def pareto_rows(result: StudyResult) -> tuple[list[str], list[list[Any]]]:
    """Header and rows of the Pareto table of a finished run (see :func:`pareto_header`)."""
    first = result.pareto[0] if result.pareto else None
    names = [list(getattr(first, key)) if first else [] for key in ("x", "objectives", "reevaluated", "constraints")]
    rows = [pareto_row(p.index, p.feasible, p.to_dict(), *names) for p in result.pareto]
    return pareto_header(*names), rows


def pareto_csv(result: StudyResult) -> str:
    header, rows = pareto_rows(result)
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def summary_text(study: Study, result: StudyResult) -> str:
    hist = result.history
    last = hist[-1] if hist else None
    lines = [
        f"Study: {study.name}",
        f"{len(study.variable_paths)} variables, {len(study.objective_names)} objectives, "
        f"{len(study.constraint_names)} constraint bounds; {study.spec.algorithm.label}, population "
        f"{study.population}, {study.generations} generations, {study.samples} samples "
        f"({study.spec.uncertainty.sampling})",
    ]
    if last:
        lines.append(
            f"{last.n_evals:,} robust evaluations ({last.n_systems:,} systems) in {last.elapsed_s:.1f} s; "
            f"final hypervolume {last.hypervolume:.4f} (generation 1: {hist[0].hypervolume:.4f})"
        )
    feasible = sum(p.feasible for p in result.pareto)
    lines.append(
        f"Pareto front: {len(result.pareto)} designs ({feasible} feasible), re-evaluated on "
        f"{result.reevaluation_samples} fresh samples"
    )
    if result.pareto:
        lines.append("Mean |optimisation estimate - re-evaluated| over the front:")
        for name in study.objective_names:
            diffs = [abs(p.objectives[name] - p.reevaluated[name]) for p in result.pareto]
            lines.append(f"  {name:<36} {sum(diffs) / len(diffs):.4g}")
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, study: Study, result: StudyResult) -> None:
    out.mkdir(parents=True, exist_ok=True)
    doc = finite(result.to_dict())
    history = doc.pop("history")
    doc["study"] = study.name
    atomic_write(out / "pareto.json", json.dumps(doc, indent=1))
    atomic_write(out / "history.json", json.dumps(history))
    atomic_write(out / "pareto.csv", pareto_csv(result))
    atomic_write(out / "summary.txt", summary_text(study, result))
