"""Local parallel evaluation without Dask (solver/parallel.py): the spawned process pool
and the in-process chunk threads give the same front as one thread, and survive a killed
process."""

from __future__ import annotations

import numpy as np
import pytest

from solver.parallel import ProcessChunkMapper
from solver.runner import run_study

from .study_helpers import front_rows_with_reestimates, parallel_study


def test_local_process_pool_gives_the_same_front_as_one_process():
    """Two spawned processes with one kernel thread each, chunks split evenly between them."""
    local = run_study(parallel_study())
    with ProcessChunkMapper(2) as pool:
        seen = []
        real_map = pool.pool.map
        pool.pool.map = lambda func, chunks, samples: seen.append(len(chunks)) or real_map(func, chunks, samples)
        pooled = run_study(parallel_study(), map_chunks=pool, chunk_size=4096)
    np.testing.assert_array_equal(front_rows_with_reestimates(local), front_rows_with_reestimates(pooled))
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
    assert isinstance(mapper, parallel.ThreadChunkMapper) and mapper.workers == threads
    seen: list[tuple[int, int, int, int]] = []  # per call: chunks, designs, the largest, samples
    real_map = mapper.map_checked
    monkeypatch.setattr(
        mapper,
        "map_checked",
        lambda func, chunks, samples, check: (
            seen.append((len(chunks), sum(map(len, chunks)), max(map(len, chunks)), samples.size))
            or real_map(func, chunks, samples, check)
        ),
    )
    threaded = run_study(parallel_study(), chunk_size=24)
    numba.set_num_threads(1)
    try:
        assert isinstance(parallel.in_process_mapper(), parallel.CallingThreadMapper)
        single = run_study(parallel_study(), chunk_size=24)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(front_rows_with_reestimates(single), front_rows_with_reestimates(threaded))
    # chunks of at most 24 systems (or one design), one per thread at least: 6 samples in the
    # generations (4 designs a chunk), 40 in the re-estimate (1)
    per = {6: 4, 40: 1}
    assert seen and {s for *_, s in seen} == {6, 40}
    assert all(big <= per[s] and n == min(max(-(-p // per[s]), threads), p) for n, p, big, s in seen)


def test_queued_chunks_give_every_design_the_metrics_of_its_own_evaluation(monkeypatch):
    """The threads' queue cuts a call into chunks of QUEUED_CHUNK systems or fewer (here 12:
    two designs of 6 samples), at least one per thread: each design's metrics are those of
    evaluating it alone, bit for bit, whatever chunk it lands in."""
    import numba

    from solver import parallel, robust
    from solver.uncertainty import generation_rng

    if numba.get_num_threads() < 2:
        pytest.skip("one kernel thread: nothing runs in parallel")
    study = parallel_study()
    evaluator = robust.RobustEvaluator(study)
    designs = study.lower + (study.upper - study.lower) * np.random.default_rng(5).random((7, study.lower.size))
    samples = evaluator.scatter.draw(generation_rng(5, 0), 6, designs)
    alone = np.concatenate([evaluator.design_metrics(designs[i : i + 1], samples) for i in range(len(designs))])
    mapper = parallel.in_process_mapper()
    seen: list[int] = []
    real_submit = mapper.pool.submit
    monkeypatch.setattr(
        mapper.pool, "submit", lambda func, chunk, s: seen.append(len(chunk)) or real_submit(func, chunk, s)
    )
    monkeypatch.setattr(parallel, "QUEUED_CHUNK", 12)
    for chunk in (1, 6, 12, 24, 4096):
        seen.clear()
        evaluator.chunk = chunk
        np.testing.assert_array_equal(evaluator.sample_metrics(designs, samples), alone)
        assert sum(seen) == len(designs) and len(seen) >= min(mapper.workers, len(designs))
        assert max(seen) == max(1, min(chunk, 12) // 6) or len(seen) == min(mapper.workers, len(designs))


def test_a_stop_between_queued_chunks_cancels_those_not_started():
    """map_checked asks ``check`` before the first chunk and between results; its exception
    cancels the queued chunks and lets the running ones finish."""
    import threading

    from solver.parallel import ThreadChunkMapper
    from solver.stopping import StopRequested

    started: list[int] = []
    lock = threading.Lock()
    never = threading.Event()

    def chunk_work(chunk, samples):
        with lock:
            started.append(chunk)
        if chunk:  # the first returns at once, the others hold their thread for a second
            never.wait(1.0)
        return chunk

    calls = [0]

    def check():
        calls[0] += 1
        if calls[0] == 2:  # after the first result
            raise StopRequested

    mapper = ThreadChunkMapper(2)
    try:
        with pytest.raises(StopRequested):
            mapper.map_checked(chunk_work, list(range(20)), None, check)
        # chunk 0, and at most one more per thread, running when the stop came
        assert calls[0] == 2 and 0 in started and set(started) <= {0, 1, 2}
        assert mapper.map_checked(chunk_work, [0, 0, 0], None, lambda: None) == [0, 0, 0]
    finally:
        mapper.close()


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
    assert isinstance(parallel.in_process_mapper(), parallel.ThreadChunkMapper)
    monkeypatch.setattr(models.kernels, "threading_layer", lambda: "workqueue")
    assert isinstance(parallel.in_process_mapper(), parallel.CallingThreadMapper)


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
    local = run_study(parallel_study())
    with _LosesAProcessInTheFirstGeneration(2) as pool:
        pooled = run_study(parallel_study(), map_chunks=pool)
    np.testing.assert_array_equal(front_rows_with_reestimates(local), front_rows_with_reestimates(pooled))
    assert pool.killed and pool.restarts >= 1


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_waves_cut_chunks_within_the_cap_and_fill_every_wave(workers):
    """ChunkWaves (processes, Dask): no chunk over ``chunk`` systems unless it is one
    design, whole waves of one chunk per worker while there are designs enough, every
    design once and in order."""
    from solver.parallel import ChunkWaves

    class Waves(ChunkWaves):
        def __init__(self, n: int):
            self.workers = n

    designs = np.arange(40.0)[:, None]
    for n_samples, chunk in [(6, 4096), (100, 250), (100, 50), (7, 20), (1, 1)]:
        chunks = Waves(workers).split(designs, n_samples, chunk)
        np.testing.assert_array_equal(np.concatenate(chunks), designs)
        assert all(len(c) * n_samples <= chunk or len(c) == 1 for c in chunks)
        assert len(chunks) % workers == 0 or len(chunks) == len(designs)
        assert max(map(len, chunks)) - min(map(len, chunks)) <= 1


def test_designs_without_samples_still_split_into_chunks():
    """A split for no samples a design (nothing to evaluate per design) cuts the designs by
    the design count alone, on both ways of cutting, instead of dividing by zero."""
    from solver.parallel import CallingThreadMapper, ChunkWaves

    class Waves(ChunkWaves):
        workers = 2

    designs = np.arange(10.0)[:, None]
    for mapper in (Waves(), CallingThreadMapper()):
        chunks = mapper.split(designs, 0, 4)
        np.testing.assert_array_equal(np.concatenate(chunks), designs)
        assert all(len(c) <= 4 for c in chunks)


@pytest.mark.parametrize("kind", ["waves", "calling thread"])
def test_a_stop_is_asked_before_every_wave_or_chunk(kind):
    """ChunkWaves asks ``check`` before each wave of one chunk per worker, the calling
    thread before each chunk; a stop raised there runs no chunk after it."""
    from solver.parallel import CallingThreadMapper, ChunkWaves
    from solver.stopping import StopRequested

    class TwoWorkers(ChunkWaves):
        workers = 2

        def __call__(self, func, chunks, samples):
            return [func(c, samples) for c in chunks]

    mapper = TwoWorkers() if kind == "waves" else CallingThreadMapper()
    ran: list[int] = []
    asked: list[int] = []

    def check():
        asked.append(len(ran))
        if len(asked) == 3:
            raise StopRequested

    with pytest.raises(StopRequested):
        mapper.map_checked(lambda c, s: ran.append(c) or c, list(range(10)), None, check)
    step = mapper.workers
    assert asked == [0, step, 2 * step] and ran == list(range(2 * step))
    assert mapper.map_checked(lambda c, s: c + s, [1, 2, 3], 10, lambda: None) == [11, 12, 13]


def test_a_plain_function_is_refused_as_a_chunk_mapper():
    with pytest.raises(TypeError, match="map_chunks must be a chunk mapper"):
        run_study(parallel_study(), map_chunks=lambda func, chunks, samples: [func(c, samples) for c in chunks])
