"""One text rule for every stored string (models/text.py), on SQLite and PostgreSQL.

A lone UTF-16 surrogate or a NUL anywhere in a body is a 422 naming the field; a name with
a control character too. Text stored before the rule is served (U+FFFD for a lone
surrogate), not a 500.
"""

from __future__ import annotations

import copy
import json

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from models.text import document_text_errors, name_problem, text_problem

from .service_helpers import api_study

JSON = {"content-type": "application/json"}


def _client(tmp_path, db_url) -> TestClient:
    settings = Settings(db=tmp_path / "unused.sqlite", database_url=db_url)
    return TestClient(create_app(settings, reaper=False, upgrade=True), raise_server_exceptions=False)


def _post(client, path, document):
    # json.dumps escapes a lone surrogate as \ud800 and NUL as \u0000: valid JSON text
    return client.post(path, content=json.dumps(document), headers=JSON)


def _paths(response) -> list[str]:
    assert response.status_code == 422, response.text
    return [item["path"] for item in response.json()["detail"]]


def _inline_system(study: dict) -> dict:
    from solver.study import load_study

    return load_study(study).to_json()


def test_the_rule_itself():
    assert text_problem("a\nb\tc é 😀") is None
    assert "lone surrogate U+D800" in text_problem("x\ud800")
    assert "NUL" in text_problem("a\x00b")
    assert name_problem("engine mount é 😀") is None
    assert "control characters (U+0009" in name_problem("a\tb")
    assert "control characters (U+0000" in name_problem("a\x00b")
    assert "lone surrogate" in name_problem("\udfff")
    assert document_text_errors({"a": [1, {"b": "\ud800"}], "c\x00": 1, "ok": "ok"}) == [
        "a[1].b: must be valid Unicode text: a lone surrogate U+D800 at character 0 is not a character",
        "(top level): the key 'c\\\\u0000' must not contain NUL (U+0000, at character 1)",
    ]


@pytest.mark.parametrize(
    "mutate, path",
    [
        (lambda d: d.update(notes="\ud800"), "notes"),
        (lambda d: d.update(name="a\x00b"), "name"),
        (lambda d: d.update(name="two\nlines"), "name"),
        (lambda d: d.update(name="\u202etxt.exe"), "name"),  # a format character: bidi override
        (lambda d: d["system"].update(notes="x\udc00"), "system.notes"),
        (lambda d: d["system"].update(name="a\x00"), "system.name"),
        (lambda d: d["objectives"][0].update({"metric\ud800": 1}), "objectives[0]"),
    ],
)
def test_bad_text_in_a_study_is_a_422_naming_the_field(tmp_path, db_url, mutate, path):
    with _client(tmp_path, db_url) as client:
        study = api_study()
        study["system"] = _inline_system(study)["system"]
        mutate(study)
        for route in ("/api/studies", "/api/studies/validate"):
            assert _paths(_post(client, route, study)) == [path], route
        listing = client.get("/api/studies")
        assert listing.status_code == 200 and listing.json()["total"] == 0


def test_bad_text_on_the_other_routes(tmp_path, sqlite_url):
    with _client(tmp_path, sqlite_url) as client:
        ride = client.get("/api/ride/examples").json()["examples"][0]["file"]
        from app.settings import Settings as S

        scenario = json.loads((S().examples_path() / ride).read_text())
        scenario["name"] = "ride\ud800"
        assert _paths(_post(client, "/api/ride", scenario)) == ["name"]
        system = _inline_system(api_study())["system"]
        assert _paths(_post(client, "/api/evaluate", {"system": {**system, "notes": "\x00"}})) == ["system.notes"]
        assert _paths(_post(client, "/api/gap", {"example": "\ud800"})) == ["example"]


def test_text_stored_before_the_rule_is_served(tmp_path, sqlite_url):
    """SQLite kept what PostgreSQL refused: those rows are still served, not a 500."""
    with _client(tmp_path, sqlite_url) as client:
        created = _post(client, "/api/studies", api_study())
        assert created.status_code == 201, created.text
        storage = client.app.state.storage
        spec = copy.deepcopy(client.get(f"/api/studies/{created.json()['id']}/spec").json())
        spec["notes"] = "bad \ud800 notes"
        spec["name"] = "bad\x00name\ud800"
        spec["system"]["notes"] = "\udfff"
        # the name column held the NUL; the JSON spec (escaped text) the surrogates too
        old = storage.create_study(spec, name="bad\x00name", owner="local", generations_total=3)
        for url in (
            "/api/studies",
            f"/api/studies/{old.id}",
            f"/api/studies/{old.id}/spec",
            f"/api/studies/{old.id}/export.json",
            f"/api/studies/{old.id}/export.csv",
            f"/api/studies/{old.id}/pareto",
            f"/api/studies/{old.id}/generations",
        ):
            r = client.get(url)
            assert r.status_code == 200, (url, r.text)
            r.content.decode("utf-8")  # valid UTF-8
        served = client.get(f"/api/studies/{old.id}/spec").json()
        assert served["notes"] == "bad \ufffd notes"
        assert served["name"] == "bad\x00name\ufffd"
        detail = client.get(f"/api/studies/{old.id}").json()
        assert detail["name"] == "bad\x00name"
