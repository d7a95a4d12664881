"""Shared builders for tests: small systems and small variants of the shipped robust study."""

from __future__ import annotations

import copy
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def example_system() -> dict:
    return json.loads((EXAMPLES / "fwd-diesel-i4.json").read_text())


def rubber_mount(name, pos, k, lmax=0.01, n=3, beta=1.0, loss=0.0, linear=True, fmax=None):
    """A rubber mount dict at ``pos`` (m) with axes along global x and z and stiffness ``k``
    (N/m per local axis); linear (fmax = k·lmax) unless ``linear=False`` with ``fmax``."""
    k = list(map(float, k))
    return {
        "name": name,
        "kind": "rubber",
        "position": list(map(float, pos)),
        "axes": {"u": [1, 0, 0], "w": [0, 0, 1]},
        "k0": k,
        "lmax": [lmax] * 3,
        "fmax": [ki * lmax for ki in k] if linear else fmax,
        "n": n,
        "beta": beta,
        "loss_angle_deg": loss,
    }


def symmetric_system(m=150.0, J=(4.0, 6.0, 8.0), k=(1.0e5, 1.4e5, 2.0e5), a=0.3, b=0.2, beta=1.3, loss=0.0):
    """Four identical linear mounts at (±a, ±b, 0) around the powertrain CG at the origin,
    axes aligned with the principal axes: every coordinate is its own mode."""
    data = example_system()
    data["powertrain"].update(mass=m, cg=[0.0, 0.0, 0.0], inertia=[[J[0], 0, 0], [0, J[1], 0], [0, 0, J[2]]])
    data["mounts"] = [
        rubber_mount(f"M{i}", (sx * a, sy * b, 0.0), k, beta=beta, loss=loss)
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]
    data["engine"]["centre"] = [0.0, 0.0, 0.0]
    data["points"] = [{"name": "P", "body": "chassis", "position": [0.0, 0.0, 0.0]}]
    return data


def small_study(population: int = 24, generations: int = 4, samples: int = 8, **algorithm) -> dict:
    """The shipped study (30 variables, 6 objectives) at a test-sized budget, system inline."""
    data = json.loads((EXAMPLES / "robust-study.json").read_text())
    data["system"] = example_system()
    data["algorithm"].update(population=population, generations=generations, **algorithm)
    data["uncertainty"]["samples"] = samples
    data["settings"]["reevaluation_samples"] = 40
    return copy.deepcopy(data)


def unnamed(**algorithm) -> dict:
    """A test-sized study whose algorithm names no search."""
    data = small_study(**algorithm)
    del data["algorithm"]["surrogate_generations"]
    return data


def parallel_study():
    """A loaded study small enough to run several times per test, big enough for 4 chunks."""
    from solver.study import load_study

    return load_study(small_study(population=16, generations=3, samples=6))


def run_with_checkpoints(study):
    """Run a study; its result and the checkpoint after every generation."""
    from solver.runner import run_study

    checkpoints = []
    result = run_study(study, on_generation=lambda record, blob: checkpoints.append(blob))
    return result, checkpoints


def front_rows(result):
    """The reported front as rows of variables and objective estimates."""
    import numpy as np

    return np.array([list(p.x.values()) + list(p.objectives.values()) for p in result.pareto])


def front_rows_with_reestimates(result):
    """:func:`front_rows` plus the re-estimates of the front (the end of a run)."""
    import numpy as np

    return np.array(
        [list(p.x.values()) + list(p.objectives.values()) + list(p.reevaluated.values()) for p in result.pareto]
    )


def assert_reproducible_and_resumable(make_study, result, checkpoints, resume_after=(1, 3)):
    """The same seed gives the same front, and a resume from a checkpoint the identical one."""
    import numpy as np

    from solver.runner import run_study

    np.testing.assert_array_equal(front_rows(result), front_rows(run_study(make_study())))
    for k in resume_after:
        resumed = run_study(make_study(), checkpoint=checkpoints[k - 1])
        np.testing.assert_array_equal(front_rows(result), front_rows(resumed))


def assert_same_start_other_offspring(plain, result):
    """Generation 0 is the same LHS sample as plain NSGA-II's; the offspring after it differ."""
    import numpy as np

    np.testing.assert_array_equal(np.array(plain.history[0].X), np.array(result.history[0].X))
    assert not np.array_equal(np.array(plain.history[1].X), np.array(result.history[1].X))
