"""The HTTP API on a temporary SQLite store: every bad input is a 4xx with field paths."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import time
from pathlib import Path

import httpx

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .conftest import requires_solver
from .service_helpers import SERVICE, api_study, check_front, make_client, non_dominated, start_serve

ROOT = Path(__file__).resolve().parent.parent
SYSTEM = json.loads((ROOT / "examples" / "fwd-diesel-i4.json").read_text())


@pytest.fixture
def client(tmp_path):
    with make_client(tmp_path, max_body_bytes=256 * 1024, max_queued_per_owner=3) as c:
        yield c


def _paths(response) -> list[str]:
    body = response.json()
    assert isinstance(body["detail"], list) and body["errors"], body
    return [item["path"] for item in body["detail"]]


# -------------------------------------------------------------------- bad input


def _with(mutate) -> dict:
    data = api_study()
    mutate(data)
    return data


def _inline_system(data: dict, **powertrain) -> None:
    system = copy.deepcopy(SYSTEM)
    system["powertrain"].update(powertrain)
    data["system"] = system


BAD_JSON = {
    "broken JSON": (b'{"format": "mountopt.study/1", "name": ', "(top level)"),
    "empty body": (b"", "(top level)"),
    "not UTF-8": (b'{"name": "\xff\xfe"}', "(top level)"),
    "an array": (b"[1, 2, 3]", "(top level)"),
    "too deep": (b"[" * 100_000 + b"]" * 100_000, None),
    "huge integer": (b'{"name": ' + b"9" * 5000 + b"}", "(top level)"),
}


@requires_solver
@pytest.mark.parametrize("case", list(BAD_JSON))
def test_broken_json_is_422(client, case):
    raw, path = BAD_JSON[case]
    r = client.post("/api/studies", content=raw, headers={"content-type": "application/json"})
    assert r.status_code in (413, 422), r.text
    if path and r.status_code == 422:
        assert path in _paths(r)
    assert client.get("/healthz").status_code == 200


NON_FINITE = ["NaN", "Infinity", "-Infinity", "1e999"]


@requires_solver
@pytest.mark.parametrize("token", NON_FINITE)
def test_nan_and_inf_are_422_with_their_path(client, token):
    text = json.dumps(api_study()).replace('"lower": 0.02', f'"lower": {token}', 1)
    assert token in text
    r = client.post("/api/studies", content=text.encode(), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert "design_variables[0].lower" in _paths(r)
    assert "finite" in r.text


BAD_STUDIES = {
    "unknown top-level key": (lambda d: d.update(bogus=1), "bogus"),
    "unknown nested key": (lambda d: d["algorithm"].update(populaton=5), "algorithm.populaton"),
    "inverted bounds": (lambda d: d["design_variables"][3].update(lower=5e5, upper=1e5), "design_variables[3]"),
    "negative mass": (lambda d: _inline_system(d, mass=-172.0), "system.powertrain.mass"),
    "singular mounts": (
        lambda d: d.update(system={**copy.deepcopy(SYSTEM), "mounts": SYSTEM["mounts"][:1]}),
        "system.mounts",
    ),
    "unknown system file": (lambda d: d.update(system="no-such-car.json"), "system"),
    "wrong type": (lambda d: d["algorithm"].update(population="many"), "algorithm.population"),
    "missing field": (lambda d: d.pop("objectives"), "objectives"),
    "oversized study": (lambda d: d["algorithm"].update(population=5000, generations=1000), "algorithm.population"),
    "surrogate with another algorithm": (
        lambda d: d["algorithm"].update(name="nsga3", surrogate_generations=5),
        "algorithm",
    ),
    "surrogate for too large a population": (
        lambda d: d["algorithm"].update(population=6000, surrogate_generations=5),
        "algorithm.surrogate_generations",
    ),
}


@requires_solver
def test_validate_names_every_problem_at_once(client):
    """A misspelt design-variable path next to an impossible population: both in one answer
    (the path check used to wait until the schema errors were fixed)."""
    study = api_study()
    study["algorithm"]["population"] = -5
    study["design_variables"][0]["path"] = study["design_variables"][0]["path"].replace("position", "positon")
    for route in ("/api/studies/validate", "/api/studies"):
        r = client.post(route, json=study)
        assert r.status_code == 422, r.text
        assert _paths(r) == ["algorithm.population", "design_variables[0].path"], r.json()


@requires_solver
@pytest.mark.parametrize("case", list(BAD_STUDIES))
def test_bad_studies_are_422_with_field_paths(client, case):
    mutate, path = BAD_STUDIES[case]
    r = client.post("/api/studies", json=_with(mutate))
    assert r.status_code == 422, r.text
    paths = _paths(r)
    assert any(p == path or p.startswith(path + ".") or p.startswith(path + "[") for p in paths), (path, r.json())
    assert client.get("/api/studies").json()["total"] == 0
    assert client.get("/healthz").status_code == 200


@requires_solver
def test_oversized_study_names_the_limit(client):
    r = client.post("/api/studies", json=api_study(population=5000, generations=1000))
    assert r.status_code == 422 and "max_study_evaluations" in r.text


def test_oversized_body_is_413(client):
    big = b'{"name": "' + b"x" * (300 * 1024) + b'"}'
    r = client.post("/api/studies", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "max_body_bytes" in r.text
    r = client.post("/api/evaluate", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413

    def chunks():  # no Content-Length: counted as it streams
        for _ in range(40):
            yield b" " * 10_000

    r = client.post("/api/studies", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert client.get("/healthz").status_code == 200


def test_bad_query_parameters_are_422_with_paths(client):
    r = client.get("/api/studies", params={"limit": 0})
    assert r.status_code == 422 and _paths(r) == ["query.limit"]
    r = client.get("/api/studies", params={"status": "sleeping"})
    assert r.status_code == 422 and _paths(r) == ["query.status"]
    assert client.get("/api/studies/0").status_code == 422  # ids start at 1
    assert client.get("/api/studies/123").status_code == 404


def test_unknown_api_paths_are_404_and_wrong_methods_405_with_allow(client):
    # an id that is not a number is no path of the API (not a study with a bad id)
    r = client.get("/api/studies/abc")
    assert r.status_code == 404 and r.json() == {"detail": "no API path /api/studies/abc (see /docs)"}
    assert client.get("/api/nothing").status_code == 404
    # RFC 9110 §15.5.6: 405 names the methods the path has in Allow
    for method, path, allow in [
        ("GET", "/api/studies/validate", "POST"),
        ("PUT", "/api/studies", "GET, HEAD, POST"),
        ("GET", "/api/ride", "POST"),
        ("GET", "/api/studies/7/cancel", "POST"),
        ("POST", "/api/studies/7/pareto", "GET, HEAD"),
    ]:
        r = client.request(method, path)
        assert (r.status_code, r.headers.get("allow")) == (405, allow), (method, path, r.text)
        assert r.json() == {"detail": f"{method} is not allowed on {path} (allowed: {allow})"}
    assert client.get("/").status_code == 200  # the viewer's static files are still served at /
    # RFC 9110 §9.3.2: HEAD is GET without the body, wherever GET is answered
    for path in ("/api/studies", "/healthz", "/api/examples", "/"):
        got, head = client.get(path), client.head(path)
        assert (head.status_code, head.content) == (got.status_code, b""), path
        assert head.headers["content-length"] == got.headers["content-length"], path
    assert client.head("/api/studies/123").status_code == 404 and client.head("/api/nothing").status_code == 404


# ---------------------------------------------------------------- studies CRUD


@requires_solver
def test_submit_list_get_cancel_delete(client):
    r = client.post("/api/studies", json=api_study())
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert r.headers["location"] == f"/api/studies/{sid}"
    named = client.post("/api/studies", json=api_study())  # system by shipped file name
    assert named.status_code == 201
    page = client.get("/api/studies", params={"limit": 1}).json()
    assert page["total"] == 2 and len(page["items"]) == 1 and page["items"][0]["id"] == named.json()["id"]
    detail = client.get(f"/api/studies/{sid}").json()
    assert detail["status"] == "queued" and detail["history"] == [] and detail["eta_s"] is None
    assert len(detail["objective_names"]) == 6 and len(detail["variable_paths"]) == 30
    assert detail["algorithm"] == "nsga2"
    surrogate = client.post("/api/studies", json=api_study(surrogate_generations=5)).json()["id"]
    assert (
        client.get(f"/api/studies/{surrogate}").json()["algorithm"]
        == "nsga2 with quadratic surrogates (5 inner generations)"
    )
    spec = client.get(f"/api/studies/{sid}/spec").json()
    assert isinstance(spec["system"], dict)  # stored with the system inlined
    assert client.get(f"/api/studies/{sid}/pareto").json()["source"] == "none"
    assert client.get(f"/api/studies/{sid}/export.csv").text.startswith("k,feasible,")
    r = client.post(f"/api/studies/{sid}/cancel")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"
    assert client.post(f"/api/studies/{sid}/cancel").status_code == 409
    assert client.delete(f"/api/studies/{sid}").status_code == 204
    r = client.get(f"/api/studies/{sid}")
    assert r.status_code == 404 and r.json()["detail"].startswith(f"study {sid} was deleted on ")
    assert client.delete(f"/api/studies/{sid}").status_code == 404
    newer = client.post("/api/studies", json=api_study()).json()["id"]
    assert newer > sid  # the deleted study's id is not given again


def test_a_study_stored_before_the_submission_rules_still_shows(client):
    """A spec the store holds from before the 2026-12-17 submission rules (bounds past a
    file rule) lost its objective names on GET (the stored spec no longer loaded)."""
    from solver.study import load_study

    spec = load_study(api_study(), base_dir=ROOT / "examples").to_json()
    spec["design_variables"].append({"path": "mounts.LHM.loss_angle_deg", "lower": 2.0, "upper": 120.0})
    assert client.post("/api/studies/validate", json=spec).status_code == 422  # refused as a new submission
    sid = client.app.state.storage.create_study(spec, name="old", owner="local", generations_total=2).id
    r = client.get(f"/api/studies/{sid}")
    assert r.status_code == 200 and len(r.json()["objective_names"]) == 6
    assert r.json()["variable_paths"][-1] == "mounts.LHM.loss_angle_deg"


@requires_solver
def test_queued_studies_per_owner_are_limited(client):
    for _ in range(3):
        assert client.post("/api/studies", json=api_study()).status_code == 201
    r = client.post("/api/studies", json=api_study())
    assert r.status_code == 422 and "max_queued_per_owner" in r.text


def test_non_finite_results_are_sent_as_null(client):
    storage = client.app.state.storage
    sid = storage.create_study({"name": "x", "design_variables": []}, name="x", owner="local", generations_total=2).id
    storage.claim("w")
    storage.record_generation(
        sid,
        "w",
        {"generation": 0, "hypervolume": float("nan"), "F": [[float("inf")]], "X": [[1.0]], "G": [[0.0]], "rank": [0]},
        b"c",
    )
    r = client.get(f"/api/studies/{sid}/generations")
    assert r.status_code == 200
    body = json.loads(r.text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert body[0]["hypervolume"] is None and body[0]["record"]["F"] == [[None]]
    assert client.get(f"/api/studies/{sid}").status_code == 200
    assert client.get(f"/api/studies/{sid}/pareto").json()["source"] == "latest_generation"


# -------------------------------------------------------------------- evaluate


def test_evaluate_a_shipped_system_and_a_bare_document(client):
    r = client.post("/api/evaluate", json={"system": "fwd-diesel-i4.json"})
    assert r.status_code == 200, r.text
    ev = r.json()["evaluation"]
    assert len(ev["modes"]["frequencies_hz"]) == 6 and "tra" in ev and "load_cases" in ev
    r2 = client.post("/api/evaluate", json=SYSTEM)
    assert r2.status_code == 200 and r2.json()["evaluation"]["modes"] == ev["modes"]
    r3 = client.post("/api/evaluate", json={"system": SYSTEM, "settings": {"sweep_rpm": [700, 900, 5]}})
    assert r3.json()["evaluation"]["response"]["sweep"]["rpm"] == [700.0, 750.0, 800.0, 850.0, 900.0]


@pytest.mark.parametrize(
    "body, path",
    [
        ({"system": {**SYSTEM, "powertrain": {**SYSTEM["powertrain"], "mass": -1}}}, "system.powertrain.mass"),
        ({**SYSTEM, "chassis": {**SYSTEM["chassis"], "extra": 1}}, "chassis.extra"),
        ({"system": "fwd-diesel-i4.json", "settings": {"sweep_rpm": [900, 700, 5]}}, "settings.sweep_rpm"),
        ({"system": "fwd-diesel-i4.json", "setings": {}}, "setings"),
        ({"system": "robust-study.json"}, "system"),
    ],
)
def test_evaluate_bad_input_is_422(client, body, path):
    r = client.post("/api/evaluate", json=body)
    assert r.status_code == 422, r.text
    assert any(p.startswith(path) for p in _paths(r)), r.json()


def test_a_falling_sweep_is_named_with_its_values(client):
    # one check for the API and the CLI: models.evaluate.EvaluateSettings
    r = client.post("/api/evaluate", json={"system": "fwd-diesel-i4.json", "settings": {"sweep_rpm": [900, 700, 5]}})
    assert r.status_code == 422
    assert r.json()["detail"] == [
        {"path": "settings.sweep_rpm", "msg": "the first speed must be below the last (got 900 and 700)"}
    ], r.json()


def test_evaluate_request_errors_are_worded_as_the_system_files(client):
    # one line per field, as for a system file (models.spec_errors.format_validation_errors), not
    # one per member of the str | object union or pydantic's "tuple should have ..." text
    for body, errors in [
        ({"system": 5}, ["system: must be a system object or the file name of one (got 5)"]),
        (
            {"system": "fwd-diesel-i4.json", "settings": {"sweep_rpm": [600] * 600}},
            ["settings.sweep_rpm: must have at most 3 entries (got 600)"],
        ),
        (
            {"system": "fwd-diesel-i4.json", "settings": {"sweep_rpm": [600, 1200, 5000]}},
            ["settings.sweep_rpm[2]: must be <= 2000 (got 5000)"],
        ),
    ]:
        r = client.post("/api/evaluate", json=body)
        assert (r.status_code, r.json()["errors"]) == (422, errors)
    r = client.post("/api/studies/validate", json={**api_study(), "system": 5})
    assert (r.status_code, r.json()["errors"]) == (
        422,
        ["system: must be a system object or the file name of one (got 5)"],
    )


def test_examples_health_and_docs(client):
    files = {e["file"]: e for e in client.get("/api/examples").json()}
    assert files["robust-study.json"]["kind"] == "study" and files["fwd-diesel-i4.json"]["kind"] == "system"
    assert client.get("/api/examples/fwd-diesel-i4.json").json()["format"] == "mountopt.system/1"
    assert client.get("/api/examples/..%2Fpyproject.toml").status_code == 404
    health = client.get("/healthz").json()
    assert health["status"] == "ok" and health["database"] == "sqlite" and health["revision"]
    assert client.get("/docs").status_code == 200
    schema = client.get("/openapi.json").json()
    assert "/api/studies/{study_id}/pareto" in schema["paths"] and "StudySpec" in schema["components"]["schemas"]
    tags = {t for p in schema["paths"].values() for op in p.values() for t in op.get("tags", [])}
    assert {"studies", "evaluate", "examples", "health"} <= tags


def test_tokens_when_auth_is_on(tmp_path):
    with make_client(tmp_path, auth=True) as c:
        storage = c.app.state.storage
        writer, reader = storage.create_token("ann"), storage.create_token("bob", read_only=True)
        assert c.get("/api/studies").status_code == 401
        assert c.get("/api/studies", headers={"authorization": "Bearer nope"}).status_code == 401
        assert c.get("/api/studies", headers={"authorization": f"Bearer {reader}"}).status_code == 200
        r = c.post("/api/studies", json={}, headers={"authorization": f"Bearer {reader}"})
        assert r.status_code == 403
        sid = storage.create_study({"name": "a"}, name="a", owner="ann", generations_total=1).id
        assert c.get(f"/api/studies/{sid}", headers={"authorization": f"Bearer {writer}"}).status_code == 200
        assert c.get(f"/api/studies/{sid}", headers={"authorization": f"Bearer {reader}"}).status_code == 404


# ------------------------------------------------------------- with a worker


@requires_solver
def test_end_to_end_with_the_embedded_worker(tmp_path):
    s = Settings(
        db=tmp_path / "e2e.sqlite", database_url=None, heartbeat_interval_s=0.2, stale_timeout_s=5, worker_poll_s=0.05
    )
    with TestClient(create_app(s, workers=1)) as c:
        sid = c.post("/api/studies", json=api_study()).json()["id"]
        deadline = time.time() + 120
        while (status := c.get(f"/api/studies/{sid}").json()["status"]) in ("queued", "running"):
            assert time.time() < deadline
            time.sleep(0.1)
        detail = c.get(f"/api/studies/{sid}").json()
        assert status == "succeeded", detail["error"]
        assert len(detail["history"]) == 3 and detail["progress"] == 1.0
        # population 12 × 3 generations, each design evaluated once (pymoo refills duplicates)
        assert [h["n_evals"] for h in detail["history"]] == [12, 24, 36] and detail["n_evals"] == 36
        pareto = c.get(f"/api/studies/{sid}/pareto").json()
        assert pareto["source"] == "final" and pareto["designs"]
        feasible = [d for d in pareto["designs"] if d["feasible"]]
        names = pareto["objective_names"]
        assert non_dominated([[d["objectives"][n] for n in names] for d in feasible])
        k = pareto["designs"][0]["k"]
        design = c.get(f"/api/studies/{sid}/designs/{k}")
        assert design.status_code == 200 and "evaluation" in design.json()
        assert c.get(f"/api/studies/{sid}/designs/{k}").json() == design.json()  # cached
        exported = c.get(f"/api/studies/{sid}/export.csv").text
        assert len(exported.strip().splitlines()) == len(pareto["designs"]) + 1
        # the same study through `mountopt study run` writes the very same table (one writer,
        # solver/outputs.py; the layouts had differed in order, flags and columns)
        study_file = tmp_path / "stored-study.json"
        study_file.write_text(json.dumps(c.get(f"/api/studies/{sid}/spec").json()))
        from app.cli import main as cli_main

        assert cli_main(["study", "run", str(study_file), "--out", str(tmp_path / "run"), "--quiet"]) == 0
        assert (tmp_path / "run" / "pareto.csv").read_text() == exported.replace("\r\n", "\n")
        gens = c.get(f"/api/studies/{sid}/generations").json()
        assert [g["generation"] for g in gens] == [g["generation"] for g in detail["history"]]
        assert len(gens[0]["record"]["X"]) == 12
        # Any stored design, not only the Pareto ones, has its full evaluation.
        any_design = c.get(f"/api/studies/{sid}/generations/2/designs/5").json()
        assert any_design["x"] == dict(zip(any_design["x"], gens[1]["record"]["X"][5]))
        assert list(any_design["objectives"].values()) == gens[1]["record"]["F"][5]
        assert len(any_design["evaluation"]["modes"]["frequencies_hz"]) == 6
        assert c.get(f"/api/studies/{sid}/generations/2/designs/99").status_code == 404
        assert c.get(f"/api/studies/{sid}/generations/9/designs/0").status_code == 404


# ------------------------------------------------- real processes (CI smoke study)


def _wait_succeeded(http: httpx.Client, sid: int, timeout: float = 180) -> dict:
    deadline = time.time() + timeout
    while True:
        detail = http.get(f"/api/studies/{sid}").json()
        if detail["status"] not in ("queued", "running"):
            return detail
        assert time.time() < deadline, detail
        time.sleep(0.2)


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "MOUNTOPT_DATABASE_URL")}
    env.update(MOUNTOPT_HEARTBEAT_INTERVAL_S="0.5", MOUNTOPT_STALE_TIMEOUT_S="5", MOUNTOPT_WORKER_POLL_S="0.1", **extra)
    return env


@requires_solver
def test_serve_process_runs_the_example_and_a_submitted_study(tmp_path):
    proc, url = start_serve(["--db", str(tmp_path / "serve.sqlite"), "--workers", "2"], _env(), tmp_path)
    try:
        with httpx.Client(base_url=url, timeout=30) as http:
            listed = http.get("/api/studies").json()
            assert listed["total"] == 1 and listed["items"][0]["name"].startswith("Example: the shipped robust study")
            r = http.post("/api/studies", json=api_study())
            assert r.status_code == 201, r.text
            sid = r.json()["id"]
            assert (
                http.post("/api/studies", content=b"{nope", headers={"content-type": "application/json"}).status_code
                == 422
            )
            detail = _wait_succeeded(http, sid)
            assert detail["status"] == "succeeded", detail["error"]
            check_front(http, sid)
            assert _wait_succeeded(http, listed["items"][0]["id"])["status"] == "succeeded"
            assert http.get("/healthz").json()["status"] == "ok"
    finally:
        proc.terminate()
        proc.wait(30)


@requires_solver
@pytest.mark.postgres
def test_api_and_two_worker_processes_on_postgres(pg_url, tmp_path):
    env = _env(DATABASE_URL=pg_url)
    subprocess.run(SERVICE + ["db", "upgrade"], env=env, cwd=tmp_path, check=True, capture_output=True)
    proc, url = start_serve(["--no-worker", "--no-upgrade", "--no-example"], env, tmp_path)
    workers = [
        subprocess.Popen(
            SERVICE + ["worker"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        for _ in range(2)
    ]
    try:
        with httpx.Client(base_url=url, timeout=30) as http:
            ids = [http.post("/api/studies", json=api_study(seed=s)).json()["id"] for s in (1, 2, 3)]
            for sid in ids:
                detail = _wait_succeeded(http, sid)
                assert detail["status"] == "succeeded" and detail["attempts"] == 1, detail
                check_front(http, sid)
            assert http.get("/healthz").json()["database"] == "postgresql"
    finally:
        for p in [*workers, proc]:
            p.terminate()
        for p in [*workers, proc]:
            p.wait(30)


def test_the_viewer_directory_is_served_at_the_root(tmp_path, monkeypatch):
    import app.main as main

    web = tmp_path / "web"
    web.mkdir()
    (web / "index.html").write_text("<html><body>mountopt viewer</body></html>")
    monkeypatch.setattr(main, "WEB_DIR", web)
    with make_client(tmp_path) as c:
        assert "mountopt viewer" in c.get("/").text
        assert c.get("/api/studies").json()["total"] == 0  # the API still wins over the mount
        assert c.get("/healthz").status_code == 200


def test_without_a_viewer_the_root_points_to_the_docs(tmp_path, monkeypatch):
    import app.main as main

    monkeypatch.setattr(main, "WEB_DIR", tmp_path / "missing")
    with make_client(tmp_path) as c:
        r = c.get("/", follow_redirects=False)
        assert r.status_code in (302, 307) and r.headers["location"] == "/docs"


def test_validate_checks_like_a_submission_and_creates_nothing(client):
    ok = client.post("/api/studies/validate", json=api_study())
    assert ok.status_code == 200 and ok.json()["valid"] and ok.json()["variables"] == 30
    bad = api_study()
    bad["design_variables"][0]["path"] = "mounts.NOPE.k0[0]"
    r = client.post("/api/studies/validate", json=bad)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "design_variables[0].path"
    assert client.get("/api/studies").json()["total"] == 0


def test_a_system_by_name_is_a_plain_example_name(client, tmp_path):
    """The API reads no file but the shipped examples: a path (absolute, relative or with
    ..) is refused before any file is touched, so a submission can neither read another file
    nor learn whether it exists (before 2026-12-17 /etc/passwd got "could not read passwd")."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    outside = tmp_path / "copy.json"
    outside.write_text((examples / "fwd-diesel-i4.json").read_text())
    for name in (
        str(outside),
        str(examples / "fwd-diesel-i4.json"),
        "../examples/fwd-diesel-i4.json",
        "/etc/passwd",
        "./fwd-diesel-i4.json",
    ):
        r = client.post("/api/studies/validate", json={**api_study(), "system": name})
        assert r.status_code == 422 and r.json()["errors"] == [
            f"system: {name!r} must be a shipped example name or an inline system"
        ], (name, r.text)
    r = client.post("/api/studies/validate", json={**api_study(), "system": "a" * 256})
    assert r.status_code == 422 and r.json()["errors"] == ["system: a file name of at most 255 characters (got 256)"]
    # a shipped file of the wrong kind: its errors keep their field path (not "(top level)")
    r = client.post("/api/studies/validate", json={**api_study(), "system": "robust-study.json"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "system.format"
    assert r.json()["detail"][0]["msg"].endswith("(in robust-study.json)")
    assert client.post("/api/studies/validate", json={**api_study(), "system": "fwd-diesel-i4.json"}).status_code == 200


def test_every_response_says_its_time_in_the_app(client):
    """Server-Timing (W3C Server Timing, `app;dur=<ms>`) on successes and on errors."""
    import re

    for path, status in (("/healthz", 200), ("/api/studies", 200), ("/api/studies/999999", 404)):
        r = client.get(path)
        assert r.status_code == status
        m = re.fullmatch(r"app;dur=(\d+\.\d\d)", r.headers["server-timing"])
        assert m and 0.0 <= float(m.group(1)) < 60_000.0, r.headers["server-timing"]
