"""Distributed evaluation: a real dask.distributed LocalCluster with 2 worker processes
(solver/parallel.py). The local process pool and the in-process threads: test_local_parallel.py."""

from __future__ import annotations

import distributed  # a dependency (dask[distributed]): a broken install fails here, never skips
import numpy as np
import pytest

from solver.parallel import DaskChunkMapper, dask_chunk_mapper
from solver.runner import run_study

from .study_helpers import front_rows_with_reestimates, parallel_study


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


async def _die():
    import os

    os._exit(1)  # a hard crash of the worker process (its nanny starts a new one)


def test_localcluster_gives_the_same_front_as_local(client):
    local = run_study(parallel_study())
    seen = []
    with distributed.get_task_stream(client) as stream:
        # 24 systems per chunk: 4 chunks per generation, so both workers get work.
        remote = run_study(
            parallel_study(),
            map_chunks=dask_chunk_mapper(client),
            chunk_size=24,
            on_generation=lambda record, blob: seen.append(record.generation),
        )
    np.testing.assert_array_equal(front_rows_with_reestimates(local), front_rows_with_reestimates(remote))
    assert seen == [1, 2, 3]
    assert len({task["worker"] for task in stream.data}) == 2
    assert len(stream.data) >= 3 * 4


def test_a_lost_worker_retries_its_chunks_without_losing_the_generation(client):
    """Kill one worker process while chunks are queued: Dask reschedules them (retries)."""
    local = run_study(parallel_study())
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
    remote = run_study(parallel_study(), map_chunks=map_and_kill, chunk_size=8)
    np.testing.assert_array_equal(front_rows_with_reestimates(local), front_rows_with_reestimates(remote))
    assert killed
