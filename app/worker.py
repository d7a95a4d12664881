"""Workers: claim a queued study, run it, persist every generation, survive crashes; and
run the queued model-gap runs (``POST /api/gap``, app/gap_storage.py) and sensitivity and
what-if jobs (``POST /api/studies/{id}/sensitivity``, ``/what-if``, app/analysis_storage.py)
the same way (both are jobs of one store contract, app/job_storage.py).

A :class:`Worker` loops (:meth:`Worker.serve`):

1. requeue stale studies (heartbeat older than ``stale_timeout_s``; any worker may);
2. :meth:`Storage.claim` one queued study atomically (idle: wait ``worker_poll_s``);
3. start a heartbeat thread that refreshes the heartbeat every ``heartbeat_interval_s``
   and picks up a cancel request;
4. load the study and run it with the solver, resuming from the study's last checkpoint;
   every generation is stored together with its checkpoint in one transaction;
5. between generations, and inside one between physics chunks and between the
   surrogate's inner generations (solver/stopping.py), the solver asks ``should_stop``
   (which looks the cancel request up at most every ``CANCEL_POLL_S``): true after a cancel request (the
   study ends cancelled), when the claim was lost (requeued as stale, deleted: the worker
   drops the study without writing), or when the worker is stopped (the study is released
   back to the queue and resumes from its checkpoint elsewhere);
6. on success the Pareto front is stored (succeeded); on any exception the study is
   marked failed with the error message, and the worker goes on with the next study.

Sensitivity and what-if jobs are claimed first (seconds each, and someone waits on the
design page), then model-gap runs (seconds, at most minutes), then studies; a worker running
a study also takes up to ``ANALYSES_PER_GENERATION`` queued jobs after each generation it
stores, so a long study delays a job by one generation at most. Neither jobs nor runs have
checkpoints: their heartbeat is refreshed while they compute, and one whose worker was
killed is requeued like a study and computed again from the start.

A worker killed with ``kill -9`` leaves its study running with a heartbeat that stops;
after ``stale_timeout_s`` another worker (or the API) requeues it, and the next claimer
resumes from the last checkpoint.

The database may go away (a PostgreSQL restart, a failover): every store call of a
running study is retried on connection errors with exponential backoff for up to
``DB_RETRY_S`` seconds (the engine's ``pool_pre_ping`` replaces dead pooled connections),
and the idle loop backs off from ``worker_poll_s`` up to ``MAX_IDLE_BACKOFF_S`` while the
store is unreachable. A worker never exits because of a database outage.

Failures: the solver marks a design with failed samples (statics that do not converge, a
NaN metric) infeasible and goes on (docs/physics.md, "Robust evaluation"). Anything that
raises out of the study (it cannot be loaded, the evaluation of a generation raises) fails
the study with ``"<stage>: <ExceptionType>: <message>"`` stored in ``studies.error``, for
example ``"evaluating generation 3: LinAlgError: Singular matrix"``.

When ``DASK_SCHEDULER_ADDRESS`` is set, the default runner evaluates on that Dask cluster
(solver/parallel.py); the client is made once per worker process. Otherwise ``mountopt
worker`` evaluates in its own process on a thread per core, or on a local process pool with
``--processes N``; the embedded workers of ``serve`` run in their own process with one
kernel thread.

The solver functions are looked up lazily (``solver.study.load_study`` and
``solver.runner.run_study``); tests may pass stand-ins with the same signatures.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
import traceback
import uuid
from collections.abc import Callable
from typing import Any

from sqlalchemy.exc import DBAPIError, OperationalError

from .states import RunOutcome
from .settings import Settings
from .analysis_storage import AnalysisStore, ClaimedAnalysis
from .gap_storage import ClaimedGapRun, GapRunStore
from .job_storage import JobStore
from .storage import Claimed, LostClaim, Storage, StorageError

log = logging.getLogger("mountopt.worker")

DB_RETRY_S = 90.0  # how long a running study's store calls are retried while the database is away
MAX_IDLE_BACKOFF_S = 15.0
PROGRESS_WRITE_S = 0.5  # a model-gap run's progress message is written at most this often
CANCEL_POLL_S = 1.0  # a running study looks up its cancel request at most this often
ANALYSES_PER_GENERATION = 4  # sensitivity / what-if jobs a study's worker takes after each generation


def _transient(exc: BaseException) -> bool:
    """A lost or refused database connection (worth retrying), not a bug or a refusal."""
    if isinstance(exc, OperationalError):
        return True
    return isinstance(exc, DBAPIError) and bool(getattr(exc, "connection_invalidated", False))


def retrying(fn: Callable[..., Any], *args: Any, budget_s: float = DB_RETRY_S, what: str = "", **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, retried on connection errors with backoff 0.25, 0.5, ... 8 s."""
    deadline = time.monotonic() + budget_s
    delay = 0.25
    while True:
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001
            if not _transient(exc) or time.monotonic() + delay > deadline:
                raise
            log.warning(
                "%s: database unavailable (%s); retrying in %.2g s",
                what or getattr(fn, "__name__", "store"),
                type(exc).__name__,
                delay,
            )
            time.sleep(delay)
            delay = min(8.0, delay * 2)


def new_worker_id(tag: str = "") -> str:
    """hostname:pid:random, unique per worker (and per embedded worker thread)."""
    return f"{socket.gethostname()}:{os.getpid()}:{tag}{uuid.uuid4().hex[:8]}"


def _default_load(spec: dict[str, Any]):
    from solver.study import load_study

    return load_study(spec, stored=True)  # a stored study runs as it was accepted


_DASK: dict[str, Any] = {}
_DASK_LOCK = threading.Lock()


def _dask_mapper():
    """map_chunks for DASK_SCHEDULER_ADDRESS (one client per process), or None."""
    from solver.parallel import SCHEDULER_ENV, mapper_from_environment

    address = os.environ.get(SCHEDULER_ENV)
    if not address:
        return None
    with _DASK_LOCK:
        if _DASK.get("address") != address:
            map_chunks, client = mapper_from_environment()
            _DASK.update(address=address, map_chunks=map_chunks, client=client)
        return _DASK["map_chunks"]


class StudyRunner:
    """``run_study`` with this worker process's evaluator: the Dask cluster of
    ``DASK_SCHEDULER_ADDRESS`` if it is set, else a local process pool of ``processes``
    (None or 1: in this process, on a thread per core), started at the first study and kept."""

    def __init__(self, processes: int | None = 1):
        self.processes = processes
        self.pool = None

    def __call__(self, study, **kwargs):  # noqa: ANN001
        from solver.parallel import local_mapper
        from solver.runner import run_study

        map_chunks = _dask_mapper()
        if map_chunks is None:
            if self.pool is None and self.processes != 1:
                self.pool = local_mapper(self.processes)
            map_chunks = self.pool
        if map_chunks is not None:
            kwargs.setdefault("map_chunks", map_chunks)
        return run_study(study, **kwargs)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool = None


class _Heartbeat(threading.Thread):
    """Calls ``beat()`` every ``interval`` until stopped; notes a cancel (``beat()`` true)
    and a lost claim (LostClaim)."""

    def __init__(self, name: str, beat: Callable[[], Any], interval: float):
        super().__init__(name=f"heartbeat-{name}", daemon=True)
        self.beat, self.interval = beat, interval
        self.stop_event = threading.Event()
        self.cancel = threading.Event()
        self.lost = threading.Event()

    def run(self) -> None:
        while not self.stop_event.wait(self.interval):
            try:
                if self.beat():
                    self.cancel.set()
            except LostClaim:
                self.lost.set()
                return
            except Exception:  # noqa: BLE001 - a database hiccup: try again next beat
                log.warning("%s failed", self.name, exc_info=True)

    def stop(self) -> None:
        self.stop_event.set()
        if self.is_alive() and threading.current_thread() is not self:
            self.join(timeout=self.interval + 5)


def _default_gap(measurement: dict[str, Any], progress: Callable[[str], None]) -> dict[str, Any]:
    """Parse a stored measurement (its system inline, or by name from examples/ only) and run
    the workflow, telling ``progress`` of every stage and candidate."""
    from solver.gap.measurement import parse_measurement
    from solver.gap.workflow import run_gap

    return run_gap(parse_measurement(measurement, allow_paths=False), progress=progress, detail=progress)


def _default_analysis(
    kind: str, key: tuple, spec: dict[str, Any], x: dict[str, float] | None, options: dict[str, Any], design: dict
) -> dict[str, Any]:
    from .analysis import run

    return run(kind, key, spec, x, options, design)


class Worker:
    """One worker; run several (threads or processes) on one store to scale."""

    def __init__(
        self,
        storage: Storage,
        settings: Settings,
        *,
        worker_id: str | None = None,
        load: Callable[[dict[str, Any]], Any] | None = None,
        run: Callable[..., Any] | None = None,
        gap: Callable[[dict[str, Any], Callable[[str], None]], dict[str, Any]] | None = None,
        analysis: Callable[..., dict[str, Any]] | None = None,
    ):
        self.storage = storage
        self.analyses = AnalysisStore(storage)
        self.analysis = analysis or _default_analysis
        self.gap_runs = GapRunStore(storage)
        self.gap = gap or _default_gap
        self.settings = settings
        self.worker_id = worker_id or new_worker_id()
        self.load = load or _default_load
        self.run = run or StudyRunner()
        self.stop_event = threading.Event()

    # ----------------------------------------------------------------------- the loop

    def serve(self, *, max_studies: int | None = None, exit_when_idle: bool = False) -> int:
        """Claim and run studies and model-gap runs until :meth:`stop` (or limits); returns how
        many ran."""
        done = 0
        backoff = self.settings.worker_poll_s
        log.info("worker %s serving", self.worker_id)
        while not self.stop_event.is_set():
            try:
                ran = self.run_once()
            except Exception as exc:  # noqa: BLE001 - a database outage must not end the worker
                if _transient(exc):
                    log.warning(
                        "worker %s: database unavailable (%s); retrying in %.2g s",
                        self.worker_id,
                        type(exc).__name__,
                        backoff,
                    )
                else:
                    log.exception("worker %s: store error; retrying in %.2g s", self.worker_id, backoff)
                self.stop_event.wait(backoff)
                backoff = min(MAX_IDLE_BACKOFF_S, backoff * 2)
                continue
            backoff = self.settings.worker_poll_s
            if ran:
                done += 1
                if max_studies is not None and done >= max_studies:
                    break
            elif exit_when_idle:
                break
            else:
                self.stop_event.wait(self.settings.worker_poll_s)
        return done

    def stop(self) -> None:
        self.stop_event.set()

    def run_once(self) -> bool:
        """Requeue stale work, claim one sensitivity or what-if job, else one model-gap run
        (the shorter work goes first), else one study, and run it. False when nothing was
        queued."""
        for study_id in self.storage.requeue_stale(self.settings.stale_timeout_s):
            log.warning("requeued stale study %s", study_id)
        for jobs in (self.gap_runs, self.analyses):
            for job_id in jobs.requeue_stale(self.settings.stale_timeout_s):
                log.warning("requeued stale %s %s", jobs.noun, job_id)
        if self.run_analysis_once():
            return True
        gap_run = self.gap_runs.claim(self.worker_id)
        if gap_run is not None:
            self.run_gap_claimed(gap_run)
            return True
        claimed = self.storage.claim(self.worker_id)
        if claimed is None:
            return False
        self.run_claimed(claimed)
        return True

    # -------------------------------------------------------------------- one study

    def run_claimed(self, claimed: Claimed) -> RunOutcome:
        """Run a study this worker claimed; returns its outcome (succeeded, failed, ...)."""
        sid, wid = claimed.id, self.worker_id
        beat = _Heartbeat(f"study-{sid}", lambda: self.storage.heartbeat(sid, wid), self.settings.heartbeat_interval_s)
        beat.start()
        log.info("worker %s: running study %s (attempt %s)", wid, sid, claimed.attempts)
        stage = ["loading the study"]

        polled = [time.monotonic()]

        def should_stop() -> bool:
            # asked between generations and inside them (solver/stopping.py); a cancel is
            # looked up here at most every CANCEL_POLL_S, not only at the heartbeat
            if beat.cancel.is_set() or beat.lost.is_set() or self.stop_event.is_set():
                return True
            if time.monotonic() - polled[0] >= CANCEL_POLL_S:
                polled[0] = time.monotonic()
                try:
                    if self.storage.cancel_requested(sid):
                        beat.cancel.set()
                except Exception:  # noqa: BLE001 - a database hiccup: the heartbeat tries again
                    log.warning("study %s: reading its cancel request failed", sid, exc_info=True)
            return beat.cancel.is_set()

        def on_generation(record, checkpoint: bytes) -> None:  # noqa: ANN001
            data = record.to_dict() if hasattr(record, "to_dict") else dict(record)
            cancel = retrying(
                self.storage.record_generation,
                sid,
                wid,
                data,
                checkpoint,
                what=f"study {sid}: storing generation {data.get('generation')}",
            )
            stage[0] = f"evaluating generation {int(data.get('generation', -1)) + 1}"
            if cancel:
                beat.cancel.set()
            self._analyses_between_generations()

        def body() -> RunOutcome:
            study = self.load(claimed.spec)
            ck = retrying(self.storage.latest_checkpoint, sid, what=f"study {sid}: reading the checkpoint")
            stage[0] = f"evaluating generation {0 if ck is None else ck.generation + 1}"
            result = self.run(
                study, checkpoint=None if ck is None else ck.data, on_generation=on_generation, should_stop=should_stop
            )
            if beat.lost.is_set():
                raise LostClaim(f"study {sid} was taken away from {wid}")
            if result is None:
                if beat.cancel.is_set() or retrying(self.storage.cancel_requested, sid):
                    retrying(self.storage.finish_cancelled, sid, wid, what=f"study {sid}: cancelling")
                    return RunOutcome.CANCELLED
                if self.stop_event.is_set():  # shutting down: hand the study back at once
                    retrying(self.storage.release, sid, wid, what=f"study {sid}: releasing")
                    return RunOutcome.RELEASED
                raise RuntimeError("the solver stopped without a result and without a cancel request")
            stage[0] = "storing the Pareto front"
            pareto = [d.to_dict() if hasattr(d, "to_dict") else dict(d) for d in result.pareto]
            retrying(self.storage.finish, sid, wid, pareto, what=f"study {sid}: storing the front")
            return RunOutcome.SUCCEEDED

        return self._settle(
            f"study {sid}", beat, body, lambda: stage[0], lambda message: self.storage.fail(sid, wid, message)
        )

    # ------------------------------------------------------- sensitivity and what-if jobs

    def run_analysis_once(self) -> bool:
        """Claim one queued sensitivity or what-if job and run it; False when none was queued."""
        claimed = self.analyses.claim(self.worker_id)
        if claimed is None:
            return False
        self.run_analysis_claimed(claimed)
        return True

    def _analyses_between_generations(self) -> None:
        """Up to ANALYSES_PER_GENERATION queued jobs, between two generations of a study (its
        own heartbeat thread goes on meanwhile); a store error leaves them to the next time."""
        for _ in range(ANALYSES_PER_GENERATION):
            if self.stop_event.is_set():
                return
            try:
                if not self.run_analysis_once():
                    return
            except Exception:  # noqa: BLE001 - the study must not fail because of a job
                log.warning("worker %s: claiming an analysis between generations failed", self.worker_id, exc_info=True)
                return

    def run_analysis_claimed(self, claimed: ClaimedAnalysis) -> RunOutcome:
        """Compute a job this worker claimed; returns done, failed, lost or abandoned. A
        refused request (AnalysisRefused: checked at submission, so only a changed limit)
        fails with its ``field: reason`` lines."""
        from .analysis import AnalysisRefused, study_key

        what = f"{claimed.kind} job {claimed.id}"

        def compute(beat: _Heartbeat) -> dict[str, Any]:
            row = retrying(self.storage.get_study, claimed.study_id, what=f"{what}: reading its study")
            return self.analysis(claimed.kind, study_key(row), row.spec, claimed.x, claimed.options, claimed.design)

        return self._run_job(
            self.analyses, claimed, what, f"computing the {claimed.kind}", compute, refused=AnalysisRefused
        )

    # ----------------------------------------------------------------- one model-gap run

    def run_gap_claimed(self, claimed: ClaimedGapRun) -> RunOutcome:
        """Run a model-gap run this worker claimed; returns done, failed, lost or abandoned.

        The workflow stops only at its progress reports: a run deleted or taken away meanwhile
        ends there; a worker asked to stop finishes the run first (a killed one leaves it to be
        requeued as stale and run again).
        """
        rid, wid = claimed.id, self.worker_id
        what = f"model-gap run {rid}"

        def compute(beat: _Heartbeat) -> dict[str, Any]:
            last_write = [0.0]

            def progress(message: str) -> None:
                # A run deleted or requeued meanwhile stops here (LostClaim out of the workflow).
                if beat.lost.is_set():
                    raise LostClaim(f"{what} was taken away from {wid}")
                if time.monotonic() - last_write[0] < PROGRESS_WRITE_S:
                    return  # the next message will do: at most one progress write per PROGRESS_WRITE_S
                last_write[0] = time.monotonic()
                try:
                    self.gap_runs.beat(rid, wid, message)
                except LostClaim:
                    beat.lost.set()
                    raise
                except Exception:  # noqa: BLE001 - progress is best effort; the heartbeat goes on
                    log.warning("%s: progress not stored", what, exc_info=True)

            return self.gap(claimed.measurement, progress)

        return self._run_job(self.gap_runs, claimed, what, "the run failed", compute)

    # ------------------------------------------------------------ any job, and the end

    def _run_job(
        self,
        jobs: JobStore,
        claimed: Any,
        what: str,
        stage: str,
        compute: Callable[[_Heartbeat], dict[str, Any]],
        *,
        refused: type[Exception] | tuple[type[Exception], ...] = (),
    ) -> RunOutcome:
        """Run ``claimed``, a job of ``jobs`` this worker claimed: ``compute(beat)`` gives its
        result while its heartbeat runs, and the result is stored. A ``refused`` exception
        fails the job with its ``errors`` lines as they are, any other with ``"<stage>:
        <error>"``; a job taken away meanwhile is dropped (see :meth:`_settle`)."""
        jid, wid = claimed.id, self.worker_id
        beat = _Heartbeat(
            f"{jobs.model.__tablename__}-{jid}", lambda: jobs.beat(jid, wid), self.settings.heartbeat_interval_s
        )
        beat.start()
        log.info("worker %s: running %s (attempt %s)", wid, what, claimed.attempts)

        def body() -> RunOutcome:
            try:
                result = compute(beat)
            except refused as exc:
                errors = getattr(exc, "errors", None) or [str(exc)]
                retrying(jobs.fail, jid, wid, "\n".join(errors), what=f"{what}: storing the failure")
                return RunOutcome.FAILED
            if beat.lost.is_set():
                raise LostClaim(f"{what} was taken away from {wid}")
            retrying(jobs.finish, jid, wid, result, what=f"{what}: storing the result")
            return RunOutcome.DONE

        return self._settle(what, beat, body, lambda: stage, lambda message: jobs.fail(jid, wid, message))

    def _settle(
        self,
        what: str,
        beat: _Heartbeat,
        body: Callable[[], RunOutcome],
        stage: Callable[[], str],
        fail: Callable[[str], None],
    ) -> RunOutcome:
        """``body()``'s outcome; on a lost claim "lost" (nothing written); on any other
        exception the failure stored through ``fail("<stage>: <error>")``. Stops the heartbeat."""
        try:
            return body()
        except LostClaim:
            log.warning("worker %s: lost %s (requeued or deleted); dropping it", self.worker_id, what)
            return RunOutcome.LOST
        except Exception as exc:  # noqa: BLE001 - the study or run fails, the worker keeps serving
            return self._failed(what, exc, stage(), fail)
        finally:
            beat.stop()

    def _failed(self, what: str, exc: Exception, stage: str, fail: Callable[[str], None]) -> RunOutcome:
        """Store the failure of ``what`` through ``fail(message)``; returns its outcome."""
        wid = self.worker_id
        if _transient(exc):
            # The database stayed away past the retry budget: leave it running; its heartbeat
            # stops, so it is requeued after the stale timeout and run again.
            log.error("worker %s: %s: database unavailable for %s s; leaving it to be requeued", wid, what, DB_RETRY_S)
            return RunOutcome.ABANDONED
        message = f"{stage}: {_error_message(exc)}"
        log.error("worker %s: %s failed: %s\n%s", wid, what, message, traceback.format_exc())
        try:
            retrying(fail, message, what=f"{what}: storing the failure")
        except StorageError:
            return RunOutcome.LOST
        except Exception:  # noqa: BLE001
            return RunOutcome.ABANDONED
        return RunOutcome.FAILED


def _error_message(exc: BaseException) -> str:
    errors = getattr(exc, "errors", None)
    if isinstance(errors, list) and errors and all(isinstance(e, str) for e in errors):
        return f"{type(exc).__name__}: " + "; ".join(errors[:20])
    return f"{type(exc).__name__}: {exc}"


class WorkerThread(threading.Thread):
    """A worker in a daemon thread (the embedded worker of ``mountopt serve``)."""

    def __init__(self, storage: Storage, settings: Settings, **kwargs: Any):
        self.worker = Worker(storage, settings, worker_id=new_worker_id("embedded-"), **kwargs)
        super().__init__(name=f"worker-{self.worker.worker_id}", daemon=True)

    def run(self) -> None:
        self.worker.serve()

    def stop(self, timeout: float | None = None) -> None:
        self.worker.stop()
        self.join(timeout)
