"""The default search of a study that names none (``algorithm.surrogate_generations`` left
out) and the surrogate's inner population (``algorithm.surrogate_population``): resolved
when the study is accepted, stored with it, and as before for a spec stored without them
(plain NSGA-II; an inner population of twice the population)."""

from __future__ import annotations

import copy
import json

import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2

import solver.study
from solver.runner import make_algorithm
from solver.runner import load_checkpoint
from solver.study import (
    DEFAULT_SURROGATE_GENERATIONS,
    DEFAULT_SURROGATE_POPULATION,
    StudyFileError,
    evaluation_count,
    load_study,
)
from solver.surrogate import INNER_POPULATION_FACTOR, SurrogateNSGA2

from .study_helpers import EXAMPLES, small_study


def unnamed(**algorithm) -> dict:
    """A test-sized study whose algorithm names no search."""
    data = small_study(**algorithm)
    del data["algorithm"]["surrogate_generations"]
    return data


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
    # what is stored names the search, and reads back as the same search
    stored = study.to_json()
    assert stored["algorithm"]["surrogate_generations"] == DEFAULT_SURROGATE_GENERATIONS
    assert stored["algorithm"]["surrogate_population"] == DEFAULT_SURROGATE_POPULATION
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
    ],
)
def test_the_inner_population_is_checked(algorithm, expected):
    data = small_study(**algorithm) if "surrogate_generations" in algorithm else unnamed(**algorithm)
    with pytest.raises(StudyFileError) as exc:
        load_study(data)
    assert any(e.startswith("algorithm") and expected in e for e in exc.value.errors), exc.value.errors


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
    assert client.get(f"/api/studies/{sid}").json()["algorithm"].startswith("nsga2 with quadratic surrogates")
    plain = client.post("/api/studies", json=api_study(surrogate_generations=0)).json()["id"]
    assert client.get(f"/api/studies/{plain}/spec").json()["algorithm"]["surrogate_generations"] == 0
    assert client.get(f"/api/studies/{plain}").json()["algorithm"] == "nsga2"
