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
    """Not as any object: the system's own schema (types, bounds, required fields), or the
    name of a shipped system (the only files the API reads; a study's or a measurement's
    may leave out .json)."""
    components = client.get("/openapi.json").json()["components"]["schemas"]
    for owner in ("StudySpec", "MeasurementFile", "EvaluateRequest"):
        system = components[owner]["properties"]["system"]
        assert {"$ref": "#/components/schemas/SystemSpec"} in system["anyOf"], (owner, system)
        shipped = ["fwd-diesel-i4-fitted.json", "fwd-diesel-i4.json"]
        names = sorted(shipped + [n.removesuffix(".json") for n in shipped]) if owner != "EvaluateRequest" else shipped
        assert {"type": "string", "enum": names} in system["anyOf"], (owner, system)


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


def _example(name: str) -> dict:
    return json.loads((EXAMPLES / name).read_text())


def _set(doc: dict, path: tuple, value: object) -> dict:
    """``doc`` (a copy) with the item at ``path`` replaced, or removed when ``value`` is DROP."""
    import copy

    doc = copy.deepcopy(doc)
    node = doc
    for key in path[:-1]:
        node = node[key]
    if value is DROP:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


DROP = object()
SYSTEM, FITTED = "fwd-diesel-i4.json", "fwd-diesel-i4-fitted.json"
QUARTER_CAR, FULL_VEHICLE = "ride-seed000-quarter-car.json", "ride-seed001-speed-table.json"
MEASUREMENT, MAGNITUDES = "measurement-nominal.json", "magnitudes"
_TORQUE = {"metric": "tra_index"}

# One case per class of rule that the validators enforce and the published schema carries:
# (route, document, path, value, the field the service's 422 names; a full-vehicle ride
# checks its values case by case).
RULES = {
    "a name with a control character": ("/api/evaluate", SYSTEM, ("mounts", 0, "name"), "L\nHM", "mounts[0].name"),
    "a name that is blank": ("/api/evaluate", SYSTEM, ("points", 0, "name"), " \u3000", "points[0].name"),
    "a name with a path character": ("/api/evaluate", SYSTEM, ("mounts", 0, "name"), "L.HM", "mounts[0].name"),
    "a name that is too long": ("/api/evaluate", SYSTEM, ("load_cases", 0, "name"), "x" * 201, "load_cases[0].name"),
    "a study name with a format character": ("/api/studies/validate", "study", ("name",), "a\u200bb", "name"),
    "a NUL in free text": ("/api/evaluate", SYSTEM, ("notes",), "a\x00b", "notes"),
    "a NUL in a map key": ("/api/ride", FULL_VEHICLE, ("cases", 0, "set"), {"operating.rpm\x00": 900}, "cases[0].set"),
    "an empty list of mounts": ("/api/evaluate", SYSTEM, ("mounts",), [], "mounts"),
    "an empty list of quarter-car mounts": ("/api/ride", QUARTER_CAR, ("mounts",), [], "mounts"),
    "a coordinate beyond 1000 m": ("/api/evaluate", SYSTEM, ("powertrain", "cg", 0), 1001.0, "powertrain.cg[0]"),
    "a ride number beyond 1e12": ("/api/ride", QUARTER_CAR, ("vehicle", "k_t"), 2e12, "vehicle.k_t"),
    "an engine of six cylinders": ("/api/evaluate", SYSTEM, ("engine", "cylinders"), 6, "engine.cylinders"),
    "a system name that is not shipped": ("/api/studies/validate", "study", ("system",), "nope.json", "system"),
    "both std and relative_std": (
        "/api/studies/validate",
        "study",
        ("uncertainty", "parameters"),
        [{"match": "mounts.*.k0", "std": 1.0, "relative_std": 0.1}],
        "uncertainty.parameters[0]",
    ),
    "neither std nor relative_std": (
        "/api/studies/validate",
        "study",
        ("uncertainty", "parameters"),
        [{"match": "mounts.*.k0"}],
        "uncertainty.parameters[0]",
    ),
    "a pre-screening factor with NSGA-III": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"name": "nsga3", "prescreen": 5},
        "algorithm",
    ),
    "pre-screening and surrogates at once": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"name": "nsga2", "prescreen": 5, "surrogate_generations": 10},
        "algorithm",
    ),
    "an inner population with 0 inner generations": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"surrogate_generations": 0, "surrogate_population": 3},
        "algorithm",
    ),
    "a surfaces' ridge with 0 inner generations": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"surrogate_generations": 0, "surrogate_ridge": 0.1},
        "algorithm",
    ),
    "a surfaces' ridge with pre-screening": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"name": "nsga2", "prescreen": 5, "surrogate_ridge": 0.1},
        "algorithm",
    ),
    "a surfaces' ridge with NSGA-III": (
        "/api/studies/validate",
        "study",
        ("algorithm",),
        {"name": "nsga3", "surrogate_ridge": 0.1},
        "algorithm",
    ),
    "a constraint without min or max": (
        "/api/studies/validate",
        "study",
        ("constraints",),
        [{"metric": "bounce_hz"}],
        "constraints[0]",
    ),
    "point_accel_db without a point": (
        "/api/studies/validate",
        "study",
        ("objectives",),
        [{"metric": "point_accel_db", "direction": "z"}],
        "objectives[0]",
    ),
    "a point for another metric": (
        "/api/studies/validate",
        "study",
        ("objectives",),
        [{**_TORQUE, "point": "seat", "direction": "z"}],
        "objectives[0]",
    ),
    "a road class outside A..H": ("/api/ride", FULL_VEHICLE, ("road", "class"), "Z", "cases[0].road.class"),
    "a road without class or gd0": ("/api/ride", FULL_VEHICLE, ("road", "class"), DROP, "cases[0].road.class"),
    "an operating point without gear or speed": (
        "/api/ride",
        FULL_VEHICLE,
        ("operating", "gear"),
        DROP,
        "cases[0].operating.gear",
    ),
    "a fitted curve with another form's parameter": (
        "/api/evaluate",
        FITTED,
        ("mounts", 0, "fits", 0, "stiffness", "s1"),
        1.0,
        "mounts[0].fits[0].stiffness.s1",
    ),
    "a fitted curve without its form's parameter": (
        "/api/evaluate",
        FITTED,
        ("mounts", 0, "fits", 0, "damping", "s2"),
        DROP,
        "mounts[0].fits[0].damping.s2",
    ),
    "a sigmoid net of unequal lengths": (
        "/api/evaluate",
        FITTED,
        ("mounts", 0, "fits", 0, "stiffness"),
        {"form": "sigmoid_net", "d1": [1.0, 2.0], "d2": [0.1], "d3": [0.0], "d4": 1e5},
        "mounts[0].fits[0].stiffness.d1",
    ),
    "a quarter-car curve without its form's parameter": (
        "/api/ride",
        QUARTER_CAR,
        ("mounts", 0),
        {"name": "fit", "fit": {"K": {"form": "power_law", "b1": 1e5}, "C": {"form": "logarithmic", "s1": 1, "s2": 9}}},
        "mounts[0].fit.K.b2",
    ),
    "a quarter-car mount without k and c": ("/api/ride", QUARTER_CAR, ("mounts", 0), {"name": "m"}, "mounts[0].k"),
    "an effect on both one mount and a group": (
        "/api/evaluate",
        SYSTEM,
        ("effects",),
        [{"type": "damping", "mount": "LHM", "mounts": ["LHM", "RHM"]}],
        "effects[0]",
    ),
    "a group naming a mount twice": (
        "/api/evaluate",
        SYSTEM,
        ("effects",),
        [{"type": "damping", "mounts": ["LHM", "LHM"]}],
        "effects[0]",
    ),
    "a key of a map of names with a control character": (
        "/api/evaluate",
        SYSTEM,
        ("effects",),
        [{"type": "body_mode", "frequency_hz": 40.0, "damping_ratio": 0.05, "participation": {"LHSF\t": [0, 0, 1]}}],
        "effects[0].participation",
    ),
    "a negative max of a metric that is never negative": (
        "/api/studies/validate",
        "study",
        ("constraints",),
        [{"metric": "bounce_hz", "max": -1.0}],
        "constraints[0].max",
    ),
    "a negative max of a STDV": (
        "/api/studies/validate",
        "study",
        ("constraints",),
        [{"metric": "point_accel_db", "point": "LHSF", "direction": "z", "stat": "std", "max": -1.0}],
        "constraints[0].max",
    ),
    "a blank channel name": ("/api/gap", MEASUREMENT, ("channels", 0, "name"), " \u3000", "channels[0].name"),
    "a channel name with a control character": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "name"),
        "a\tb",
        "channels[0].name",
    ),
    "a mount name with a format character": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "point"),
        "LH\u200bM",
        "channels[0].point",
    ),
    "a blank measurement name": ("/api/gap", MEASUREMENT, ("name",), " ", "name"),
    "a sensor coordinate beyond 1000 m": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "point"),
        [0.0, 0.0, 1001.0],
        "channels[0].point",
    ),
    "a measurement without channels": ("/api/gap", MEASUREMENT, ("channels",), [], "channels"),
    "a mount force without its mount and axis": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "quantity"),
        "mount_force",
        "channels[0]",
    ),
    "an acceleration with a mount": ("/api/gap", MEASUREMENT, ("channels", 0, "mount"), "LHM", "channels[0].mount"),
    "a channel without re": ("/api/gap", MEASUREMENT, ("channels", 0, "re"), DROP, "channels[0].re"),
    "a channel with re, im and magnitude": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "magnitude"),
        [1.0] * 61,
        "channels[0].magnitude",
    ),
    "a negative magnitude": ("/api/gap", MAGNITUDES, ("channels", 0, "magnitude", 0), -1.0, "channels[0].magnitude"),
    "a noise_std of 0": ("/api/gap", MEASUREMENT, ("channels", 0, "noise_std"), 0.0, "channels[0].noise_std"),
    "a noise_std below the physical range": (
        "/api/gap",
        MEASUREMENT,
        ("channels", 0, "noise_std"),
        [1e-300] * 61,
        "channels[0].noise_std",
    ),
    "a sensitivity sample count that is not a power of 2": (
        "/api/studies/1/sensitivity",
        "sensitivity",
        ("samples",),
        96,
        "samples",
    ),
}


def _magnitudes_only() -> dict:
    """The nominal measurement with its channels as magnitudes, phases left out."""
    doc = _example(MEASUREMENT)
    for channel in doc["channels"]:
        channel["magnitude"] = [abs(complex(r, i)) for r, i in zip(channel.pop("re"), channel.pop("im"))]
    return doc


def _rule_document(document: str) -> dict:
    if document == "sensitivity":
        return {"design": "nominal", "samples": 64}
    if document == MAGNITUDES:
        return _magnitudes_only()
    return api_study() if document == "study" else _example(document)


@pytest.mark.parametrize("rule", list(RULES))
def test_a_rule_of_the_validators_is_in_the_published_schema(client, rule):
    """Each class of rule the validators enforce and JSON Schema can express is published: the
    document that breaks it is schema-invalid, and the service refuses it naming the field
    (so a schema-valid body is not refused for it: schemathesis's ST202)."""
    route, document, path, value, field = RULES[rule]
    base = _rule_document(document)
    openapi = client.get("/openapi.json").json()
    validator = _body_validator(openapi, re.sub(r"/\d+/", "/{study_id}/", route))
    assert validator.is_valid(base), [e.message[:200] for e in validator.iter_errors(base)]
    broken = _set(base, path, value)
    assert not validator.is_valid(broken), rule
    r = client.post(route, content=json.dumps(broken), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    paths = [d["path"] for d in r.json()["detail"]]
    assert any(p == field or p.startswith(field + ".") or p.startswith(field + "[") for p in paths), (field, paths)


def test_a_negative_max_of_a_signed_statistic_is_valid_and_accepted(client):
    """The MEAN of point_accel_db is in dB and may be negative: the published rule of a max
    below 0 leaves it out, as the validators do."""
    study = api_study()
    study["constraints"] = [{"metric": "point_accel_db", "point": "LHSF", "direction": "z", "max": -3.0}]
    validator = _body_validator(client.get("/openapi.json").json(), "/api/studies/validate")
    assert validator.is_valid(study), [e.message[:200] for e in validator.iter_errors(study)]
    r = client.post("/api/studies/validate", json=study)
    assert r.status_code == 200, r.text


NESTED = {
    "/api/studies": ("study", ("algorithm", "zzz"), "algorithm.zzz"),
    "/api/studies/validate": ("study", ("uncertainty", "zzz"), "uncertainty.zzz"),
    "/api/evaluate": (SYSTEM, ("mounts", 0, "axes", "zzz"), "mounts[0].axes.zzz"),
    "/api/gap": ("measurement-nominal.json", ("channels", 0, "zzz"), "channels[0].zzz"),
    "/api/ride": (FULL_VEHICLE, ("vehicle", "body", "zzz"), "vehicle.body.zzz"),
}
RIDE_NESTED = {
    "a full-vehicle mount": (FULL_VEHICLE, ("mount_sets", "HEM", 0, "inertia_track", "zzz")),
    "a full-vehicle section with defaults": (FULL_VEHICLE, ("simulation", "zzz")),
    "a case": (FULL_VEHICLE, ("cases", 0, "zzz")),
    "the quarter car's vehicle": (QUARTER_CAR, ("vehicle", "zzz")),
    "a quarter-car mount": (QUARTER_CAR, ("mounts", 0, "zzz")),
    "the quarter car's excitation": (QUARTER_CAR, ("excitation", "zzz")),
}


@pytest.mark.parametrize("route", list(NESTED))
def test_unknown_nested_fields_are_refused(client, route):
    document, path, field = NESTED[route]
    body = _set(_rule_document(document), path, 1)
    r = client.post(route, content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert field in [d["path"] for d in r.json()["detail"]], r.text


@pytest.mark.parametrize("where", list(RIDE_NESTED))
def test_unknown_fields_are_refused_anywhere_in_a_ride(client, where):
    document, path = RIDE_NESTED[where]
    doc = _example(document)
    node = doc
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(node, dict) else node[key]
    node[path[-1]] = 1
    r = client.post("/api/ride", content=json.dumps(doc), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    paths = [d["path"] for d in r.json()["detail"]]
    assert any(p.endswith(".zzz") for p in paths), paths


def test_gear_ratios_whose_product_underflows_are_refused_not_a_server_error(client):
    """A schema-valid drivetrain whose final drive and gear multiply to 0 (5e-324 · 0.5): no
    finite road speed, refused at the speed limit instead of dividing by zero."""
    ride = _example(FULL_VEHICLE)
    ride["drivetrain"]["final_drive"] = 5e-324
    ride["drivetrain"]["gears"] = [0.5] * len(ride["drivetrain"]["gears"])
    r = client.post("/api/ride", content=json.dumps(ride), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert "operating.gear" in r.text and "km/h" in r.text, r.text


def test_a_quarter_car_grid_without_a_finite_period_is_refused_at_its_size(client):
    """A schema-valid grid from 5e-324 rad/s: its longest period overflows (inf / inf was a
    NaN the sample count could not hold); refused as too many samples, at the grid."""
    ride = _example(QUARTER_CAR)
    ride["excitation"] = {"omega_rad_s": {"start": 5e-324, "stop": 5e-324, "step": 1.0}}
    r = client.post("/api/ride", content=json.dumps(ride), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert [d["path"] for d in r.json()["detail"]] == ["excitation.omega_rad_s"], r.text
