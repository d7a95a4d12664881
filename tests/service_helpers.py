"""Shared builders for the service tests: the app's test client, a small API study, and a
real ``mountopt serve`` process.

Test modules import these (or use the ``client`` and ``small_study`` fixtures of
tests/conftest.py) instead of each other's private helpers.
"""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

from fastapi.testclient import TestClient

ROOT = Path(__file__).resolve().parent.parent
STUDY = json.loads((ROOT / "examples" / "robust-study.json").read_text())
#: The service's command line, run as a child process.
SERVICE = [sys.executable, "-m", "app.cli_service"]


def api_study(**algorithm) -> dict:
    """The shipped study (system by name) at an API-test budget: 12 designs × 3 generations ×
    4 samples; ``algorithm`` overrides its algorithm fields."""
    data = copy.deepcopy(STUDY)
    data["name"] = "api test study"
    data["algorithm"].update({"population": 12, "generations": 3, "seed": 5, **algorithm})
    data["uncertainty"]["samples"] = 4
    data.setdefault("settings", {})["reevaluation_samples"] = 8
    return data


def mountopt(*args, **kwargs) -> subprocess.CompletedProcess:
    """``mountopt ARGS`` as a user runs it, from the repository root: its exit code and its
    captured stdout and stderr (text)."""
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *map(str, args)],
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
    Its log goes to a file in ``cwd``."""
    log = open(cwd / f"serve-{time.time_ns()}.log", "w")  # noqa: SIM115 - the child writes it until it ends
    proc = subprocess.Popen(
        SERVICE + ["serve", "--port", "0", *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=log, text=True
    )
    assert proc.stdout is not None
    deadline = time.time() + 60
    for line in proc.stdout:
        match = re.search(r"mountopt serving on (http://[\w.\-]+:\d+)", line)
        if match:
            # keep draining the output so the server never blocks on a full pipe
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
            return proc, match.group(1)
        assert time.time() < deadline, "serve did not start"
    raise AssertionError(f"serve exited with {proc.wait()}")


def non_dominated(front: list[list[float]]) -> bool:
    """No point of ``front`` is dominated by another (all objectives minimised)."""
    for i, a in enumerate(front):
        for j, b in enumerate(front):
            if i != j and all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b)):
                return False
    return True


def check_front(http, sid: int) -> None:
    """The final front of study ``sid`` (an httpx client of a running service) is a
    non-empty, mutually non-dominated set."""
    pareto = http.get(f"/api/studies/{sid}/pareto").json()
    assert pareto["source"] == "final" and pareto["designs"]
    names = pareto["objective_names"]
    assert non_dominated([[d["objectives"][n] for n in names] for d in pareto["designs"] if d["feasible"]])
