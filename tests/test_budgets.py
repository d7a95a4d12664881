"""Budgets that hold: the evaluation limit and the ETA count the surrogate's inner search,
a cancel takes effect inside a generation, and a study stopped inside one resumes exactly
as it would have run on."""

from __future__ import annotations

import datetime as dt
import json
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from solver.runner import run_study
from solver.study import evaluation_count, load_study

from .conftest import requires_solver
from .study_helpers import small_study

JSON = {"content-type": "application/json"}


def test_the_limit_counts_the_surrogates_inner_search(tmp_path):
    # inside every other limit: 5000 × 2 × 200 = 2,000,000 robust evaluations, the default limit
    study = small_study(population=5000, generations=200, samples=2, surrogate_generations=200, surrogate_population=2)
    count = evaluation_count(load_study(study).spec)
    # the surrogate search screens its start (10 populations) and each later generation's new
    # designs (at most the inner population) at the nominal parameters, one system each
    assert count == {"physics": 2_000_000, "screen": 10 * 5000 + 199 * 2 * 5000, "surrogate": 200 * 200 * 2 * 5000}
    with TestClient(
        create_app(Settings(db=tmp_path / "b.sqlite", database_url=None), reaper=False), raise_server_exceptions=False
    ) as client:
        r = client.post("/api/studies/validate", content=json.dumps(study), headers=JSON)
        assert r.status_code == 422, r.text
        item = r.json()["detail"][0]
        assert item["path"] == "algorithm.surrogate_generations"
        assert "404,040,000 evaluations exceeds the limit max_study_evaluations" in item["msg"]
        plain = small_study(population=5000, generations=200, samples=2)
        assert client.post("/api/studies/validate", content=json.dumps(plain), headers=JSON).status_code == 200


def test_the_eta_waits_for_a_generation_with_the_surrogates_work():
    start = dt.datetime(2026, 1, 1, 12, 0, 0)
    history = [{"created_at": start + dt.timedelta(seconds=10)}]
    from app.api.routes.studies import _eta

    def row(**algorithm):
        return SimpleNamespace(
            status="running", generations_total=10, generations_done=1, started_at=start, spec={"algorithm": algorithm}
        )

    assert _eta(row(), history) == 90.0  # plain NSGA-II: generation 0 is a fair measure
    assert _eta(row(surrogate_generations=200), history) is None  # it had no inner search
    assert _eta(row(prescreen=4), history) is None
    later = history + [{"created_at": start + dt.timedelta(seconds=70)}]
    assert _eta(row(surrogate_generations=200), later) == 9 * 60.0


def _front(result):
    return (
        np.array([list(p.x.values()) for p in result.pareto]),
        np.array([list(p.objectives.values()) for p in result.pareto]),
    )


@requires_solver
@pytest.mark.parametrize("algorithm, stop_at", [({}, 2), ({"surrogate_generations": 5}, 3)])
def test_a_stop_inside_a_generation_resumes_identically(algorithm, stop_at):
    """``stop_at``: the call of should_stop after generation 2 that says stop: 2 is the
    physics check of generation 3, 3 the surrogate's third inner generation in it."""
    study = load_study(small_study(population=12, generations=3, samples=4, **algorithm))
    checkpoints: list[bytes] = []
    baseline = run_study(study, on_generation=lambda r, blob: checkpoints.append(blob))
    seen: list[int] = []
    calls = [0]

    def should_stop() -> bool:
        if len(seen) < 2:  # generations 1 and 2 run through
            return False
        calls[0] += 1
        return calls[0] >= stop_at

    stored: list[bytes] = []
    out = run_study(
        study, on_generation=lambda r, blob: (seen.append(r.generation), stored.append(blob)), should_stop=should_stop
    )
    assert out is None and seen == [1, 2] and calls[0] == stop_at  # stopped inside generation 3
    resumed = run_study(study, checkpoint=stored[-1])
    for a, b in zip(_front(baseline), _front(resumed)):
        np.testing.assert_array_equal(a, b)


@requires_solver
def test_cancel_takes_effect_within_5_s_inside_a_long_generation(tmp_path):
    """A generation of a surrogate's long inner search (and many physics chunks): before,
    the cancel waited for its end."""
    from app.storage import Storage
    from app.worker import Worker
    from app.main import open_storage

    settings = Settings(db=tmp_path / "c.sqlite", database_url=None, heartbeat_interval_s=5.0, stale_timeout_s=60)
    storage: Storage = open_storage(settings, upgrade=True)
    try:
        spec = load_study(small_study(population=3000, generations=3, samples=2, surrogate_generations=200)).to_json()
        sid = storage.create_study(spec, name="long inner search", owner="local", generations_total=3).id
        worker = Worker(storage, settings, worker_id="w-cancel")
        t = threading.Thread(target=worker.run_once)
        t.start()
        deadline = time.monotonic() + 300
        while storage.get_study(sid).generations_done < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert storage.get_study(sid).generations_done == 1
        time.sleep(1.0)  # well inside generation 1's inner search
        asked = time.monotonic()
        assert storage.request_cancel(sid) == "running"
        while storage.get_study(sid).status == "running" and time.monotonic() - asked < 60:
            time.sleep(0.05)
        took = time.monotonic() - asked
        row = storage.get_study(sid)
        assert row.status == "cancelled", row.status
        assert took < 5.0, took
        assert row.generations_done == 1  # the generation cut short left nothing behind
        t.join(60)
    finally:
        storage.dispose()


def test_the_list_reads_a_running_studys_algorithm_without_its_spec(tmp_path, db_url):
    from app.main import open_storage

    settings = Settings(db=tmp_path / "unused.sqlite", database_url=db_url)
    storage = open_storage(settings, upgrade=True)
    try:
        spec = {"name": "x", "algorithm": {"population": 8, "surrogate_generations": 20}}
        sid = storage.create_study(spec, name="x", owner="local", generations_total=3).id
        assert storage.algorithms([sid]) == {sid: spec["algorithm"]}
        (row,), total = storage.list_studies(with_spec=False)
        assert total == 1 and row.id == sid
    finally:
        storage.dispose()
