"""NSGA-II assisted by quadratic response surfaces (``algorithm.surrogate_generations``).

Each generation, every objective and constraint of the designs evaluated so far is fitted
with a full quadratic response surface; an inner NSGA-II of twice the population runs
``surrogate_generations`` generations on those surfaces, started from the current
population; and of its final designs not evaluated before, the population size that
rank-and-crowding prefers on the predictions are evaluated for real. The evaluation budget is unchanged:
one population of robust evaluations per generation. The real survival step is NSGA-II's.

Notes
-----
Variables are scaled to ``z = 2 (x − xl)/(xu − xl) − 1 ∈ [−1, 1]``. The features are the
``d`` linear terms and the ``d (d + 1)/2`` products ``zᵢ zⱼ`` (i ≤ j), centred on the
training mean; each output column is standardised and fitted by ridge regression,
``W = (ΦᵀΦ + λ I)⁻¹ Φᵀ Y`` with ``λ = RIDGE · n`` for n training designs, so the fit is
defined also while n is smaller than the number of features (generation 0: 360 designs,
495 features for the paper's 30 variables). Designs with a failed sample have statistics
over their valid samples only (F = 1e30 where too few are valid), so the surfaces are
fitted on the designs without one (failing that, on those with finite statistics), and
the failed-sample share (G's last column) is predicted by the k-nearest-neighbour rule of
:mod:`solver.prescreen`. On the paper's study, held-out Spearman rank correlations of the
quadratic predictions with the 20-sample estimates are 0.55–0.99 per objective (k-NN:
0.57–0.88; the STDV objectives are the noisy, low ones); docs/benchmarks.md has these and
the effect on the front.
"""
from __future__ import annotations

import numpy as np
from moocore import pareto_rank
from pymoo.algorithms.moo.nsga2 import NSGA2, RankAndCrowding
from pymoo.core.population import Population
from pymoo.operators.crossover.sbx import cross_sbx
from pymoo.operators.mutation.pm import mut_pm
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from scipy.linalg import cho_factor, cho_solve

from .prescreen import InverseDistanceKNN, RemembersEvaluations, distinct_rows, rows_in, squared_distances

RIDGE = 1e-4
# The inner search's operators: pymoo's NSGA-II SBX (η 15, crossover probability 0.9, each
# variable with 0.5) and polynomial mutation of η 20 with 1/n_var per variable, applied to
# every child (pymoo mutates 90 % of them); binary tournament on rank, then crowding.
SBX_ETA, SBX_PROB, SBX_PROB_VAR, PM_ETA = 15.0, 0.9, 0.5, 20.0
MAX_TRAINING_DESIGNS = 20_000  # the most recent evaluations kept for the fit (in the checkpoint)
# The inner search's population, in outer populations: rank and crowding on the predictions
# then pick the outer population from it (1 or 3 gave lower fronts: docs/benchmarks.md)
INNER_POPULATION_FACTOR = 2


class QuadraticSurface:
    """Ridge-regularised full quadratic regression of Y (n, m) on z (n, d) in [−1, 1].

    The fit uses the feature matrix; a prediction evaluates the same polynomial as
    ``c + z b + Σⱼ zⱼ (z Q)ⱼ`` with Q (d, d, m) holding the product weights, one matrix
    product instead of building the (n, 495) features (about 4× faster for 720 queries)."""

    def __init__(self, z: np.ndarray, Y: np.ndarray, ridge: float = RIDGE):
        phi = self._features(z)
        phi_mean, y_mean = phi.mean(axis=0), Y.mean(axis=0)
        y_std = np.where(Y.std(axis=0) > 0, Y.std(axis=0), 1.0)
        A = phi - phi_mean
        B = (Y - y_mean) / y_std
        lam = ridge * len(z)
        W = cho_solve(cho_factor(A.T @ A + lam * np.eye(A.shape[1])), A.T @ B) * y_std
        d, m = z.shape[1], Y.shape[1]
        self.intercept = y_mean - phi_mean @ W
        self.linear = W[:d]
        Q = np.zeros((d, d, m))
        Q[np.triu_indices(d)] = W[d:]
        self.products = Q.reshape(d, d * m)

    @staticmethod
    def _features(z: np.ndarray) -> np.ndarray:
        i, j = np.triu_indices(z.shape[1])
        return np.hstack([z, z[:, i] * z[:, j]])

    def predict(self, z: np.ndarray) -> np.ndarray:
        """(n, m) predictions at z (n, d)."""
        n, d = z.shape
        quadratic = np.einsum("njm,nj->nm", (z @ self.products).reshape(n, d, -1), z)
        return self.intercept + z @ self.linear + quadratic


class FailedShareKNN:
    """:class:`InverseDistanceKNN` of the failed-sample share, exact but cheaper where the
    share is zero for most designs: a query whose nearest failed design lies beyond the
    k-th nearest of a subset of the training designs (the most recent) has no failed design
    among its k nearest, so its prediction is exactly 0 without the full distance matrix.

    That test runs in float32 (twice as fast) with a margin above its rounding error. For
    points in [−1, 1]^d (SBX and polynomial mutation keep designs inside the bounds),
    ``|a|² + |b|² − 2 a·b`` in float32 is off by less than ``4 d² u + 8 d u`` (u = 2⁻²⁴:
    d² u each for the norms, 2 d² u for the product, 4 d u each for the two final additions
    of values up to 4 d), and rounding the points themselves to float32 moves it by less
    than ``8 d u``. The difference of two such values is so off by less than
    ``8 d² u + 32 d u = (4 d² + 16 d) ε``; the margin is twice that. Only queries that are
    clearly far skip the exact float64 prediction, and the result is unchanged."""

    SUBSET = 1000

    def __init__(self, z: np.ndarray, share: np.ndarray):
        self.full = InverseDistanceKNN(z, share[:, None])
        self.failed_z = z[share > 0.0].astype(np.float32)
        self.subset = z[-self.SUBSET:].astype(np.float32)
        d = z.shape[1]
        self.margin = (8.0 * d * d + 32.0 * d) * float(np.finfo(np.float32).eps)

    def predict(self, q: np.ndarray) -> np.ndarray:
        """(n, 1) predicted shares at q (n, d)."""
        out = np.zeros((len(q), 1))
        if len(self.failed_z) == 0:
            return out
        k = self.full.k
        near = np.zeros(len(q), dtype=bool)
        step = max(1, InverseDistanceKNN.CHUNK_ELEMENTS // max(len(self.failed_z), len(self.subset)))
        for lo in range(0, len(q), step):  # blocks bound the memory, not a per-design loop
            block = q[lo:lo + step].astype(np.float32)
            nearest_failed = squared_distances(block, self.failed_z).min(axis=1)
            kth = np.partition(squared_distances(block, self.subset), k - 1, axis=1)[:, k - 1]
            near[lo:lo + step] = nearest_failed <= kth + self.margin  # undecided go exact
        if near.any():
            out[near] = self.full.predict(q[near])
        return out


class RobustSurrogate:
    """Quadratic surfaces of F and of G but its last column; k-NN for the failed share."""

    def __init__(self, xl: np.ndarray, xu: np.ndarray, X: np.ndarray, F: np.ndarray, G: np.ndarray):
        self.xl, self.span = xl, np.where(xu > xl, xu - xl, 1.0)
        z = self.scaled(X)
        finite = np.all(np.abs(F) < 1e29, axis=1) & np.all(np.abs(G) < 1e29, axis=1)
        clean = finite & (G[:, -1] <= 0.0)
        if clean.sum() < 2:  # every design failed somewhere: fit the statistics of the valid samples
            clean = finite if finite.sum() >= 2 else np.ones(len(X), dtype=bool)
        self.n_obj = F.shape[1]
        self.surface = QuadraticSurface(z[clean], np.hstack([F[clean], G[clean, :-1]]))
        self.failed = FailedShareKNN(z, G[:, -1])

    def scaled(self, X: np.ndarray) -> np.ndarray:
        return 2.0 * (X - self.xl) / self.span - 1.0

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = self.scaled(X)
        Y = self.surface.predict(z)
        return Y[:, :self.n_obj], np.hstack([Y[:, self.n_obj:], self.failed.predict(z)])


def _rank_and_crowding(F: np.ndarray, cv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rank, crowding) of each design, feasibility first: the infeasible rank after every
    feasible front, ordered by constraint violation (Deb's rules, as pymoo's NSGA-II)."""
    rank = np.empty(len(F), dtype=float)
    crowd = np.zeros(len(F))
    feasible = cv <= 0.0
    if feasible.any():
        rank[feasible] = pareto_rank(F[feasible])
        members = np.flatnonzero(feasible)
        members = members[np.argsort(rank[members], kind="stable")]  # front by front, O(n log n)
        for front in np.split(members, np.flatnonzero(np.diff(rank[members])) + 1):
            crowd[front] = calc_crowding_distance(F[front]) if len(front) > 2 else np.inf
    top = rank[feasible].max() + 1 if feasible.any() else 0.0
    rank[~feasible] = top + np.argsort(np.argsort(cv[~feasible]))
    return rank, crowd


def _survivors(F: np.ndarray, cv: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the n best by rank, then crowding (ties broken by index), and their
    rank and crowding."""
    rank, crowd = _rank_and_crowding(F, cv)
    order = np.lexsort((-crowd, rank))[:n]
    return order, rank[order], crowd[order]


def surrogate_search(model: "RobustSurrogate", X0: np.ndarray, xl: np.ndarray, xu: np.ndarray,
                     generations: int, rng: np.random.Generator, size: int) -> np.ndarray:
    """NSGA-II of population ``size`` on the surrogate, started from X0 (n, n_var): its
    final population (size, n_var).

    Array operations only (binary tournament on rank and crowding, SBX, polynomial
    mutation, exact duplicates dropped, rank-and-crowding survival), so one inner
    generation costs milliseconds, not pymoo's per-individual bookkeeping."""
    n, n_var = size, X0.shape[1]
    X = distinct_rows(X0)  # the merge below relies on it
    F, G = model.predict(X)
    cv = np.maximum(G, 0.0).sum(axis=1)
    order, rank, crowd = _survivors(F, cv, n)
    X, F, cv = X[order], F[order], cv[order]
    n_mating = (n + 1) // 2
    for _ in range(generations):
        a, b = rng.integers(len(X), size=(2, 2 * n_mating))
        a_wins = (rank[a] < rank[b]) | ((rank[a] == rank[b]) & (crowd[a] >= crowd[b]))
        parents = np.where(a_wins, a, b).reshape(2, n_mating)
        ones = np.ones((n_mating, 1))
        children = cross_sbx(X[parents], xl, xu, SBX_ETA * ones, SBX_PROB_VAR * ones, 0.5 * ones,
                             random_state=rng)
        unmated = rng.random(n_mating) >= SBX_PROB
        children[:, unmated] = X[parents][:, unmated]
        children = children.reshape(-1, n_var)[:n]
        children = mut_pm(children, xl, xu, np.full(len(children), PM_ETA), np.full(len(children), 1.0 / n_var),
                          at_least_once=False, random_state=rng)
        merged = distinct_rows(np.vstack([X, children]))  # X itself first, then the new children
        F_children, G_children = model.predict(merged[len(X):])
        F_all = np.vstack([F, F_children])
        cv_all = np.concatenate([cv, np.maximum(G_children, 0.0).sum(axis=1)])
        order, rank, crowd = _survivors(F_all, cv_all, n)
        X, F, cv = merged[order], F_all[order], cv_all[order]
    return X


class SurrogateNSGA2(RemembersEvaluations, NSGA2):
    """NSGA-II whose offspring come from an inner NSGA-II run on :class:`RobustSurrogate`."""

    def __init__(self, inner_generations: int, **kwargs):
        super().__init__(**kwargs)
        self.inner_generations = int(inner_generations)

    def archive_size(self) -> int:
        return MAX_TRAINING_DESIGNS

    def _infill(self):
        X_seen, F_seen, G_seen = self.evaluated
        model = RobustSurrogate(self.problem.xl, self.problem.xu, X_seen, F_seen, G_seen)
        X = surrogate_search(model, self.pop.get("X"), self.problem.xl, self.problem.xu,
                             self.inner_generations, self.random_state, INNER_POPULATION_FACTOR * self.pop_size)
        # new designs only: not in the archive, nor in the population (an elite may outlive the archive)
        seen = np.vstack([X_seen, self.pop.get("X")])
        X = X[~rows_in(X, seen)]
        if len(X) > self.n_offsprings:
            F, G = model.predict(X)
            chosen = RankAndCrowding().do(self.problem, Population.new(X=X, F=F, G=G),
                                          n_survive=self.n_offsprings, random_state=self.random_state)
            X = chosen.get("X")
        if len(X) < self.n_offsprings:  # the surfaces' optimum is already evaluated: mate the rest
            mated = self.mating.do(self.problem, self.pop, self.n_offsprings - len(X), algorithm=self,
                                   random_state=self.random_state).get("X")
            mated = mated[~rows_in(mated, np.vstack([seen, X]))] if len(mated) else mated
            X = np.vstack([X, mated]) if len(mated) else X
        if len(X) == 0:  # nothing new left to evaluate: the search is over
            self.termination.force_termination = True
            return None
        return Population.new(X=X)
