"""The Saltelli design of :func:`solver.sensitivity.sobol_indices`, built as whole arrays.

``SALib.sample.sobol.sample`` fills the design one element at a time in Python loops: 1.7 s
of the shipped study's 8.5 s analysis for its three levels (docs/benchmarks.md,
"Sensitivity"). :func:`saltelli_design` builds the same matrix, bit for bit (the test
compares it with SALib's), from the same scrambled Sobol' points; SALib still estimates the
indices.

Notes
-----
The base sequence is ``scipy.stats.qmc.Sobol(d=2D, scramble=True, seed=seed).random(N)``;
its first D columns are the rows of ``A``, the last D those of ``B``. Without second-order
indices, SALib's row order is, for each base row n,

    A[n], A_B^(1)[n], …, A_B^(G)[n], B[n]

with ``A_B^(g)`` the row of ``A`` whose columns in group g come from ``B``, the groups in
order of their first appearance (one per factor where no groups are given): N·(G + 2) rows
of D columns.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import qmc


def saltelli_design(problem: dict[str, Any], base_samples: int, seed: int) -> np.ndarray:
    """``SALib.sample.sobol.sample(problem, base_samples, calc_second_order=False,
    seed=seed)`` (scrambled, no skipped points) for a problem on the unit cube:
    (N·(G + 2), D) rows in SALib's order.

    One difference: SALib takes groups that are all one as no groups (a design of D
    factors); here the one group stays one, rows A, A_B = B, B, as for any G."""
    D = int(problem["num_vars"])
    bounds = np.asarray(problem["bounds"], dtype=float)
    if not (np.all(bounds[:, 0] == 0.0) and np.all(bounds[:, 1] == 1.0)):
        raise ValueError("saltelli_design is for the unit cube: every bound must be [0, 1]")
    base = qmc.Sobol(d=2 * D, scramble=True, seed=seed).random(base_samples)
    A, B = base[:, :D], base[:, D:]
    member = problem.get("groups")
    if member is None:
        from_b = np.eye(D, dtype=bool)  # (G, D): factor g's columns come from B
    else:
        names = np.array(list(dict.fromkeys(member)), dtype=object)
        from_b = names[:, None] == np.array(member, dtype=object)[None, :]
    crossed = np.where(from_b[None], B[:, None, :], A[:, None, :])  # (N, G, D)
    return np.concatenate([A[:, None], crossed, B[:, None]], axis=1).reshape(-1, D)


def distinct_sorted_rows(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unique, inverse) as ``np.unique(X, axis=0, return_inverse=True)`` gives them for a
    float matrix without NaN or −0.0 (rows in lexicographic order, the first column
    first), by one ``np.lexsort`` of the columns instead of numpy's sort of row records."""
    order = np.lexsort(X.T[::-1])
    ranked = X[order]
    new = np.ones(len(X), dtype=bool)
    new[1:] = np.any(ranked[1:] != ranked[:-1], axis=1)
    inverse = np.empty(len(X), dtype=np.intp)
    inverse[order] = np.cumsum(new) - 1
    return ranked[new], inverse
