"""Parallel evaluation: a real dask.distributed LocalCluster with 2 worker processes, and
the local process pool (solver/parallel.py)."""
from __future__ import annotations

import numpy as np
import pytest

from solver.parallel import DaskChunkMapper, ProcessChunkMapper, dask_chunk_mapper
from solver.runner import run_study
from solver.study import load_study

from .study_helpers import small_study

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def _front(result):
    return np.array([list(p.x.values()) + list(p.objectives.values()) + list(p.reevaluated.values()) for p in result.pareto])


async def _die():
    import os

    os._exit(1)  # a hard crash of the worker process (its nanny starts a new one)


def _study():
    return load_study(small_study(population=16, generations=3, samples=6))


def test_localcluster_gives_the_same_front_as_local(client):
    local = run_study(_study())
    seen = []
    with distributed.get_task_stream(client) as stream:
        # 24 systems per chunk: 4 chunks per generation, so both workers get work.
        remote = run_study(_study(), map_chunks=dask_chunk_mapper(client), chunk_size=24,
                           on_generation=lambda record, blob: seen.append(record.generation))
    np.testing.assert_array_equal(_front(local), _front(remote))
    assert seen == [1, 2, 3]
    assert len({task["worker"] for task in stream.data}) == 2
    assert len(stream.data) >= 3 * 4


def test_a_lost_worker_retries_its_chunks_without_losing_the_generation(client):
    """Kill one worker process while chunks are queued: Dask reschedules them (retries)."""
    local = run_study(_study())
    killed = []

    class KillFirstGeneration(DaskChunkMapper):
        def __call__(self, func, chunks, samples):
            if killed:
                return super().__call__(func, chunks, samples)
            victim = sorted(client.scheduler_info()["workers"])[0]
            futures = self.submit(func, chunks, samples)
            client.run(_die, workers=[victim], wait=False)
            killed.append(victim)
            return client.gather(futures)

    map_and_kill = KillFirstGeneration(client, retries=3)
    remote = run_study(_study(), map_chunks=map_and_kill, chunk_size=8)
    np.testing.assert_array_equal(_front(local), _front(remote))
    assert killed


def test_local_process_pool_gives_the_same_front_as_one_process():
    """Two spawned processes with one kernel thread each, chunks split evenly between them."""
    local = run_study(_study())
    with ProcessChunkMapper(2) as pool:
        seen = []
        real_map = pool.pool.map
        pool.pool.map = lambda func, chunks, samples: seen.append(len(chunks)) or real_map(func, chunks, samples)
        pooled = run_study(_study(), map_chunks=pool, chunk_size=4096)
    np.testing.assert_array_equal(_front(local), _front(pooled))
    # 16 designs × 6 samples fit one 4096-system chunk, but each of the 2 processes gets one.
    assert seen and all(n == 2 for n in seen)


def test_in_process_threads_give_the_same_front_as_one_thread(monkeypatch):
    """Given no mapper, a run evaluates its chunks on one thread per compiled-kernel thread
    (solver.parallel.in_process_mapper); with one kernel thread, in the calling thread."""
    import numba

    from solver import parallel

    threads = numba.get_num_threads()
    if threads < 2:
        pytest.skip("one kernel thread: nothing runs in parallel")
    mapper = parallel.in_process_mapper()
    assert mapper is not None and mapper.workers == threads
    seen = []
    real_map = mapper.pool.map
    monkeypatch.setattr(mapper.pool, "map", lambda func, chunks, samples: seen.append(len(chunks))
                        or real_map(func, chunks, samples))
    threaded = run_study(_study(), chunk_size=24)
    numba.set_num_threads(1)
    try:
        assert parallel.in_process_mapper() is None
        single = run_study(_study(), chunk_size=24)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(_front(single), _front(threaded))
    # 16 designs × 6 samples in chunks of 24 systems: 4 per generation, a multiple of the threads
    assert seen and all(n >= threads and n % threads == 0 for n in seen)


def test_chunk_threads_run_the_kernels_on_one_thread_each():
    """Each chunk thread limits numba to one thread (numba's count is per thread), so two
    chunks use two cores, not four threads on two."""
    import numba

    from solver.parallel import ThreadChunkMapper

    mapper = ThreadChunkMapper(2)
    try:
        counts = mapper(lambda chunk, samples: (chunk, numba.get_num_threads()), [0, 1, 2, 3], None)
    finally:
        mapper.close()
    assert counts == [(0, 1), (1, 1), (2, 1), (3, 1)]


def test_no_chunk_threads_without_a_thread_safe_kernel_layer(monkeypatch):
    """numba's workqueue layer must not be entered from two threads at once: the chunks then
    run in the calling thread."""
    import numba

    import models.kernels
    from solver import parallel

    if numba.get_num_threads() < 2:
        pytest.skip("one kernel thread: nothing runs in parallel")
    assert parallel.in_process_mapper() is not None
    monkeypatch.setattr(models.kernels, "threading_layer", lambda: "workqueue")
    assert parallel.in_process_mapper() is None




class _LosesAProcessInTheFirstGeneration(ProcessChunkMapper):
    """Kills one pool process with SIGKILL (as the OOM killer would) before the first map."""

    killed = False

    def __call__(self, func, chunks, samples):
        if not self.killed:
            import os
            import signal

            self.pool.submit(int).result()  # the processes are up
            victim = next(iter(self.pool._processes.values()))
            os.kill(victim.pid, signal.SIGKILL)
            victim.join(timeout=30)
            self.killed = victim.exitcode == -signal.SIGKILL
        return super().__call__(func, chunks, samples)


def test_a_killed_pool_process_restarts_the_pool_without_losing_the_generation():
    local = run_study(_study())
    with _LosesAProcessInTheFirstGeneration(2) as pool:
        pooled = run_study(_study(), map_chunks=pool)
    np.testing.assert_array_equal(_front(local), _front(pooled))
    assert pool.killed and pool.restarts >= 1
