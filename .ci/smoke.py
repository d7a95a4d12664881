#!/usr/bin/env python3
"""CI smoke test of the service as a user runs it: real processes, a real HTTP client.

Phase 1 (SQLite): ``mountopt serve`` (uvicorn, embedded worker) on a free port with a
temporary SQLite file; submit a small study over HTTP, poll until it succeeds, check the
Pareto front is non-empty and its feasible designs are mutually non-dominated.

Phase 2 (PostgreSQL): a fresh database on the local server (``DATABASE_URL_TEST`` or
``postgresql+psycopg://postgres@127.0.0.1:5432/test`` as the admin connection),
``mountopt db upgrade``, ``mountopt serve --no-worker`` and two ``mountopt worker``
processes; submit two studies, both must succeed once each, on either worker.

Prints one line per phase; exits 1 with a clear message on any failure. Bounded: each
phase has a deadline, the whole run well under 3 minutes. Run from the repository root:
``.venv/bin/python .ci/smoke.py``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx

from app.service_process import ServeFailed, cli_command, non_dominated, service_env, small_study, start_serve

ROOT = Path(__file__).resolve().parent.parent
PHASE_TIMEOUT_S = 80
PG_ADMIN_URL = os.environ.get("DATABASE_URL_TEST", "postgresql+psycopg://postgres@127.0.0.1:5432/test")


class SmokeFailure(Exception):
    pass


def env_for(database_url: str | None) -> dict[str, str]:
    env = service_env(
        MOUNTOPT_HEARTBEAT_INTERVAL_S="0.5",
        MOUNTOPT_STALE_TIMEOUT_S="10",
        MOUNTOPT_WORKER_POLL_S="0.2",
        PYTHONUNBUFFERED="1",
    )
    if database_url:
        env["DATABASE_URL"] = database_url
    return env


class Processes:
    """Started processes, all stopped (TERM, then KILL) at the end, whatever happened."""

    def __init__(self, workdir: Path):
        self.workdir, self.procs = workdir, []

    def start(self, args: list[str], env: dict[str, str], tag: str) -> subprocess.Popen:
        log = self.workdir / f"{tag}.log"
        proc = subprocess.Popen(
            cli_command() + args, cwd=self.workdir, env=env, stdout=subprocess.PIPE, stderr=open(log, "w"), text=True
        )  # noqa: SIM115
        self.procs.append((tag, proc))
        return proc

    def serve(self, args: list[str], env: dict[str, str], tag: str) -> str:
        """``mountopt serve --no-example ARGS`` (log ``tag``.log): its URL once it serves."""
        try:
            proc, url = start_serve(["--no-example", *args], env=env, cwd=self.workdir, log=self.workdir / f"{tag}.log")
        except ServeFailed as exc:
            raise SmokeFailure(f"{tag}: {exc}") from None
        self.procs.append((tag, proc))
        return url

    def tail(self, tag: str, n: int = 1500) -> str:
        log = self.workdir / f"{tag}.log"
        return f"(last log lines of {tag}: {log.read_text(errors='replace')[-n:]!r})" if log.is_file() else ""

    def check_alive(self) -> None:
        for tag, proc in self.procs:
            if proc.poll() is not None:
                raise SmokeFailure(f"{tag} exited unexpectedly with {proc.returncode} {self.tail(tag)}")

    def stop(self) -> None:
        for _tag, proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
        for _tag, proc in self.procs:
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)


def run_studies(url: str, procs: Processes, names: list[str], deadline: float) -> list[dict]:
    """Submit the studies, wait for them, check each front; returns their details."""
    out = []
    with httpx.Client(base_url=url, timeout=30) as http:
        health = http.get("/healthz")
        if health.status_code != 200:
            raise SmokeFailure(f"/healthz answered {health.status_code}: {health.text[:300]}")
        ids = []
        for seed, name in enumerate(names, start=1):
            r = http.post("/api/studies", json=small_study(name, population=16, generations=4, samples=4, seed=seed))
            if r.status_code != 201:
                raise SmokeFailure(f"submitting {name!r} gave {r.status_code}: {r.text[:500]}")
            ids.append(r.json()["id"])
        for sid in ids:
            while True:
                detail = http.get(f"/api/studies/{sid}").json()
                if detail["status"] not in ("queued", "running"):
                    break
                if time.time() > deadline:
                    raise SmokeFailure(
                        f"study {sid} still {detail['status']} at the deadline "
                        f"({detail['generations_done']}/{detail['generations_total']} generations)"
                    )
                procs.check_alive()
                time.sleep(0.2)
            if detail["status"] != "succeeded":
                raise SmokeFailure(f"study {sid} ended {detail['status']}: {detail.get('error')}")
            pareto = http.get(f"/api/studies/{sid}/pareto").json()
            designs = pareto.get("designs") or []
            if pareto.get("source") != "final" or not designs:
                raise SmokeFailure(f"study {sid}: empty or non-final Pareto front ({pareto.get('source')})")
            names_ = pareto["objective_names"]
            feasible = [[d["objectives"][n] for n in names_] for d in designs if d["feasible"]]
            if not non_dominated(feasible):
                raise SmokeFailure(f"study {sid}: the feasible Pareto designs dominate one another")
            csv = http.get(f"/api/studies/{sid}/export.csv")
            if csv.status_code != 200 or len(csv.text.strip().splitlines()) != len(designs) + 1:
                raise SmokeFailure(f"study {sid}: the CSV export does not match the front")
            out.append({**detail, "front": len(designs), "feasible": len(feasible)})
    return out


def run_gap(url: str, procs: Processes, deadline: float) -> dict:
    """A model-gap run on the shipped example, run by the service's workers; its report."""
    with httpx.Client(base_url=url, timeout=30) as http:
        r = http.post("/api/gap", json={"example": "compact-inertia"})
        if r.status_code != 202:
            raise SmokeFailure(f"POST /api/gap gave {r.status_code}: {r.text[:500]}")
        run_id = r.json()["id"]
        while (run := http.get(f"/api/gap/{run_id}").json())["status"] in ("queued", "running"):
            if time.time() > deadline:
                raise SmokeFailure(f"model-gap run {run_id} still {run['status']} at the deadline ({run['progress']})")
            procs.check_alive()
            time.sleep(0.2)
        effect = (run.get("report") or {}).get("effect") or {}
        if run["status"] != "done" or effect.get("type") != "powertrain_inertia":
            raise SmokeFailure(
                f"model-gap run {run_id} ended {run['status']} with {effect.get('type')!r} "
                f"(expected powertrain_inertia): {run.get('errors')}"
            )
        if http.get(f"/api/gap/{run_id}/report.html").status_code != 200:
            raise SmokeFailure(f"model-gap run {run_id}: no HTML report")
        return run


def phase_sqlite(workdir: Path) -> str:
    t0 = time.time()
    procs = Processes(workdir)
    try:
        url = procs.serve(["--db", str(workdir / "smoke.sqlite"), "--workers", "1"], env_for(None), "serve-sqlite")
        [detail] = run_studies(url, procs, ["smoke sqlite"], t0 + PHASE_TIMEOUT_S)
        gap = run_gap(url, procs, t0 + PHASE_TIMEOUT_S)
    finally:
        procs.stop()
    return (
        f"smoke sqlite: OK study {detail['id']} succeeded, {detail['generations_done']} generations, "
        f"front {detail['front']} designs ({detail['feasible']} feasible, non-dominated); model-gap run "
        f"{gap['verdict']} ({gap['report']['effect']['type']}); "
        f"in {time.time() - t0:.1f} s"
    )


def _pg_admin():
    from sqlalchemy.engine import make_url

    return make_url(PG_ADMIN_URL)


def phase_postgres(workdir: Path) -> str:
    t0 = time.time()
    try:
        import psycopg
    except ImportError as exc:
        raise SmokeFailure(f"psycopg is not installed: {exc}") from None
    admin = _pg_admin()
    conninfo = admin.set(drivername="postgresql").render_as_string(hide_password=False)
    name = f"mt_smoke_{uuid.uuid4().hex[:10]}"
    try:
        with psycopg.connect(conninfo, autocommit=True, connect_timeout=5) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
    except Exception as exc:  # noqa: BLE001
        raise SmokeFailure(
            f"PostgreSQL is unreachable at {admin.render_as_string(hide_password=True)}: {exc}"
        ) from None
    url = admin.set(drivername="postgresql+psycopg", database=name).render_as_string(hide_password=False)
    procs = Processes(workdir)
    try:
        env = env_for(url)
        up = subprocess.run(
            cli_command() + ["db", "upgrade"], cwd=workdir, env=env, capture_output=True, text=True, timeout=60
        )
        if up.returncode != 0:
            raise SmokeFailure(f"`mountopt db upgrade` failed ({up.returncode}): {up.stderr[-800:]}")
        api = procs.serve(["--no-worker", "--no-upgrade"], env, "serve-postgres")
        for i in range(2):
            procs.start(["worker"], env, f"worker-{i}")
        details = run_studies(api, procs, ["smoke postgres 1", "smoke postgres 2"], t0 + PHASE_TIMEOUT_S)
        gap = run_gap(api, procs, t0 + PHASE_TIMEOUT_S)
        with httpx.Client(base_url=api, timeout=30) as http:
            db = http.get("/healthz").json().get("database")
        if db != "postgresql":
            raise SmokeFailure(f"/healthz says the database is {db!r}, not postgresql")
        if any(d["attempts"] != 1 for d in details):
            raise SmokeFailure(f"a study ran more than once: {[(d['id'], d['attempts']) for d in details]}")
        workers = sorted({d["worker_id"].split(":")[1] for d in details if d.get("worker_id")})
    finally:
        procs.stop()
        try:
            with psycopg.connect(conninfo, autocommit=True, connect_timeout=5) as conn:
                conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        except Exception:  # noqa: BLE001
            pass
    fronts = ", ".join(f"study {d['id']}: {d['front']} designs" for d in details)
    return (
        f"smoke postgres: OK {len(details)} studies succeeded once each on 2 worker processes "
        f"(ran on pid {', '.join(workers)}); {fronts}; model-gap run {gap['verdict']} "
        f"({gap['report']['effect']['type']}); in {time.time() - t0:.1f} s"
    )


def main() -> int:
    os.chdir(ROOT)
    workdir = Path(tempfile.mkdtemp(prefix="mountopt-smoke-"))
    t0 = time.time()
    ok = False
    try:
        for phase in (phase_sqlite, phase_postgres):
            try:
                print(phase(workdir), flush=True)
            except SmokeFailure as exc:
                print(f"{phase.__name__.replace('phase_', 'smoke ')}: FAILED: {exc}", file=sys.stderr, flush=True)
                return 1
            except Exception as exc:  # noqa: BLE001 - anything else is a failure too, with its message
                print(
                    f"{phase.__name__.replace('phase_', 'smoke ')}: FAILED: {type(exc).__name__}: {exc}",
                    file=sys.stderr,
                    flush=True,
                )
                return 1
        ok = True
        print(f"smoke: OK in {time.time() - t0:.1f} s", flush=True)
        return 0
    finally:
        if ok:
            shutil.rmtree(workdir, ignore_errors=True)
        else:
            print(f"smoke: logs kept in {workdir}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
