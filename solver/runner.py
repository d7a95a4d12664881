"""Run a study: build the algorithm, loop over generations, re-evaluate the final front.

``run_study`` is the one entry point of the CLI and the workers. A run is reproducible from
its seed, also when resumed from any checkpoint: the algorithm's random state, the problem
and the recorder are all in the pickled checkpoint, and each generation's sample set comes
from ``SeedSequence([seed, 0, generation])``.
"""

from __future__ import annotations

import pickle
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.operators.sampling.lhs import LHS
from pymoo.termination.max_gen import MaximumGenerationTermination
from threadpoolctl import threadpool_limits

from .stopping import StopRequested, stop_checks
from .problem import RobustMountProblem
from .recorder import GenerationRecord, GenerationRecorder, ranks
from .robust import RobustEvaluator
from .nominal_screen import ScreenedLHS
from .study import Study
from .uncertainty import generation_rng

FINAL_STREAM = 1


def make_algorithm(study: Study):
    """The study's algorithm by name, with pymoo's default operators, an LHS start (screened
    at the nominal parameters with ``algorithm.nominal_screen``) and duplicate elimination
    (NSGA-II with k-NN pre-screening and an exact duplicate check when ``algorithm.prescreen``
    > 1, with offspring from quadratic surrogates when ``algorithm.surrogate_generations`` > 0)."""
    spec = study.spec.algorithm
    sampling = ScreenedLHS() if spec.nominal_screen else LHS()
    common = dict(pop_size=spec.population, sampling=sampling, eliminate_duplicates=True)
    if spec.name == "nsga2" and spec.surrogate_generations:
        from .surrogate import INNER_POPULATION_FACTOR, RIDGE, SurrogateNSGA2

        # a spec is resolved (solver/study.py, StudySpec._resolve_search); the fallbacks are what
        # the search had before the fields
        return SurrogateNSGA2(
            spec.surrogate_generations,
            spec.surrogate_population or INNER_POPULATION_FACTOR,
            ridge=RIDGE if spec.surrogate_ridge is None else spec.surrogate_ridge,
            nominal_screen=bool(spec.nominal_screen),
            **common,
        )
    if spec.name == "nsga2" and spec.prescreen > 1:
        from .prescreen import PrescreenedNSGA2

        return PrescreenedNSGA2(spec.prescreen, **common)
    if spec.name == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(**common)
    if spec.name == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3
        from pymoo.util.ref_dirs import get_reference_directions

        n_obj = len(study.objective_names)
        partitions = 1
        while _simplex_points(n_obj, partitions + 1) <= spec.population:
            partitions += 1
        return NSGA3(ref_dirs=get_reference_directions("das-dennis", n_obj, n_partitions=partitions), **common)
    if spec.name == "agemoea":
        from pymoo.algorithms.moo.age import AGEMOEA

        return AGEMOEA(**common)
    from pymoo.algorithms.moo.sms import SMSEMOA

    return SMSEMOA(**common)


def _simplex_points(n_obj: int, partitions: int) -> int:
    from math import comb

    return comb(n_obj + partitions - 1, partitions)


@dataclass
class ParetoDesign:
    """A final Pareto design: variables by path, the optimisation's estimates of the
    objectives and constrained statistics, and the same re-estimated on a fresh sample."""

    index: int
    x: dict[str, float]
    objectives: dict[str, float]
    constraints: dict[str, float]
    reevaluated: dict[str, float]
    feasible: bool

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class StudyResult:
    pareto: list[ParetoDesign]
    history: list[GenerationRecord]
    reevaluation_samples: int
    reevaluation_redraws: int
    objective_names: list[str] = field(default_factory=list)
    constraint_names: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "objective_names": self.objective_names,
            "constraint_names": self.constraint_names,
            "reevaluation_samples": self.reevaluation_samples,
            "reevaluation_redraws": self.reevaluation_redraws,
            "pareto": [p.to_dict() for p in self.pareto],
            "history": [h.to_dict() for h in self.history],
        }


def _constraint_stats(evaluator: RobustEvaluator, stats: np.ndarray, names: list[str]) -> list[dict[str, float]]:
    return [
        {name: float(stats[p, m, k]) for name, (m, k, _, _) in zip(names, evaluator.constraint_terms)}
        for p in range(stats.shape[0])
    ]


def final_front(X: np.ndarray, F: np.ndarray, G: np.ndarray) -> tuple[np.ndarray, bool]:
    """Indices of the reported front: the feasible non-dominated designs, distinct in X.
    With no feasible design, the least-violating ones are returned and flagged."""
    feasible = np.all(G <= 0.0, axis=1)
    if feasible.any():
        idx = np.flatnonzero(feasible & (ranks(F, feasible) == 0))
    else:
        cv = np.sum(np.maximum(G, 0.0), axis=1)
        idx = np.flatnonzero(cv <= cv.min() * (1 + 1e-12))
    _, first = np.unique(X[idx], axis=0, return_index=True)
    return idx[np.sort(first)], bool(feasible.any())


class CheckpointError(ValueError):
    """A checkpoint that does not load: a torn, overwritten or foreign file."""


# What pickle.loads raises on bytes that are not an intact pickle of this code's classes
# (a bug in the unpickled objects' own code is not among them: it stays an internal error).
_UNPICKLING_ERRORS = (
    pickle.UnpicklingError,
    EOFError,
    ValueError,
    IndexError,
    KeyError,
    TypeError,
    OverflowError,
    AttributeError,
    ImportError,
)


def load_checkpoint(blob: bytes) -> Algorithm:
    """The algorithm pickled in ``blob`` (a ``checkpoint`` of ``on_generation``); CheckpointError otherwise."""
    if not blob:
        raise CheckpointError("empty file")
    try:
        algorithm = pickle.loads(blob)
    except _UNPICKLING_ERRORS as exc:
        raise CheckpointError(f"{type(exc).__name__}: {exc}"[:200]) from exc
    if not isinstance(algorithm, Algorithm) or not isinstance(algorithm.callback, GenerationRecorder):
        raise CheckpointError(f"a pickled {type(algorithm).__name__}, not a study's checkpoint")
    return algorithm


def extend_generations(algorithm: Algorithm, generations: int) -> None:
    """Let a resumed run go on to ``generations`` when that is more than it was set up for
    (e.g. a finished run continued); never fewer. The n_gen criterion does not steer the
    search, so the run then equals an uninterrupted one of ``generations``."""
    term = algorithm.termination
    if isinstance(term, MaximumGenerationTermination) and generations > term.n_max_gen:
        term.n_max_gen = generations
        if not term.force_termination:  # a search that ran out of new designs stays over
            term.perc = (algorithm.n_gen - 1) / generations  # n_gen is already the next generation's


def run_study(
    study: Study,
    *,
    checkpoint: bytes | Algorithm | None = None,
    on_generation: Callable[[GenerationRecord, bytes], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    map_chunks=None,
    chunk_size: int | None = None,
) -> StudyResult | None:
    """Run (or resume) a study; None if ``should_stop()`` turned true: it is asked between
    generations and, inside one, between physics chunks and between the surrogate's
    inner generations (solver/stopping.py; a generation cut short leaves nothing behind).

    checkpoint: the bytes of one (CheckpointError if they do not load) or what
    :func:`load_checkpoint` made of them; the run goes on to ``study.generations`` if that
    is more than the checkpoint's run was set up for.

    on_generation(record, checkpoint) is called after every generation; map_chunks, if given,
    maps the physics over chunks of designs on local processes or a Dask cluster: a chunk
    mapper with ``workers``, ``split`` and ``map_checked`` (:mod:`solver.parallel`; TypeError
    otherwise); chunk_size sets the most systems per chunk.
    """
    if map_chunks is not None and not (hasattr(map_chunks, "split") and hasattr(map_chunks, "map_checked")):
        raise TypeError(
            "map_chunks must be a chunk mapper with workers, split and map_checked (solver/parallel.py), "
            f"not {type(map_chunks).__name__}"
        )
    history: list[GenerationRecord] = []

    def sink(record: GenerationRecord, take_checkpoint: Callable[[], bytes]) -> None:
        history.append(record)
        if on_generation is not None:
            on_generation(record, take_checkpoint())

    if checkpoint is not None:
        algorithm = checkpoint if isinstance(checkpoint, Algorithm) else load_checkpoint(checkpoint)
        recorder: GenerationRecorder = algorithm.callback
        recorder.resume_clock()
        extend_generations(algorithm, study.generations)
    else:
        recorder = GenerationRecorder(study.samples)
        problem = RobustMountProblem(study, RobustEvaluator(study))
        algorithm = make_algorithm(study)
        algorithm.setup(
            problem,
            termination=("n_gen", study.generations),
            seed=study.spec.algorithm.seed,
            callback=recorder,
            verbose=False,
            save_history=False,
        )
    recorder.sink = sink
    evaluator: RobustEvaluator = algorithm.problem.evaluator
    evaluator.map_chunks = map_chunks
    if chunk_size is not None:
        evaluator.chunk = int(chunk_size)
    # One BLAS thread: the run's parallelism is its chunk threads (solver/parallel.py); BLAS
    # threads on the same cores only slowed the surrogate's fits and inner search (1 s of 8)
    with threadpool_limits(limits=1, user_api="blas"), stop_checks(should_stop):
        try:
            while algorithm.has_next():
                if should_stop():
                    return None
                algorithm.next()
            return reevaluate_front(study, evaluator, algorithm.pop, history)
        except StopRequested:  # inside a generation: its work is dropped, the last checkpoint stands
            return None


def reevaluate_front(study: Study, evaluator: RobustEvaluator, pop, history) -> StudyResult:
    """Re-estimate the final front on a fresh, larger sample (settings.reevaluation_samples)."""
    X, F, G = pop.get("X"), pop.get("F"), pop.get("G")
    idx, any_feasible = final_front(X, F, G)
    n = study.spec.settings.reevaluation_samples
    samples = evaluator.scatter.draw(generation_rng(study.spec.algorithm.seed, 0, FINAL_STREAM), n, X[idx])
    again = evaluator.evaluate(X[idx], samples)
    names_o, names_c = study.objective_names, study.constraint_names
    designs = []
    for k, i in enumerate(idx):
        re = {name: float(v) for name, v in zip(names_o, again.F[k])}
        re.update(_constraint_stats(evaluator, again.stats[k : k + 1], names_c)[0])
        designs.append(
            ParetoDesign(
                index=k,
                x={path: float(v) for path, v in zip(study.variable_paths, X[i])},
                objectives={name: float(v) for name, v in zip(names_o, F[i])},
                constraints=_constraint_g_to_stats(evaluator, G[i], names_c),
                reevaluated=re,
                feasible=bool(np.all(G[i] <= 0.0)),
            )
        )
    return StudyResult(designs, history, n, samples.redraws, names_o, names_c)


def _constraint_g_to_stats(evaluator: RobustEvaluator, g: np.ndarray, names: list[str]) -> dict[str, float]:
    """Invert the normalised g = sign·(value − bound)/|bound| back to the statistic's value."""
    out = {}
    for name, gi, (_, _, sign, bound) in zip(names, g, evaluator.constraint_terms):
        out[name] = float(bound + sign * gi * max(abs(bound), 1e-12))
    out["failed_share"] = float(g[-1])
    return out
