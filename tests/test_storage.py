"""The storage contract (app/storage.py docstring), run on a SQLite file and on PostgreSQL."""

from __future__ import annotations

import datetime as dt
import json
import math
import subprocess
import sys

import pytest
from sqlalchemy import select, text

from app.orm import ApiToken
from app.storage import IllegalTransition, LostClaim, NotFound, QuotaExceeded, Storage

from .conftest import at_once

SPEC = {"format": "mountopt.study/1", "name": "s", "system": {"inline": True}}


def _record(gen: int, hv: float = 1.0, **extra) -> dict:
    # n_evals is cumulative, as in solver.recorder.GenerationRecord: 10 designs per generation
    return {
        "generation": gen,
        "n_evals": 10 * (gen + 1),
        "elapsed_s": 0.5,
        "hypervolume": hv,
        "feasible": 3,
        "population": 4,
        "X": [[0.1]],
        "F": [[1.0]],
        "G": [[0.0]],
        "rank": [0],
        **extra,
    }


def _queue(storage: Storage, n: int, owner: str = "local", total: int = 3) -> list[int]:
    return [storage.create_study(SPEC, name=f"s{i}", owner=owner, generations_total=total).id for i in range(n)]


class TestStorageContract:
    def test_create_get_list(self, storage):
        ids = _queue(storage, 5)
        study = storage.get_study(ids[0])
        assert study.status == "queued" and study.progress == 0.0 and study.spec == SPEC
        assert study.created_at.tzinfo is not None
        page, total = storage.list_studies(limit=2, offset=1)
        assert total == 5 and [s.id for s in page] == [ids[3], ids[2]]
        with pytest.raises(NotFound):
            storage.get_study(10_000)
        with pytest.raises(NotFound):
            storage.get_study(ids[0], owner="someone-else")

    def test_claim_is_atomic_between_threads(self, storage, db_url):
        ids = _queue(storage, 6)

        def claim_all(store: Storage, i: int) -> list[int]:
            got = []
            while (c := store.claim(f"worker-{i}")) is not None:
                got.append(c.id)
            return got

        claimed = at_once(db_url, 2, claim_all)
        assert sorted(claimed[0] + claimed[1]) == sorted(ids), claimed  # each study claimed exactly once
        for i, mine in enumerate(claimed):
            for study_id in mine:
                row = storage.get_study(study_id)
                assert row.status == "running" and row.worker_id == f"worker-{i}" and row.attempts == 1

    def test_claim_is_atomic_between_processes(self, storage, db_url):
        ids = _queue(storage, 6)
        script = (
            "import sys, json; from app.db import make_engine; from app.storage import Storage\n"
            "s = Storage(make_engine(sys.argv[1])); sys.stdin.readline(); got = []\n"
            "while (c := s.claim(sys.argv[2])) is not None: got.append(c.id)\n"
            "print(json.dumps(got))\n"
        )
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", script, db_url, f"p{i}"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,
            )
            for i in range(2)
        ]
        for p in procs:  # release both at once
            p.stdin.write("go\n")
            p.stdin.flush()
        got = [json.loads(p.communicate(timeout=60)[0]) for p in procs]
        assert all(p.returncode == 0 for p in procs)
        assert sorted(got[0] + got[1]) == sorted(ids)

    def test_claim_order_and_empty_queue(self, storage):
        assert storage.claim("w") is None
        ids = _queue(storage, 2)
        first = storage.claim("w")
        assert first.id == ids[0] and first.spec == SPEC and first.attempts == 1
        assert storage.claim("w").id == ids[1]
        assert storage.claim("w") is None

    def test_an_idle_poll_writes_nothing(self, storage):
        """An idle worker's requeue and claims (studies and model-gap runs) only read: many
        workers polling an empty queue never take SQLite's write lock."""
        from sqlalchemy import event

        from app.gap_storage import GapRunStore

        statements: list[str] = []
        listener = lambda conn, cursor, statement, *args: statements.append(" ".join(statement.upper().split()))  # noqa: E731
        event.listen(storage.engine, "before_cursor_execute", listener)
        try:
            gap_runs = GapRunStore(storage)
            assert storage.requeue_stale(60.0) == [] and gap_runs.requeue_stale(60.0) == []
            assert storage.claim("w") is None and gap_runs.claim("w") is None
            assert storage.claim("w") is None and gap_runs.claim("w") is None
        finally:
            event.remove(storage.engine, "before_cursor_execute", listener)
        writes = [
            st
            for st in statements
            if st.startswith(("UPDATE", "INSERT", "DELETE", "BEGIN IMMEDIATE")) or "FOR UPDATE" in st
        ]
        assert statements and writes == [], writes
        # ... and with work queued the claim still writes, in one transaction
        (sid,) = _queue(storage, 1)
        assert storage.claim("w").id == sid

    def test_guarded_transitions_refuse_illegal_moves(self, storage):
        (sid,) = _queue(storage, 1)
        with pytest.raises(IllegalTransition):  # queued -> succeeded without a claim
            storage.finish(sid, "w1", [])
        with pytest.raises(IllegalTransition):
            storage.fail(sid, "w1", "boom")
        with pytest.raises(IllegalTransition):
            storage.record_generation(sid, "w1", _record(0), b"ck")
        assert storage.claim("w1").id == sid
        for other in (
            lambda: storage.finish(sid, "w2", []),
            lambda: storage.fail(sid, "w2", "x"),
            lambda: storage.finish_cancelled(sid, "w2"),
            lambda: storage.heartbeat(sid, "w2"),
            lambda: storage.record_generation(sid, "w2", _record(0), b"ck"),
        ):
            with pytest.raises(LostClaim):  # only the owning worker may touch a running study
                other()
        assert storage.get_study(sid).status == "running"
        assert storage.latest_checkpoint(sid) is None and storage.generations(sid) == []
        storage.finish(sid, "w1", [{"index": 0, "x": {"a": 1.0}, "feasible": True}])
        row = storage.get_study(sid)
        assert row.status == "succeeded" and row.progress == 1.0 and row.finished_at is not None
        with pytest.raises(IllegalTransition):  # terminal states are final
            storage.fail(sid, "w1", "late")
        with pytest.raises(IllegalTransition):
            storage.request_cancel(sid)
        assert storage.claim("w3") is None
        assert storage.get_study(sid).status == "succeeded"

    def test_failure_keeps_error(self, storage):
        (sid,) = _queue(storage, 1)
        storage.claim("w")
        storage.fail(sid, "w", "ValueError: singular system")
        row = storage.get_study(sid)
        assert row.status == "failed" and row.error == "ValueError: singular system"

    def test_generations_and_checkpoint_in_one_transaction(self, storage):
        (sid,) = _queue(storage, 1, total=4)
        storage.claim("w")
        assert storage.record_generation(sid, "w", _record(0, hv=1.0), b"ck0") is False
        assert storage.record_generation(sid, "w", _record(1, hv=2.0), b"ck1") is False
        ck = storage.latest_checkpoint(sid)
        assert (ck.generation, ck.data) == (1, b"ck1")
        row = storage.get_study(sid)
        assert row.generations_done == 2 and row.progress == pytest.approx(0.5)
        assert row.hypervolume == 2.0 and row.n_evals == 20
        # re-recording a generation (after a resume) replaces it and what follows
        storage.record_generation(sid, "w", _record(1, hv=2.5), b"ck1b")
        assert storage.get_study(sid).n_evals == 20  # not 10 + 20 + 20: the newest record counts
        gens = storage.generations(sid)
        assert [g.generation for g in gens] == [0, 1] and gens[1].hypervolume == 2.5
        assert storage.latest_checkpoint(sid).data == b"ck1b"
        assert gens[0].record["X"] == [[0.1]]
        big = bytes(range(256)) * 4096  # 1 MiB of binary
        storage.record_generation(sid, "w", _record(2), big)
        assert storage.latest_checkpoint(sid).data == big

    def test_non_finite_floats_are_stored_as_null(self, storage):
        (sid,) = _queue(storage, 1)
        storage.claim("w")
        storage.record_generation(sid, "w", _record(0, hv=float("nan"), F=[[float("-inf"), 1.0]]), b"c")
        (gen,) = storage.generations(sid)
        assert gen.hypervolume is None and gen.record["F"] == [[None, 1.0]] and gen.record["hypervolume"] is None
        storage.finish(sid, "w", [{"index": 0, "objectives": {"a": math.inf}, "feasible": False}])
        (design,) = storage.pareto(sid)
        assert design.design["objectives"] == {"a": None} and design.feasible is False

    def test_stale_heartbeat_requeues_and_keeps_checkpoints(self, storage):
        a, b = _queue(storage, 2)
        storage.claim("dead")
        storage.claim("alive")
        storage.record_generation(a, "dead", _record(0), b"ck-a0")
        assert storage.requeue_stale(60.0) == []  # fresh heartbeats stay running
        later = dt.datetime.now(dt.timezone.utc) + dt.timedelta(seconds=120)
        storage.heartbeat(b, "alive")
        requeued = storage.requeue_stale(60.0, now=later)
        assert sorted(requeued) == [a, b]  # both silent for 120 s in that clock
        row = storage.get_study(a)
        assert row.status == "queued" and row.worker_id is None
        assert storage.latest_checkpoint(a).data == b"ck-a0" and len(storage.generations(a)) == 1
        with pytest.raises(LostClaim):  # the old worker wakes up: it must drop the study
            storage.record_generation(a, "dead", _record(1), b"ck-a1")
        with pytest.raises(LostClaim):
            storage.heartbeat(a, "dead")
        again = storage.claim("next")
        assert again.id == a and again.attempts == 2
        assert storage.latest_checkpoint(a).data == b"ck-a0"

    def test_cancel_flag(self, storage):
        q, r = _queue(storage, 2)
        storage.claim("w")  # takes q
        assert storage.request_cancel(r) == "cancelled"  # a queued study is cancelled at once
        assert storage.get_study(r).status == "cancelled"
        assert storage.claim("w2") is None
        assert storage.request_cancel(q) == "running"  # a running one gets the flag
        assert storage.get_study(q).status == "running" and storage.cancel_requested(q)
        assert storage.heartbeat(q, "w") is True
        assert storage.record_generation(q, "w", _record(0), b"c") is True
        storage.finish_cancelled(q, "w")
        row = storage.get_study(q)
        assert row.status == "cancelled" and storage.latest_checkpoint(q).data == b"c"
        with pytest.raises(IllegalTransition):
            storage.request_cancel(q)

    def test_delete_cascades_and_the_worker_loses_its_claim(self, storage):
        sid, keep = _queue(storage, 2)
        storage.claim("w")
        storage.record_generation(sid, "w", _record(0), b"c")
        storage.put_design_detail(sid, 0, {"modes": [1.0]})
        storage.delete_study(sid)
        with pytest.raises(NotFound):
            storage.get_study(sid)
        assert storage.generations(sid) == [] and storage.latest_checkpoint(sid) is None
        assert storage.design_detail(sid, 0) is None
        with pytest.raises(LostClaim):
            storage.record_generation(sid, "w", _record(1), b"c")
        assert storage.get_study(keep).status == "queued"
        with pytest.raises(NotFound):
            storage.delete_study(sid)

    def test_a_deleted_study_id_is_never_given_again_and_says_it_was_deleted(self, storage):
        # SQLite gives a row the largest rowid + 1: deleting the newest study handed its id
        # to the next one, and a bookmark of the old study opened the new one
        first, newest = _queue(storage, 2)
        storage.delete_study(newest)
        again = storage.create_study(SPEC, name="x", owner="local", generations_total=1).id
        assert again > newest > first
        with pytest.raises(NotFound, match=rf"^study {newest} was deleted on \d{{4}}-\d\d-\d\d \d\d:\d\d UTC$"):
            storage.get_study(newest)
        with pytest.raises(NotFound, match=rf"^study {newest} was deleted on "):
            storage.delete_study(newest)
        # another owner learns nothing of it (as of any study not its own)
        with pytest.raises(NotFound, match=rf"^no study {newest}$"):
            storage.get_study(newest, owner="someone else")
        with pytest.raises(NotFound, match=rf"^no study {again + 1}$"):
            storage.get_study(again + 1)

    def test_queued_quota_per_owner(self, storage):
        for _ in range(2):
            storage.create_study(SPEC, name="x", owner="ann", generations_total=1, max_queued=2)
        with pytest.raises(QuotaExceeded, match="max_queued_per_owner"):
            storage.create_study(SPEC, name="x", owner="ann", generations_total=1, max_queued=2)
        storage.create_study(SPEC, name="x", owner="bob", generations_total=1, max_queued=2)
        storage.claim("w")  # ann's first one leaves the queue
        storage.create_study(SPEC, name="x", owner="ann", generations_total=1, max_queued=2)

    def test_queued_quota_holds_under_simultaneous_submissions(self, storage, db_url):
        results = at_once(
            db_url,
            8,
            lambda store, i: store.create_study(SPEC, name="x", owner="ann", generations_total=1, max_queued=3),
        )
        refused = [r for r in results if isinstance(r, QuotaExceeded)]
        assert (len(results) - len(refused), len(refused)) == (3, 5)  # the count and the insert are serialised
        assert storage.list_studies(owner="ann")[1] == 3

    def test_a_token_name_with_control_characters_is_refused(self, storage):
        # the storage's own contract, not only the CLI's: a tab or newline breaks `token list`
        for name in ("ann\tadmin", "bob\nreader", "x\x00", "", "a" * 201):
            with pytest.raises(ValueError):
                storage.create_token(name)
        assert storage.list_tokens() == []

    def test_tokens_are_stored_hashed(self, storage):
        token = storage.create_token("ci", read_only=True)
        found = storage.find_token(token)
        assert found.name == "ci" and found.read_only and found.last_used_at is not None
        assert storage.find_token(token + "x") is None
        with storage.session(write=False) as s:
            row = s.scalar(select(ApiToken))
            assert token not in row.token_hash and len(row.token_hash) == 64
            raw = s.execute(text("SELECT * FROM api_tokens")).all()
            assert token not in repr(raw)
