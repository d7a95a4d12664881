"""The job store contract (app/job_storage.py docstring) for both kinds of job, model-gap runs
(app/gap_storage.py) and sensitivity and what-if jobs (app/analysis_storage.py), on a SQLite
file and on PostgreSQL: atomic claims, guarded writes, stale requeue, deletes, owners and the
pending quota; what a model-gap run has of its own (its page, its verdict); and a worker that
runs a stored run (the workflow replaced by a stand-in, so this file is quick:
tests/test_gap_interfaces.py and tests/test_faults.py run the real one, and
tests/test_api_sensitivity.py the analyses)."""

from __future__ import annotations

import datetime as dt
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pytest
from sqlalchemy import func, select

from app.analysis_storage import AnalysisStore
from app.gap_storage import GapRunStore
from app.job_storage import MAX_ATTEMPTS, JobStore
from app.settings import Settings
from app.storage import LostClaim, NotFound, QuotaExceeded, Storage
from app.worker import Worker

from .conftest import at_once

MEASUREMENT = {"format": "mountopt.measurement/1", "name": "m", "channels": [{"x": 1.0}]}
OPTIONS = {"samples": 4, "seed": 7, "scales": [["mounts.*.k0", 0.5]]}


@dataclass(frozen=True)
class Kind:
    """One kind of job under the shared contract: how to queue one, what its claimer reads
    back, where its result lands, and how it is deleted."""

    store: Callable[[Storage], JobStore]
    queue: Callable[[JobStore, str, int | None], str]  # (store, owner, max_pending) -> job id
    input_of: Callable[[Any], Any]  # a claimed job's (or a row's) input
    input: Any
    stored_result: Callable[[Any], Any]  # a row's result column
    remove: Callable[[JobStore, str], None]  # delete the job (an analysis: with its study)


def _study(storage: Storage, owner: str) -> int:
    return storage.create_study({"format": "mountopt.study/1"}, name="s", owner=owner, generations_total=1).id


def _queue_analysis(jobs: JobStore, owner: str, max_pending: int | None) -> str:
    assert isinstance(jobs, AnalysisStore)
    sid = _study(jobs.storage, owner)  # a study of its own: deleting one job keeps the others
    design = {"source": "nominal"}
    return jobs.create("what-if", sid, owner=owner, design=design, x=None, options=OPTIONS, max_pending=max_pending).id


KINDS = {
    "gap": Kind(
        store=GapRunStore,
        queue=lambda runs, owner, max_pending: (
            runs.create(MEASUREMENT, name="m", owner=owner, max_pending=max_pending).id
        ),
        input_of=lambda job: job.measurement,
        input=MEASUREMENT,
        stored_result=lambda row: row.report,
        remove=lambda runs, run_id: runs.delete(run_id),
    ),
    "analysis": Kind(
        store=AnalysisStore,
        queue=_queue_analysis,
        input_of=lambda job: (job.kind, job.design, job.x, job.options),
        input=("what-if", {"source": "nominal"}, None, OPTIONS),
        stored_result=lambda row: row.result,
        remove=lambda jobs, job_id: jobs.storage.delete_study(jobs.get(job_id).study_id),
    ),
}


@pytest.fixture(params=list(KINDS))
def kind(request) -> Kind:
    return KINDS[request.param]


@pytest.fixture
def jobs(storage, kind) -> JobStore:
    return kind.store(storage)


@pytest.fixture
def runs(storage):
    return GapRunStore(storage)


def _queue(runs: GapRunStore, n: int, owner: str = "local") -> list[str]:
    return [runs.create(MEASUREMENT, name=f"m{i}", owner=owner).id for i in range(n)]


def _jobs_of(jobs: JobStore, owner: str) -> int:
    """How many jobs of this kind ``owner`` has, in any state."""
    with jobs.storage.session(write=False) as s:
        return int(s.scalar(select(func.count()).select_from(jobs.model).where(jobs.model.owner == owner)))


class TestJobStoreContract:
    """Every kind of job through the one store (app/job_storage.py), on every backend."""

    def _queue(self, kind: Kind, jobs: JobStore, n: int, owner: str = "local") -> list[str]:
        return [kind.queue(jobs, owner, None) for _ in range(n)]

    def test_create_and_get(self, kind, jobs):
        ids = self._queue(kind, jobs, 3)
        job = jobs.get(ids[0])
        assert job.status == "queued" and job.progress == "queued" and kind.input_of(job) == kind.input
        assert job.attempts == 0 and job.worker_id is None and kind.stored_result(job) is None
        assert len(job.id) == 24 and int(job.id, 16) >= 0 and job.created_at.tzinfo is not None
        assert len(set(ids)) == 3 and [jobs.queued_before(jobs.get(i)) for i in ids] == [0, 1, 2]
        with pytest.raises(NotFound):
            jobs.get("0" * 24)
        with pytest.raises(NotFound):
            jobs.get(ids[0], owner="someone-else")
        assert jobs.get(ids[0], owner="local").id == ids[0]

    def test_claim_is_atomic_between_threads(self, kind, jobs, db_url):
        ids = self._queue(kind, jobs, 6)

        def claim_all(store: Storage, i: int) -> list[str]:
            got, mine = [], kind.store(store)
            while (c := mine.claim(f"worker-{i}")) is not None:
                got.append(c.id)
            return got

        got = at_once(db_url, 2, claim_all)
        assert sorted(got[0] + got[1]) == sorted(ids), got  # each job claimed exactly once
        for i, mine in enumerate(got):
            for job_id in mine:
                row = jobs.get(job_id)
                assert row.status == "running" and row.worker_id == f"worker-{i}" and row.attempts == 1

    def test_claim_order_and_guarded_writes(self, kind, jobs):
        assert jobs.claim("w") is None
        first, second = self._queue(kind, jobs, 2)
        claimed = jobs.claim("w1")
        assert claimed.id == first and kind.input_of(claimed) == kind.input and claimed.attempts == 1
        assert jobs.get(first).progress == jobs.claim_progress and jobs.queued_before(jobs.get(second)) == 0
        with pytest.raises(LostClaim):  # a queued job cannot be finished without a claim
            jobs.finish(second, "w1", {"verdict": "none"})
        for other in (
            lambda: jobs.finish(first, "w2", {}),
            lambda: jobs.fail(first, "w2", "x"),
            lambda: jobs.beat(first, "w2", "fitting"),
        ):
            with pytest.raises(LostClaim):  # only the claiming worker writes a running job
                other()
        jobs.beat(first, "w1", "fitting " + "x" * 1000)
        assert jobs.get(first).progress.startswith("fitting") and len(jobs.get(first).progress) == 500
        jobs.finish(first, "w1", {"verdict": "effect", "chi2": float("nan")})
        row = jobs.get(first)
        assert (row.status, row.progress, row.error) == ("done", "done", None) and row.finished_at is not None
        assert kind.stored_result(row) == {"verdict": "effect", "chi2": None}  # JSON-safe
        with pytest.raises(LostClaim):  # done is final
            jobs.fail(first, "w1", "late")
        jobs.claim("w1")
        jobs.fail(second, "w1", "ValueError: bad")
        row = jobs.get(second)
        assert (row.status, row.progress, row.error) == ("failed", "failed", "ValueError: bad")
        assert kind.stored_result(row) is None

    def test_stale_heartbeat_requeues_for_a_new_attempt(self, kind, jobs):
        a, b = self._queue(kind, jobs, 2)
        jobs.claim("dead")
        jobs.claim("alive")
        assert jobs.requeue_stale(60.0) == []  # fresh heartbeats stay running
        later = dt.datetime.now(dt.timezone.utc) + dt.timedelta(seconds=120)
        assert sorted(jobs.requeue_stale(60.0, now=later)) == sorted([a, b])
        assert jobs.get(a).status == "queued" and jobs.get(a).worker_id is None
        with pytest.raises(LostClaim):  # the old worker wakes up: it must drop the job
            jobs.finish(a, "dead", {"verdict": "none"})
        again = jobs.claim("next")
        assert again.id == a and again.attempts == 2

    def test_a_job_that_keeps_losing_its_worker_fails_after_max_attempts(self, kind, jobs):
        (job_id,) = self._queue(kind, jobs, 1)
        clock = dt.datetime.now(dt.timezone.utc)
        for attempt in range(1, MAX_ATTEMPTS + 1):
            assert jobs.claim(f"w{attempt}").attempts == attempt
            clock += dt.timedelta(seconds=120)  # the worker dies: its heartbeat goes stale
            requeued = jobs.requeue_stale(60.0, now=clock)
            assert requeued == ([job_id] if attempt < MAX_ATTEMPTS else [])
        row = jobs.get(job_id)
        assert row.status == "failed" and f"each of {MAX_ATTEMPTS} attempts" in row.error
        assert jobs.claim("w-next") is None  # not run again

    def test_a_deleted_job_is_taken_from_its_worker(self, kind, jobs):
        job_id, keep = self._queue(kind, jobs, 2)
        jobs.claim("w")
        kind.remove(jobs, job_id)
        with pytest.raises(NotFound):
            jobs.get(job_id)
        with pytest.raises(LostClaim):
            jobs.beat(job_id, "w")
        assert jobs.get(keep).status == "queued"

    def test_pending_quota_per_owner(self, kind, jobs):
        for _ in range(2):
            kind.queue(jobs, "ann", 2)
        with pytest.raises(QuotaExceeded, match=jobs.quota_setting) as refused:
            kind.queue(jobs, "ann", 2)
        assert refused.value.limit == 2 and f"already has 2 {jobs.nouns} queued or running" in str(refused.value)
        kind.queue(jobs, "bob", 2)
        claimed = jobs.claim("w")  # ann's first one runs: still pending
        with pytest.raises(QuotaExceeded):
            kind.queue(jobs, "ann", 2)
        jobs.finish(claimed.id, "w", {"verdict": "none"})
        kind.queue(jobs, "ann", 2)
        assert (_jobs_of(jobs, "ann"), _jobs_of(jobs, "bob")) == (3, 1)

    def test_pending_quota_holds_under_simultaneous_submissions(self, kind, jobs, db_url):
        results = at_once(db_url, 6, lambda store, i: kind.queue(kind.store(store), "ann", 2))
        refused = [r for r in results if isinstance(r, QuotaExceeded)]
        assert (len(results) - len(refused), len(refused)) == (2, 4) and _jobs_of(jobs, "ann") == 2


class TestGapRunsOwn:
    """What a model-gap run has beyond the shared contract."""

    def test_page_newest_first_per_owner(self, runs):
        ids = _queue(runs, 3)
        bobs = runs.create(MEASUREMENT, name="b", owner="bob").id
        page, total = runs.page(limit=2)
        assert total == 4 and [r.id for r in page] == [bobs, ids[2]]  # newest first
        page, total = runs.page(owner="local", limit=2, offset=1)
        assert total == 3 and [r.id for r in page] == [ids[1], ids[0]]

    def test_the_verdict_is_a_column_of_its_own(self, runs):
        with_verdict, without = _queue(runs, 2)
        runs.claim("w")
        runs.finish(with_verdict, "w", {"verdict": "effect"})
        runs.claim("w")
        runs.finish(without, "w", {"updated_system": {}})
        assert (runs.get(with_verdict).verdict, runs.get(without).verdict) == ("effect", None)

    def test_delete_of_another_owners_run_is_not_found(self, runs):
        (run_id,) = _queue(runs, 1)
        with pytest.raises(NotFound):
            runs.delete(run_id, owner="someone-else")
        runs.delete(run_id, owner="local")
        with pytest.raises(NotFound):
            runs.delete(run_id)


class TestAnalysesOwn:
    """What a sensitivity or what-if job has beyond the shared contract."""

    def test_get_by_study_and_kind(self, storage):
        jobs = AnalysisStore(storage)
        job_id = _queue_analysis(jobs, "local", None)
        sid = jobs.get(job_id).study_id
        assert jobs.get(job_id, study_id=sid, kind="what-if").id == job_id
        with pytest.raises(NotFound, match=f"no sensitivity job '{job_id}' of study {sid}"):
            jobs.get(job_id, study_id=sid, kind="sensitivity")
        with pytest.raises(NotFound, match="of study"):
            jobs.get(job_id, study_id=sid + 1)
        with pytest.raises(ValueError, match="kind"):
            jobs.create("nonsense", sid, owner="local", design={}, x=None, options={})


class TestGapRunWorker:
    """A worker runs a stored model-gap run (the workflow: a stand-in)."""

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
