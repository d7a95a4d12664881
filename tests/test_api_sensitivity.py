"""POST /api/studies/{id}/sensitivity and /what-if (app/api/routes/sensitivity.py) as queued
jobs: 202 with the job's URL, polled through queued -> running -> done, the CLI's document
when done; computed by a worker (app/worker.py), requeued when that worker dies; 422 with
field paths, 404 for another owner's study or job, 409 without a front, 429 past the
owner's pending limit. On a SQLite file and on PostgreSQL (the physics checks, which take
seconds each, on SQLite only)."""

from __future__ import annotations

import datetime as dt
import uuid

import pytest
from sqlalchemy import update

from .conftest import PG_ADMIN_URL, _pg_admin_conninfo, requires_solver
from .service_helpers import api_study, make_client

pytestmark = requires_solver


def _pg_database(postgres_available: bool):
    """A fresh PostgreSQL database for the module: (url, drop)."""
    if not postgres_available:
        pytest.skip(f"PostgreSQL not reachable at {PG_ADMIN_URL}")
    import psycopg
    from sqlalchemy.engine import make_url

    name = f"mt_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(_pg_admin_conninfo(), autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')

    def drop() -> None:
        with psycopg.connect(_pg_admin_conninfo(), autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    url = make_url(PG_ADMIN_URL).set(drivername="postgresql+psycopg", database=name)
    return url.render_as_string(hide_password=False), drop


@pytest.fixture(scope="module", params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def env(request, tmp_path_factory):
    """An auth-on app with a succeeded study of ann's (a final front) and a queued one; bob
    may write, carl only read."""
    from app.worker import Worker
    from solver.study import load_study

    drop = None
    if request.param == "sqlite":
        store = tmp_path_factory.mktemp("sens")
    else:
        store, drop = _pg_database(request.getfixturevalue("postgres_available"))
    try:
        with make_client(store, auth=True, submit_rate_limit=0, upgrade=True) as c:
            storage, s = c.app.state.storage, c.app.state.settings
            ann, bob = storage.create_token("ann"), storage.create_token("bob")
            carl = storage.create_token("carl", read_only=True)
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
                "backend": request.param,
                "client": c,
                "spec": spec,
                "ann": {"authorization": f"Bearer {ann}"},
                "bob": {"authorization": f"Bearer {bob}"},
                "carl": {"authorization": f"Bearer {carl}"},
                "done": done,
                "queued": queued,
                "front": front,
            }
    finally:
        if drop is not None:
            drop()


#: The tests that check the physics (seconds each): on SQLite only.
sqlite_only = pytest.mark.parametrize("env", ["sqlite"], indirect=True)


def _post(env, study, route, body, who="ann"):
    return env["client"].post(f"/api/studies/{study}/{route}", json=body, headers=env[who])


def _get(env, url, who="ann"):
    return env["client"].get(url, headers=env[who])


def _worker(env, **kwargs):
    from app.worker import Worker

    c = env["client"]
    return Worker(c.app.state.storage, c.app.state.settings, worker_id=kwargs.pop("worker_id", "w-api"), **kwargs)


def _submitted(env, study, route, body) -> str:
    """Submit; the job's URL (Location), checked against the 202 body."""
    r = _post(env, study, route, body)
    assert r.status_code == 202, r.text
    created = r.json()
    assert created["status"] == "queued" and created["kind"] == route and len(created["id"]) == 24
    assert r.headers["location"] == created["url"] == f"/api/studies/{study}/{route}/{created['id']}"
    return created["url"]


def _finish(env, url, **worker) -> dict:
    """Let a worker compute queued jobs until the job at ``url`` has ended; its GET answer."""
    w = _worker(env, **worker)
    for _ in range(50):
        job = _get(env, url).json()
        if job["status"] in ("done", "failed"):
            return job
        assert w.run_analysis_once(), job
    raise AssertionError(f"{url} did not end")


def _compute(env, study, route, body) -> dict:
    """Submit, poll once while queued, compute, poll: the document."""
    url = _submitted(env, study, route, body)
    queued = _get(env, url)
    assert queued.status_code == 200, queued.text
    assert queued.json()["status"] == "queued" and queued.json()["result"] is None
    job = _finish(env, url)
    assert job["status"] == "done", job
    assert job["attempts"] == 1 and job["errors"] is None and job["finished_at"] >= job["started_at"]
    return job["result"]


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


@sqlite_only
def test_sensitivity_of_the_nominal_design_has_every_metric(env):
    """At the CLI's default, 1024 base samples (fewer let a noisy S1 stray past [-0.1, 1.1])."""
    import time

    url = _submitted(env, env["done"], "sensitivity", {"design": "nominal"})
    job = _get(env, url).json()
    assert job["request"] == {"design": "nominal", "samples": 1024, "seed": None}
    assert job["progress"] == "queued" and job["queued_before"] == 0 and job["started_at"] is None
    started = time.perf_counter()
    job = _finish(env, url)
    elapsed = time.perf_counter() - started
    assert job["status"] == "done", job
    doc = job["result"]
    _check_indices(doc)
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    assert doc["design"]["source"] == "nominal"
    assert doc["samples"]["base"] == 1024
    print(f"sensitivity job at 1024 base samples: {elapsed:.2f} s in the worker (solver {doc['elapsed_s']:.2f} s)")


@sqlite_only
def test_sensitivity_of_pareto_design_k_uses_its_stored_x(env):
    k = env["front"] - 1
    doc = _compute(env, env["done"], "sensitivity", {"design": k, "samples": 1024, "seed": 7})
    _check_indices(doc)
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    stored = env["client"].app.state.storage.pareto_design(env["done"], k).design["x"]
    assert doc["design"]["source"] == "pareto" and doc["design"]["k"] == k
    assert doc["design"]["x"] == pytest.approx(stored)
    assert doc["method"]["seed"] == 7


def test_what_if_with_scale_one_changes_nothing(env):
    doc = _compute(env, env["done"], "what-if", {"design": 0, "scales": {"mounts.LHM.k0": 1.0}, "samples": 128})
    assert doc["format"] == "mountopt.what-if/1"
    assert doc["scales"] == [{"match": "mounts.LHM.k0", "scale": 1.0}]
    assert doc["scaled_parameters"] and set(doc["scaled_parameters"].values()) == {1.0}
    assert [m["metric"] for m in doc["metrics"]] == _metric_labels(env)
    for m in doc["metrics"]:
        for stat in ("mean", "std"):
            assert m[stat]["after"] == m[stat]["before"], (m["metric"], stat)
            assert m[stat]["change"]["value"] == 0


@sqlite_only
def test_what_if_with_a_tighter_tolerance(env):
    body = {"design": "nominal", "scales": {"mounts.LHM.k0": 1.0, "**": 0.5}, "samples": 128, "seed": 1}
    url = _submitted(env, env["done"], "what-if", body)
    job = _finish(env, url)
    assert job["request"] == body, "the scales echoed in their order"
    doc = job["result"]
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
        # nested wildcards would take hours to match: refused at once
        ("what-if", {"scales": {"**" * 10 + "x": 0.5}}, "scales." + "**" * 10 + "x"),
        ("what-if", {"scales": {}}, "scales"),
        ("what-if", {}, "scales"),
        ("what-if", {"scales": {"**": 0.5}, "samples": 16_385}, "samples"),
        ("what-if", {"scales": {"**": 0.5}, "extra": True}, "extra"),
    ],
)
def test_bad_input_is_422_naming_the_field_and_queues_nothing(env, route, body, path):
    from app.orm import Analysis

    storage = env["client"].app.state.storage
    with storage.session(write=False) as s:
        before = s.query(Analysis).count()
    r = _post(env, env["done"], route, body)
    assert r.status_code == 422, r.text
    assert path in _paths(r), r.text
    with storage.session(write=False) as s:
        assert s.query(Analysis).count() == before


def test_nan_is_422_with_its_path(env):
    r = env["client"].post(
        f"/api/studies/{env['done']}/what-if",
        content=b'{"scales": {"**": NaN}}',
        headers={**env["ann"], "content-type": "application/json"},
    )
    assert r.status_code == 422, r.text


@pytest.mark.parametrize("route", ["sensitivity", "what-if"])
def test_another_owners_study_and_job_are_404(env, route):
    body = {"scales": {"**": 0.5}, "samples": 2} if route == "what-if" else {"samples": 4}
    assert _post(env, env["done"], route, body, who="bob").status_code == 404
    assert _post(env, 999_999, route, body).status_code == 404
    assert env["client"].post(f"/api/studies/{env['done']}/{route}", json=body).status_code == 401
    assert _post(env, env["done"], route, body, who="carl").status_code == 403  # a job is a write
    url = _submitted(env, env["done"], route, body)
    assert _get(env, url, who="bob").status_code == 404
    assert _get(env, url, who="carl").status_code == 404
    other = "what-if" if route == "sensitivity" else "sensitivity"
    assert _get(env, url.replace(f"/{route}/", f"/{other}/")).status_code == 404  # a job of the other kind
    assert _get(env, url.replace(f"/{env['done']}/", f"/{env['queued']}/")).status_code == 404  # of another study
    missing = _get(env, f"/api/studies/{env['done']}/{route}/{'0' * 24}")
    assert missing.status_code == 404 and "no " in missing.json()["detail"], missing.text
    assert _get(env, f"/api/studies/{env['done']}/{route}/nope").status_code == 422
    assert _finish(env, url)["status"] == "done"


@pytest.mark.parametrize("route", ["sensitivity", "what-if"])
def test_design_k_without_a_final_front_is_409(env, route):
    body = {"design": 0, **({"scales": {"**": 0.5}, "samples": 16} if route == "what-if" else {"samples": 16})}
    r = _post(env, env["queued"], route, body)
    assert r.status_code == 409, r.text
    assert "front" in r.json()["detail"][0]["msg"], r.text
    url = _submitted(env, env["queued"], route, {**body, "design": "nominal"})
    assert _finish(env, url)["status"] == "done"


def test_the_owners_pending_limit_is_429(env, monkeypatch):
    settings = env["client"].app.state.settings
    monkeypatch.setattr(settings, "max_analyses_per_owner", 2)
    urls = [_submitted(env, env["done"], "what-if", {"scales": {"**": 0.5}, "samples": 2}) for _ in range(2)]
    r = _post(env, env["done"], "sensitivity", {"samples": 4})
    assert r.status_code == 429, r.text
    assert r.headers["retry-after"] == "5"
    assert "max_analyses_per_owner" in r.text and _paths(r) == ["(owner)"]
    assert _post(env, env["done"], "sensitivity", {"samples": 4}, who="bob").status_code == 404  # per owner
    for url in urls:
        assert _finish(env, url)["status"] == "done"
    assert _post(env, env["done"], "sensitivity", {"samples": 4}).status_code == 202  # room again
    _finish(env, _post(env, env["done"], "what-if", {"scales": {"**": 1}, "samples": 2}).json()["url"])


def test_a_job_left_running_by_a_dead_worker_is_computed_again(env):
    from app.analysis_storage import AnalysisStore
    from app.orm import Analysis

    storage = env["client"].app.state.storage
    url = _submitted(env, env["done"], "what-if", {"scales": {"mounts.LHM.k0": 0.5}, "samples": 16, "seed": 3})
    job_id = url.rsplit("/", 1)[1]
    claimed = AnalysisStore(storage).claim("dead-worker")  # the oldest queued job: this one
    assert claimed is not None and claimed.id == job_id and claimed.kind == "what-if"
    assert claimed.options["scales"] == [["mounts.LHM.k0", 0.5]] and claimed.x is None
    running = _get(env, url).json()
    assert running["status"] == "running" and running["attempts"] == 1 and running["queued_before"] is None
    with storage.session() as s:  # the dead worker's heartbeat stopped long ago
        old = dt.datetime.now(dt.timezone.utc) - dt.timedelta(hours=1)
        s.execute(update(Analysis).where(Analysis.id == job_id).values(heartbeat_at=old))
    assert _worker(env).run_once()  # requeues it and, analyses first, computes it
    job = _get(env, url).json()
    assert job["status"] == "done" and job["attempts"] == 2, job
    assert job["result"]["seed"] == 3 and job["result"]["samples"] == 16
    with pytest.raises(Exception, match="not running"):  # the dead worker cannot write it any more
        AnalysisStore(storage).finish(job_id, "dead-worker", {})


def test_a_job_that_keeps_losing_its_worker_fails(env):
    from app.analysis_storage import AnalysisStore
    from app.job_storage import MAX_ATTEMPTS
    from app.orm import Analysis

    storage = env["client"].app.state.storage
    url = _submitted(env, env["done"], "sensitivity", {"samples": 4})
    job_id = url.rsplit("/", 1)[1]
    jobs = AnalysisStore(storage)
    assert jobs.claim("dead").id == job_id
    old = dt.datetime.now(dt.timezone.utc) - dt.timedelta(hours=1)
    with storage.session() as s:
        s.execute(update(Analysis).where(Analysis.id == job_id).values(heartbeat_at=old, attempts=MAX_ATTEMPTS))
    assert jobs.requeue_stale(60) == []
    job = _get(env, url).json()
    assert job["status"] == "failed" and "stopped answering" in job["errors"][0], job


def test_a_failing_computation_is_stored_as_failed(env):
    from app.analysis import AnalysisRefused

    def boom(*_args):
        raise RuntimeError("boom")

    url = _submitted(env, env["done"], "what-if", {"scales": {"**": 0.5}, "samples": 2})
    job = _finish(env, url, analysis=boom)
    assert job["status"] == "failed" and job["result"] is None
    assert job["errors"] == ["computing the what-if: RuntimeError: boom"], job

    def refused(*_args):
        raise AnalysisRefused(422, ["samples: too many", "design: no room"])

    url = _submitted(env, env["done"], "sensitivity", {"samples": 4})
    assert _finish(env, url, analysis=refused)["errors"] == ["samples: too many", "design: no room"]


def test_a_study_worker_computes_queued_jobs_between_its_generations(env):
    """A long study does not hold a job up: its worker takes queued jobs after each generation."""
    from types import SimpleNamespace

    from app.orm import Study
    from app.storage import Claimed, utcnow

    storage = env["client"].app.state.storage
    url = _submitted(env, env["done"], "what-if", {"scales": {"**": 0.5}, "samples": 2})
    states = []

    def one_generation(_study, *, checkpoint, on_generation, should_stop):
        on_generation({"generation": 1, "n_evals": 8, "population": 8}, b"checkpoint")
        states.append(_get(env, url).json()["status"])
        return SimpleNamespace(pareto=[])

    w = _worker(env, worker_id="w-study", load=lambda spec: None, run=one_generation, analysis=lambda *a: {"ok": 1})
    sid = storage.create_study(env["spec"], name="sens: long", owner="ann", generations_total=5).id
    with storage.session() as s:  # claimed by this worker (the module's queued study stays queued)
        row = s.get(Study, sid)
        row.status, row.worker_id, row.heartbeat_at, row.attempts = "running", w.worker_id, utcnow(), 1
    assert w.run_claimed(Claimed(id=sid, name="sens: long", spec=env["spec"], attempts=1)) == "succeeded"
    assert states == ["done"], "computed after the first generation, before the study ended"
    assert _get(env, url).json()["result"] == {"ok": 1}


def test_deleting_the_study_deletes_its_jobs(env):
    storage = env["client"].app.state.storage
    sid = storage.create_study(env["spec"], name="sens: deleted", owner="ann", generations_total=2).id
    url = _submitted(env, sid, "what-if", {"scales": {"**": 0.5}, "samples": 2})
    assert env["client"].delete(f"/api/studies/{sid}", headers=env["ann"]).status_code == 204
    assert _get(env, url).status_code == 404
    assert _worker(env).run_analysis_once() is False


def test_the_routes_are_documented(env):
    paths = env["client"].get("/openapi.json", headers=env["ann"]).json()["paths"]
    for route in ("sensitivity", "what-if"):
        op = paths[f"/api/studies/{{study_id}}/{route}"]["post"]
        assert {"202", "403", "404", "409", "422", "429"} <= set(op["responses"]), op["responses"]
        schema = op["requestBody"]["content"]["application/json"]["schema"]
        assert schema["additionalProperties"] is False
        job = paths[f"/api/studies/{{study_id}}/{route}/{{job_id}}"]["get"]
        assert {"200", "404"} <= set(job["responses"]), job["responses"]


def test_kill_9_a_worker_during_a_job(storage, db_url, tmp_path):
    """A real ``mountopt worker`` process killed while it computes a what-if: the job is left
    running, requeued when its heartbeat goes stale and computed by the next worker."""
    import os
    import signal
    import subprocess
    import time

    from app.analysis_storage import AnalysisStore
    from solver.study import load_study

    from .service_helpers import ROOT, SERVICE

    spec = load_study(api_study(), base_dir=ROOT / "examples").to_json()
    sid = storage.create_study(spec, name="kill-job", owner="local", generations_total=3).id
    jobs = AnalysisStore(storage)
    options = {"samples": 4096, "seed": 2, "scales": [["mounts.*.k0", 0.5]]}
    job_id = jobs.create("what-if", sid, owner="local", design={"source": "nominal"}, x=None, options=options).id
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "MOUNTOPT_DATABASE_URL")}
    env.update(
        DATABASE_URL=db_url,
        MOUNTOPT_HEARTBEAT_INTERVAL_S="0.3",
        MOUNTOPT_STALE_TIMEOUT_S="2.5",
        MOUNTOPT_WORKER_POLL_S="0.1",
    )

    def worker(tag: str) -> subprocess.Popen:
        log = open(tmp_path / f"worker-{tag}.log", "w")  # noqa: SIM115 - the child writes it until it ends
        return subprocess.Popen(SERVICE + ["worker", "-v"], env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)

    def wait_for(status: tuple[str, ...], timeout: float):  # noqa: ANN202
        deadline = time.time() + timeout
        while (row := jobs.get(job_id)).status not in status:
            assert time.time() < deadline, f"the job is still {row.status} after {timeout:g} s"
            time.sleep(0.02)
        return row

    procs = [worker("a")]
    try:
        victim = wait_for(("running", "done", "failed"), 120)
        assert victim.status == "running", "the job ended before it could be killed"
        os.kill(int(victim.worker_id.split(":")[1]), signal.SIGKILL)
        procs[0].wait(10)
        assert jobs.get(job_id).status == "running"  # left behind by the dead worker
        procs.append(worker("b"))
        done = wait_for(("done", "failed"), 300)
        assert done.status == "done" and done.attempts == 2, (done.status, done.error)
        assert done.result["samples"] == 4096 and done.result["seed"] == 2
        assert done.result["scales"] == [{"match": "mounts.*.k0", "scale": 0.5}]
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                p.wait(30)
