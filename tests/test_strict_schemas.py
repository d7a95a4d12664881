"""Strict request schemas: unknown fields refused on every route with a body, and OPTIONS
advertising only the methods a path really has."""

from __future__ import annotations

import json
import re

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .service_helpers import api_study
from .viewer_server import EXAMPLES


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    s = Settings(db=tmp_path_factory.mktemp("strict") / "s.sqlite", database_url=None, submit_rate_limit=0)
    with TestClient(create_app(s, reaper=False), raise_server_exceptions=False) as c:
        yield c


def _bodies() -> dict[str, dict]:
    from solver.study import load_study

    system = load_study(api_study()).to_json()["system"]
    return {
        "/api/studies": api_study(),
        "/api/studies/validate": api_study(),
        "/api/evaluate": {"system": system},
        "/api/gap": json.loads((EXAMPLES / "measurement-nominal.json").read_text()),
        "/api/ride": json.loads((EXAMPLES / "ride-seed001-speed-table.json").read_text()),
        "/api/studies/{study_id}/sensitivity": {"design": "nominal", "samples": 16},
        "/api/studies/{study_id}/what-if": {"design": 0, "scales": {"mounts.LHM.k0": 0.5}},
    }


@pytest.mark.parametrize("path", list(_bodies()))
def test_unknown_fields_are_refused_on_every_route(client, path):
    body = {**_bodies()[path], "zzz": 1}
    url = path.replace("{study_id}", "1")
    r = client.post(url, content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert "zzz" in [d["path"] for d in r.json()["detail"]], r.text


def test_options_advertises_only_real_methods(client):
    paths = client.get("/openapi.json").json()["paths"]
    for template, item in paths.items():
        methods = [m.upper() for m in item if m in ("get", "post", "put", "patch", "delete")]
        url = re.sub(r"\{[^}]+\}", "1", template)
        if "{run_id}" in template:
            url = template.replace("{run_id}", "0" * 24)
        r = client.options(url)
        assert r.status_code == 405, (url, r.status_code)
        allowed = [m.strip() for m in r.headers["allow"].split(",")]
        expected = set(methods) | ({"HEAD"} if "GET" in methods else set())
        assert set(allowed) == expected, (url, allowed, methods)
        assert "OPTIONS" not in allowed


def _resolve(schema: dict, node: dict) -> dict:
    while "$ref" in node:
        node = schema["components"]["schemas"][node["$ref"].rsplit("/", 1)[1]]
    return node


@pytest.mark.parametrize("path", list(_bodies()))
def test_published_request_schemas_refuse_unknown_fields(client, path):
    """Every request body's published schema is a closed object (or a union of closed
    objects), so a schema-valid body never carries a field the validators refuse."""
    openapi = client.get("/openapi.json").json()
    body = openapi["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]
    alternatives = body.get("oneOf") or body.get("anyOf") or [body]
    for alternative in alternatives:
        assert _resolve(openapi, alternative).get("additionalProperties") is False, (path, alternative)


def test_a_system_reference_is_published_as_a_name_or_a_system(client):
    """Not as any object: the system's own schema (types, bounds, required fields)."""
    components = client.get("/openapi.json").json()["components"]["schemas"]
    for owner in ("StudySpec", "MeasurementFile", "EvaluateRequest"):
        system = components[owner]["properties"]["system"]
        assert {"$ref": "#/components/schemas/SystemSpec"} in system["anyOf"], (owner, system)
        assert {"type": "string", "minLength": 1, "maxLength": 255} in system["anyOf"], (owner, system)


ROUTE_OF_FORMAT = {
    "mountopt.system/1": "/api/evaluate",
    "mountopt.study/1": "/api/studies",
    "mountopt.measurement/1": "/api/gap",
    "mountopt.ride/1": "/api/ride",
}


def _body_validator(openapi: dict, path: str):
    import jsonschema_rs  # schemathesis's JSON Schema validator (test extras)

    body = openapi["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]
    return jsonschema_rs.validator_for({**body, "components": openapi["components"]})


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.json")))
def test_every_shipped_example_conforms_to_its_published_schema(client, example):
    """The published schemas are not stricter than the validators: each shipped document is
    valid against the request schema of the route that reads it (a number for a 3-vector
    that one number fills, the bounds under their JSON Schema names)."""
    openapi = client.get("/openapi.json").json()
    doc = json.loads((EXAMPLES / example).read_text())
    errors = [
        f"{e.instance_path}: {e.message}"
        for e in _body_validator(openapi, ROUTE_OF_FORMAT[doc["format"]]).iter_errors(doc)
    ]
    assert errors == []


def test_published_bounds_use_json_schema_keywords(client):
    text = json.dumps(client.get("/openapi.json").json())
    assert not [k for k in ('"gt":', '"ge":', '"lt":', '"le":') if k in text]
    assert '"exclusiveMinimum":' in text and '"minimum":' in text


def test_a_schema_valid_system_that_no_body_can_have_is_still_refused(client):
    """Why a schema-valid body can get a 422 (schemathesis's ST202): JSON Schema has no rule
    across the entries of a 3×3 tensor, so an inertia that breaks the triangle inequality is
    valid against the published schema and refused by the validator, with its field."""
    openapi = client.get("/openapi.json").json()
    system = json.loads((EXAMPLES / "fwd-diesel-i4.json").read_text())
    system["powertrain"]["inertia"] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 5.0]]
    assert _body_validator(openapi, "/api/evaluate").is_valid(system)
    r = client.post("/api/evaluate", json=system)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "powertrain.inertia", r.text
