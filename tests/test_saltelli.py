"""The Saltelli design built as whole arrays (solver/saltelli.py) against SALib's own sampler,
``SALib.sample.sobol.sample``, which fills it one element at a time: the same matrix, bit
for bit, with and without groups; and the distinct rows against ``np.unique``."""

from __future__ import annotations

import numpy as np
import pytest
from SALib.sample import sobol as sobol_sample

from solver.saltelli import distinct_sorted_rows, saltelli_design

pytestmark = pytest.mark.solver


def unit_problem(d: int, groups: list[str] | None = None) -> dict:
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    if groups is not None:
        problem["groups"] = groups
    return problem


@pytest.mark.parametrize(
    "problem",
    [
        unit_problem(3),
        unit_problem(7, ["b", "a", "b", "c", "a", "a", "d"]),  # groups in order of first appearance
        unit_problem(4, [f"x{i}" for i in range(4)]),  # groups that are the factors
    ],
)
@pytest.mark.parametrize("seed", [0, 7])
def test_the_design_is_salibs(problem, seed):
    expected = sobol_sample.sample(problem, 64, calc_second_order=False, seed=seed)
    assert np.array_equal(saltelli_design(problem, 64, seed), expected)


def test_one_group_of_every_factor_stays_one():
    """SALib's sampler reads groups that are all one as no groups; the design keeps the one
    group: per base row A, A_B = B (every column from B), B."""
    problem = unit_problem(5, ["g"] * 5)
    design = saltelli_design(problem, 16, 3).reshape(16, 3, 5)
    ungrouped = sobol_sample.sample(unit_problem(5), 16, calc_second_order=False, seed=3).reshape(16, 7, 5)
    assert np.array_equal(design[:, 0], ungrouped[:, 0])  # A
    assert np.array_equal(design[:, 1], ungrouped[:, -1]) and np.array_equal(design[:, 2], ungrouped[:, -1])  # B


def test_a_design_off_the_unit_cube_is_refused():
    problem = unit_problem(2)
    problem["bounds"] = [[0.0, 1.0], [0.0, 2.0]]
    with pytest.raises(ValueError, match="unit cube"):
        saltelli_design(problem, 8, 0)


def test_distinct_rows_are_numpys():
    rng = np.random.default_rng(5)
    X = rng.random((300, 6))
    X = np.vstack([X, X[rng.integers(0, 300, 200)]])  # repeated rows
    X[:50, 0] = X[50:100, 0]  # rows equal in their first column, not in the rest
    unique, inverse = distinct_sorted_rows(X)
    expected, expected_inverse = np.unique(X, axis=0, return_inverse=True)
    assert np.array_equal(unique, expected)
    assert np.array_equal(inverse, expected_inverse.ravel())
    assert np.array_equal(unique[inverse], X)
