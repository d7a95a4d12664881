"""Workers on a real store: run, fail and keep serving, cancel, resume, crash.

The first tests use a small stand-in solver with the real solver's signatures
(``load(spec)``, ``run(study, checkpoint=, on_generation=, should_stop=)``) so the worker
logic is tested on its own; the tests marked ``requires_solver`` run the real solver and
skip until solver/runner.py and solver/details.py exist.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path


from app.settings import Settings
from app.storage import Storage
from app.worker import Worker

from .conftest import requires_solver

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ stand-in solver


@dataclass
class FakeRecord:
    generation: int
    hypervolume: float

    def to_dict(self) -> dict:
        return {
            "generation": self.generation,
            "n_evals": 4,
            "elapsed_s": 0.01,
            "hypervolume": self.hypervolume,
            "feasible": 2,
            "population": 2,
            "X": [[0.0]],
            "F": [[float(self.generation)]],
            "G": [[0.0]],
            "rank": [0],
        }


@dataclass
class FakeDesign:
    index: int
    pid: int = field(default_factory=os.getpid)

    def to_dict(self) -> dict:
        return {
            "index": self.index,
            "x": {"a": 0.5},
            "objectives": {"f": 1.0},
            "constraints": {},
            "reevaluated": {"f": 1.1},
            "feasible": True,
            "pid": self.pid,
        }


@dataclass
class FakeResult:
    pareto: list
    history: list


def fake_load(spec: dict) -> dict:
    if spec.get("broken"):
        raise ValueError("cannot load this study")
    return spec


CALLS: list[dict] = []


def fake_run(study: dict, *, checkpoint=None, on_generation=None, should_stop=lambda: False):
    start = 0 if checkpoint is None else int(checkpoint.decode()) + 1
    CALLS.append({"name": study["name"], "start": start})
    for g in range(start, study["generations"]):
        if should_stop():
            return None
        time.sleep(study.get("sleep", 0.0))
        if study.get("fail_at") == g:
            raise RuntimeError(f"exploded in generation {g}")
        on_generation(FakeRecord(g, float(g + 1)), str(g).encode())
    return FakeResult(pareto=[FakeDesign(0), FakeDesign(1)], history=[])


def _settings(tmp_path, **kw) -> Settings:
    base = dict(
        db=tmp_path / "w.sqlite", database_url=None, heartbeat_interval_s=0.05, stale_timeout_s=0.5, worker_poll_s=0.02
    )
    return Settings(**{**base, **kw})


def _submit(storage: Storage, name: str, generations: int = 3, **extra) -> int:
    spec = {"name": name, "generations": generations, **extra}
    return storage.create_study(spec, name=name, owner="local", generations_total=generations).id


def _worker(storage, tmp_path, **kw) -> Worker:
    return Worker(
        storage, _settings(tmp_path), worker_id=kw.pop("worker_id", "w-test"), load=fake_load, run=fake_run, **kw
    )


# -------------------------------------------------------------------------- tests


def test_runs_a_study_to_success(storage, tmp_path):
    sid = _submit(storage, "ok", 3)
    assert _worker(storage, tmp_path).run_once() is True
    row = storage.get_study(sid)
    assert row.status == "succeeded" and row.progress == 1.0 and row.generations_done == 3
    assert [g.generation for g in storage.generations(sid)] == [0, 1, 2]
    assert [d.k for d in storage.pareto(sid)] == [0, 1]
    assert storage.latest_checkpoint(sid).data == b"2"
    assert _worker(storage, tmp_path).run_once() is False  # nothing left


def test_a_failing_study_is_marked_failed_and_the_worker_keeps_serving(storage, tmp_path):
    bad = _submit(storage, "bad", 3, fail_at=1)
    unloadable = _submit(storage, "unloadable", 3, broken=True)
    good = _submit(storage, "good", 2)
    assert _worker(storage, tmp_path).serve(exit_when_idle=True) == 3
    row = storage.get_study(bad)
    assert row.status == "failed" and "RuntimeError: exploded in generation 1" in row.error
    assert len(storage.generations(bad)) == 1  # what was done before the failure is kept
    assert "cannot load this study" in storage.get_study(unloadable).error
    assert storage.get_study(good).status == "succeeded"


def test_cancel_takes_effect_between_generations(storage, tmp_path):
    sid = _submit(storage, "slow", 50, sleep=0.03)
    worker = _worker(storage, tmp_path)
    t = threading.Thread(target=worker.run_once)
    t.start()
    deadline = time.time() + 10
    while storage.get_study(sid).generations_done < 2 and time.time() < deadline:
        time.sleep(0.01)
    assert storage.request_cancel(sid) == "running"
    t.join(10)
    row = storage.get_study(sid)
    assert row.status == "cancelled" and 2 <= row.generations_done < 50
    assert storage.latest_checkpoint(sid) is not None


def test_heartbeat_advances_while_running(storage, tmp_path):
    # Polls instead of fixed sleeps: on a loaded CI machine the claim itself can take
    # longer than 0.1 s, and then the first read saw no heartbeat at all.
    sid = _submit(storage, "beat", 200, sleep=0.02)
    worker = _worker(storage, tmp_path)
    t = threading.Thread(target=worker.run_once)
    t.start()
    deadline = time.time() + 10
    while storage.get_study(sid).status != "running" and time.time() < deadline:
        time.sleep(0.01)
    first = storage.get_study(sid)
    assert first.status == "running" and first.heartbeat_at is not None
    later = first
    while later.heartbeat_at == first.heartbeat_at and time.time() < deadline:
        time.sleep(0.02)
        later = storage.get_study(sid)
    assert later.status == "running", "the study ended before its heartbeat was seen to move"
    assert later.heartbeat_at > first.heartbeat_at
    storage.request_cancel(sid)
    t.join(10)


def test_a_stale_study_is_requeued_and_resumes_from_its_checkpoint(storage, tmp_path):
    sid = _submit(storage, "resume", 5)
    # a worker that claimed it, stored two generations and died (no more heartbeats)
    assert storage.claim("dead-worker").id == sid
    for g in (0, 1):
        storage.record_generation(sid, "dead-worker", FakeRecord(g, 1.0).to_dict(), str(g).encode())
    time.sleep(0.6)  # > stale_timeout_s
    CALLS.clear()
    assert _worker(storage, tmp_path, worker_id="rescuer").run_once() is True
    assert CALLS == [{"name": "resume", "start": 2}]
    row = storage.get_study(sid)
    assert row.status == "succeeded" and row.attempts == 2 and row.worker_id == "rescuer"
    assert [g.generation for g in storage.generations(sid)] == [0, 1, 2, 3, 4]


def test_a_worker_that_loses_its_claim_drops_the_study(storage, tmp_path):
    sid = _submit(storage, "taken", 40, sleep=0.02)
    worker = _worker(storage, tmp_path)
    outcome = {}
    t = threading.Thread(target=lambda: outcome.setdefault("r", worker.run_claimed(storage.claim("w-test"))))
    t.start()
    while storage.get_study(sid).generations_done < 1:
        time.sleep(0.01)
    storage.delete_study(sid)
    t.join(10)
    assert outcome["r"] == "lost"
    assert storage.generations(sid) == [] and storage.latest_checkpoint(sid) is None


def test_stopping_a_worker_releases_its_study(storage, tmp_path):
    sid = _submit(storage, "stop", 100, sleep=0.02)
    worker = _worker(storage, tmp_path)
    t = threading.Thread(target=worker.serve)
    t.start()
    while storage.get_study(sid).generations_done < 1:
        time.sleep(0.01)
    worker.stop()
    t.join(10)
    row = storage.get_study(sid)
    assert row.status == "queued" and row.worker_id is None and storage.latest_checkpoint(sid) is not None


_PROC_WORKER = """
import json, sys
from app.db import make_engine
from app.settings import Settings
from app.storage import Storage
from app.worker import Worker
from tests import test_worker as tw
ran = []
def run(study, **kw):
    ran.append(study["name"])
    return tw.fake_run(study, **kw)
settings = Settings(heartbeat_interval_s=0.05, stale_timeout_s=5, worker_poll_s=0.02)
w = Worker(Storage(make_engine(sys.argv[1])), settings, worker_id=sys.argv[2], load=tw.fake_load, run=run)
sys.stdin.readline()
w.serve(exit_when_idle=True)
print(json.dumps(ran))
"""


def test_two_worker_processes_never_run_the_same_study(storage, db_url):
    ids = [_submit(storage, f"s{i}", 3, sleep=0.01) for i in range(6)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _PROC_WORKER, db_url, f"proc-{i}"],
            cwd=ROOT,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    ran = [json.loads(p.communicate(timeout=60)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sorted(ran[0] + ran[1]) == sorted(f"s{i}" for i in range(6))  # each exactly once
    for sid in ids:
        row = storage.get_study(sid)
        assert row.status == "succeeded" and row.attempts == 1
        assert [g.generation for g in storage.generations(sid)] == [0, 1, 2]


# ------------------------------------------------------------ with the real solver


def _small_study(population: int = 12, generations: int = 4, samples: int = 4, seed: int = 3) -> dict:
    data = json.loads((ROOT / "examples" / "robust-study.json").read_text())
    data["name"] = "worker test"
    data["algorithm"].update(population=population, generations=generations, seed=seed)
    data["uncertainty"]["samples"] = samples
    data["settings"]["reevaluation_samples"] = 8
    return data


def _front(storage: Storage, sid: int) -> list:
    return sorted(json.dumps(d.design["objectives"], sort_keys=True) for d in storage.pareto(sid))


@requires_solver
def test_real_study_runs_on_a_worker(storage, tmp_path):
    from solver.study import load_study

    study = load_study(_small_study())
    sid = storage.create_study(study.to_json(), name=study.name, owner="local", generations_total=study.generations).id
    Worker(storage, _settings(tmp_path)).run_once()
    row = storage.get_study(sid)
    assert row.status == "succeeded", row.error
    assert len(storage.pareto(sid)) > 0 and row.generations_done >= study.generations


_REAL_WORKER = """
import sys
from app.db import make_engine
from app.settings import Settings
from app.storage import Storage
from app.worker import Worker
settings = Settings(heartbeat_interval_s=0.1, stale_timeout_s=1.0, worker_poll_s=0.05)
Worker(Storage(make_engine(sys.argv[1])), settings, worker_id=sys.argv[2]).serve(exit_when_idle=True)
"""


@requires_solver
def test_kill_9_mid_study_then_another_worker_finishes_with_the_same_front(storage, sqlite_url, tmp_path):
    from solver.study import load_study

    spec = load_study(_small_study(generations=6)).to_json()
    crashed = storage.create_study(spec, name="crash", owner="local", generations_total=6).id
    db = storage.engine.url.render_as_string(hide_password=False)
    victim = subprocess.Popen([sys.executable, "-c", _REAL_WORKER, db, "victim"], cwd=ROOT)
    deadline = time.time() + 120
    while storage.get_study(crashed).generations_done < 2 and time.time() < deadline:
        time.sleep(0.02)
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    assert storage.get_study(crashed).status == "running"  # left behind by the dead worker
    time.sleep(1.1)  # let its heartbeat go stale
    subprocess.run([sys.executable, "-c", _REAL_WORKER, db, "rescuer"], cwd=ROOT, check=True, timeout=300)
    row = storage.get_study(crashed)
    assert row.status == "succeeded" and row.attempts == 2, row.error

    clean = storage.create_study(copy.deepcopy(spec), name="clean", owner="local", generations_total=6).id
    Worker(storage, _settings(tmp_path), worker_id="clean").run_once()  # uninterrupted, in-process
    assert storage.get_study(clean).status == "succeeded"
    assert _front(storage, crashed) == _front(storage, clean) and _front(storage, clean)


@requires_solver
def test_a_study_whose_evaluation_raises_fails_with_a_clear_error(storage, tmp_path, monkeypatch):
    """Per-sample failures only make designs infeasible; an evaluation that raises fails the study."""
    import numpy as np
    from solver import robust
    from solver.study import load_study

    study = load_study(_small_study(generations=4))
    sid = storage.create_study(study.to_json(), name="singular", owner="local", generations_total=4).id
    real = robust.RobustEvaluator.evaluate
    calls = {"n": 0}

    def evaluate(self, designs, samples):  # noqa: ANN001
        calls["n"] += 1
        if calls["n"] == 3:  # the third generation's evaluation: the first two are stored
            raise np.linalg.LinAlgError("Singular matrix")
        return real(self, designs, samples)

    monkeypatch.setattr(robust.RobustEvaluator, "evaluate", evaluate)
    assert Worker(storage, _settings(tmp_path), worker_id="w-sing").run_claimed(storage.claim("w-sing")) == "failed"
    row = storage.get_study(sid)
    assert row.status == "failed" and row.finished_at is not None
    assert row.error.startswith("evaluating generation ") and "LinAlgError: Singular matrix" in row.error, row.error
    assert len(storage.generations(sid)) == 2  # what was done before is kept
    assert storage.pareto(sid) == []
