"""Normalised hypervolume of a front: exact where that is cheap, else quasi-Monte Carlo.

Notes
-----
Objectives are normalised with bounds fixed at the study's start,
``f̂ = (f − lower)/(upper − lower)``, and the reference point is ``1.1`` on every axis. The
normalised hypervolume is the share of the box ``[0, 1.1]^d`` dominated by the front (a
point beyond the lower bounds dominates the box ``[max(f̂, 0), 1.1]``, so the share is at
most 1).

With at most ``EXACT_MAX_OBJECTIVES`` objectives and ``EXACT_MAX_POINTS`` front points it
is computed exactly (moocore's hypervolume: 4 ms for 150 points in 6 objectives, 0.17 s
for 360, against 0.1–0.4 s for the estimate). Exact algorithms are exponential in d (1–2.4 s
for 1,000 points in 6 objectives, 26 s for 300 in 8), so larger fronts are estimated on a
fixed scrambled Sobol point set (2¹⁵ points, seed 0): exactly reproducible, with a standard
error below 0.3 % of the box. A study's record picks one of the two for the whole run
(by its population size, which bounds the front), so its history does not switch method.
Both are deterministic, so a resumed run reports the same numbers as an uninterrupted one.
"""

from __future__ import annotations

from functools import lru_cache

import moocore
import numpy as np
from scipy.stats import qmc

REFERENCE = 1.1
POINTS_LOG2 = 15
EXACT_MAX_OBJECTIVES = 6
EXACT_MAX_POINTS = 500


@lru_cache(maxsize=8)
def _probe_points(dim: int) -> np.ndarray:
    return qmc.Sobol(d=dim, scramble=True, rng=np.random.default_rng(0)).random_base2(POINTS_LOG2) * REFERENCE


def estimated_share(f: np.ndarray) -> float:
    """Share of ``[0, 1.1]^d`` dominated by the normalised points f (n, d), by quasi-Monte Carlo."""
    probes = _probe_points(f.shape[1])
    dominated = np.zeros(probes.shape[0], dtype=bool)
    for start in range(0, f.shape[0], 64):  # bounded memory: 64 front points at a time
        block = f[start : start + 64]
        dominated |= np.any(np.all(block[None, :, :] <= probes[:, None, :], axis=2), axis=1)
    return float(dominated.mean())


def exact_share(f: np.ndarray) -> float:
    """Share of ``[0, 1.1]^d`` dominated by the normalised points f (n, d), exactly."""
    d = f.shape[1]
    return float(moocore.hypervolume(f, ref=np.full(d, REFERENCE))) / REFERENCE**d


def exact_is_cheap(n_points: int, n_objectives: int) -> bool:
    """Whether a front of up to n_points in n_objectives gets the exact hypervolume."""
    return n_objectives <= EXACT_MAX_OBJECTIVES and n_points <= EXACT_MAX_POINTS


def normalised_hypervolume(front: np.ndarray, lower: np.ndarray, upper: np.ndarray, exact: bool | None = None) -> float:
    """Share of ``[0, 1.1]^d`` dominated by ``front`` (n, d) after normalisation (0 if empty).

    exact: True or False to force the method; None picks it by the front's size."""
    if front.shape[0] == 0:
        return 0.0
    scale = np.where(upper > lower, upper - lower, 1.0)
    f = (front - lower) / scale
    f = f[np.all(f < REFERENCE, axis=1)]
    if f.shape[0] == 0:
        return 0.0
    use_exact = exact_is_cheap(*f.shape) if exact is None else exact
    if use_exact:
        return exact_share(np.maximum(f, 0.0))  # what a point dominates inside the box
    return estimated_share(f)
