"""Per-generation callback: record the population and persist a checkpoint (pymoo Callback)."""

from __future__ import annotations

import cloudpickle
import time
from dataclasses import dataclass, fields
from typing import Callable

import numpy as np
from pymoo.core.callback import Callback
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from .hypervolume import exact_is_cheap, normalised_hypervolume


@dataclass
class GenerationRecord:
    """One generation of a run.

    n_evals counts robust design evaluations (each is ``samples`` systems); X, F, G and
    rank are the population after survival; hypervolume is normalised (see
    :mod:`solver.hypervolume`); feasible counts designs with every g ≤ 0.
    """

    generation: int
    n_evals: int
    n_systems: int
    elapsed_s: float
    hypervolume: float
    feasible: int
    population: int
    redraws: int
    X: list[list[float]]
    F: list[list[float]]
    G: list[list[float]]
    rank: list[int]

    def to_dict(self) -> dict:
        # Shallow on purpose: the fields are plain numbers and lists of them, and
        # dataclasses.asdict deep-copies every element (seconds per run for X, F and G).
        return {f.name: getattr(self, f.name) for f in fields(self)}


def ranks(F: np.ndarray, feasible: np.ndarray) -> np.ndarray:
    """Non-dominated rank per design (0 = front); infeasible designs rank after all feasible."""
    out = np.full(F.shape[0], -1, dtype=int)
    offset = 0
    for subset in (np.flatnonzero(feasible), np.flatnonzero(~feasible)):
        if subset.size:
            fronts = NonDominatedSorting().do(F[subset])
            for r, front in enumerate(fronts):
                out[subset[front]] = offset + r
            offset += len(fronts)
    return out


class GenerationRecorder(Callback):
    """Builds a :class:`GenerationRecord` after every generation and hands it, with a
    function that pickles a checkpoint of the whole algorithm, to ``sink(record,
    take_checkpoint)``: the pickling costs about 40 ms a generation on the paper's study,
    so it is done only for a caller that keeps the checkpoint.

    The hypervolume normalisation bounds are fixed at the first generation and travel in
    the checkpoint, so a resumed run reports the same numbers as an uninterrupted one.
    """

    def __init__(self, samples_per_design: int):
        super().__init__()
        self.samples_per_design = samples_per_design
        self.sink: Callable[[GenerationRecord, Callable[[], bytes]], None] | None = None
        self.bounds: tuple[np.ndarray, np.ndarray] | None = None
        self.elapsed_before = 0.0  # seconds spent before the last resume
        self.started = time.perf_counter()
        self.last: GenerationRecord | None = None

    def resume_clock(self) -> None:
        """Called after unpickling: keep the elapsed time of the earlier part of the run."""
        self.started = time.perf_counter()

    def notify(self, algorithm) -> None:
        pop = algorithm.pop
        X, F, G = pop.get("X"), pop.get("F"), pop.get("G")
        feasible = np.all(G <= 0.0, axis=1)
        if self.bounds is None:
            # The spread of the whole initial population (designs whose samples all
            # evaluated): the few feasible designs of generation 1 may be a single point.
            evaluated = G[:, -1] <= 0.0
            ref = F[evaluated] if evaluated.any() else F
            self.bounds = (ref.min(axis=0), ref.max(axis=0))
        rank = ranks(F, feasible)
        front = F[feasible & (rank == 0)]
        problem = algorithm.problem
        record = GenerationRecord(
            generation=int(algorithm.n_gen),
            n_evals=int(algorithm.evaluator.n_eval),
            n_systems=int(algorithm.evaluator.n_eval) * self.samples_per_design,
            elapsed_s=self.elapsed_before + time.perf_counter() - self.started,
            # one method for the whole run, by the population size: the front never outgrows it
            hypervolume=normalised_hypervolume(
                front, *self.bounds, exact=exact_is_cheap(algorithm.pop_size, F.shape[1])
            ),
            feasible=int(feasible.sum()),
            population=int(len(pop)),
            redraws=int(problem.last.redraws) if problem.last is not None else 0,
            X=X.tolist(),
            F=F.tolist(),
            G=G.tolist(),
            rank=rank.tolist(),
        )
        self.last = record
        self.elapsed_before, self.started = record.elapsed_s, time.perf_counter()
        if self.sink is not None:
            self.sink(record, lambda: self.checkpoint(algorithm))

    def checkpoint(self, algorithm) -> bytes:
        """The algorithm with its random state, problem and this recorder, as bytes
        (cloudpickle: some pymoo operators hold local functions; plain pickle loads it).

        pymoo calls the callback just before it increments ``n_iter``; the checkpoint is
        taken as of after that increment, so a resumed run starts the next generation.
        """
        algorithm.n_iter += 1
        try:
            return cloudpickle.dumps(algorithm)
        finally:
            algorithm.n_iter -= 1

    def __getstate__(self):
        state = self.__dict__.copy()
        state["sink"] = None  # the sink belongs to the process that runs the study
        state["last"] = None
        return state
