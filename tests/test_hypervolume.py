"""Normalised hypervolume (solver/hypervolume.py) against analytic values.

References: the hypervolume of one point is the volume of the box it dominates up to the
reference point; for several points, inclusion-exclusion over their boxes (Zitzler and
Thiele 1998, "Multiobjective optimization using evolutionary algorithms — a comparative
case study", the "size of the space covered"). Both are derived in the tests below.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from solver.hypervolume import EXACT_MAX_POINTS, REFERENCE, estimated_share, exact_share, normalised_hypervolume


def inclusion_exclusion_share(f: np.ndarray) -> float:
    """Share of [0, 1.1]^d dominated by the points f, by inclusion-exclusion (small n only):
    the intersection of the boxes [f_i, 1.1] is the box [max_i f_i, 1.1]."""
    n, d = f.shape
    total = 0.0
    for size in range(1, n + 1):
        for subset in itertools.combinations(range(n), size):
            corner = f[list(subset)].max(axis=0)
            total += (-1) ** (size + 1) * np.prod(REFERENCE - corner)
    return total / REFERENCE**d


def test_one_point_dominates_its_box():
    lower, upper = np.array([0.0, 10.0]), np.array([2.0, 20.0])
    # normalised: (0.5, 0.5) -> (1.1 − 0.5)² / 1.1²
    assert normalised_hypervolume(np.array([[1.0, 15.0]]), lower, upper) == pytest.approx(0.36 / 1.21, rel=1e-12)


def test_points_beyond_the_reference_count_nothing():
    lower, upper = np.zeros(3), np.ones(3)
    assert normalised_hypervolume(np.array([[1.2, 0.0, 0.0]]), lower, upper) == 0.0
    assert normalised_hypervolume(np.empty((0, 3)), lower, upper) == 0.0


@pytest.mark.parametrize("d", [2, 4, 6])
def test_exact_share_equals_inclusion_exclusion(d):
    f = np.random.default_rng(d).random((6, d))
    assert exact_share(f) == pytest.approx(inclusion_exclusion_share(f), rel=1e-12)


def test_estimate_agrees_with_the_exact_value_within_its_error():
    # 6 objectives, 200 mutually non-dominated points on the simplex-like surface Σf = 2
    rng = np.random.default_rng(7)
    f = rng.dirichlet(np.ones(6), size=200) * 2.0
    exact = exact_share(f)
    # QMC on 2^15 points: a plain MC standard error is sqrt(p(1 − p)/2^15) ≤ 0.0028
    assert abs(estimated_share(f) - exact) < 3 * 0.0028
    lower, upper = np.zeros(6), np.ones(6)
    assert normalised_hypervolume(f, lower, upper) == exact  # small front: the exact path


def test_large_fronts_are_estimated_unless_the_method_is_forced():
    f = np.random.default_rng(3).dirichlet(np.ones(6), size=EXACT_MAX_POINTS + 1)  # Σf = 1: all inside the box
    assert normalised_hypervolume(f, np.zeros(6), np.ones(6)) == estimated_share(f)
    assert normalised_hypervolume(f[:10], np.zeros(6), np.ones(6), exact=False) == estimated_share(f[:10])
    assert normalised_hypervolume(f[:10], np.zeros(6), np.ones(6), exact=True) == exact_share(f[:10])


def test_share_is_of_the_box_so_at_most_one():
    # a point below the lower bounds dominates all of [0, 1.1]^d, as the estimate counts it
    f = np.array([[-0.5, 0.2], [0.3, -2.0]])
    assert normalised_hypervolume(f, np.zeros(2), np.ones(2)) == pytest.approx(
        inclusion_exclusion_share(np.maximum(f, 0.0)), rel=1e-12
    )
    assert normalised_hypervolume(np.array([[-1.0, -1.0]]), np.zeros(2), np.ones(2)) == pytest.approx(1.0)


@pytest.mark.parametrize("population, exact", [(24, True), (EXACT_MAX_POINTS + 20, False)])
def test_a_study_records_one_method_for_its_whole_history(population, exact):
    # the recorder picks the method from the population, which bounds every front: each
    # generation's hypervolume is recomputed here from its record with that method forced
    from solver.runner import run_study
    from solver.study import load_study

    from .study_helpers import small_study

    records = []
    run_study(
        load_study(small_study(population=population, generations=3, samples=2)),
        on_generation=lambda record, blob: records.append(record),
    )
    first_F, first_G = np.array(records[0].F), np.array(records[0].G)
    evaluated = first_F[first_G[:, -1] <= 0.0]
    lower, upper = evaluated.min(axis=0), evaluated.max(axis=0)
    for record in records:
        F, G, rank = np.array(record.F), np.array(record.G), np.array(record.rank)
        front = F[np.all(G <= 0.0, axis=1) & (rank == 0)]
        assert record.hypervolume == normalised_hypervolume(front, lower, upper, exact=exact)
    assert len(front) > 0 and record.hypervolume != normalised_hypervolume(front, lower, upper, exact=not exact)
