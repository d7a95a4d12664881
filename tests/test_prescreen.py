"""NSGA-II with surrogate pre-screening (solver/prescreen.py, ``algorithm.prescreen``).

References: inverse-distance-weighted k-nearest-neighbour regression (Shepard 1968, "A
two-dimensional interpolation function for irregularly-spaced data"; the weights here are
1/d), checked against values written out by hand; reproducibility and resume as for plain
NSGA-II (tests/test_solver.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from pymoo.core.population import Population

from solver import prescreen
from solver.prescreen import ExactDuplicateElimination, PrescreenedNSGA2, distinct_rows, knn_predict, rows_in
from solver.runner import make_algorithm, run_study
from solver.study import StudyFileError, load_study

from .study_helpers import (
    assert_reproducible_and_resumable,
    assert_same_start_other_offspring,
    run_with_checkpoints,
    small_study,
)


def test_knn_prediction_by_hand():
    X = np.array([[0.0], [1.0], [3.0]])
    Y = np.array([[0.0, 10.0], [2.0, 20.0], [6.0, 60.0]])
    # at x = 0.5 the two nearest are 0 and 1, both at distance 0.5: the plain mean
    np.testing.assert_allclose(knn_predict(X, Y, np.array([[0.5]]), k=2), [[1.0, 15.0]])
    # at x = 2.0: distances 1 (to 1.0 and 3.0): mean of 2 and 6; with k=3 the point 0.0 at
    # distance 2 weighs half: (2 + 6 + 0.5·0) / 2.5 and (20 + 60 + 0.5·10) / 2.5
    np.testing.assert_allclose(knn_predict(X, Y, np.array([[2.0]]), k=2), [[4.0, 40.0]])
    np.testing.assert_allclose(knn_predict(X, Y, np.array([[2.0]]), k=3), [[8.0 / 2.5, 85.0 / 2.5]])
    # exact at a training point, and k larger than the data is capped
    np.testing.assert_allclose(knn_predict(X, Y, X, k=10), Y, atol=1e-9)


def test_squared_distances_with_known_norms_are_the_same_bits():
    # the in-place form, with the training norms computed once, against the plain expression
    rng = np.random.default_rng(3)
    a, b = rng.uniform(-1, 1, size=(50, 30)), rng.uniform(-1, 1, size=(700, 30))
    expected = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :] - 2.0 * a @ b.T
    np.testing.assert_array_equal(prescreen.squared_distances(a, b), expected)
    np.testing.assert_array_equal(prescreen.squared_distances(a, b, np.einsum("ij,ij->i", b, b)), expected)


def test_exact_duplicates_only():
    pop = Population.new(X=np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0 + 1e-12], [3.0, 4.0]]))
    other = Population.new(X=np.array([[3.0, 4.0]]))
    kept = ExactDuplicateElimination().do(pop, other)
    np.testing.assert_array_equal(kept.get("X"), [[1.0, 2.0], [1.0, 2.0 + 1e-12]])


def _rows_with_repeats() -> np.ndarray:
    grid = np.stack(np.meshgrid(*[np.arange(3.0)] * 4), axis=-1).reshape(-1, 4)  # 81 distinct rows
    X = np.random.default_rng(3).permutation(np.vstack([grid] * 5))  # each five times, shuffled
    X[X == 0.0] = -0.0  # ...some of them spelled −0.0, which equals 0.0
    X[::7, 0] = 0.0
    return X


def _numpy_reference(X: np.ndarray, seen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What ``np.unique(axis=0)`` (numpy's sort of rows) gives: distinct rows, first
    occurrences in order, and the membership of X's rows in ``seen``."""
    _, first = np.unique(X, axis=0, return_index=True)
    _, inverse = np.unique(np.vstack([seen, X]), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    return X[np.sort(first)], np.isin(inverse[len(seen) :], inverse[: len(seen)])


@pytest.mark.parametrize("keys", ["hashed", "all colliding"])
def test_row_grouping_agrees_with_numpys_sort_of_rows(keys, monkeypatch):
    if keys == "all colliding":  # every key shared by different rows: the exact sort decides
        monkeypatch.setattr(prescreen, "_row_keys", lambda X: np.zeros(len(X), dtype=np.uint64))
    X = _rows_with_repeats()
    seen = np.array([[1.0, 2.0, 0.0, 1.0], [-0.0, 0.0, 0.0, 0.0], [5.0, 5.0, 5.0, 5.0]])
    expected_distinct, expected_in = _numpy_reference(X, seen)
    np.testing.assert_array_equal(distinct_rows(X), expected_distinct)
    np.testing.assert_array_equal(rows_in(X, seen), expected_in)
    assert len(expected_distinct) == 3**4 and expected_in.sum() > 0


def _study(**algorithm):
    return load_study(small_study(population=16, generations=4, samples=6, prescreen=8, **algorithm))


@pytest.fixture(scope="module")
def baseline():
    return run_with_checkpoints(_study())


def test_prescreen_selects_the_algorithm_and_keeps_the_budget(baseline):
    assert isinstance(make_algorithm(_study()), PrescreenedNSGA2)
    result, _ = baseline
    # 16 evaluated designs per generation, as plain NSGA-II
    assert [h.n_evals for h in result.history] == [16, 32, 48, 64]
    assert result.pareto


def test_prescreen_same_seed_same_front_and_resume_identical(baseline):
    assert_reproducible_and_resumable(_study, *baseline)


def test_prescreen_changes_the_search(baseline):
    plain = run_study(load_study(small_study(population=16, generations=4, samples=6)))
    assert_same_start_other_offspring(plain, baseline[0])


def test_prescreen_needs_nsga2():
    with pytest.raises(StudyFileError) as exc:
        load_study(small_study(name="nsga3", prescreen=4))
    assert any("algorithm" in e and "prescreen" in e for e in exc.value.errors), exc.value.errors


def test_prescreen_candidates_are_bounded():
    data = small_study(population=10_000, prescreen=50)
    data["uncertainty"]["samples"] = 2
    data["settings"]["reevaluation_samples"] = 2
    with pytest.raises(StudyFileError) as exc:
        load_study(data)
    (line,) = exc.value.errors
    assert line.startswith("algorithm.prescreen:") and "500,000" in line and "200,000" in line
