"""The default search of a study that names none (``algorithm.surrogate_generations`` left
out): resolved when the study is accepted, stored with it, and plain NSGA-II for a spec
stored before the default changed."""

from __future__ import annotations

import copy
import json

import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2

import solver.study
from solver.runner import make_algorithm
from solver.study import DEFAULT_SURROGATE_GENERATIONS, evaluation_count, load_study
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
    # what is stored names the search, and reads back as the same search
    stored = study.to_json()
    assert stored["algorithm"]["surrogate_generations"] == DEFAULT_SURROGATE_GENERATIONS
    assert load_study(stored, stored=True).spec.algorithm == study.spec.algorithm
    assert load_study(stored).spec.algorithm == study.spec.algorithm


def test_a_study_without_an_algorithm_section_gets_the_default_search():
    data = unnamed()
    del data["algorithm"]
    assert load_study(data).spec.algorithm.surrogate_generations == DEFAULT_SURROGATE_GENERATIONS


def test_the_default_counts_the_surrogate_evaluations():
    study = load_study(unnamed(population=360, generations=10))
    count = evaluation_count(study.spec)
    assert count["surrogate"] == 10 * DEFAULT_SURROGATE_GENERATIONS * INNER_POPULATION_FACTOR * 360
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
