"""Scaling of one study on this machine: threads, local processes and a Dask cluster.

Configurations: numba with 1 thread (one core); one process with the chunks one after
another and the kernels on all threads; one process with a thread per kernel thread, each
evaluating its own chunks with one kernel thread (what ``run_study`` does given no mapper);
two local single-threaded processes (``mountopt study run --processes 2``, and ``mountopt
worker --processes 2``); and a dask.distributed LocalCluster of 2 single-threaded worker processes.
Studies: the paper-sized ``examples/robust-study.json`` and a 10× larger one (population
3600). Usage: ``python bench/scaling.py [--large]``.

``--chunking N`` compares instead, N times in alternation on the paper-sized study, the
default threads (chunks of at most 1,024 systems from one queue) with the same threads given
waves of one chunk of at most 4,096 systems per thread (what processes and Dask get).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numba

from solver.parallel import (
    CallingThreadMapper,
    ChunkWaves,
    ProcessChunkMapper,
    ThreadChunkMapper,
    dask_chunk_mapper,
    in_process_mapper,
)
from solver.runner import run_study
from solver.study import load_study

ROOT = Path(__file__).resolve().parent.parent


def study(population: int, generations: int = 10):
    data = json.loads((ROOT / "examples" / "robust-study.json").read_text())
    data["system"] = json.loads((ROOT / "examples" / data["system"]).read_text())
    data["algorithm"].update(population=population, generations=generations)
    return load_study(data)


def timed(population, **kwargs) -> tuple[float, float]:
    st = study(population)
    t = time.perf_counter()
    result = run_study(st, **kwargs)
    wall = time.perf_counter() - t
    return wall, result.history[-1].n_systems / result.history[-1].elapsed_s


class OneAfterAnother(ChunkWaves, CallingThreadMapper):
    """Chunks of up to 4,096 systems (cut as waves cut them) in the calling thread (the
    kernels use their threads)."""


class Waves(ChunkWaves):
    """The in-process chunk threads in waves of one chunk per thread."""

    def __init__(self, mapper: ThreadChunkMapper):
        self.mapper, self.workers = mapper, mapper.workers

    def __call__(self, func, chunks, samples) -> list:
        return self.mapper(func, chunks, samples)


def chunking(repeat: int) -> None:
    """Wall of the paper-sized study, queued chunks against waves, ``repeat`` alternations."""
    mapper = in_process_mapper()
    if not isinstance(mapper, ThreadChunkMapper):
        raise SystemExit("one kernel thread: no chunk threads to compare")
    walls: dict[str, list[float]] = {"queue": [], "waves": []}
    for _ in range(repeat):
        walls["queue"].append(timed(360)[0])
        walls["waves"].append(timed(360, map_chunks=Waves(mapper))[0])
    print("| chunks on the threads | wall s, median | range |")
    print("|---|---:|---:|")
    for key, label in (
        ("queue", "one queue, at most 1,024 systems (the default)"),
        ("waves", "waves, at most 4,096 systems"),
    ):
        print(f"| {label} | {statistics.median(walls[key]):.2f} | {min(walls[key]):.2f}–{max(walls[key]):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--large", action="store_true", help="also the 10x larger study")
    parser.add_argument("--chunking", type=int, metavar="N", help="queued chunks against waves, N alternations")
    args = parser.parse_args()
    run_study(study(8, 1))  # load the compiled kernels
    if args.chunking:
        chunking(args.chunking)
        return
    sizes = [360] + ([3600] if args.large else [])
    print("| study | configuration | wall s | systems/s in the loop |")
    print("|---|---|---:|---:|")
    for pop in sizes:
        label = f"population {pop}"
        cores = numba.get_num_threads()
        numba.set_num_threads(1)
        wall, rate = timed(pop)
        print(f"| {label} | numba 1 thread | {wall:.1f} | {rate:,.0f} |", flush=True)
        numba.set_num_threads(cores)
        wall, rate = timed(pop, map_chunks=OneAfterAnother())
        print(
            f"| {label} | one process, chunks one after another, numba {cores} threads | {wall:.1f} | {rate:,.0f} |",
            flush=True,
        )
        wall, rate = timed(pop)
        print(
            f"| {label} | one process, {cores} threads × 1 numba thread (the default) | {wall:.1f} | {rate:,.0f} |",
            flush=True,
        )
        t = time.perf_counter()
        with ProcessChunkMapper(2) as pool:  # `mountopt study run --processes 2`
            wall, rate = timed(pop, map_chunks=pool)
        cold = time.perf_counter() - t
        print(
            f"| {label} | 2 local processes × 1 thread (--processes 2) | {wall:.1f} (incl. pool start: {cold:.1f}) "
            f"| {rate:,.0f} |",
            flush=True,
        )
        from distributed import Client, LocalCluster

        with (
            LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
            ) as cluster,
            Client(cluster) as client,
        ):
            client.run(numba.set_num_threads, 1)
            timed(8, map_chunks=dask_chunk_mapper(client))
            wall, rate = timed(pop, map_chunks=dask_chunk_mapper(client))
        print(f"| {label} | Dask LocalCluster 2 workers × 1 thread | {wall:.1f} | {rate:,.0f} |", flush=True)


if __name__ == "__main__":
    main()
