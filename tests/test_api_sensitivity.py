"""POST /api/studies/{id}/sensitivity and /what-if (app/api/routes/sensitivity.py): the CLI's
documents of a stored study's nominal design or final Pareto design k, computed in the
compute pool; 422 with field paths, 404 for another owner's study, 409 without a front."""

from __future__ import annotations

import pytest

from .conftest import requires_solver
from .service_helpers import api_study, make_client

pytestmark = requires_solver


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """An auth-on app with a succeeded study of ann's (a final front) and a queued one."""
    from app.worker import Worker
    from solver.study import load_study

    with make_client(tmp_path_factory.mktemp("sens"), auth=True, submit_rate_limit=0) as c:
        storage, s = c.app.state.storage, c.app.state.settings
        ann, bob = storage.create_token("ann"), storage.create_token("bob", read_only=True)
        spec = load_study(api_study(population=8, generations=2), base_dir=s.examples_path()).to_json()
        spec["uncertainty"]["samples"] = 2
        spec["settings"]["reevaluation_samples"] = 4
        done = storage.create_study(spec, name="sens: done", owner="ann", generations_total=2).id
        Worker(storage, s, worker_id="sens").run_once()
        assert storage.get_study(done).status == "succeeded", storage.get_study(done).error
        queued = storage.create_study(spec, name="sens: queued", owner="ann", generations_total=2).id
        front = len(storage.pareto(done))
        assert front >= 1
        yield {
            "client": c,
            "ann": {"authorization": f"Bearer {ann}"},
            "bob": {"authorization": f"Bearer {bob}"},
            "done": done,
            "queued": queued,
            "front": front,
        }


def _post(env, study, route, body, who="ann"):
    return env["client"].post(f"/api/studies/{study}/{route}", json=body, headers=env[who])


def _paths(r) -> list[str]:
    return [d["path"] for d in r.json()["detail"]]


def _check_indices(doc: dict) -> None:
    assert doc["format"] == "mountopt.sensitivity/1"
    assert doc["metrics"], doc
    for m in doc["metrics"]:
        n = len(m["parameters"])
        assert n > 0
        for key in ("S1", "ST", "S1_conf", "ST_conf"):
            assert len(m[key]) == n, (m["metric"], key)
        for level in ("groups", "tolerances"):
            assert len(m[level]["S1"]) == len(m[level]["ST"]) == len(m[level]["names"]) > 0
        for block in (m, m["groups"], m["tolerances"]):
            for key in ("S1", "ST"):
                for v, conf in zip(block[key], block[key + "_conf"]):
                    # a heavy-tailed metric's estimate (the TRA index of a Pareto design of this small
                    # study) strays past [0, 1] by up to its own interval (docs/sensitivity.md)
                    assert v is not None and -0.1 - conf <= v <= 1.1 + conf, (m["metric"], key, v, conf)


def _metric_labels(env) -> list[str]:
    from solver.robust import RobustEvaluator
    from solver.sensitivity import metric_labels
    from solver.study import load_study

    row = env["client"].app.state.storage.get_study(env["done"])
    return metric_labels(RobustEvaluator(load_study(row.spec, stored=True)))


def test_sensitivity_of_the_nominal_design_has_every_metric(env):
    """At the CLI's default, 1024 base samples (fewer let a noisy S1 stray past [-0.1, 1.1])."""
    import time

    started = time.perf_counter()
    r = _post(env, env["done"], "sensitivity", {"design": "nominal"})
    elapsed = time.perf_counter() - started
    assert r.status_code == 200, r.text
    doc = r.json()
    _check_indices(doc)
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    assert doc["design"]["source"] == "nominal"
    assert doc["samples"]["base"] == 1024
    print(f"POST /sensitivity at 1024 base samples: {elapsed:.2f} s (solver {doc['elapsed_s']:.2f} s)")


def test_sensitivity_of_pareto_design_k_uses_its_stored_x(env):
    k = env["front"] - 1
    r = _post(env, env["done"], "sensitivity", {"design": k, "samples": 1024, "seed": 7})
    assert r.status_code == 200, r.text
    doc = r.json()
    _check_indices(doc)
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    stored = env["client"].app.state.storage.pareto_design(env["done"], k).design["x"]
    assert doc["design"]["source"] == "pareto" and doc["design"]["k"] == k
    assert doc["design"]["x"] == pytest.approx(stored)
    assert doc["method"]["seed"] == 7


def test_what_if_with_scale_one_changes_nothing(env):
    r = _post(env, env["done"], "what-if", {"design": 0, "scales": {"mounts.LHM.k0": 1.0}, "samples": 128})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["format"] == "mountopt.what-if/1"
    assert doc["scales"] == [{"match": "mounts.LHM.k0", "scale": 1.0}]
    assert doc["scaled_parameters"] and set(doc["scaled_parameters"].values()) == {1.0}
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    for m in doc["metrics"]:
        for stat in ("mean", "std"):
            assert m[stat]["after"] == m[stat]["before"], (m["metric"], stat)
            assert m[stat]["change"]["value"] == 0


def test_what_if_with_a_tighter_tolerance(env):
    r = _post(env, env["done"], "what-if", {"design": "nominal", "scales": {"**": 0.5}, "samples": 128, "seed": 1})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["seed"] == 1 and doc["samples"] == 128
    assert any(m["std"]["after"]["value"] < m["std"]["before"]["value"] for m in doc["metrics"])


@pytest.mark.parametrize(
    ("route", "body", "path"),
    [
        ("sensitivity", {"zzz": 1}, "zzz"),
        ("sensitivity", {"design": "best"}, "design"),
        ("sensitivity", {"design": -1}, "design"),
        ("what-if", {"design": True, "scales": {"**": 0.5}}, "design"),
        ("sensitivity", {"design": 10_000}, "design"),
        ("sensitivity", {"samples": 1000}, "samples"),
        ("sensitivity", {"samples": 2048}, "samples"),
        ("sensitivity", {"seed": -1}, "seed"),
        ("what-if", {"scales": {"mounts.LHM.k0": -0.5}}, "scales.mounts.LHM.k0"),
        ("what-if", {"scales": {"mounts.NOPE.k0": 0.5}}, "scales.mounts.NOPE.k0"),
        ("what-if", {"scales": {}}, "scales"),
        ("what-if", {}, "scales"),
        ("what-if", {"scales": {"**": 0.5}, "samples": 16_385}, "samples"),
        ("what-if", {"scales": {"**": 0.5}, "extra": True}, "extra"),
    ],
)
def test_bad_input_is_422_naming_the_field(env, route, body, path):
    r = _post(env, env["done"], route, body)
    assert r.status_code == 422, r.text
    assert path in _paths(r), r.text


def test_nan_is_422_with_its_path(env):
    r = env["client"].post(
        f"/api/studies/{env['done']}/what-if",
        content=b'{"scales": {"**": NaN}}',
        headers={**env["ann"], "content-type": "application/json"},
    )
    assert r.status_code == 422, r.text


@pytest.mark.parametrize("route", ["sensitivity", "what-if"])
def test_another_owners_study_is_404(env, route):
    body = {"scales": {"**": 0.5}} if route == "what-if" else {}
    assert _post(env, env["done"], route, body, who="bob").status_code == 404
    assert _post(env, 999_999, route, body).status_code == 404
    assert env["client"].post(f"/api/studies/{env['done']}/{route}", json=body).status_code == 401


@pytest.mark.parametrize("route", ["sensitivity", "what-if"])
def test_design_k_without_a_final_front_is_409(env, route):
    body = {"design": 0, **({"scales": {"**": 0.5}, "samples": 16} if route == "what-if" else {"samples": 16})}
    r = _post(env, env["queued"], route, body)
    assert r.status_code == 409, r.text
    assert "front" in r.json()["detail"][0]["msg"], r.text
    nominal = {**body, "design": "nominal"}
    assert _post(env, env["queued"], route, nominal).status_code == 200


def test_a_full_pool_is_429_with_retry_after(env, monkeypatch):
    from app.compute import PoolBusy

    async def busy(*_args):
        raise PoolBusy(4)

    monkeypatch.setattr(env["client"].app.state.compute, "run", busy)
    r = _post(env, env["done"], "sensitivity", {"samples": 16})
    assert r.status_code == 429, r.text
    assert r.headers["retry-after"] == "10"
    assert "max_pending_rides" in r.text


def test_the_routes_are_documented(env):
    paths = env["client"].get("/openapi.json", headers=env["ann"]).json()["paths"]
    for route in ("sensitivity", "what-if"):
        op = paths[f"/api/studies/{{study_id}}/{route}"]["post"]
        assert {"200", "404", "409", "422", "429"} <= set(op["responses"]), op["responses"]
        schema = op["requestBody"]["content"]["application/json"]["schema"]
        assert schema["additionalProperties"] is False
