"""The default search of a study that names none (``algorithm.surrogate_generations`` left
out), the surrogate's inner population (``algorithm.surrogate_population``) and its surfaces'
ridge (``algorithm.surrogate_ridge``): resolved when the study is accepted, stored with it,
and as before for a spec stored without them (plain NSGA-II; an inner population of twice
the population; a ridge of 1e-4)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2

import solver.study
from solver.runner import make_algorithm
from solver.runner import load_checkpoint
from solver.study import (
    DEFAULT_SURROGATE_GENERATIONS,
    DEFAULT_SURROGATE_POPULATION,
    DEFAULT_SURROGATE_RIDGE,
    MAX_SURROGATE_RIDGE,
    StudyFileError,
    evaluation_count,
    load_study,
)
from solver.surrogate import INNER_POPULATION_FACTOR, RIDGE, SurrogateNSGA2

from .study_helpers import EXAMPLES, front_rows, run_with_checkpoints, small_study, unnamed


def test_the_shipped_paper_study_names_the_plain_search():
    data = json.loads((EXAMPLES / "robust-study.json").read_text())
    assert data["algorithm"]["surrogate_generations"] == 0
    study = load_study(small_study())
    assert type(make_algorithm(study)) is NSGA2
    assert study.spec.algorithm.label == "nsga2"


def test_a_study_that_names_no_search_gets_the_surrogate_search():
    study = load_study(unnamed())
    assert study.spec.algorithm.surrogate_generations == DEFAULT_SURROGATE_GENERATIONS
    algorithm = make_algorithm(study)
    assert isinstance(algorithm, SurrogateNSGA2)
    assert algorithm.inner_generations == DEFAULT_SURROGATE_GENERATIONS
    assert algorithm.population_factor == DEFAULT_SURROGATE_POPULATION
    assert algorithm.ridge == DEFAULT_SURROGATE_RIDGE == 0.03
    # what is stored names the search, and reads back as the same search
    stored = study.to_json()
    assert stored["algorithm"]["surrogate_generations"] == DEFAULT_SURROGATE_GENERATIONS
    assert stored["algorithm"]["surrogate_population"] == DEFAULT_SURROGATE_POPULATION
    assert stored["algorithm"]["surrogate_ridge"] == 0.03
    assert load_study(stored, stored=True).spec.algorithm == study.spec.algorithm
    assert load_study(stored).spec.algorithm == study.spec.algorithm


def test_a_study_without_an_algorithm_section_gets_the_default_search():
    data = unnamed()
    del data["algorithm"]
    assert load_study(data).spec.algorithm.surrogate_generations == DEFAULT_SURROGATE_GENERATIONS


def test_the_default_counts_the_surrogate_evaluations():
    study = load_study(unnamed(population=360, generations=10))
    count = evaluation_count(study.spec)
    assert count["surrogate"] == 10 * DEFAULT_SURROGATE_GENERATIONS * DEFAULT_SURROGATE_POPULATION * 360
    assert evaluation_count(load_study(small_study(population=360, generations=10)).spec)["surrogate"] == 0


@pytest.mark.parametrize(
    "algorithm",
    [dict(name="nsga3"), dict(name="smsemoa"), dict(prescreen=4), dict(population=6_000)],
    ids=["nsga3", "smsemoa", "prescreen", "large population"],
)
def test_where_the_surrogate_cannot_run_the_default_is_plain(algorithm):
    data = unnamed(**algorithm)
    data["uncertainty"]["samples"] = data["settings"]["reevaluation_samples"] = 2
    study = load_study(data)  # no error about a field the study never gave
    assert study.spec.algorithm.surrogate_generations == 0
    assert "surrogate_population" not in study.to_json()["algorithm"]
    assert "surrogate_ridge" not in study.to_json()["algorithm"]
    assert not isinstance(make_algorithm(study), SurrogateNSGA2)


def test_too_many_variables_for_the_surrogate_default_to_plain(monkeypatch):
    monkeypatch.setattr(solver.study, "MAX_SURROGATE_VARIABLES", 29)  # the paper's 30 variables
    assert load_study(unnamed()).spec.algorithm.surrogate_generations == 0


def test_a_spec_stored_without_the_field_stays_plain_nsga2(storage):
    """A spec written the old way (before the default changed, the field left out) is read as
    the plain NSGA-II it was accepted with, by the API's loader and by the worker."""
    from app.worker import _default_load

    old = load_study(small_study()).to_json()
    del old["algorithm"]["surrogate_generations"]
    sid = storage.create_study(copy.deepcopy(old), name="old", owner="local", generations_total=4).id
    spec = storage.get_study(sid).spec
    assert "surrogate_generations" not in spec["algorithm"]
    for study in (load_study(spec, stored=True), _default_load(spec)):
        assert study.spec.algorithm.surrogate_generations == 0
        assert type(make_algorithm(study)) is NSGA2
    # the same document submitted anew gets the default search
    assert load_study(spec).spec.algorithm.surrogate_generations == DEFAULT_SURROGATE_GENERATIONS


def test_a_surrogate_spec_stored_without_the_inner_population_keeps_twice_the_population():
    old = load_study(small_study(surrogate_generations=5)).to_json()
    del old["algorithm"]["surrogate_population"]
    stored = load_study(old, stored=True)
    assert stored.spec.algorithm.surrogate_population == INNER_POPULATION_FACTOR == 2
    assert make_algorithm(stored).population_factor == 2
    assert stored.to_json()["algorithm"]["surrogate_population"] == 2
    assert evaluation_count(stored.spec)["surrogate"] == 4 * 5 * 2 * 24
    # submitted anew, the same search names the current inner population
    assert load_study(old).spec.algorithm.surrogate_population == DEFAULT_SURROGATE_POPULATION


def test_a_named_surrogate_search_without_a_ridge_gets_the_default_ridge():
    """Like the inner population: 0.03 for a study accepted now, 1e-4 for one stored without it."""
    data = small_study(surrogate_generations=5, surrogate_population=2)
    study = load_study(data)
    assert study.spec.algorithm.surrogate_ridge == DEFAULT_SURROGATE_RIDGE
    assert make_algorithm(study).ridge == DEFAULT_SURROGATE_RIDGE
    assert study.to_json()["algorithm"]["surrogate_ridge"] == DEFAULT_SURROGATE_RIDGE
    assert study.spec.algorithm.label == "nsga2 with quadratic surrogates (5 inner generations of 2× the population)"
    given = load_study(small_study(surrogate_generations=5, surrogate_ridge=0.3))
    assert make_algorithm(given).ridge == 0.3
    assert given.spec.algorithm.label == "nsga2 with quadratic surrogates (5 inner generations, ridge 0.3)"


def _stored_without_the_ridge(**algorithm) -> dict:
    """A surrogate spec as stored before the ridge (and the nominal screen) existed."""
    old = load_study(small_study(surrogate_generations=2, **algorithm)).to_json()
    del old["algorithm"]["surrogate_ridge"]
    del old["algorithm"]["nominal_screen"]
    return old


def test_a_surrogate_spec_stored_without_the_ridge_keeps_1e_4(storage):
    from app.worker import _default_load

    old = _stored_without_the_ridge()
    sid = storage.create_study(copy.deepcopy(old), name="old", owner="local", generations_total=4).id
    spec = storage.get_study(sid).spec
    assert "surrogate_ridge" not in spec["algorithm"]
    for study in (load_study(spec, stored=True), _default_load(spec)):
        assert study.spec.algorithm.surrogate_ridge == RIDGE == 1e-4
        assert make_algorithm(study).ridge == 1e-4
        assert study.to_json()["algorithm"]["surrogate_ridge"] == 1e-4
    # submitted anew, the same search names the current ridge
    assert load_study(spec).spec.algorithm.surrogate_ridge == DEFAULT_SURROGATE_RIDGE


def test_a_spec_stored_without_the_ridge_runs_and_resumes_as_before(monkeypatch):
    """The front of a spec stored without the ridge is the one the search built without a
    ridge (solver.surrogate.RIDGE) gives, uninterrupted and resumed; the default ridge's is
    another."""
    from pymoo.operators.sampling.lhs import LHS

    import solver.runner
    from solver.runner import run_study

    sizes = dict(population=16, generations=3, samples=4)
    old = _stored_without_the_ridge(**sizes)
    stored, checkpoints = run_with_checkpoints(load_study(old, stored=True))
    resumed = run_study(load_study(old, stored=True), checkpoint=checkpoints[0])
    fresh = run_study(load_study(old))  # submitted anew: the default ridge
    with monkeypatch.context() as m:  # make_algorithm as it was before the field
        m.setattr(
            solver.runner,
            "make_algorithm",
            lambda study: SurrogateNSGA2(
                2, study.spec.algorithm.surrogate_population, pop_size=16, sampling=LHS(), eliminate_duplicates=True
            ),
        )
        before = run_study(load_study(old, stored=True))
    np.testing.assert_array_equal(front_rows(stored), front_rows(before))
    np.testing.assert_array_equal(front_rows(resumed), front_rows(before))
    assert not np.array_equal(front_rows(fresh), front_rows(before))


def test_a_checkpoint_pickled_before_the_inner_population_resumes_with_twice_the_population():
    import pickle

    from solver.runner import run_study

    study = load_study(small_study(population=8, generations=2, samples=3, surrogate_generations=2))
    blobs = []
    run_study(study, on_generation=lambda record, blob: blobs.append(blob))
    algorithm = load_checkpoint(blobs[0])
    del algorithm.__dict__["population_factor"]  # as pickled by the code before the field
    assert load_checkpoint(pickle.dumps(algorithm)).population_factor == INNER_POPULATION_FACTOR


@pytest.mark.parametrize(
    "algorithm, expected",
    [
        (dict(surrogate_generations=0, surrogate_population=3), "surrogate_population needs the surrogate search"),
        (dict(name="nsga3", surrogate_population=3), "surrogate_population needs name 'nsga2'"),
        (dict(prescreen=4, surrogate_population=3), "either prescreen or surrogate_population"),
        (dict(surrogate_generations=5, surrogate_population=5), "algorithm.surrogate_population: must be <= 4"),
        (dict(surrogate_generations=5, surrogate_ridge=0), "algorithm.surrogate_ridge: must be > 0 (got 0)"),
        (dict(surrogate_generations=5, surrogate_ridge=-0.1), "algorithm.surrogate_ridge: must be > 0"),
        (
            dict(surrogate_generations=5, surrogate_ridge=MAX_SURROGATE_RIDGE * 2),
            f"algorithm.surrogate_ridge: must be <= {MAX_SURROGATE_RIDGE}",
        ),
        (dict(surrogate_generations=5, surrogate_ridge="0.1"), "algorithm.surrogate_ridge: must be a number"),
        (dict(surrogate_generations=0, surrogate_ridge=0.1), "surrogate_ridge needs the surrogate search"),
        (dict(name="nsga3", surrogate_ridge=0.1), "surrogate_ridge needs name 'nsga2'"),
        (dict(prescreen=4, surrogate_ridge=0.1), "either prescreen or surrogate_ridge"),
    ],
)
def test_the_surrogate_settings_are_checked(algorithm, expected):
    data = small_study(**algorithm) if "surrogate_generations" in algorithm else unnamed(**algorithm)
    with pytest.raises(StudyFileError) as exc:
        load_study(data)
    assert any(e.startswith("algorithm") and expected in e for e in exc.value.errors), exc.value.errors


def test_a_ridge_alone_asks_for_the_surrogate_search():
    spec = load_study(unnamed(surrogate_ridge=0.1)).spec.algorithm
    assert (spec.surrogate_generations, spec.surrogate_population, spec.surrogate_ridge) == (
        DEFAULT_SURROGATE_GENERATIONS,
        DEFAULT_SURROGATE_POPULATION,
        0.1,
    )


def test_an_inner_population_alone_asks_for_the_surrogate_search():
    spec = load_study(unnamed(surrogate_population=2)).spec.algorithm
    assert (spec.surrogate_generations, spec.surrogate_population) == (DEFAULT_SURROGATE_GENERATIONS, 2)
    assert spec.label == "nsga2 with quadratic surrogates (40 inner generations of 2× the population)"


def test_the_api_stores_the_resolved_search(client):
    from .service_helpers import api_study

    data = api_study()
    del data["algorithm"]["surrogate_generations"]
    r = client.post("/api/studies", json=data)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    spec = client.get(f"/api/studies/{sid}/spec").json()
    assert spec["algorithm"]["surrogate_generations"] == DEFAULT_SURROGATE_GENERATIONS
    assert spec["algorithm"]["surrogate_ridge"] == DEFAULT_SURROGATE_RIDGE
    assert client.get(f"/api/studies/{sid}").json()["algorithm"].startswith("nsga2 with quadratic surrogates")
    plain = client.post("/api/studies", json=api_study(surrogate_generations=0)).json()["id"]
    assert client.get(f"/api/studies/{plain}/spec").json()["algorithm"]["surrogate_generations"] == 0
    assert client.get(f"/api/studies/{plain}").json()["algorithm"] == "nsga2"
    assert "surrogate_ridge" not in client.get(f"/api/studies/{plain}/spec").json()["algorithm"]


@pytest.mark.parametrize("ridge", [0, 11, "x"])
def test_the_api_refuses_a_bad_ridge_naming_the_field(client, ridge):
    from .service_helpers import api_study

    r = client.post("/api/studies", json=api_study(surrogate_generations=5, surrogate_ridge=ridge))
    assert r.status_code == 422, r.text
    assert "algorithm.surrogate_ridge" in [d["path"] for d in r.json()["detail"]], r.text


def test_the_ridge_is_published_with_its_bounds(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    (algorithm,) = [s for name, s in schemas.items() if name.startswith("Algorithm")]
    field = algorithm["properties"]["surrogate_ridge"]
    (number,) = [s for s in field["anyOf"] if s.get("type") == "number"]
    assert (number["exclusiveMinimum"], number["maximum"]) == (0, MAX_SURROGATE_RIDGE)
    assert "λ/n" in field["description"] and f"{DEFAULT_SURROGATE_RIDGE:g}" in field["description"]


def test_the_cli_refuses_a_bad_ridge_naming_the_field(tmp_path):
    from .service_helpers import mountopt

    path = tmp_path / "study.json"
    path.write_text(json.dumps(small_study(surrogate_generations=5, surrogate_ridge=0)))
    out = mountopt("study", "run", path, "--out", tmp_path / "run", "--quiet")
    assert out.returncode == 2, out.stderr
    assert "algorithm.surrogate_ridge: must be > 0" in out.stderr, out.stderr
