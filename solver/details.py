"""Everything about one design: its nominal evaluation, its Monte Carlo cloud and its
system file.

Used by the API's ``GET /api/studies/{id}/designs/{k}`` (and ``.../system.json``) and the
viewer's detail page.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from models.checks import parse_and_check
from models.evaluate import EvaluationSettings, evaluate
from models.excitation import ORDER, engine_speed_rad
from models.layout import ParameterLayout
from models.mount_specs import softening_reason
from models.rigid import point_map
from models.summary import evaluation_dict

from .outputs import finite
from .robust import RobustEvaluator, metric_values
from .runner import FINAL_STREAM
from .system_document import set_path
from .study import Study
from .uncertainty import generation_rng

CLOUD_SAMPLES = 200


def seat_contributions(batch, x_idle: np.ndarray, rpm: float, item: int = 0) -> dict[str, dict[str, list[float]]]:
    """Shares of chassis bounce, roll and pitch in the vertical acceleration of each chassis
    point at idle, as complex phasors [re, im] in m/s² (the paper's Figures 8 and 11).

    Notes
    -----
    With ``T(r) = [I | −skew(r)]`` the vertical motion of a chassis point at offset r is
    ``u_z + r_y·θ_x − r_x·θ_y``: bounce ``u_z``, roll ``r_y θ_x`` and pitch ``−r_x θ_y``.
    The acceleration phasor is ``−ω²`` times each.
    """
    omega = ORDER * engine_speed_rad(rpm)
    xc = x_idle[item, 6:]
    out = {}
    for p, name in enumerate(batch.names.points):
        if not batch.point_on_chassis[p]:
            continue
        r = batch.point_pos[item, p] - batch.cg_c[item]
        parts = {"bounce": xc[2], "roll": r[1] * xc[3], "pitch": -r[0] * xc[4]}
        total = (point_map(r) @ xc)[2]
        parts["total"] = total
        out[name] = {k: [float((-(omega**2) * v).real), float((-(omega**2) * v).imag)] for k, v in parts.items()}
    return out


def mount_geometry(batch, item: int = 0) -> dict[str, Any]:
    """Positions and axes for drawing the layout in 3D (m, unit vectors)."""
    mounts = []
    for j, name in enumerate(batch.names.mounts):
        mounts.append(
            {
                "name": name,
                "kind": "rod" if batch.is_rod[j] else "rubber",
                "position": batch.mount_pos[item, j].tolist(),
                "axes": batch.mount_rot[item, j].T.tolist(),  # rows u, v, w
                "k0": batch.k0[item, j].tolist(),
                "lmax": batch.lmax[item, j].tolist() if not batch.is_rod[j] else [float(batch.lmax[item, j, 0])],
            }
        )
    return {
        "powertrain_cg": batch.cg_p[item].tolist(),
        "chassis_cg": batch.cg_c[item].tolist(),
        "crank_axis": batch.crank_axis[item].tolist(),
        "engine_centre": batch.engine_centre[item].tolist(),
        "mounts": mounts,
        "points": [
            {
                "name": n,
                "position": batch.point_pos[item, p].tolist(),
                "body": "chassis" if batch.point_on_chassis[p] else "powertrain",
            }
            for p, n in enumerate(batch.names.points)
        ],
        "corners": [
            {"name": n, "position": batch.susp_pos[item, s].tolist()} for s, n in enumerate(batch.names.corners)
        ],
    }


def monte_carlo_cloud(study: Study, x: np.ndarray, samples: int = CLOUD_SAMPLES) -> dict[str, Any]:
    """Per-sample metrics of the design on the re-evaluation stream: every study metric and
    the idle acceleration in dB of every point and direction."""
    evaluator = RobustEvaluator(study)
    scatter = evaluator.scatter
    sample_set = scatter.draw(generation_rng(study.spec.algorithm.seed, 0, FINAL_STREAM), samples, x[None])
    values = scatter.parameters(x[None], sample_set)
    batch = scatter.apply_point_masses(study.layout.assemble(values), values, sample_set)
    ev = evaluate(batch, evaluator.settings)
    cloud: dict[str, list[float]] = {m.label: metric_values(study, ev, m).tolist() for m in evaluator.metrics}
    for p, name in enumerate(batch.names.points):
        for a, axis in enumerate("xyz"):
            cloud[f"{name}_{axis.upper()}"] = ev.point_accel_db[:, p, a].tolist()
    cloud["converged"] = ev.statics_converged.tolist()
    return {"samples": samples, "redraws": sample_set.redraws, "values": cloud}


def design_values(study: Study, x: np.ndarray) -> np.ndarray:
    """The full parameter row of design x (the system's nominal values elsewhere): (1, P)."""
    values = study.layout.matrix(1)
    values[:, study.variable_columns] = x
    return values


def nominal_statics(ev) -> dict[str, Any]:  # noqa: ANN001 - an Evaluation of one system
    """Whether the nominal working points converged: a load case that did not has no
    deflections to show, and without the idle point the modes and responses mean nothing."""
    return {
        "idle_converged": bool(ev.idle.converged[0, 0]),
        "load_cases_converged": bool(ev.load_cases.converged[0].all()),
    }


def design_detail(study: Study, x: list[float] | np.ndarray, *, samples: int = CLOUD_SAMPLES) -> dict[str, Any]:
    """Nominal evaluation of design x (no scatter), its layout, seat-floor contributions and
    Monte Carlo cloud, as JSON-safe data."""
    x = np.asarray(x, dtype=float)
    batch = study.layout.assemble(design_values(study, x))
    s = study.spec.settings
    ev = evaluate(batch, EvaluationSettings(s.tra_frequency_hz, s.sweep_rpm))
    return finite(
        {
            "x": dict(zip(study.variable_paths, x.tolist())),
            "evaluation": evaluation_dict(batch, ev),
            "statics": nominal_statics(ev),
            "geometry": mount_geometry(batch),
            "seat_contributions": seat_contributions(batch, ev.idle_x, float(batch.idle_rpm[0])),
            "cloud": monte_carlo_cloud(study, x, samples),
        }
    )


def design_system(
    study: Study, x: list[float] | np.ndarray, *, name: str | None = None, notes: str | None = None
) -> dict[str, Any]:
    """The study's system with design x applied: a ``mountopt.system/1`` document (SI).

    Checked as ``mountopt evaluate`` checks a file (``models.checks.parse_and_check``):
    SystemFileError with the field paths when the design is no valid system file, e.g. a
    load case whose working point does not converge. A mount whose law the design makes
    soften (fmax < k0·lmax) is marked ``"softening": true``, as the file format asks. The written file is read back: its
    parameters are exactly the design's, so it evaluates to the design's nominal results.
    """
    x = np.asarray(x, dtype=float)
    document = study.system.model_dump(mode="json", exclude_none=True)
    for path, value in zip(study.variable_paths, x.tolist()):
        set_path(document, path, value)
    for mount in document["mounts"]:  # the study searched a softening law: the file says it is meant
        laws = zip(*(np.broadcast_to(np.asarray(mount[k], dtype=float), (3,)) for k in ("k0", "lmax", "fmax")))
        if any(softening_reason(*law) for law in laws):
            mount["softening"] = True
    if name is not None:
        document["name"] = name
    if notes is not None:
        document["notes"] = notes
    spec = parse_and_check(document)
    layout = ParameterLayout.from_spec(spec)
    if layout.paths != study.layout.paths or not np.array_equal(layout.nominal, design_values(study, x)[0]):
        raise RuntimeError("the written system file does not read back as the design")  # a bug, not the input
    return document
