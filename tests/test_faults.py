"""Fault injection on real processes: kill -9 a worker during a generation, restart
PostgreSQL in the middle of a study, kill -9 the API while submissions are in flight.

After each fault: no study is lost (every accepted study exists), none is duplicated (no
two rows for one submission, each generation stored once), and every study ends
succeeded. The PostgreSQL test always leaves the server running (``finally`` +
``pg_isready``), also when it fails.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from collections import Counter
from pathlib import Path

import httpx
import pytest

from app.db import make_engine, upgrade
from app.storage import Storage

from .conftest import requires_solver
from .service_helpers import SERVICE, api_study, check_front, start_serve

ROOT = Path(__file__).resolve().parent.parent
pytestmark = requires_solver


def fault_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "MOUNTOPT_DATABASE_URL")}
    env.update(
        MOUNTOPT_HEARTBEAT_INTERVAL_S="0.3",
        MOUNTOPT_STALE_TIMEOUT_S="2.5",
        MOUNTOPT_WORKER_POLL_S="0.1",
        MOUNTOPT_SUBMIT_RATE_LIMIT="0",
        MOUNTOPT_MAX_QUEUED_PER_OWNER="1000",
        PYTHONUNBUFFERED="1",
        **extra,
    )
    return env


def slow_study(name: str, seed: int = 1) -> dict:
    """About 0.5 s per generation on this machine: long enough to be hit mid-generation."""
    data = api_study(population=32, generations=6, seed=seed)
    data["name"] = name
    data["uncertainty"]["samples"] = 12
    return data


def _spec(name: str, seed: int = 1) -> dict:
    from solver.study import load_study

    return load_study(slow_study(name, seed)).to_json()


def _submit(storage: Storage, name: str, seed: int = 1) -> int:
    return storage.create_study(_spec(name, seed), name=name, owner="local", generations_total=6).id


def _wait(predicate, timeout: float, what: str, poll: float = 0.05):  # noqa: ANN001
    deadline = time.time() + timeout
    while True:
        try:
            value = predicate()
        except Exception:  # noqa: BLE001 - e.g. the database is restarting
            value = None
        if value:
            return value
        if time.time() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll)


def _all_done(storage: Storage, ids: list[int]) -> bool:
    return all(storage.get_study(i).status in ("succeeded", "failed", "cancelled") for i in ids)


def assert_ended_well(storage: Storage, ids: list[int]) -> None:
    """Every study succeeded, with one stored record per generation and a front."""
    rows, total = storage.list_studies(limit=1000)
    assert total == len(ids) and sorted(r.id for r in rows) == sorted(ids), "a study was lost or duplicated"
    names = Counter(r.name for r in rows)
    assert all(n == 1 for n in names.values()), f"duplicated studies: {names}"
    for sid in ids:
        row = storage.get_study(sid)
        assert row.status == "succeeded", (sid, row.status, row.error)
        gens = [g.generation for g in storage.generations(sid)]
        assert len(gens) == len(set(gens)) == row.generations_total, (sid, gens)
        assert row.generations_done == row.generations_total and row.progress == 1.0
        assert storage.pareto(sid), f"study {sid} has no front"


def _workers(n: int, db_url: str, tmp_path: Path, tag: str) -> list[subprocess.Popen]:
    env = fault_env(DATABASE_URL=db_url)
    procs = []
    for i in range(n):
        log = open(tmp_path / f"worker-{tag}-{i}.log", "w")  # noqa: SIM115
        procs.append(
            subprocess.Popen(SERVICE + ["worker", "-v"], env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
        )
    return procs


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(10)


# ------------------------------------------------------------ kill -9 a worker


def test_kill_9_a_worker_during_a_generation(storage, db_url, tmp_path):
    ids = [_submit(storage, f"kill-worker-{i}", seed=i + 1) for i in range(3)]
    procs = _workers(2, db_url, tmp_path, "a")
    try:
        # a study in the middle of its run: at least one generation stored, more to come
        victim_study = _wait(
            lambda: next(
                (
                    storage.get_study(i)
                    for i in ids
                    if storage.get_study(i).status == "running" and 1 <= storage.get_study(i).generations_done < 5
                ),
                None,
            ),
            120,
            "a study in the middle of its run",
            poll=0.01,
        )
        pid = int(victim_study.worker_id.split(":")[1])
        victim = next(p for p in procs if p.pid == pid)
        os.kill(pid, signal.SIGKILL)
        victim.wait(10)
        assert storage.get_study(victim_study.id).status == "running"  # left behind by the dead worker
        procs.append(_workers(1, db_url, tmp_path, "b")[0])  # a replacement
        _wait(lambda: _all_done(storage, ids), 240, "every study to end")
        assert_ended_well(storage, ids)
        assert storage.get_study(victim_study.id).attempts >= 2  # requeued after its heartbeat went stale
        assert all(p.poll() is None for p in procs if p is not victim)  # the others kept serving
    finally:
        _stop(procs)


def test_kill_9_a_worker_during_a_model_gap_run(storage, db_url, tmp_path):
    """A model-gap run has no checkpoint: its run is requeued when the heartbeat goes stale
    and run again from the start by the next worker, with the same verdict."""
    import json

    from app.gap_storage import GapRunStore

    runs = GapRunStore(storage)
    measurement = json.loads((ROOT / "examples" / "measurement-compact-inertia.json").read_text())
    run_id = runs.create(measurement, name="kill-gap", owner="local").id
    procs = _workers(1, db_url, tmp_path, "gap-a")
    try:
        # the workflow under way: past the claim, with a progress message of its own
        victim_run = _wait(
            lambda: (lambda r: r if r.status == "running" and r.progress != "starting" else None)(runs.get(run_id)),
            120,
            "the model-gap run under way",
            poll=0.01,
        )
        os.kill(int(victim_run.worker_id.split(":")[1]), signal.SIGKILL)
        procs[0].wait(10)
        assert runs.get(run_id).status == "running"  # left behind by the dead worker
        procs += _workers(1, db_url, tmp_path, "gap-b")
        done = _wait(
            lambda: (lambda r: r if r.status in ("done", "failed") else None)(runs.get(run_id)),
            240,
            "the model-gap run to end",
        )
        assert done.status == "done" and done.attempts == 2, (done.status, done.error)
        # examples/measurement-compact-inertia.json hides a powertrain inertia error (docs/model-gap.md, Examples)
        assert done.report["verdict"] == "effect" and done.report["effect"]["type"] == "powertrain_inertia"
        assert runs.page()[1] == 1  # one run: nothing lost, nothing duplicated
    finally:
        _stop(procs)


# ---------------------------------------------------------- restart PostgreSQL


def _pg_cluster() -> tuple[str, str] | None:
    base = Path("/etc/postgresql")
    if not base.is_dir() or not shutil.which("pg_ctlcluster"):
        return None
    for version in sorted(base.iterdir(), reverse=True):
        if (version / "main").is_dir():
            return version.name, "main"
    return None


def _pg_ready(timeout: float = 60) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if subprocess.run(["pg_isready", "-q", "-h", "127.0.0.1", "-p", "5432"]).returncode == 0:
            return True
        time.sleep(0.2)
    return False


def _pg_ctl(action: str) -> subprocess.CompletedProcess:
    version, name = _pg_cluster()
    return subprocess.run(
        ["pg_ctlcluster", "--skip-systemctl-redirect", version, name, action],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.postgres
def test_restart_postgres_in_the_middle_of_a_study(pg_url, tmp_path):
    if _pg_cluster() is None:
        pytest.skip("no local PostgreSQL cluster to restart (pg_ctlcluster)")
    engine = make_engine(pg_url)
    upgrade(engine)
    storage = Storage(engine)
    ids = [_submit(storage, f"pg-restart-{i}", seed=i + 1) for i in range(3)]
    procs = _workers(2, pg_url, tmp_path, "pg")
    env = fault_env(DATABASE_URL=pg_url)
    api, url = start_serve(["--no-worker", "--no-upgrade", "--no-example"], env, tmp_path)
    procs.append(api)
    try:
        _wait(
            lambda: any(
                storage.get_study(i).status == "running" and storage.get_study(i).generations_done >= 1 for i in ids
            ),
            120,
            "a study in the middle of its run",
            poll=0.01,
        )
        try:
            restarted = _pg_ctl("restart")
            assert restarted.returncode == 0, restarted.stderr
        finally:
            if not _pg_ready(30):
                _pg_ctl("start")
            assert _pg_ready(60), "PostgreSQL did not come back"
        _wait(lambda: _all_done(storage, ids), 300, "every study to end")
        assert_ended_well(storage, ids)
        assert all(p.poll() is None for p in procs), "a worker or the API died with the database restart"
        with httpx.Client(base_url=url, timeout=30) as http:
            assert _wait(lambda: http.get("/healthz").status_code == 200, 60, "the API to be healthy again")
            for sid in ids:
                assert http.get(f"/api/studies/{sid}").json()["status"] == "succeeded"
                check_front(http, sid)
    finally:
        _stop(procs)
        if not _pg_ready(5):  # whatever happened: leave PostgreSQL running
            _pg_ctl("start")
            _pg_ready(60)
        engine.dispose()


# ------------------------------------------------------- kill -9 the API


def test_kill_9_the_api_during_submissions(db_url, tmp_path):
    engine = make_engine(db_url)
    upgrade(engine)
    storage = Storage(engine)
    sqlite = engine.dialect.name == "sqlite"
    env = fault_env(**({} if sqlite else {"DATABASE_URL": db_url}))
    args = ["--no-example", "--workers", "1"] + (["--db", db_url.removeprefix("sqlite:///")] if sqlite else [])
    api, url = start_serve(args, env, tmp_path)
    procs = [api]
    accepted: dict[str, int] = {}
    unknown: list[str] = []  # sent, but no answer (the API died): may or may not exist
    lock = threading.Lock()
    stop = threading.Event()
    counter = iter(range(10_000))

    def client() -> None:
        with httpx.Client(base_url=url, timeout=30) as http:
            while not stop.is_set():
                with lock:
                    name = f"kill-api-{next(counter)}"
                try:
                    r = http.post("/api/studies", json=slow_study(name))
                except httpx.HTTPError:
                    with lock:
                        unknown.append(name)
                    return
                with lock:
                    if r.status_code == 201:
                        accepted[name] = r.json()["id"]
                    else:
                        raise AssertionError(f"{name}: {r.status_code} {r.text}")

    threads = [threading.Thread(target=client, daemon=True) for _ in range(4)]
    try:
        for t in threads:
            t.start()
        _wait(lambda: len(accepted) >= 6, 60, "some accepted submissions", poll=0.005)
        os.kill(api.pid, signal.SIGKILL)  # with POSTs in flight
        api.wait(10)
        stop.set()
        for t in threads:
            t.join(40)
        assert unknown, "no submission was in flight when the API was killed"
        api2, url2 = start_serve(args, env, tmp_path)  # restart on the same database
        procs.append(api2)
        rows, _ = storage.list_studies(limit=1000)
        ids = [r.id for r in rows]
        by_name = Counter(r.name for r in rows)
        for name, sid in accepted.items():  # every 201 exists, exactly once, under its id
            assert by_name[name] == 1 and storage.get_study(sid).name == name
        assert set(by_name) <= set(accepted) | set(unknown)  # nothing that was never sent
        _wait(lambda: _all_done(storage, ids), 300, "every study to end")
        assert_ended_well(storage, ids)
        with httpx.Client(base_url=url2, timeout=30) as http:
            assert http.get("/api/studies", params={"limit": 200}).json()["total"] == len(ids)
    finally:
        stop.set()
        _stop(procs)
        engine.dispose()
