"""Long computations off the request path: a bounded pool of processes of their own.

A ride scenario takes seconds to minutes of numerical integration. Run inside a request it
held one of the few threads that serve every read (``api_threads``), and the GIL besides:
two rides stalled ``GET /api/studies`` for seconds. :class:`ComputePool` runs them in
``ride_workers`` separate processes (started on first use with ``spawn``, so they inherit
no lock of the server's threads, and at a lower CPU priority, ``os.nice(COMPUTE_NICE)``, so
that the server's reads go first on a busy machine). At most ``max_pending_rides`` run or
wait at once; past that :class:`PoolBusy` (the API says 429 with ``Retry-After``). The
request awaits its result without holding a thread.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor
from typing import Any

log = logging.getLogger("mountopt.compute")

COMPUTE_NICE = 10


class PoolBusy(Exception):
    def __init__(self, limit: int):
        super().__init__(limit)
        self.limit = limit


def _child_init() -> None:
    try:
        os.nice(COMPUTE_NICE)
    except OSError:  # pragma: no cover - a platform without nice
        pass
    try:  # one BLAS thread per process: the pool's size is the parallelism
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except Exception:  # noqa: BLE001
        pass


def run_ride(body: dict[str, Any], max_steps: int) -> tuple[str, Any]:
    """In a pool process: validate a ride scenario, check its cost against ``max_steps``,
    run it and shape it for display. ``("ok", result)`` or ``("errors", ["path: reason",
    ...])`` (exceptions with their own arguments do not pickle back reliably). Validation
    runs here too: its first call imports and compiles the ride models, seconds that would
    otherwise hold an API thread."""
    from models.ride.results import for_display
    from models.ride.scenario import ScenarioError, prepare

    try:
        prepared = prepare(body)
    except ScenarioError as exc:
        return "errors", list(exc.errors)
    except (TypeError, KeyError, AttributeError, IndexError) as exc:  # a shape the validators missed
        log.warning("a ride scenario broke its validation", exc_info=True)
        return "errors", [
            f"(top level): the scenario is not a valid mountopt.ride/1 document ({type(exc).__name__}: {exc})"
        ]
    if prepared.steps > max_steps:
        return "errors", [
            f"simulation.duration: the scenario needs {prepared.steps:.3g} time steps over its cases, "
            f"more than max_ride_steps = {max_steps:.3g} (MOUNTOPT_MAX_RIDE_STEPS): shorten it, lower "
            "simulation.fs or run it with `mountopt ride`"
        ]
    try:
        return "ok", for_display(prepared.run())
    except ScenarioError as exc:
        return "errors", list(exc.errors)
    except (RuntimeError, ValueError) as exc:  # an integration the scenario's numbers make fail
        return "errors", [f"simulation: the run failed: {exc}"]


class ComputePool:
    """``workers`` processes for long computations; at most ``max_pending`` jobs at once."""

    def __init__(self, workers: int, max_pending: int):
        self.workers, self.max_pending = workers, max_pending
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()
        self._pending = 0

    def _executor(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    self.workers, mp_context=multiprocessing.get_context("spawn"), initializer=_child_init
                )
            return self._pool

    async def run(self, fn, *args: Any) -> Any:  # noqa: ANN001
        """``fn(*args)`` in a pool process; PoolBusy past ``max_pending`` jobs."""
        with self._lock:
            if self._pending >= self.max_pending:
                raise PoolBusy(self.max_pending)
            self._pending += 1
        try:
            return await asyncio.wrap_future(self._executor().submit(fn, *args))
        finally:
            with self._lock:
                self._pending -= 1

    @property
    def pending(self) -> int:
        return self._pending

    def shutdown(self) -> None:
        """Stop the processes now; a job still running is abandoned (its request gets no answer)."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(timeout=10)
