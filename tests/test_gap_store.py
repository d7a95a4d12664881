"""The model-gap run contract (app/gap_storage.py docstring), on a SQLite file and on
PostgreSQL: atomic claims, guarded writes, stale requeue, owners and the pending quota; and a
worker that runs a stored run (the workflow replaced by a stand-in, so this file is quick:
tests/test_gap_interfaces.py and tests/test_faults.py run the real one)."""

from __future__ import annotations

import datetime as dt
import time

import pytest

from app.gap_storage import MAX_ATTEMPTS, GapRunStore
from app.settings import Settings
from app.storage import LostClaim, NotFound, QuotaExceeded, Storage
from app.worker import Worker

from .conftest import at_once

MEASUREMENT = {"format": "mountopt.measurement/1", "name": "m", "channels": [{"x": 1.0}]}


@pytest.fixture
def runs(storage):
    return GapRunStore(storage)


def _queue(runs: GapRunStore, n: int, owner: str = "local") -> list[str]:
    return [runs.create(MEASUREMENT, name=f"m{i}", owner=owner).id for i in range(n)]


class TestGapRunContract:
    def test_create_get_page(self, runs):
        ids = _queue(runs, 3)
        run = runs.get(ids[0])
        assert run.status == "queued" and run.progress == "queued" and run.measurement == MEASUREMENT
        assert len(run.id) == 24 and int(run.id, 16) >= 0 and run.created_at.tzinfo is not None
        page, total = runs.page(limit=2)
        assert total == 3 and [r.id for r in page] == [ids[2], ids[1]]  # newest first
        with pytest.raises(NotFound):
            runs.get("0" * 24)
        with pytest.raises(NotFound):
            runs.get(ids[0], owner="someone-else")

    def test_claim_is_atomic_between_threads(self, runs, db_url):
        ids = _queue(runs, 6)

        def claim_all(store: Storage, i: int) -> list[str]:
            got, mine = [], GapRunStore(store)
            while (c := mine.claim(f"worker-{i}")) is not None:
                got.append(c.id)
            return got

        got = at_once(db_url, 2, claim_all)
        assert sorted(got[0] + got[1]) == sorted(ids), got  # each run claimed exactly once
        for i, mine in enumerate(got):
            for run_id in mine:
                row = runs.get(run_id)
                assert row.status == "running" and row.worker_id == f"worker-{i}" and row.attempts == 1

    def test_claim_order_and_guarded_writes(self, runs):
        assert runs.claim("w") is None
        first, second = _queue(runs, 2)
        claimed = runs.claim("w1")
        assert claimed.id == first and claimed.measurement == MEASUREMENT and claimed.attempts == 1
        with pytest.raises(LostClaim):  # a queued run cannot be finished without a claim
            runs.finish(second, "w1", {"verdict": "none"})
        for other in (
            lambda: runs.finish(first, "w2", {}),
            lambda: runs.fail(first, "w2", "x"),
            lambda: runs.beat(first, "w2", "fitting"),
        ):
            with pytest.raises(LostClaim):  # only the claiming worker writes a running run
                other()
        runs.beat(first, "w1", "fitting " + "x" * 1000)
        assert runs.get(first).progress.startswith("fitting") and len(runs.get(first).progress) == 500
        runs.finish(first, "w1", {"verdict": "effect", "chi2": float("nan")})
        row = runs.get(first)
        assert (row.status, row.verdict, row.progress) == ("done", "effect", "done")
        assert row.report == {"verdict": "effect", "chi2": None} and row.finished_at is not None
        with pytest.raises(LostClaim):  # done is final
            runs.fail(first, "w1", "late")
        runs.claim("w1")
        runs.fail(second, "w1", "ValueError: bad")
        assert runs.get(second).status == "failed" and runs.get(second).error == "ValueError: bad"

    def test_stale_heartbeat_requeues_for_a_new_attempt(self, runs):
        a, b = _queue(runs, 2)
        runs.claim("dead")
        runs.claim("alive")
        assert runs.requeue_stale(60.0) == []  # fresh heartbeats stay running
        later = dt.datetime.now(dt.timezone.utc) + dt.timedelta(seconds=120)
        assert sorted(runs.requeue_stale(60.0, now=later)) == sorted([a, b])
        assert runs.get(a).status == "queued" and runs.get(a).worker_id is None
        with pytest.raises(LostClaim):  # the old worker wakes up: it must drop the run
            runs.finish(a, "dead", {"verdict": "none"})
        again = runs.claim("next")
        assert again.id == a and again.attempts == 2

    def test_a_run_that_keeps_losing_its_worker_fails_after_max_attempts(self, runs):
        (run_id,) = _queue(runs, 1)
        clock = dt.datetime.now(dt.timezone.utc)
        for attempt in range(1, MAX_ATTEMPTS + 1):
            assert runs.claim(f"w{attempt}").attempts == attempt
            clock += dt.timedelta(seconds=120)  # the worker dies: its heartbeat goes stale
            requeued = runs.requeue_stale(60.0, now=clock)
            assert requeued == ([run_id] if attempt < MAX_ATTEMPTS else [])
        row = runs.get(run_id)
        assert row.status == "failed" and f"each of {MAX_ATTEMPTS} attempts" in row.error
        assert runs.claim("w-next") is None  # not run again

    def test_a_report_without_a_verdict_stores_none(self, runs):
        (run_id,) = _queue(runs, 1)
        runs.claim("w")
        runs.finish(run_id, "w", {"updated_system": {}})
        assert runs.get(run_id).verdict is None

    def test_delete_takes_the_run_from_its_worker(self, runs):
        run_id, keep = _queue(runs, 2)
        runs.claim("w")
        with pytest.raises(NotFound):
            runs.delete(run_id, owner="someone-else")
        runs.delete(run_id)
        with pytest.raises(NotFound):
            runs.get(run_id)
        with pytest.raises(LostClaim):
            runs.beat(run_id, "w")
        assert runs.get(keep).status == "queued"

    def test_pending_quota_per_owner(self, runs):
        for _ in range(2):
            runs.create(MEASUREMENT, name="m", owner="ann", max_pending=2)
        with pytest.raises(QuotaExceeded, match="max_gap_runs_per_owner"):
            runs.create(MEASUREMENT, name="m", owner="ann", max_pending=2)
        runs.create(MEASUREMENT, name="m", owner="bob", max_pending=2)
        claimed = runs.claim("w")  # ann's first one runs: still pending
        with pytest.raises(QuotaExceeded):
            runs.create(MEASUREMENT, name="m", owner="ann", max_pending=2)
        runs.finish(claimed.id, "w", {"verdict": "none"})
        runs.create(MEASUREMENT, name="m", owner="ann", max_pending=2)
        page, total = runs.page(owner="bob")
        assert total == 1 and page[0].owner == "bob"

    def test_pending_quota_holds_under_simultaneous_submissions(self, runs, db_url):
        results = at_once(
            db_url, 6, lambda store, i: GapRunStore(store).create(MEASUREMENT, name="m", owner="ann", max_pending=2)
        )
        refused = [r for r in results if isinstance(r, QuotaExceeded)]
        assert (len(results) - len(refused), len(refused)) == (2, 4) and runs.page(owner="ann")[1] == 2

    def test_a_worker_runs_gap_runs_before_studies(self, storage, runs):
        storage.create_study({"format": "mountopt.study/1"}, name="s", owner="local", generations_total=1)
        ok, bad = _queue(runs, 2)
        seen: list[dict] = []

        def gap(measurement, progress):  # noqa: ANN001 - the workflow's stand-in
            progress("screening 3 candidates")
            seen.append(measurement)
            if len(seen) == 2:
                raise ValueError("the stand-in refuses the second run")
            return {"verdict": "none", "updated_system": {}}

        settings = Settings(database_url="sqlite://", heartbeat_interval_s=0.05, stale_timeout_s=1.0)
        worker = Worker(
            storage,
            settings,
            worker_id="w",
            gap=gap,
            load=lambda spec: None,
            run=lambda *a, **k: pytest.fail("a study ran before the queued gap runs"),
        )
        assert worker.run_once() and worker.run_once()
        assert seen == [MEASUREMENT, MEASUREMENT]
        assert runs.get(ok).status == "done" and runs.get(ok).report["verdict"] == "none"
        failed = runs.get(bad)
        assert (
            failed.status == "failed"
            and failed.error == "the run failed: ValueError: the stand-in refuses the second run"
        )
        assert storage.list_studies()[0][0].status == "queued"

    def test_a_run_deleted_while_it_runs_stops_at_its_next_progress_report(self, storage, runs):
        (run_id,) = _queue(runs, 1)
        reached = []

        def gap(measurement, progress):  # noqa: ANN001 - the workflow's stand-in
            progress("localised")
            runs.delete(run_id)  # someone deletes the run meanwhile: the next heartbeat sees it
            time.sleep(0.3)
            progress("fitting candidates (step 1)")
            reached.append("the end")  # not reached: the report above raised LostClaim
            return {"verdict": "none"}

        settings = Settings(database_url="sqlite://", heartbeat_interval_s=0.05, stale_timeout_s=1.0)
        worker = Worker(storage, settings, worker_id="w", gap=gap)
        assert worker.run_gap_claimed(runs.claim("w")) == "lost"
        assert reached == [] and runs.page()[1] == 0
