"""The initial population screened for feasibility at the nominal parameters
(``algorithm.start_pool``).

A Latin hypercube pool of ``start_pool`` × the population is drawn, each design is
evaluated once at the nominal values of the uncertain parameters (one system per design,
no scatter), and the population is the designs that violate the study's MEAN constraints
least there, the nominally feasible first, in the pool's random order among equals.

Notes
-----
On the paper's study about 7 % of a plain Latin hypercube start is feasible (16–35 of 360
designs over seeds 11–40), and a search started from the fewest of them loses the most of
its front: they are the ancestors of every later design. Screened from ten populations, the
start holds 222–279 designs feasible under the scatter (docs/benchmarks.md, "The screened
start"). The screen costs ``start_pool`` × the
population single-system evaluations, 3,600 on the paper's study, against the run's 72,000
(20 samples × 3,600 robust evaluations); it is not counted among the robust evaluations.

A MEAN constraint is judged at the nominal parameters, where the mean is close to the
nominal value; a STDV constraint cannot be judged from one system and is left to the search.
A design whose nominal statics fail ranks last. The constraint violation of a design is
``Σ max(0, sign·(value − bound)/|bound|)`` over the MEAN constraints, as
:class:`solver.robust.RobustEvaluator` forms g.
"""

from __future__ import annotations

import numpy as np
from pymoo.core.sampling import Sampling
from pymoo.operators.sampling.lhs import sampling_lhs_unit

from .uncertainty import SampleSet

MEAN = 0  # the statistic index of a MEAN in RobustEvaluator.constraint_terms


class ScreenedLHS(Sampling):
    """The ``n`` least-violating designs of a Latin hypercube pool of ``pool`` × ``n``.

    Needs a :class:`solver.problem.RobustMountProblem` (its ``evaluator``)."""

    def __init__(self, pool: int):
        super().__init__()
        self.pool = int(pool)

    def _do(self, problem, n_samples, random_state=None, **kwargs):
        unit = sampling_lhs_unit(self.pool * n_samples, problem.n_var, random_state=random_state)
        candidates = problem.xl + unit * (problem.xu - problem.xl)
        violation = nominal_violation(problem.evaluator, candidates)
        return candidates[np.argsort(violation, kind="stable")[:n_samples]]


def nominal_violation(evaluator, designs: np.ndarray) -> np.ndarray:
    """Violation (P,) of the MEAN constraints by designs (P, n_var) at the nominal values of
    the uncertain parameters (0 = feasible; ∞ where the nominal statics fail)."""
    scatter = evaluator.scatter
    n_masses = len(scatter.point_masses)
    nominal = SampleSet(np.zeros((1, scatter.n_unc)), np.zeros((1, n_masses, 3)), np.zeros((1, n_masses)), 0)
    values = evaluator.sample_metrics(designs, nominal)[:, 0, :]  # (P, n_metric)
    violation = np.zeros(len(designs))
    for metric, stat, sign, bound in evaluator.constraint_terms:
        if stat == MEAN:
            violation += np.maximum(sign * (values[:, metric] - bound) / max(abs(bound), 1e-12), 0.0)
    violation[~np.all(np.isfinite(values), axis=1)] = np.inf
    return violation
