"""Designs screened at the nominal parameters (``algorithm.nominal_screen``,
solver/nominal_screen.py): the start is the least-violating of its pool, the surrogate
search ranks its offspring on their nominal MEAN constraints, how a study resolves the field,
and that a screened run resumes to the front of an uninterrupted one."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from pymoo.operators.sampling.lhs import LHS

from solver.problem import RobustMountProblem
from solver.robust import RobustEvaluator
from solver.runner import make_algorithm, run_study
from solver.nominal_screen import START_POOL, ScreenedLHS, nominal_violation, with_nominal_means
from solver.study import StudyFileError, evaluation_count, load_study
from solver.surrogate import RobustSurrogate, SurrogateNSGA2
from solver.uncertainty import SampleSet

from .study_helpers import front_rows, run_with_checkpoints, small_study, unnamed


def _problem(**algorithm) -> RobustMountProblem:
    study = load_study(small_study(**algorithm))
    return RobustMountProblem(study, RobustEvaluator(study))


def _violation_from_the_robust_statistics(evaluator: RobustEvaluator, designs: np.ndarray) -> np.ndarray:
    """The same violation by another path: two samples both at the nominal values, so that
    RobustEvaluator.evaluate forms the MEAN (the nominal value) and its g columns itself."""
    n_masses = len(evaluator.scatter.point_masses)
    twice = SampleSet(np.zeros((2, evaluator.scatter.n_unc)), np.zeros((2, n_masses, 3)), np.zeros((2, n_masses)), 0)
    G = evaluator.evaluate(designs, twice).G
    means = [i for i, (_, stat, _, _) in enumerate(evaluator.constraint_terms) if stat == 0]
    failed = (G[:, -1] > 0.0) | np.any(G >= 1e29, axis=1)  # the failed-sample share, and FAILED_OBJECTIVE
    return np.where(failed, np.inf, np.maximum(G[:, means], 0.0).sum(axis=1))


def test_the_nominal_violation_is_the_robust_evaluators_mean_constraints_at_zero_scatter():
    problem = _problem()
    rng = np.random.default_rng(7)
    designs = problem.xl + rng.random((40, problem.n_var)) * (problem.xu - problem.xl)
    np.testing.assert_allclose(
        nominal_violation(problem.evaluator, designs),
        _violation_from_the_robust_statistics(problem.evaluator, designs),
        rtol=1e-12,
        atol=0.0,
    )


def test_the_screen_solves_no_forced_response_when_its_constraints_need_none(monkeypatch):
    """The paper's MEAN constraints (bounce, deflection, rotation) need the statics and the
    modes only: the screen takes them from models.evaluate.evaluate_statics, which gives the
    same values as the full evaluation, bit for bit."""
    import solver.robust

    problem = _problem()
    rng = np.random.default_rng(11)
    designs = problem.xl + rng.random((30, problem.n_var)) * (problem.xu - problem.xl)
    expected = _violation_from_the_robust_statistics(problem.evaluator, designs)

    def no_response(*args, **kwargs):
        raise AssertionError("the screen solved the forced response")

    monkeypatch.setattr(solver.robust, "evaluate", no_response)
    np.testing.assert_array_equal(nominal_violation(problem.evaluator, designs), expected)


def test_the_start_is_the_least_violating_of_its_pool_in_the_pools_order():
    problem = _problem()
    start = ScreenedLHS(4)._do(problem, 24, random_state=np.random.default_rng(3))
    # the pool, drawn again from the same stream
    from pymoo.operators.sampling.lhs import sampling_lhs_unit

    unit = sampling_lhs_unit(96, problem.n_var, random_state=np.random.default_rng(3))
    pool = problem.xl + unit * (problem.xu - problem.xl)
    violation = _violation_from_the_robust_statistics(problem.evaluator, pool)
    chosen = np.array([np.flatnonzero(np.all(pool == x, axis=1))[0] for x in start])
    assert len(set(chosen)) == 24
    left_out = np.setdiff1d(np.arange(96), chosen)
    assert violation[chosen].max() <= violation[left_out].min()
    feasible = chosen[violation[chosen] == 0.0]
    assert list(feasible) == sorted(feasible)  # equals keep the pool's random order
    assert np.all((start >= problem.xl) & (start <= problem.xu))


def test_on_the_paper_study_the_screened_start_holds_far_more_feasible_designs():
    """The paper's study (examples/robust-study.json) at its population of 360, generation 0
    only, 20 samples: a plain Latin hypercube start held 16-35 feasible designs over seeds
    11-40 (docs/benchmarks.md, "The screened start")."""
    plain = run_study(load_study(small_study(population=360, generations=1, samples=20)))
    screened = run_study(load_study(small_study(population=360, generations=1, samples=20, nominal_screen=True)))
    assert plain.history[0].feasible < 60
    assert screened.history[0].feasible > 180


def test_a_screened_run_resumes_to_the_front_of_an_uninterrupted_one():
    sizes = dict(population=16, generations=3, samples=4, surrogate_generations=2)
    study = load_study(small_study(**sizes, nominal_screen=True))
    algorithm = make_algorithm(study)
    assert isinstance(algorithm.initialization.sampling, ScreenedLHS) and algorithm.nominal_screen
    uninterrupted, checkpoints = run_with_checkpoints(study)
    unscreened = run_study(load_study(small_study(**sizes, nominal_screen=False)))
    assert not np.array_equal(front_rows(unscreened), front_rows(uninterrupted))
    again = load_study(small_study(**sizes, nominal_screen=True))
    resumed = run_study(again, checkpoint=checkpoints[0])
    np.testing.assert_array_equal(front_rows(resumed), front_rows(uninterrupted))


def test_the_offspring_are_ranked_on_their_nominal_mean_constraints():
    """with_nominal_means replaces the predicted MEAN terms by nominal_violation's g and keeps
    the failed-sample share predicted."""
    problem = _problem()
    rng = np.random.default_rng(11)
    X = problem.xl + rng.random((30, problem.n_var)) * (problem.xu - problem.xl)
    result = problem.evaluator.evaluate(X, problem.samples_for(0, X))
    model = RobustSurrogate(problem.xl, problem.xu, X, result.F, result.G)
    _, G = model.predict(X)
    screened = with_nominal_means(problem.evaluator, X, G)
    np.testing.assert_array_equal(screened[:, -1], G[:, -1])
    violation = np.maximum(screened[:, :-1], 0.0).sum(axis=1)
    expected = _violation_from_the_robust_statistics(problem.evaluator, X)
    finite = np.isfinite(expected)
    np.testing.assert_allclose(violation[finite], expected[finite], rtol=1e-12, atol=0.0)
    assert np.all(violation[~finite] >= 1e30)


def test_a_new_study_with_the_surrogate_search_gets_the_nominal_screen():
    for data in (unnamed(), small_study(surrogate_generations=5)):
        study = load_study(data)
        assert study.spec.algorithm.nominal_screen is True
        assert study.to_json()["algorithm"]["nominal_screen"] is True
        algorithm = make_algorithm(study)
        assert isinstance(algorithm, SurrogateNSGA2) and algorithm.nominal_screen
        assert isinstance(algorithm.initialization.sampling, ScreenedLHS)
        assert algorithm.initialization.sampling.pool == START_POOL == 10


def test_the_papers_plain_search_is_not_screened():
    study = load_study(small_study())  # the shipped study names surrogate_generations 0
    assert study.spec.algorithm.nominal_screen is False
    assert type(make_algorithm(study).initialization.sampling) is LHS
    assert study.spec.algorithm.label == "nsga2"


def test_a_spec_stored_without_the_field_is_not_screened():
    old = load_study(unnamed()).to_json()
    del old["algorithm"]["nominal_screen"]
    stored = load_study(copy.deepcopy(old), stored=True)
    assert stored.spec.algorithm.nominal_screen is False
    algorithm = make_algorithm(stored)
    assert type(algorithm.initialization.sampling) is LHS and not algorithm.nominal_screen
    assert stored.spec.algorithm.label == "nsga2 with quadratic surrogates (40 inner generations), unscreened"
    assert load_study(old).spec.algorithm.nominal_screen is True  # submitted anew


def test_a_plain_search_may_ask_for_the_screened_start():
    study = load_study(small_study(nominal_screen=True))
    assert isinstance(make_algorithm(study).initialization.sampling, ScreenedLHS)
    assert study.spec.algorithm.label == "nsga2, screened at the nominal parameters"


def test_the_screen_is_counted_in_the_studys_evaluations():
    # the paper's 360 × 10 with the default search: the start's 3,600 and up to 1,080 per later generation
    count = evaluation_count(load_study(unnamed(population=360, generations=10)).spec)
    assert count["screen"] == 10 * 360 + 9 * 3 * 360 == 13_320
    assert evaluation_count(load_study(small_study(population=360, generations=10)).spec)["screen"] == 0


@pytest.mark.parametrize("value", [1, 0, "true", "yes", 2.5])
def test_a_bad_screen_names_the_field(value):
    with pytest.raises(StudyFileError, match=r"algorithm\.nominal_screen"):
        load_study(small_study(nominal_screen=value))
