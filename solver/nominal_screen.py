"""Designs screened at the nominal parameters (``algorithm.nominal_screen``): the initial
population, and the surrogate search's offspring.

A MEAN constraint of a design is close to its value at the nominal parameters (one system,
no scatter), which costs 1/samples of a robust evaluation and is exact where the quadratic
surfaces are not (they predict the constraints' feasibility of new offspring right for
about 70 % of them on the paper's study: docs/benchmarks.md, "The surfaces' ridge").

- **The start** (:class:`ScreenedLHS`): a Latin hypercube pool of ``START_POOL`` × the
  population, each design evaluated once at the nominal parameters, and the population the
  designs that violate the MEAN constraints least there, the nominally feasible first, in the
  pool's random order among equals.
- **The offspring** (:mod:`solver.surrogate`, through :func:`with_nominal_means`): the
  inner search's new designs are ranked for evaluation with their MEAN constraints taken at
  the nominal parameters instead of predicted.

Notes
-----
The violation of a design is ``Σ max(0, g)`` over its MEAN constraint terms, with
``g = sign·(value − bound)/|bound|`` as :class:`solver.robust.RobustEvaluator` forms it. A
STDV constraint cannot be judged from one system and keeps its prediction (the start: is
left to the search). A design whose nominal statics fail ranks last.

On the paper's study a plain Latin hypercube start holds 16–35 feasible designs of 360
(seeds 11–40), a screened one 222–279; of the surrogate search's offspring 30–60 % were
feasible per generation, and a search started from few feasible designs loses the most of
its front (docs/benchmarks.md, "The nominal screen"). The screen costs ``START_POOL`` ×
the population single systems at the start and up to the inner population's size per
generation after it: 13,320 on the paper's study, against the run's 72,000; they are counted
in :func:`solver.study.evaluation_count`, not among the robust evaluations.
"""

from __future__ import annotations

import numpy as np
from pymoo.core.sampling import Sampling
from pymoo.operators.sampling.lhs import sampling_lhs_unit

from .robust import FAILED_OBJECTIVE, STAT_INDEX, constraint_g
from .uncertainty import SampleSet

MEAN = STAT_INDEX["mean"]
START_POOL = 10  # the start's pool, in populations (20 measured no better)


def nominal_constraints(evaluator, designs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """g (P, T) of designs (P, n_var) for each of ``evaluator.constraint_terms`` at the
    nominal values of the uncertain parameters, and whether their nominal statics or MEAN
    constraint metrics failed (P,): the MEAN terms' normalised g (``FAILED_OBJECTIVE`` where
    the design failed), NaN for the STDV terms (one system has no scatter).

    Only the MEAN terms' metrics are evaluated (every metric where there is none), so a
    study whose constraints need no forced response (the paper's: bounce, deflection and
    rotation) is screened without the sweep."""
    scatter = evaluator.scatter
    n_masses = len(scatter.point_masses)
    nominal = SampleSet(np.zeros((1, scatter.n_unc)), np.zeros((1, n_masses, 3)), np.zeros((1, n_masses)), 0)
    mean_terms = [(column, term) for column, term in enumerate(evaluator.constraint_terms) if term[1] == MEAN]
    columns = sorted({metric for _, (metric, _, _, _) in mean_terms})
    # with no MEAN term, every metric: a design whose nominal statics fail still ranks last
    values = evaluator.sample_metrics(designs, nominal, columns or None)[:, 0, :]
    failed = ~np.all(np.isfinite(values), axis=1)
    g = np.full((len(designs), len(evaluator.constraint_terms)), np.nan)
    for column, (metric, _, sign, bound) in mean_terms:
        g[:, column] = np.where(failed, FAILED_OBJECTIVE, constraint_g(values[:, columns.index(metric)], sign, bound))
    return g, failed


def nominal_violation(evaluator, designs: np.ndarray) -> np.ndarray:
    """Violation (P,) of the MEAN constraints by designs (P, n_var) at the nominal values of
    the uncertain parameters (0 = feasible; ∞ where the nominal statics fail)."""
    g, failed = nominal_constraints(evaluator, designs)
    violation = np.nansum(np.maximum(g, 0.0), axis=1)
    violation[failed] = np.inf
    return violation


def with_nominal_means(evaluator, X: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Predicted constraints G (n, T + 1) of designs X (n, n_var) with the MEAN terms taken
    at the nominal parameters instead (:func:`nominal_constraints`;
    the STDV terms and the failed-sample share stay predicted)."""
    g, _ = nominal_constraints(evaluator, X)
    out = G.copy()
    out[:, :-1] = np.where(np.isnan(g), G[:, :-1], g)
    return out


class ScreenedLHS(Sampling):
    """The ``n`` least-violating designs of a Latin hypercube pool of ``pool`` × ``n``.

    Needs a :class:`solver.problem.RobustMountProblem` (its ``evaluator``)."""

    def __init__(self, pool: int = START_POOL):
        super().__init__()
        self.pool = int(pool)

    def _do(self, problem, n_samples, random_state=None, **kwargs):
        unit = sampling_lhs_unit(self.pool * n_samples, problem.n_var, random_state=random_state)
        candidates = problem.xl + unit * (problem.xu - problem.xl)
        violation = nominal_violation(problem.evaluator, candidates)
        return candidates[np.argsort(violation, kind="stable")[:n_samples]]
