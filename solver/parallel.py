"""Parallel evaluation: each generation's designs, in chunks, on threads, processes or Dask.

A *chunk mapper*, given to :func:`solver.runner.run_study` as ``map_chunks``, has

- ``workers``: how many chunks it runs at once;
- ``split(designs, n_samples, chunk)``: the designs (P, n_var) cut into chunks of whole
  design rows, in order, for ``n_samples`` samples a design and at most ``chunk`` systems a
  chunk (or one design);
- ``map_checked(func, chunks, samples, check)``: ``[func(chunk, samples)]`` in chunk order,
  calling ``check()`` (a stop request raises there) before the first chunk and between
  chunks or waves;
- ``mapper(func, chunks, samples)``: the same without the checks.

The systems of a chunk are built where it runs, so a task ships kilobytes, not the
parameter matrix. The physics of one chunk is deterministic and independent of where it
runs, so a study on threads, local processes or a cluster gives the same front as in one
thread for the same seed. Dask retries the chunks of a lost worker (``retries``), so the
generation is not lost.

Two ways to cut and run the chunks:

- :class:`QueuedChunks`, on the run's own threads (:class:`ThreadChunkMapper`) or in the
  calling thread (:class:`CallingThreadMapper`): chunks of at most
  ``min(chunk, QUEUED_CHUNK)`` systems (or one design), at least one per worker, all taken
  from one queue, so a chunk with more Newton steps, or on a core the host slows, holds up
  only itself;
- :class:`ChunkWaves`, on processes (:class:`ProcessChunkMapper`) and Dask
  (:class:`DaskChunkMapper`): chunks of at most ``chunk`` systems, a whole number of waves
  of one chunk per worker, each wave one call of the mapper.

Locally, by default, :func:`in_process_mapper` runs the chunks on threads of the calling
process, one per compiled-kernel thread, each chunk with one kernel thread: the numpy glue
between the kernels then runs in parallel too, and nothing is shipped to another process.
On the Xeon that measured faster than the kernels' own threads on one chunk after another,
and than two single-threaded processes (docs/benchmarks.md, "Scaling"). A pool of local
processes (``--processes N``) isolates a crash of the physics; Dask spreads the chunks over
machines.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Protocol

import numpy as np

from .allocator import keep_freed_memory

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: The most systems in a queued chunk: one queue of small chunks keeps both threads busy to
#: the end of a call (docs/benchmarks.md, "Scaling").
QUEUED_CHUNK = 1024


class _Mapper(Protocol):
    """What the two ways of cutting chunks need of their mapper."""

    @property
    def workers(self) -> int: ...

    def __call__(self, func, chunks, samples) -> list: ...


class QueuedChunks:
    """Chunks of at most ``min(chunk, QUEUED_CHUNK)`` systems or one design, at least one
    per worker while there are designs enough, their sizes within one design of each other."""

    def split(self: _Mapper, designs: np.ndarray, n_samples: int, chunk: int) -> list[np.ndarray]:
        per_chunk = max(1, min(chunk, QUEUED_CHUNK) // max(1, n_samples))  # designs
        n_chunks = min(max(-(-len(designs) // per_chunk), self.workers), len(designs))
        return np.array_split(designs, n_chunks)


class ChunkWaves:
    """Chunks of at most ``chunk`` systems (or one design), as many as fill whole waves of
    one chunk per worker while there are designs enough, their sizes within one design of
    each other; :meth:`map_checked` sends one wave per call of the mapper."""

    def split(self: _Mapper, designs: np.ndarray, n_samples: int, chunk: int) -> list[np.ndarray]:
        per_chunk = max(1, chunk // max(1, n_samples))  # designs
        n_chunks = -(-len(designs) // per_chunk)
        n_chunks = min(-(-n_chunks // self.workers) * self.workers, len(designs))
        return np.array_split(designs, n_chunks)  # sizes within one of each other

    def map_checked(self: _Mapper, func, chunks, samples, check) -> list:
        workers = self.workers  # read once: Dask's count changes while a worker restarts
        out: list = []
        for start in range(0, len(chunks), workers):
            check()
            out += list(self(func, chunks[start : start + workers], samples))
        return out


class DaskChunkMapper(ChunkWaves):
    """Chunks as tasks on a Dask client; a lost worker's tasks are retried ``retries`` times."""

    def __init__(self, client, retries: int = 3):
        self.client, self.retries = client, retries

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values()))

    def submit(self, func, chunks, samples) -> list:
        """One future per chunk. The sample set (kilobytes) travels inside each task rather
        than scattered: scattered data lost with a worker cannot be recomputed, and the
        retried chunks would be cancelled with it."""
        return self.client.map(func, chunks, [samples] * len(chunks), retries=self.retries, pure=False)

    def __call__(self, func, chunks, samples):
        return self.client.gather(self.submit(func, chunks, samples))


def dask_chunk_mapper(client, retries: int = 3) -> DaskChunkMapper:
    """A ``map_chunks`` for :func:`solver.runner.run_study` that runs on a Dask client."""
    return DaskChunkMapper(client, retries)


def mapper_from_environment():
    """(map_chunks, client) for ``DASK_SCHEDULER_ADDRESS`` if it is set, else (None, None)."""
    address = os.environ.get(SCHEDULER_ENV)
    if not address:
        return None, None
    from distributed import Client

    client = Client(address, timeout="30s")
    return dask_chunk_mapper(client), client


def _start_process() -> None:
    """Pool initializer: one kernel thread per process; Ctrl-C is the parent's to handle
    (it finishes or checkpoints the generation); die with the parent (Linux); and import
    the physics (loading its compiled kernels) while the parent still sets the study up."""
    import signal

    import numba

    numba.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    import solver.robust  # noqa: F401


class ProcessChunkMapper(ChunkWaves):
    """Chunks on a pool of local processes (spawned), each with one compiled-kernel thread.

    A process that dies (killed, out of memory) breaks a ``ProcessPoolExecutor``; the mapper
    then starts a new pool and runs the generation's chunks again (they are pure), up to
    ``retries`` times, so the generation is not lost. Use it as a context manager, or call
    :meth:`close`; the pool lives across studies.
    """

    def __init__(self, processes: int, retries: int = 2):
        self.workers, self.retries = int(processes), retries
        self.restarts = 0
        self.pool = self._start()

    def _start(self) -> ProcessPoolExecutor:
        pool = ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn"), initializer=_start_process
        )
        for _ in range(self.workers):  # start the processes now, not at the first generation
            pool.submit(int)
        return pool

    def __call__(self, func, chunks, samples):
        for attempt in range(self.retries + 1):
            try:
                return list(self.pool.map(func, chunks, [samples] * len(chunks)))
            except BrokenProcessPool:
                if attempt == self.retries:
                    raise
                self.pool.shutdown(wait=False, cancel_futures=True)
                self.pool = self._start()
                self.restarts += 1

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "ProcessChunkMapper":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class CallingThreadMapper(QueuedChunks):
    """Chunks one after another in the calling thread, ``check()`` before each of them (a
    wave of one chunk, as :class:`ChunkWaves` runs them for one worker)."""

    workers = 1
    map_checked = ChunkWaves.map_checked

    def __call__(self, func, chunks, samples) -> list:
        return [func(c, samples) for c in chunks]


class ThreadChunkMapper(QueuedChunks):
    """Chunks on threads of this process, each with one compiled-kernel thread.

    The kernels release the GIL, and so does numpy's work on whole arrays, so the numpy
    glue between the kernels runs in parallel too, without shipping anything to another
    process. That needs a thread-safe kernel threading layer (OpenMP or TBB). The threads'
    freed arrays are kept for reuse (:func:`solver.allocator.keep_freed_memory`)."""

    def __init__(self, threads: int):
        import numba

        keep_freed_memory()
        self.workers = int(threads)
        self.pool = ThreadPoolExecutor(
            self.workers, thread_name_prefix="mountopt-chunk", initializer=numba.set_num_threads, initargs=(1,)
        )

    def __call__(self, func, chunks, samples):
        return list(self.pool.map(func, chunks, [samples] * len(chunks)))

    def map_checked(self, func, chunks, samples, check) -> list:
        """``func(chunk, samples)`` of every chunk, all queued at once, with ``check()`` in
        the calling thread first and between the results: an exception there (a stop
        request) cancels the chunks not yet started and waits for those running."""
        check()
        futures = []
        try:
            futures += [self.pool.submit(func, c, samples) for c in chunks]
            out = []
            for k, future in enumerate(futures):
                if k:
                    check()
                out.append(future.result())
            return out
        finally:
            for future in futures:
                future.cancel()
            wait(futures)

    def close(self) -> None:
        self.pool.shutdown(wait=True)


_THREAD_MAPPERS: dict[int, ThreadChunkMapper] = {}
_THREAD_MAPPERS_LOCK = threading.Lock()


def in_process_mapper() -> ThreadChunkMapper | CallingThreadMapper:
    """The evaluator of a run given no ``map_chunks``: a thread per compiled-kernel thread
    the calling thread may use (``numba.get_num_threads()``, so ``NUMBA_NUM_THREADS=1``
    keeps a run on one core), shared by the runs of this process; the calling thread for
    one thread or a kernel threading layer that is not thread-safe."""
    import numba

    from models.kernels import threading_layer

    threads = numba.get_num_threads()
    if threads < 2 or threading_layer() not in ("omp", "tbb"):
        return CallingThreadMapper()
    with _THREAD_MAPPERS_LOCK:
        if threads not in _THREAD_MAPPERS:
            _THREAD_MAPPERS[threads] = ThreadChunkMapper(threads)
        return _THREAD_MAPPERS[threads]


def local_mapper(processes: int | None) -> ProcessChunkMapper | None:
    """The local evaluator for ``processes``: a pool of that many processes, or None
    (evaluate in this process, on a thread per kernel thread: :func:`in_process_mapper`)
    for None or 1."""
    n = 1 if processes is None else int(processes)
    return ProcessChunkMapper(n) if n > 1 else None
