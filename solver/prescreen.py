"""NSGA-II with surrogate pre-screening of the offspring (``algorithm.prescreen``).

Each generation, mating makes ``prescreen`` times the usual number of offspring; a
nearest-neighbour surrogate of the designs evaluated so far predicts their objectives and
constraints, and NSGA-II's own rank-and-crowding survival on those predictions picks the
usual number, which are then evaluated for real. The evaluation budget is unchanged; the
surrogate only decides which offspring are worth it.

Notes
-----
The surrogate is inverse-distance-weighted k-nearest-neighbour regression (k =
``NEIGHBOURS``) in the design space scaled to the variable bounds,
``ŷ(x) = Σ wᵢ yᵢ / Σ wᵢ`` with ``wᵢ = 1/(dᵢ + ε)`` over the k nearest evaluated designs. It
needs no fitting, is exact at evaluated designs and cannot extrapolate beyond the data,
which keeps the pre-screening conservative in 30 dimensions with a few thousand points.
The archive keeps the ``ARCHIVE_GENERATIONS`` × population most recent evaluations (the
checkpoint carries it). Measured effect on the paper's study: docs/benchmarks.md, "Why the
search is built as it is".
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2, RankAndCrowding
from pymoo.core.duplicate import DuplicateElimination
from pymoo.core.population import Population

NEIGHBOURS = 10
ARCHIVE_GENERATIONS = 10
MAX_ARCHIVE = 20_000  # rows, whatever the population (the archive is in every checkpoint)


def squared_distances(a: np.ndarray, b: np.ndarray, b_norms: np.ndarray | None = None) -> np.ndarray:
    """(len(a), len(b)) squared Euclidean distances ``|a|² + |b|² − 2 a·b`` by one matrix
    product; ``b_norms`` (len(b),), b's squared norms if already known."""
    if b_norms is None:
        b_norms = np.einsum("ij,ij->i", b, b)
    d2 = np.einsum("ij,ij->i", a, a)[:, None] + b_norms[None, :]
    d2 -= 2.0 * a @ b.T  # in place: one (len(a), len(b)) temporary fewer
    return d2


def _row_keys(X: np.ndarray) -> np.ndarray:
    """(n,) uint64 keys of the rows of a C-contiguous float64 X (n, d): equal rows, equal keys."""
    bits = X.view(np.uint64)
    weights = (np.arange(1, X.shape[1] + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)) | np.uint64(1)
    return ((bits ^ (bits >> np.uint64(29))) * weights).sum(axis=1, dtype=np.uint64)  # modulo 2⁶⁴


def _row_groups(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse): for each group of equal rows of X (n, d) the index of its first
    occurrence, and for each row its group, as ``np.unique(X, axis=0, return_index=True,
    return_inverse=True)`` gives them (0.0 and −0.0 equal).

    The rows are grouped by a 64-bit key of their bit patterns (a sort of n integers, about
    six times faster than numpy's sort of rows); every row is then compared with its group's
    first row, and if any key is shared by different rows (odds of about n²/2⁶⁴) numpy's
    exact sort of rows decides instead."""
    canonical = np.ascontiguousarray(X, dtype=np.float64) + 0.0  # −0.0 + 0.0 = +0.0
    _, first, inverse = np.unique(_row_keys(canonical), return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if not np.array_equal(canonical, canonical[first[inverse]]):
        _, first, inverse = np.unique(canonical, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.ravel()
    return first, inverse


def distinct_rows(X: np.ndarray) -> np.ndarray:
    """X without repeated rows, first occurrences in their order."""
    first, _ = _row_groups(X)
    return X[np.sort(first)]


class InverseDistanceKNN:
    """Inverse-distance-weighted mean of the k nearest training rows.

    Brute force in chunks of query rows: in 30 dimensions a k-d tree visits most of its
    leaves anyway, and one matrix product per chunk is several times faster."""

    CHUNK_ELEMENTS = 4_000_000  # query rows × training rows per distance block

    def __init__(self, X_train: np.ndarray, Y_train: np.ndarray, k: int = NEIGHBOURS):
        self.X, self.Y, self.k = X_train, Y_train, min(k, X_train.shape[0])
        self.norms = np.einsum("ij,ij->i", X_train, X_train)  # once, not per query chunk

    def predict(self, X: np.ndarray) -> np.ndarray:
        """(n, d_out) predictions at X (n, d)."""
        out = np.empty((X.shape[0], self.Y.shape[1]))
        step = max(1, self.CHUNK_ELEMENTS // max(self.X.shape[0], self.k * self.X.shape[1]))
        for lo in range(0, X.shape[0], step):  # chunks bound the memory, not a per-design loop
            q = X[lo : lo + step]
            d2 = squared_distances(q, self.X, self.norms)
            idx = (
                np.argpartition(d2, self.k - 1, axis=1)[:, : self.k]
                if self.k < self.X.shape[0]
                else np.broadcast_to(np.arange(self.k), (len(q), self.k))
            )
            dist = np.linalg.norm(q[:, None, :] - self.X[idx], axis=2)  # exact, for the k only
            w = 1.0 / (dist + 1e-12)
            w /= w.sum(axis=1, keepdims=True)
            out[lo : lo + step] = np.einsum("nk,nko->no", w, self.Y[idx])
        return out


def knn_predict(X_train: np.ndarray, Y_train: np.ndarray, X: np.ndarray, k: int = NEIGHBOURS) -> np.ndarray:
    """Inverse-distance-weighted mean of the k nearest training rows: (n, d_out)."""
    return InverseDistanceKNN(X_train, Y_train, k).predict(X)


def rows_in(X: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Boolean (len(X),): rows of X equal to a row of ``seen`` (exact)."""
    _, inverse = _row_groups(np.vstack([seen, X]))
    return np.isin(inverse[len(seen) :], inverse[: len(seen)])


class ExactDuplicateElimination(DuplicateElimination):
    """Drops designs whose X equals an earlier one or one of ``other``, by sorting row keys
    (:func:`_row_groups`), not by pymoo's all-pairs distances, which at a
    ``prescreen``-fold number of candidates cost more than the physics."""

    def _do(self, pop, other, is_duplicate):  # noqa: ANN001
        X = np.asarray(pop.get("X"), dtype=float)
        if other is None:
            first, _ = _row_groups(X)
            repeated = np.ones(len(X), dtype=bool)
            repeated[first] = False
            return is_duplicate | repeated
        return is_duplicate | rows_in(X, np.asarray(other.get("X"), dtype=float))


class RemembersEvaluations:
    """Mixin for a pymoo algorithm: keeps the X, F, G of the most recent evaluated designs
    in ``self.evaluated`` (in the checkpoint), at most ``archive_size()`` rows."""

    evaluated: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # X, F, G

    def archive_size(self) -> int:
        raise NotImplementedError

    def _remember(self, evaluated: Population) -> None:
        X, F, G = evaluated.get("X"), evaluated.get("F"), evaluated.get("G")
        if self.evaluated is not None:
            X, F, G = (np.vstack([a, b]) for a, b in zip(self.evaluated, (X, F, G)))
        keep = self.archive_size()
        self.evaluated = (X[-keep:], F[-keep:], G[-keep:])

    def _initialize_advance(self, infills=None, **kwargs):  # noqa: ANN001
        self._remember(infills)
        super()._initialize_advance(infills=infills, **kwargs)

    def _advance(self, infills=None, **kwargs):  # noqa: ANN001
        if infills is not None:
            self._remember(infills)
        super()._advance(infills=infills, **kwargs)


class PrescreenedNSGA2(RemembersEvaluations, NSGA2):
    """NSGA-II whose offspring are pre-screened ``factor``-fold by :func:`knn_predict`."""

    def __init__(self, factor: int, **kwargs):
        kwargs["eliminate_duplicates"] = ExactDuplicateElimination()
        super().__init__(**kwargs)
        self.factor = int(factor)

    def archive_size(self) -> int:
        return min(ARCHIVE_GENERATIONS * self.pop_size, MAX_ARCHIVE)

    def _scaled(self, X: np.ndarray) -> np.ndarray:
        xl, xu = self.problem.xl, self.problem.xu
        return (X - xl) / np.where(xu > xl, xu - xl, 1.0)

    def _infill(self):
        candidates = self.mating.do(
            self.problem, self.pop, self.n_offsprings * self.factor, algorithm=self, random_state=self.random_state
        )
        if len(candidates) == 0:  # duplicate elimination left nothing new: the search is over
            self.termination.force_termination = True
            return None
        if len(candidates) <= self.n_offsprings or self.evaluated is None:
            return candidates
        X = candidates.get("X")
        X_seen, F_seen, G_seen = self.evaluated
        predicted = knn_predict(self._scaled(X_seen), np.hstack([F_seen, G_seen]), self._scaled(X))
        n_obj = F_seen.shape[1]
        guess = Population.new(X=X, F=predicted[:, :n_obj], G=predicted[:, n_obj:])
        chosen = RankAndCrowding().do(self.problem, guess, n_survive=self.n_offsprings, random_state=self.random_state)
        return Population.new(X=chosen.get("X"))  # without the predictions: evaluated for real
