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


# Studies loaded in a pool process, by the API's study key: a stored spec never changes, and
# loading one (system, layout, scatter) costs more than a what-if's evaluation.
_POOL_STUDIES: dict[tuple, Any] = {}
_POOL_STUDIES_MAX = 8


def _pool_study(key: tuple, spec: dict[str, Any]):  # noqa: ANN202 - a solver.study.Study
    study = _POOL_STUDIES.pop(key, None)
    if study is None:
        from solver.study import load_study

        study = load_study(spec, stored=True)  # accepted earlier: as it was accepted
    _POOL_STUDIES[key] = study
    while len(_POOL_STUDIES) > _POOL_STUDIES_MAX:
        _POOL_STUDIES.pop(next(iter(_POOL_STUDIES)))
    return study


def _pool_design(study, x: dict[str, float] | None):  # noqa: ANN001, ANN202
    from solver.sensitivity import design_from_values

    return None if x is None else design_from_values(study, x)


NO_SCATTER = "uncertainty: the study has no scatter (no parameters, no point masses)"


def _answer(compute: Any) -> tuple[str, Any]:
    """``("ok", document)`` of a sensitivity or what-if run, or ``("errors", lines)`` naming
    the field a design or sample count the study cannot take."""
    from solver.sensitivity import DesignError

    try:
        return "ok", compute().to_dict()
    except DesignError as exc:
        return "errors", [f"design: {line}" for line in exc.errors]
    except ValueError as exc:
        return "errors", [f"samples: {exc}"]


def run_sensitivity(
    key: tuple, spec: dict[str, Any], x: dict[str, float] | None, options: dict[str, Any]
) -> tuple[str, Any]:
    """In a pool process: the Sobol' indices of a stored study's design (``x`` by variable
    path, None for the nominal design), the document ``mountopt sensitivity`` writes as
    sensitivity.json. ``options``: ``samples``, ``seed``, ``design_source``. ``("ok",
    document)``, ``("errors", lines)`` for a request the study cannot answer (422) or
    ``("conflict", lines)`` for a study without scatter (409)."""
    from solver.sensitivity import (
        MAX_SYSTEMS,
        design_sensitivity,
        level_groups,
        saltelli_rows,
        scatter_factors,
    )

    study = _pool_study(key, spec)
    factors = scatter_factors(study)
    if not factors:
        return "conflict", [NO_SCATTER]
    samples = options["samples"]
    rows = saltelli_rows(len(factors), level_groups(factors), samples)
    if rows > MAX_SYSTEMS:
        return "errors", [f"samples: {samples:,} base samples need {rows:,} systems here; the limit is {MAX_SYSTEMS:,}"]
    return _answer(
        lambda: design_sensitivity(
            study,
            _pool_design(study, x),
            base_samples=samples,
            seed=options.get("seed"),
            design_source=options.get("design_source"),
        )
    )


def run_what_if(
    key: tuple, spec: dict[str, Any], x: dict[str, float] | None, options: dict[str, Any]
) -> tuple[str, Any]:
    """In a pool process: ``mountopt what-if`` of a stored study's design, the document of
    what-if.json. ``options``: ``scales`` ([pattern, scale] pairs), ``samples``, ``seed``,
    ``design_source``; results as :func:`run_sensitivity`'s (a scale pattern that names no
    scattered parameter is an error of ``scales.PATTERN``)."""
    from solver.sensitivity import DesignError, scatter_factors
    from solver.what_if import scale_vector, what_if

    study = _pool_study(key, spec)
    factors = scatter_factors(study)
    if not factors:
        return "conflict", [NO_SCATTER]
    scales = [(str(p), float(v)) for p, v in options["scales"]]
    errors = []
    for pattern, value in scales:
        try:
            scale_vector(factors, [(pattern, value)])
        except DesignError as exc:
            errors += [f"scales.{pattern}: {line.removeprefix(pattern + ': ')}" for line in exc.errors]
    if errors:
        return "errors", errors
    return _answer(
        lambda: what_if(
            study,
            scales,
            _pool_design(study, x),
            samples=options["samples"],
            seed=options.get("seed"),
            design_source=options.get("design_source"),
        )
    )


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
