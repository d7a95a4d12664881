"""NSGA-II assisted by quadratic response surfaces (``algorithm.surrogate_generations``).

Each generation, every objective and constraint of the designs evaluated so far is fitted
with a full quadratic response surface; an inner NSGA-II of ``surrogate_population`` times
the population (3 unless the study says otherwise; 2 for a study accepted before that field)
runs ``surrogate_generations`` generations on those surfaces, started from the current
population; and of its final designs not evaluated before, the population size that
rank-and-crowding prefers on the predictions (with ``algorithm.nominal_screen``, on their MEAN
constraints at the nominal parameters: :mod:`solver.nominal_screen`) are evaluated for real.
The evaluation budget is unchanged:
one population of robust evaluations per generation. The real survival step is NSGA-II's.

Notes
-----
Variables are scaled to ``z = 2 (x − xl)/(xu − xl) − 1 ∈ [−1, 1]``. The features are the
``d`` linear terms and the ``d (d + 1)/2`` products ``zᵢ zⱼ`` (i ≤ j), centred on the
training mean; each output column is standardised and fitted by ridge regression,
``W = (ΦᵀΦ + λ I)⁻¹ Φᵀ Y`` with ``λ = RIDGE · n`` for n training designs, so the fit is
defined also while n is smaller than the number of features (generation 0: 360 designs,
495 features for the paper's 30 variables); ``SurrogateNSGA2(ridge=...)`` sets RIDGE per
search (``algorithm.surrogate_ridge``). Designs with a failed sample have statistics
over their valid samples only (F = 1e30 where too few are valid), so the surfaces are
fitted on the designs without one (failing that, on those with finite statistics), and
the failed-sample share (G's last column) is predicted by the k-nearest-neighbour rule of
:mod:`solver.prescreen`. On the paper's study, held-out Spearman rank correlations of the
quadratic predictions with the 20-sample estimates are 0.55–0.99 per objective (k-NN:
0.57–0.88; the STDV objectives are the noisy, low ones); docs/benchmarks.md, "Why the
search is built as it is", has these and the effect on the front.

The inner search's SBX, polynomial mutation, Pareto ranks and crowding distances are
compiled loops (:mod:`solver._inner_kernels`) that give pymoo's ``cross_sbx`` and
``mut_pm`` (from the same random numbers), moocore's ``pareto_rank`` and pymoo's
``calc_crowding_distance`` bit for bit, in a fraction of their time at the inner
population's size.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2, RankAndCrowding
from pymoo.core.population import Population
from scipy.linalg import cho_factor, cho_solve

from . import _inner_kernels as kernels
from . import stopping
from .nominal_screen import with_nominal_means
from .prescreen import InverseDistanceKNN, RemembersEvaluations, distinct_rows, rows_in

# The ridge of the fit, λ/n on standardised outputs, where none is given: 1e-4, as a study
# stored without algorithm.surrogate_ridge runs it (and a checkpoint pickled before
# SurrogateNSGA2.ridge). New studies store 0.03, which fits the noisy STDV objectives better
# on the paper's study (solver/study.py DEFAULT_SURROGATE_RIDGE; docs/benchmarks.md, "The
# surfaces' ridge").
RIDGE = 1e-4
# The inner search's operators: pymoo's NSGA-II SBX (η 15, crossover probability 0.9, each
# variable with 0.5) and polynomial mutation of η 20 with 1/n_var per variable, applied to
# every child (pymoo mutates 90 % of them); binary tournament on rank, then crowding.
SBX_ETA, SBX_PROB, SBX_PROB_VAR, PM_ETA = 15.0, 0.9, 0.5, 20.0
MAX_TRAINING_DESIGNS = 20_000  # the most recent evaluations kept for the fit (in the checkpoint)
# The inner search's population, in outer populations (algorithm.surrogate_population), of a
# study accepted before that field existed and of its checkpoints (no population_factor)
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
    share is zero for most designs: a query with at least k training designs nearer than
    its nearest failed design has no failed design among its k nearest, so its prediction
    is exactly 0 without the full distance matrix.

    That test runs in float32 (twice as fast) with a margin above its rounding error. For
    points in [−1, 1]^d (SBX and polynomial mutation keep designs inside the bounds),
    ``|a|² + |b|² − 2 a·b`` in float32 is off by less than ``4 d² u + 8 d u`` (u = 2⁻²⁴:
    d² u each for the norms, 2 d² u for the product, 4 d u each for the two final additions
    of values up to 4 d), and rounding the points themselves to float32 moves it by less
    than ``8 d u``. The difference of two such values is so off by less than
    ``8 d² u + 32 d u = (4 d² + 16 d) ε``; the margin is twice that. Only queries that are
    clearly far skip the exact float64 prediction, and the result is unchanged.

    The training designs are counted newest first, in chunks of ``CHUNK`` doubling from
    the second on (the first with the failed designs, for the nearest of them), each for
    the queries the previous ones left undecided: one matrix product and a compiled pass
    per chunk (:func:`solver._inner_kernels.count_closer`). Most queries are decided
    within the first few hundred designs, and few go to the exact prediction."""

    CHUNK = 250

    def __init__(self, z: np.ndarray, share: np.ndarray):
        self.full = InverseDistanceKNN(z, share[:, None])
        failed = z[share > 0.0]
        self.n_failed = len(failed)
        self.points = np.vstack([failed, z[::-1]]).astype(np.float32)  # (n_failed + n, d): failed, then newest first
        self.norms = np.einsum("ij,ij->i", self.points, self.points)
        d = z.shape[1]
        self.margin = np.float32((8.0 * d * d + 32.0 * d) * float(np.finfo(np.float32).eps))

    def predict(self, q: np.ndarray) -> np.ndarray:
        """(n, 1) predicted shares at q (n, d)."""
        out = np.zeros((len(q), 1))
        if self.n_failed == 0:
            return out
        k = self.full.k
        q32 = q.astype(np.float32)
        q_norms = np.einsum("ij,ij->i", q32, q32)
        nearest = np.empty(len(q), dtype=np.float32)
        closer = np.zeros(len(q), dtype=np.int64)
        undecided = np.arange(len(q))
        lo, size = 0, self.CHUNK
        while len(undecided) and lo < len(self.points):
            hi = (self.n_failed if lo == 0 else lo) + size
            step = max(1, InverseDistanceKNN.CHUNK_ELEMENTS // (hi - lo))
            for start in range(0, len(undecided), step):  # blocks bound the memory, not a per-design loop
                rows = undecided[start : start + step]
                more, nearest[rows] = kernels.count_closer(
                    self.points[lo:hi] @ q32[rows].T,
                    q_norms[rows],
                    self.norms[lo:hi],
                    self.n_failed if lo == 0 else 0,
                    nearest[rows],
                    self.margin,
                )
                closer[rows] += more
            undecided = undecided[closer[undecided] < k]
            lo, size = hi, 2 * size
        if len(undecided):  # the undecided go exact
            out[undecided] = self.full.predict(q[undecided])
        return out


class RobustSurrogate:
    """Quadratic surfaces of F and of G but its last column; k-NN for the failed share."""

    def __init__(
        self, xl: np.ndarray, xu: np.ndarray, X: np.ndarray, F: np.ndarray, G: np.ndarray, ridge: float = RIDGE
    ):
        self.xl, self.span = xl, np.where(xu > xl, xu - xl, 1.0)
        z = self.scaled(X)
        finite = np.all(np.abs(F) < 1e29, axis=1) & np.all(np.abs(G) < 1e29, axis=1)
        clean = finite & (G[:, -1] <= 0.0)
        if clean.sum() < 2:  # every design failed somewhere: fit the statistics of the valid samples
            clean = finite if finite.sum() >= 2 else np.ones(len(X), dtype=bool)
        self.n_obj = F.shape[1]
        self.surface = QuadraticSurface(z[clean], np.hstack([F[clean], G[clean, :-1]]), ridge)
        self.failed = FailedShareKNN(z, G[:, -1])

    def scaled(self, X: np.ndarray) -> np.ndarray:
        return 2.0 * (X - self.xl) / self.span - 1.0

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) predicted at X (n, n_var): the surfaces in this thread while the k-NN of
        the failed share runs in another (the run's other core is idle during the inner
        search, and over a run the two cost about the same)."""
        z = self.scaled(X)
        failed = _side_thread().submit(self.failed.predict, z)
        Y = self.surface.predict(z)
        return Y[:, : self.n_obj], np.hstack([Y[:, self.n_obj :], failed.result()])


@functools.cache
def _side_thread() -> ThreadPoolExecutor:
    """One thread beside the inner search's, for the work that can run beside it."""
    return ThreadPoolExecutor(1, thread_name_prefix="mountopt-surrogate")


# A forked child has the executor but not its thread: it makes its own
os.register_at_fork(after_in_child=_side_thread.cache_clear)


def _pareto_rank_and_crowding(F: np.ndarray, needed: int) -> tuple[np.ndarray, np.ndarray]:
    """(rank, crowding) (n,) of the rows of F (n, m): Pareto ranks as ``moocore.pareto_rank``
    and, within each front, pymoo's ``calc_crowding_distance`` (∞ for fronts of one or two),
    bit for bit; ranked only up to the first front that brings the count to ``needed``, the
    rows after it sharing the next rank with crowding 0."""
    F = np.ascontiguousarray(F, dtype=float)
    order = np.argsort(F.T, axis=1)  # (m, n), shared by both kernels
    rank = kernels.pareto_fronts(F, order, needed)
    n_fronts = rank.max() + 1
    ranked = rank >= 0
    # summed along the rows of a C-ordered (n, m) array, as pymoo sums: the same additions
    crowd = kernels.crowding_terms(F, order, rank, n_fronts).sum(axis=1) / F.shape[1]
    small = (np.bincount(rank[ranked], minlength=n_fronts) <= 2)[rank[ranked]]
    crowd[np.flatnonzero(ranked)[small]] = np.inf
    crowd[~ranked] = 0.0
    rank[~ranked] = n_fronts
    return rank, crowd


def _rank_and_crowding(F: np.ndarray, cv: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(rank, crowding) of each design, feasibility first: the infeasible rank after every
    feasible front, ordered by constraint violation (Deb's rules, as pymoo's NSGA-II). Only
    the fronts that fill n survivors are ranked: later feasible designs share the next rank
    (crowding 0), which changes no choice of the n best."""
    rank = np.empty(len(F), dtype=float)
    crowd = np.zeros(len(F))
    feasible = cv <= 0.0
    if feasible.any():
        rank[feasible], crowd[feasible] = _pareto_rank_and_crowding(F[feasible], n)
    top = rank[feasible].max() + 1 if feasible.any() else 0.0
    rank[~feasible] = top + np.argsort(np.argsort(cv[~feasible]))
    return rank, crowd


def _sbx(P: np.ndarray, xl: np.ndarray, xu: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """pymoo's ``cross_sbx`` of the parent pairs P (2, n, d) (η ``SBX_ETA``, each variable
    with ``SBX_PROB_VAR``, exchange probability 0.5): children (2, n, d), bit for bit and
    drawing the same random numbers in the same order."""
    cross, beta = kernels.sbx_betas(rng.random(P.shape[1:]), P, xl, xu, SBX_PROB_VAR, 1.0e-14)
    rand = rng.random(beta.shape[1])
    # numpy's power with array exponents, as pymoo calls it (solver/_inner_kernels.py)
    alpha = 2.0 - np.power(beta, np.full(beta.shape, -(SBX_ETA + 1.0)))
    spread = rand * alpha
    exponent = np.full(beta.shape, 1.0 / (SBX_ETA + 1.0))
    spread_in, spread_out = np.power(spread, exponent), np.power(1.0 / (2.0 - spread), exponent)
    return kernels.sbx_children(P, xl, xu, cross, rand, alpha, spread_in, spread_out, rng.random(len(rand)), 0.5)


def _pm(X: np.ndarray, xl: np.ndarray, xu: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """pymoo's ``mut_pm`` of X (n, d) (η ``PM_ETA``, each variable with 1/d, not at least
    once): the mutated (n, d), bit for bit and drawing the same random numbers in the same
    order."""
    mutate, base = kernels.pm_bases(rng.random(X.shape), X, xl, xu, 1.0 / X.shape[1])
    rand = rng.random(base.shape[1])
    with np.errstate(invalid="ignore"):  # as pymoo
        power = np.power(base, np.full(base.shape, PM_ETA + 1.0))
        val = np.stack([2.0 * rand + (1.0 - 2.0 * rand) * power[0], 2.0 * (1.0 - rand) + 2.0 * (rand - 0.5) * power[1]])
        root = np.power(val, np.full(val.shape, 1.0 / (PM_ETA + 1.0)))
    return kernels.pm_apply(X, xl, xu, mutate, rand, root)


def _survivors(F: np.ndarray, cv: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the n best by rank, then crowding (ties broken by index), and their
    rank and crowding."""
    rank, crowd = _rank_and_crowding(F, cv, n)
    order = np.lexsort((-crowd, rank))[:n]
    return order, rank[order], crowd[order]


def surrogate_search(
    model: "RobustSurrogate",
    X0: np.ndarray,
    xl: np.ndarray,
    xu: np.ndarray,
    generations: int,
    rng: np.random.Generator,
    size: int,
) -> np.ndarray:
    """NSGA-II of population ``size`` on the surrogate, started from X0 (n, n_var): its
    final population (size, n_var).

    Array operations and compiled loops only (binary tournament on rank and crowding, SBX,
    polynomial mutation, exact duplicates dropped, rank-and-crowding survival), so one inner
    generation costs a few milliseconds, not pymoo's per-individual bookkeeping."""
    n, n_var = size, X0.shape[1]
    X = distinct_rows(X0)  # the merge below relies on it
    F, G = model.predict(X)
    cv = np.maximum(G, 0.0).sum(axis=1)
    order, rank, crowd = _survivors(F, cv, n)
    X, F, cv = X[order], F[order], cv[order]
    n_mating = (n + 1) // 2
    for _ in range(generations):
        stopping.check()  # a cancel need not wait for hundreds of inner generations
        a, b = rng.integers(len(X), size=(2, 2 * n_mating))
        a_wins = (rank[a] < rank[b]) | ((rank[a] == rank[b]) & (crowd[a] >= crowd[b]))
        parents = np.where(a_wins, a, b).reshape(2, n_mating)
        children = _sbx(X[parents], xl, xu, rng)
        unmated = rng.random(n_mating) >= SBX_PROB
        children[:, unmated] = X[parents][:, unmated]
        children = _pm(children.reshape(-1, n_var)[:n], xl, xu, rng)
        merged = distinct_rows(np.vstack([X, children]))  # X itself first, then the new children
        F_children, G_children = model.predict(merged[len(X) :])
        F_all = np.vstack([F, F_children])
        cv_all = np.concatenate([cv, np.maximum(G_children, 0.0).sum(axis=1)])
        order, rank, crowd = _survivors(F_all, cv_all, n)
        X, F, cv = merged[order], F_all[order], cv_all[order]
    return X


def compile_inner_kernels(seed: int = 0) -> None:
    """Run a small inner search once, on surfaces of random designs some of which failed, so
    that numba compiles every kernel of :mod:`solver._inner_kernels` with the argument types
    a study passes and caches them (``python3 tasks.py`` calls this after an install).
    Without it the first surrogate search on a new install spends several seconds
    compiling."""
    rng = np.random.default_rng(seed)
    n, n_var = 60, 4
    xl, xu = np.zeros(n_var), np.ones(n_var)
    X = rng.random((n, n_var))
    F = np.column_stack([X.sum(axis=1), (1.0 - X).sum(axis=1)])
    G = np.column_stack([X[:, 0] - 0.9, np.where(X[:, 1] > 0.8, 0.05, 0.0)])  # a failed share on some
    model = RobustSurrogate(xl, xu, X, F, G)
    surrogate_search(model, X[:20], xl, xu, 2, rng, 20)


class SurrogateNSGA2(RemembersEvaluations, NSGA2):
    """NSGA-II whose offspring come from an inner NSGA-II run on :class:`RobustSurrogate`, of
    ``population_factor`` × the population; with ``nominal_screen``, its new designs are
    ranked for evaluation with their MEAN constraints at the nominal parameters."""

    population_factor = INNER_POPULATION_FACTOR  # a checkpoint pickled before the attribute
    ridge = 1e-4  # the same
    nominal_screen = False  # the same

    def __init__(
        self,
        inner_generations: int,
        population_factor: int = INNER_POPULATION_FACTOR,
        ridge: float | None = None,
        nominal_screen: bool = False,
        **kwargs,
    ):
        super().__init__(**kwargs)
        self.inner_generations = int(inner_generations)
        self.population_factor = int(population_factor)
        # RIDGE read now, not bound at import: bench/paper_study.py sets it for a variant
        self.ridge = float(RIDGE if ridge is None else ridge)
        self.nominal_screen = bool(nominal_screen)

    def archive_size(self) -> int:
        return MAX_TRAINING_DESIGNS

    def _infill(self):
        X_seen, F_seen, G_seen = self.evaluated
        model = RobustSurrogate(self.problem.xl, self.problem.xu, X_seen, F_seen, G_seen, self.ridge)
        X = surrogate_search(
            model,
            self.pop.get("X"),
            self.problem.xl,
            self.problem.xu,
            self.inner_generations,
            self.random_state,
            self.population_factor * self.pop_size,
        )
        # new designs only: not in the archive, nor in the population (an elite may outlive the archive)
        seen = np.vstack([X_seen, self.pop.get("X")])
        X = X[~rows_in(X, seen)]
        if len(X) > self.n_offsprings:
            F, G = model.predict(X)
            if self.nominal_screen:
                G = with_nominal_means(self.problem.evaluator, X, G)
            chosen = RankAndCrowding().do(
                self.problem, Population.new(X=X, F=F, G=G), n_survive=self.n_offsprings, random_state=self.random_state
            )
            X = chosen.get("X")
        if len(X) < self.n_offsprings:  # the surfaces' optimum is already evaluated: mate the rest
            mated = self.mating.do(
                self.problem, self.pop, self.n_offsprings - len(X), algorithm=self, random_state=self.random_state
            ).get("X")
            mated = mated[~rows_in(mated, np.vstack([seen, X]))] if len(mated) else mated
            X = np.vstack([X, mated]) if len(mated) else X
        if len(X) == 0:  # nothing new left to evaluate: the search is over
            self.termination.force_termination = True
            return None
        return Population.new(X=X)
