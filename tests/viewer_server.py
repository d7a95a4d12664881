"""A real mountopt server for the browser tests: uvicorn in a thread on a free port, a
temporary SQLite store, the viewer routes included, and helpers that fill the store.

``ViewerServer(db_path).start()`` returns the server with ``.url``; ``.stop()`` ends it.
``run_small_study(server)`` submits a small study through the HTTP API and runs it to
completion with an in-process worker. ``store_fake_study(storage, n_designs)`` writes a
finished study with ``n_designs`` stored designs straight through the storage layer.
"""

from __future__ import annotations

import copy
import json
import socket
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ViewerServer:
    def __init__(self, db_path: Path, *, workers: int = 0, **settings: Any):
        from app.main import create_app, open_storage
        from app.settings import Settings

        self.settings = Settings(db=Path(db_path), database_url=None, **settings)
        self.storage = open_storage(self.settings, upgrade=True)
        self.app = create_app(self.settings, storage=self.storage, workers=workers, reaper=False)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self._server = None
        self._thread: threading.Thread | None = None

    def start(self, timeout: float = 30.0) -> "ViewerServer":
        import uvicorn

        config = uvicorn.Config(self.app, host="127.0.0.1", port=self.port, log_level="warning", lifespan="on")
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name="viewer-server", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self._server.started:
            if time.monotonic() > deadline or not self._thread.is_alive():
                raise RuntimeError("the viewer test server did not start")
            time.sleep(0.05)
        return self

    def stop(self) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=30)
        self.storage.dispose()

    # ----------------------------------------------------------------- HTTP helpers

    def get_json(self, path: str) -> Any:
        with urllib.request.urlopen(self.url + path, timeout=60) as r:
            return json.loads(r.read())

    def get_text(self, path: str) -> str:
        with urllib.request.urlopen(self.url + path, timeout=60) as r:
            return r.read().decode("utf-8")

    def post_json(self, path: str, data: Any) -> tuple[int, Any]:
        req = urllib.request.Request(
            self.url + path, data=json.dumps(data).encode(), method="POST", headers={"content-type": "application/json"}
        )
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read() or b"null")


def serve_for_module(tmp_path_factory, name: str, **server: Any):  # noqa: ANN001
    """The body of a module-scoped server fixture: ``yield from serve_for_module(...)``
    yields a started server on a fresh SQLite file and stops it afterwards (``server``:
    ViewerServer's keywords, e.g. ``workers=1`` for embedded worker threads)."""
    srv = ViewerServer(tmp_path_factory.mktemp(name) / "viewer.sqlite", **server).start()
    try:
        yield srv
    finally:
        srv.stop()


def small_study(population: int = 16, generations: int = 3, samples: int = 6, seed: int = 3) -> dict:
    """The shipped robust study (30 variables, 6 objectives) at a test-sized budget."""
    data = json.loads((EXAMPLES / "robust-study.json").read_text())
    data = copy.deepcopy(data)
    data["name"] = "viewer test study"
    data["algorithm"].update(population=population, generations=generations, seed=seed)
    data["uncertainty"]["samples"] = samples
    data.setdefault("settings", {})["reevaluation_samples"] = 20
    return data


def run_small_study(server: ViewerServer, **kwargs: Any) -> int:
    """Submit a small study through the API and run it to the end with an in-process worker."""
    from app.worker import Worker

    status, body = server.post_json("/api/studies", small_study(**kwargs))
    if status != 201:
        raise RuntimeError(f"submitting the test study failed: {status} {body}")
    Worker(server.storage, server.settings).serve(exit_when_idle=True)
    row = server.storage.get_study(body["id"])
    if row.status != "succeeded":
        raise RuntimeError(f"the test study ended {row.status}: {row.error}")
    return body["id"]


class FakeStudy:
    """A study of ``owner`` written straight through the storage layer, one generation at a
    time: ``record(gen)`` stores generation ``gen`` (random but plausible objectives and
    variables), ``finish()`` stores the final front, ``end(status)`` ends it otherwise
    (e.g. "cancelled"). Until then it is running, as a worker's study is."""

    def __init__(self, storage, population: int, generations: int, seed: int = 0, owner: str = "local"):  # noqa: ANN001
        from app.orm import Study as StudyRow
        from app.storage import utcnow
        from app.worker import new_worker_id
        from solver.study import load_study

        spec = small_study(population=population, generations=generations)
        spec["name"] = f"fake study with {population * generations} designs"
        self.storage, self.pop, self.generations = storage, population, generations
        self.study = load_study(spec, base_dir=EXAMPLES)
        row = storage.create_study(self.study.to_json(), name=spec["name"], owner=owner, generations_total=generations)
        self.id = row.id
        self.wid = new_worker_id("fake")
        with storage.session() as s:  # claim this very study (other queued studies stay queued)
            r = s.get(StudyRow, row.id)
            r.status, r.worker_id, r.heartbeat_at, r.started_at, r.attempts = "running", self.wid, utcnow(), utcnow(), 1
        self.rng = np.random.default_rng(seed)
        self.lo = np.array([v.lower for v in self.study.spec.design_variables])
        self.hi = np.array([v.upper for v in self.study.spec.design_variables])
        self.F = self.G = self.X = None

    def record(self, gen: int) -> None:
        from solver.recorder import ranks

        pop, rng, study = self.pop, self.rng, self.study
        n_obj, n_con = len(study.objective_names), len(study.constraint_names)
        X = self.lo + (self.hi - self.lo) * rng.random((pop, self.lo.size))
        F = np.abs(rng.normal(1.0 / gen, 0.3, (pop, n_obj)))
        G = rng.normal(-0.2 * gen, 0.5, (pop, n_con))
        feasible = np.all(G <= 0, axis=1)
        rank = ranks(F, feasible)
        self.storage.record_generation(
            self.id,
            self.wid,
            {
                "generation": gen,
                "n_evals": pop * gen,
                "n_systems": pop * gen * study.samples,
                "elapsed_s": gen * 1.0,
                "hypervolume": 1 - 0.5 / gen,
                "feasible": int(feasible.sum()),
                "population": pop,
                "redraws": 0,
                "X": X.tolist(),
                "F": F.tolist(),
                "G": G.tolist(),
                "rank": rank.tolist(),
            },
            None,
        )
        self.X, self.F, self.G = X, F, G

    def finish(self) -> int:
        from solver.recorder import ranks

        study, X, F, G = self.study, self.X, self.F, self.G
        feasible = np.all(G <= 0, axis=1)
        front = np.flatnonzero(feasible & (ranks(F, feasible) == 0))
        pareto = [
            {
                "index": int(i),
                "feasible": True,
                "x": dict(zip(study.variable_paths, X[i].tolist())),
                "objectives": dict(zip(study.objective_names, F[i].tolist())),
                "constraints": dict(zip(study.constraint_names, G[i].tolist())),
                "reevaluated": dict(zip(study.objective_names, (F[i] * 1.05).tolist())),
            }
            for i in front
        ]
        self.storage.finish(self.id, self.wid, pareto)
        return self.id

    def end(self, status: str) -> None:
        from app.orm import Study as StudyRow
        from app.storage import utcnow

        with self.storage.session() as s:
            r = s.get(StudyRow, self.id)
            r.status, r.finished_at = status, utcnow()


def store_fake_study(
    storage,
    n_designs: int = 10_000,
    generations: int = 10,
    seed: int = 0,  # noqa: ANN001
    owner: str = "local",
) -> int:
    """A finished study of ``owner`` with ``n_designs`` stored designs (``generations`` ×
    population), written through the storage layer; objectives and variables are random but
    plausible."""
    fake = FakeStudy(storage, n_designs // generations, generations, seed=seed, owner=owner)
    for gen in range(1, generations + 1):
        fake.record(gen)
    return fake.finish()


def finished_gap_run(server: "ViewerServer", example: str, timeout_s: float = 120.0) -> tuple[str, dict]:
    """A model-gap run of a shipped example made through the API, to the end: (id, report)."""
    status, body = server.post_json("/api/gap", {"example": example})
    assert status == 202, body
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        job = server.get_json(f"/api/gap/{body['id']}")
        if job["status"] in ("done", "failed"):
            assert job["status"] == "done", job
            return body["id"], job["report"]
        time.sleep(0.3)
    raise AssertionError(f"the {example} run did not finish in {timeout_s:g} s")
