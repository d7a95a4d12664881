"""The pymoo Problem: it only evaluates (pymoo style); persistence lives in the callback."""

from __future__ import annotations

import numpy as np
from pymoo.core.problem import Problem

from .robust import RobustEvaluator, RobustResult
from .study import Study
from .uncertainty import SampleSet, generation_rng


class RobustMountProblem(Problem):
    """Vectorised problem: ``_evaluate(X, out)`` with X (pop, n_var) -> F (pop, n_obj), G.

    G has one column per constraint bound, normalised by the bound, and a last column with
    the share of samples whose evaluation failed (non-converged statics or a non-finite
    metric), so such designs are infeasible but keep a defined F.
    """

    def __init__(self, study: Study, evaluator: RobustEvaluator):
        self.study = study
        self.evaluator = evaluator
        self._samples: tuple[int, SampleSet] | None = None
        self.last: RobustResult | None = None
        super().__init__(
            n_var=len(study.variable_columns),
            n_obj=len(study.objective_names),
            n_ieq_constr=len(evaluator.constraint_terms) + 1,
            xl=study.lower,
            xu=study.upper,
            requires_kwargs=True,
        )

    def samples_for(self, generation: int, designs: np.ndarray) -> SampleSet:
        """The generation's common sample set, drawn once from the study's seeded stream."""
        if self._samples is None or self._samples[0] != generation:
            rng = generation_rng(self.study.spec.algorithm.seed, generation)
            self._samples = (generation, self.evaluator.scatter.draw(rng, self.study.samples, designs))
        return self._samples[1]

    def _evaluate(self, X, out, *args, algorithm=None, **kwargs):
        generation = int(algorithm.n_gen or 0) if algorithm is not None else 0
        result = self.evaluator.evaluate(np.asarray(X, dtype=float), self.samples_for(generation, X))
        self.last = result
        out["F"] = result.F
        out["G"] = result.G

    def __getstate__(self):
        state = self.__dict__.copy()
        state["last"] = None  # per-call scratch, not part of the algorithm's state
        return state
