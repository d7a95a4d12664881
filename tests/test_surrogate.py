"""NSGA-II assisted by quadratic surrogates (solver/surrogate.py, ``algorithm.surrogate_generations``).

References: least squares recovers a polynomial that lies in the model's span exactly (a
quadratic written out here); NSGA-II's rank-and-crowding survival (Deb et al. 2002, "A fast
and elitist multiobjective genetic algorithm: NSGA-II", IEEE TEVC 6(2)) as implemented by
pymoo, used as the independent reference for the array version; the Pareto front of ZDT1,
f₂ = 1 − √f₁ (Zitzler, Deb and Thiele 2000, "Comparison of multiobjective evolutionary
algorithms: empirical results", Evolutionary Computation 8(2)); reproducibility and resume
as for plain NSGA-II (tests/test_solver.py).
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from moocore import pareto_rank
from pymoo.algorithms.moo.nsga2 import NSGA2, RankAndCrowding
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import cross_sbx
from pymoo.operators.mutation.pm import mut_pm
from pymoo.operators.sampling.lhs import LHS
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from solver.runner import make_algorithm, run_study
from solver.study import StudyFileError, load_study
from solver.prescreen import knn_predict
from solver.surrogate import (
    PM_ETA,
    SBX_ETA,
    SBX_PROB_VAR,
    FailedShareKNN,
    QuadraticSurface,
    RobustSurrogate,
    SurrogateNSGA2,
    _pareto_rank_and_crowding,
    _pm,
    _sbx,
    _survivors,
)

from .study_helpers import (
    assert_reproducible_and_resumable,
    assert_same_start_other_offspring,
    run_with_checkpoints,
    small_study,
)


def test_quadratic_surface_recovers_a_quadratic():
    rng = np.random.default_rng(0)
    z = rng.uniform(-1, 1, size=(60, 3))
    # y = 1 + 2 z0 − z1 + 3 z0 z1 + 0.5 z2²; a second output linear in z2
    Y = np.stack([1 + 2 * z[:, 0] - z[:, 1] + 3 * z[:, 0] * z[:, 1] + 0.5 * z[:, 2] ** 2, 4 - z[:, 2]], axis=1)
    surface = QuadraticSurface(z, Y, ridge=1e-12)
    at = np.array([[0.3, -0.7, 0.9], [-1.0, 1.0, 0.0]])
    expected = [[1 + 0.6 + 0.7 - 0.63 + 0.405, 4 - 0.9], [1 - 2 - 1 - 3 + 0.0, 4.0]]
    np.testing.assert_allclose(surface.predict(at), expected, atol=1e-8)


def test_quadratic_surface_is_defined_below_the_feature_count():
    # 30 variables have 495 features; generation 0 of a small study has far fewer designs
    rng = np.random.default_rng(1)
    z = rng.uniform(-1, 1, size=(40, 30))
    Y = z[:, :1] ** 2 + z[:, 1:2]
    prediction = QuadraticSurface(z, Y).predict(z)
    assert np.all(np.isfinite(prediction))
    assert np.corrcoef(prediction[:, 0], Y[:, 0])[0, 1] > 0.99


def test_fit_falls_back_to_valid_sample_statistics_when_every_design_failed_somewhere():
    # every design lost some samples (share 0.2): the statistics of its valid samples are fitted
    rng = np.random.default_rng(5)
    X = rng.uniform(0.0, 10.0, size=(80, 2))
    F = np.stack([(X[:, 0] - 3.0) ** 2 + X[:, 1], X[:, 0] * X[:, 1]], axis=1)
    G = np.full((80, 1), 0.2)
    F[:3] = 1e30  # three designs with no valid sample at all
    model = RobustSurrogate(np.zeros(2), np.full(2, 10.0), X, F, G)
    at = np.array([[3.0, 1.0], [8.0, 5.0]])
    F_pred, G_pred = model.predict(at)
    np.testing.assert_allclose(F_pred, [[1.0, 3.0], [30.0, 40.0]], rtol=0.02, atol=0.05)
    np.testing.assert_allclose(G_pred, 0.2)


def test_a_forked_child_predicts_on_a_side_thread_of_its_own():
    # predict hands the failed share to a side thread; a child forked after the parent made
    # that thread has only a copy of the executor, which would wait forever for it
    rng = np.random.default_rng(6)
    X = rng.uniform(0.0, 10.0, size=(60, 2))
    F = np.stack([X[:, 0] + X[:, 1], X[:, 0] * X[:, 1]], axis=1)
    G = np.where(rng.uniform(size=(60, 1)) < 0.2, 0.5, 0.0)
    model = RobustSurrogate(np.zeros(2), np.full(2, 10.0), X, F, G)
    expected = model.predict(X[:5])
    pid = os.fork()
    if pid == 0:  # the child: killed by the alarm if it hangs
        signal.alarm(20)
        got = model.predict(X[:5])
        os._exit(0 if all(np.array_equal(a, b) for a, b in zip(got, expected)) else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


def test_failed_share_knn_is_exactly_the_full_knn():
    # the pruned k-NN must give the full inverse-distance k-NN's values, zero or not
    rng = np.random.default_rng(4)
    z = rng.uniform(-1, 1, size=(3000, 30))
    share = np.where(rng.uniform(size=3000) < 0.01, rng.choice([0.05, 0.5, 1.0], size=3000), 0.0)
    queries = np.vstack(
        [rng.uniform(-1, 1, size=(500, 30)), z[share > 0] + rng.normal(scale=0.05, size=(int((share > 0).sum()), 30))]
    )
    predicted = FailedShareKNN(z, share).predict(queries)
    np.testing.assert_array_equal(predicted, knn_predict(z, share[:, None], queries))
    assert (predicted > 0).sum() >= (share > 0).sum()  # the queries beside failed designs see them


def test_failed_share_pruning_in_float32_keeps_near_ties_exact():
    # Near-tie: the failed design (the oldest, in the last chunk counted) is the 10th nearest
    # of the query by 1e-8 in squared distance, far below float32 resolution. Without the
    # rounding margin several of these 50 cases (8-14, depending on the BLAS) were wrongly
    # pruned to 0 (checked by setting it to 0).
    d = 30
    for seed in range(50):
        rng = np.random.default_rng(seed)
        q = rng.uniform(-0.1, 0.1, size=d)

        def at(r2):
            u = rng.normal(size=d)
            return q + np.sqrt(r2) * u / np.linalg.norm(u)

        filler = [at(4.0) for _ in range(990)]
        z = np.array([at(2.0)] + filler + [at(1.0) for _ in range(9)] + [at(2.0 + 1e-8)])
        share = np.zeros(len(z))
        share[0] = 0.5
        expected = knn_predict(z, share[:, None], q[None, :])
        assert expected[0, 0] > 0.0
        np.testing.assert_array_equal(FailedShareKNN(z, share).predict(q[None, :]), expected)


@pytest.mark.parametrize("n_feasible_share, n_survive", [(0.8, 30), (0.3, 40)])
def test_survival_matches_pymoo_rank_and_crowding(n_feasible_share, n_survive):
    # the second case keeps infeasible designs too (24 feasible of 80, 40 survive)
    rng = np.random.default_rng(2)
    F = rng.uniform(size=(80, 3))
    G = np.where(rng.uniform(size=(80, 1)) < 1 - n_feasible_share, rng.uniform(0.1, 1.0, size=(80, 1)), -1.0)
    cv = np.maximum(G, 0.0).sum(axis=1)
    pop = Population.new(X=np.arange(80)[:, None].astype(float), F=F, G=G)
    reference = RankAndCrowding().do(
        Problem(n_var=1, n_obj=3, n_ieq_constr=1), pop, n_survive=n_survive, random_state=np.random.default_rng(0)
    )
    chosen, rank, crowding = _survivors(F, cv, n_survive)
    feasible = cv[chosen] <= 0
    reference_feasible = reference.get("CV")[:, 0] <= 0
    # equal (rank, crowding) pairs of the feasible survivors: which of several infinitely
    # crowded extremes of the cut front survives is a random tie-break in pymoo; the
    # infeasible survivors are the least violating, in both
    np.testing.assert_array_equal(
        np.sort(rank[feasible]), np.sort(reference.get("rank")[reference_feasible].astype(float))
    )
    np.testing.assert_allclose(
        np.sort(crowding[feasible]), np.sort(reference.get("crowding")[reference_feasible].astype(float))
    )
    np.testing.assert_array_equal(np.sort(cv[chosen][~feasible]), np.sort(reference.get("CV")[~reference_feasible, 0]))
    assert len(set(chosen) & set(reference.get("X")[:, 0].astype(int))) >= n_survive - 2


def _reference_ranks(F: np.ndarray) -> np.ndarray:
    """Pareto ranks by their definition: the non-dominated rows peeled off, front by front."""
    rank = np.full(len(F), -1)
    r = 0
    while (rank < 0).any():
        rest = np.flatnonzero(rank < 0)
        R = F[rest]  # row i is dominated if some row j is no larger everywhere and smaller somewhere
        dominated = ((R[None] <= R[:, None]).all(axis=2) & (R[None] < R[:, None]).any(axis=2)).any(axis=1)
        rank[rest[~dominated]] = r
        r += 1
    return rank


@pytest.mark.parametrize("seed", range(6))
def test_pareto_ranks_and_crowding_are_moocores_and_pymoos(seed):
    # integer objectives: ties within every front and duplicate rows; fronts of one and two;
    # −0.0 beside 0.0; from seed 3 on also ±∞ (moocore 0.3.2 crashes on some of those with
    # three objectives, so the reference there is the definition alone)
    rng = np.random.default_rng(seed)
    for n in (1, 2, 3, 5, 40, 300):
        for m in (2, 3, 6):
            F = rng.integers(0, 4, size=(n, m)).astype(float)
            if seed % 2:
                F += np.where(rng.uniform(size=(n, m)) < 0.5, rng.uniform(size=(n, m)), 0.0)
            F[rng.uniform(size=(n, m)) < 0.1] *= -1.0
            if seed >= 3:
                F[rng.uniform(size=(n, m)) < 0.05] = np.inf
                F[rng.uniform(size=(n, m)) < 0.05] = -np.inf
            expected = _reference_ranks(F)
            if np.isfinite(F).all():
                np.testing.assert_array_equal(expected, pareto_rank(F))
            rank, crowding = _pareto_rank_and_crowding(F, len(F))
            np.testing.assert_array_equal(rank, expected)
            for r in np.unique(expected):
                front = np.flatnonzero(expected == r)
                with np.errstate(invalid="ignore"):  # pymoo's ∞ − ∞
                    reference = calc_crowding_distance(F[front]) if len(front) > 2 else np.full(len(front), np.inf)
                np.testing.assert_array_equal(crowding[front], reference)


def test_ranking_stops_after_the_front_that_fills_the_survivors():
    rng = np.random.default_rng(7)
    F = rng.uniform(size=(400, 3))
    full_rank, full_crowding = _pareto_rank_and_crowding(F, len(F))
    counts = np.cumsum(np.bincount(full_rank))
    for needed in (1, 10, 100, 399, 400):
        last = np.searchsorted(counts, needed)  # the first front that brings the count to needed
        rank, crowding = _pareto_rank_and_crowding(F, needed)
        ranked = full_rank <= last
        np.testing.assert_array_equal(rank[ranked], full_rank[ranked])
        np.testing.assert_array_equal(crowding[ranked], full_crowding[ranked])
        assert (rank[~ranked] == last + 1).all() and (crowding[~ranked] == 0.0).all()


@pytest.mark.parametrize("seed, n, d", [(0, 40, 5), (1, 200, 30), (2, 7, 2)])
def test_sbx_and_polynomial_mutation_are_pymoos_bit_for_bit(seed, n, d):
    # same children and same random stream as pymoo's functions, also for parents that are
    # equal or on the bounds and for a variable whose bounds coincide
    rng = np.random.default_rng(seed)
    xl = rng.uniform(-2.0, 0.0, size=d)
    xu = xl + rng.uniform(0.5, 3.0, size=d)
    xu[d // 2] = xl[d // 2]
    P = rng.uniform(xl, xu, size=(2, n, d))
    P[1, :3] = P[0, :3]
    P[0, 3:6] = xl
    P[1, 4:7] = xu
    state = rng.bit_generator.state
    ones = np.ones((n, 1))
    expected = cross_sbx(P, xl, xu, SBX_ETA * ones, SBX_PROB_VAR * ones, 0.5 * ones, random_state=rng)
    end = rng.bit_generator.state
    rng.bit_generator.state = state
    np.testing.assert_array_equal(_sbx(P, xl, xu, rng), expected)
    assert rng.bit_generator.state == end
    X = np.vstack([expected.reshape(-1, d), xl, xu])
    state = rng.bit_generator.state
    expected = mut_pm(
        X, xl, xu, np.full(len(X), PM_ETA), np.full(len(X), 1.0 / d), at_least_once=False, random_state=rng
    )
    end = rng.bit_generator.state
    rng.bit_generator.state = state
    np.testing.assert_array_equal(_pm(X, xl, xu, rng), expected)
    assert rng.bit_generator.state == end


class _ZDT1WithFailureShare(Problem):
    """ZDT1 with the robust problem's last constraint column (the failed-sample share, 0)."""

    def __init__(self):
        self.zdt = get_problem("zdt1", n_var=10)
        super().__init__(n_var=10, n_obj=2, n_ieq_constr=1, xl=self.zdt.xl, xu=self.zdt.xu)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = self.zdt.evaluate(X, return_values_of=["F"])
        out["G"] = np.zeros((len(X), 1))


def _distance_to_zdt1_front(F: np.ndarray) -> float:
    """Mean distance of each design to the true front f₂ = 1 − √f₁, f₁ ∈ [0, 1]."""
    f1 = np.linspace(0.0, 1.0, 2001)
    front = np.stack([f1, 1.0 - np.sqrt(f1)], axis=1)
    return float(np.mean(np.min(np.linalg.norm(F[:, None, :] - front[None], axis=2), axis=1)))


def test_surrogate_search_converges_faster_than_plain_nsga2_on_zdt1():
    distances = {}
    for label, algorithm in (
        ("plain", NSGA2(pop_size=20, sampling=LHS())),
        ("surrogate", SurrogateNSGA2(20, pop_size=20, sampling=LHS())),
    ):
        result = minimize(_ZDT1WithFailureShare(), algorithm, ("n_gen", 8), seed=3, verbose=False)
        assert result.algorithm.evaluator.n_eval == 160  # the same budget of real evaluations
        distances[label] = _distance_to_zdt1_front(result.pop.get("F"))
    # the random start lies about 3 away from the front (g(x) ≈ 1 + 9·0.5); seeds 3–5 measured 0.018–0.023 against 1.40–1.48
    assert distances["surrogate"] < 0.1 * distances["plain"], distances  # measured: 0.02 against 1.4


def test_the_search_fits_with_its_own_ridge_and_a_checkpoint_keeps_the_old_one(monkeypatch):
    import pickle

    import solver.surrogate as surrogate

    fitted_with = []
    real = surrogate.RobustSurrogate

    def recording(*args):
        model = real(*args)
        fitted_with.append(args[-1])
        return model

    monkeypatch.setattr(surrogate, "RobustSurrogate", recording)
    search = SurrogateNSGA2(2, pop_size=10, sampling=LHS(), ridge=0.3)
    algorithm = minimize(_ZDT1WithFailureShare(), search, ("n_gen", 3), seed=1, verbose=False).algorithm
    assert fitted_with == [0.3, 0.3]  # one fit per generation after the first
    # the surfaces are fitted with it: the same as a QuadraticSurface of that ridge
    X, F, G = algorithm.evaluated
    z = 2.0 * X - 1.0  # bounds [0, 1]
    clean = G[:, -1] <= 0.0
    direct = QuadraticSurface(z[clean], np.hstack([F[clean], G[clean, :-1]]), 0.3).predict(z)
    np.testing.assert_allclose(real(np.zeros(10), np.ones(10), X, F, G, 0.3).predict(X)[0], direct[:, :2])
    assert (
        SurrogateNSGA2(2, pop_size=10).ridge == surrogate.RIDGE == 1e-4
    )  # what a study stored without surrogate_ridge runs
    del algorithm.__dict__["ridge"]  # as pickled before the attribute
    assert pickle.loads(pickle.dumps(algorithm)).ridge == 1e-4


class _ShortMemory(SurrogateNSGA2):
    def archive_size(self) -> int:
        return 2 * self.pop_size  # elites outlive the archive


def test_no_design_is_evaluated_twice_even_when_elites_outlive_the_archive():
    problem = _ZDT1WithFailureShare()
    evaluated = []
    evaluate = problem._evaluate

    def recording(X, out, *args, **kwargs):
        evaluated.append(np.array(X))
        evaluate(X, out, *args, **kwargs)

    problem._evaluate = recording
    minimize(
        problem, _ShortMemory(5, pop_size=10, n_offsprings=6, sampling=LHS()), ("n_gen", 12), seed=1, verbose=False
    )
    X = np.vstack(evaluated)
    assert len(X) == 10 + 11 * 6  # n_offsprings per generation after the first
    assert len(np.unique(X, axis=0)) == len(X)


def _study(**algorithm):
    return load_study(small_study(population=16, generations=4, samples=6, surrogate_generations=5, **algorithm))


@pytest.fixture(scope="module")
def baseline():
    return run_with_checkpoints(_study())


def test_surrogate_selects_the_algorithm_and_keeps_the_budget(baseline):
    assert isinstance(make_algorithm(_study()), SurrogateNSGA2)
    result, _ = baseline
    # 16 evaluated designs per generation, as plain NSGA-II
    assert [h.n_evals for h in result.history] == [16, 32, 48, 64]
    assert result.pareto


def test_surrogate_same_seed_same_front_and_resume_identical(baseline):
    assert_reproducible_and_resumable(_study, *baseline)


def test_surrogate_changes_the_search(baseline):
    # plain NSGA-II from the same screened start (a surrogate search gets it by default)
    screen = _study().spec.algorithm.nominal_screen
    plain = run_study(load_study(small_study(population=16, generations=4, samples=6, nominal_screen=screen)))
    assert_same_start_other_offspring(plain, baseline[0])


@pytest.mark.parametrize(
    "changes, expected",
    [
        (dict(name="nsga3", surrogate_generations=5), "surrogate_generations 5 needs name 'nsga2'"),
        (dict(prescreen=4, surrogate_generations=5), "either prescreen or surrogate_generations"),
        (dict(surrogate_generations=201), "algorithm.surrogate_generations: must be <= 200 (got 201)"),
    ],
)
def test_surrogate_validation_names_the_field(changes, expected):
    with pytest.raises(StudyFileError) as exc:
        load_study(small_study(**changes))
    assert any(e.startswith("algorithm") and expected in e for e in exc.value.errors), exc.value.errors


def test_surrogate_refuses_too_many_variables(monkeypatch):
    import solver.study

    # the paper's 30 variables against a limit lowered to 29 (the shipped limit is 60)
    monkeypatch.setattr(solver.study, "MAX_SURROGATE_VARIABLES", 29)
    with pytest.raises(StudyFileError) as exc:
        load_study(small_study(surrogate_generations=5))
    (line,) = exc.value.errors
    assert line == ("algorithm.surrogate_generations: 30 design variables exceed the quadratic surrogate's limit of 29")


def test_surrogate_refuses_hostile_sizes():
    data = small_study(population=6_000, surrogate_generations=5)
    data["uncertainty"]["samples"] = 2
    data["settings"]["reevaluation_samples"] = 2
    with pytest.raises(StudyFileError) as exc:
        load_study(data)
    (line,) = exc.value.errors
    assert line.startswith("algorithm.surrogate_generations:") and "6,000" in line and "5,000" in line
