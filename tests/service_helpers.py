"""Shared builders for the service tests: the app's test client, a small API study, and a
real ``mountopt serve`` process (app/service_process.py, as the benches and the CI smoke start it).

Test modules import these (or use the ``client`` and ``small_study`` fixtures of
tests/conftest.py) instead of each other's private helpers.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

from fastapi.testclient import TestClient

from app import service_process
from app.service_process import ROOT, non_dominated, small_study

#: The service's command line, run as a child process.
SERVICE = service_process.cli_command()


def api_study(**algorithm) -> dict:
    """The shipped study (system by name) at an API-test budget: 12 designs × 3 generations ×
    4 samples; ``algorithm`` overrides its algorithm fields."""
    budget = {"population": 12, "generations": 3, "seed": 5, **algorithm}
    return small_study("api test study", samples=4, reevaluation_samples=8, **budget)


def mountopt(*args, **kwargs) -> subprocess.CompletedProcess:
    """``mountopt ARGS`` as a user runs it, from the repository root: its exit code and its
    captured stdout and stderr (text)."""
    return subprocess.run(
        [*SERVICE, *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        **kwargs,
    )


def make_client(
    store: Path | str,
    *,
    workers: int = 0,
    upgrade: bool | None = None,
    raise_server_exceptions: bool = False,
    **settings,
) -> TestClient:
    """A TestClient of the real app (no reaper thread). ``store`` is a directory, which gets
    a fresh SQLite file ``api.sqlite``, or a database URL; ``settings`` are Settings fields;
    ``workers`` embedded worker threads; ``upgrade`` as in ``create_app``."""
    from app.main import create_app
    from app.settings import Settings

    if isinstance(store, Path):
        s = Settings(db=store / "api.sqlite", database_url=None, **settings)
    else:
        s = Settings(database_url=store, **settings)
    app = create_app(s, reaper=False, upgrade=upgrade, workers=workers)
    return TestClient(app, raise_server_exceptions=raise_server_exceptions)


def start_serve(args: list[str], env: dict[str, str], cwd: Path) -> tuple[subprocess.Popen, str]:
    """``mountopt serve --port 0 ARGS`` in ``cwd``: the process and its URL once it serves.
    Its log goes to a file in ``cwd``; raises ``ServeFailed`` if it does not start."""
    return service_process.start_serve(args, env=env, cwd=cwd, log=cwd / f"serve-{time.time_ns()}.log")


def check_front(http, sid: int) -> None:
    """The final front of study ``sid`` (an httpx client of a running service) is a
    non-empty, mutually non-dominated set."""
    pareto = http.get(f"/api/studies/{sid}/pareto").json()
    assert pareto["source"] == "final" and pareto["designs"]
    names = pareto["objective_names"]
    assert non_dominated([[d["objectives"][n] for n in names] for d in pareto["designs"] if d["feasible"]])
