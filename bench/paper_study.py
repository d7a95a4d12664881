"""The reference paper's study as shipped: 30 variables, 6 objectives, population 360,
10 generations, 20 samples (72,000 robust evaluations = 1.44 M system evaluations).

Reports (see docs/benchmarks.md):
1. wall time, evaluations/s and final hypervolume of ``examples/robust-study.json`` (the
   paper's plain NSGA-II, named there by ``"surrogate_generations": 0``);
2. front quality: hypervolume at the paper's budget (3,600 robust evaluations, spent as
   360 × 10 as shipped and as 180 × 20, 120 × 30, 60 × 60; and 360 × 10 with 20-fold k-NN
   pre-screening of the offspring, with offspring from 20, 40 or 80 surrogate generations on
   quadratic response surfaces, or with the default search of a study that names none (the
   surfaces' ridge 0.03), also with the ridge of 1e-4 a study stored without that field runs)
   against a reference run of ten times the budget (360 × 100, plain NSGA-II), per seed with
   the median and the worst, on two fixed normalisations: the bounds of all fronts compared
   (strict: only the fronts' region counts) and the bounds of the reference run's initial
   population (what the run reports as its hypervolume); each on the optimisation's
   estimates, on each run's own 200-sample re-estimates, and on re-estimates of every front
   on one common sample set (the reference's own 200 samples), which takes the luck of each
   run's re-estimation draw out of the comparison; and each run's own re-estimates against
   the reference's front re-estimated on that run's samples (the same pairing, on the
   run's draw);
3. robustness of the estimates: mean |20-sample − 200-sample| MEAN and STDV per objective
   over the re-evaluated Pareto designs, plain Monte Carlo against LHS.

Usage: ``python bench/paper_study.py [--repeat N] [--skip-reference] [--skip-same-algorithm]
[--reference-cache FILE] [--only LABEL ...] [--seeds N] [--first-seed N]``. The reference run (about 80 s) is kept in
``--reference-cache`` when given, and read back while its study and seed are unchanged
(delete the file after a change of the solver: the key is the study, not the code).
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import time
from pathlib import Path

import numpy as np

from solver.hypervolume import normalised_hypervolume
from solver.robust import RobustEvaluator
from solver.runner import FINAL_STREAM, run_study
from solver.study import load_study, load_study_file
from solver.uncertainty import generation_rng

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "examples" / "robust-study.json"


def front(result, reevaluated: bool = False) -> np.ndarray:
    """Objectives of the feasible Pareto designs: the optimisation's estimates, or the
    200-sample re-estimates (free of the selection bias towards lucky draws)."""
    names = result.objective_names
    pick = (
        (lambda p: [p.reevaluated[n] for n in names]) if reevaluated else (lambda p: [p.objectives[n] for n in names])
    )
    return np.array([pick(p) for p in result.pareto if p.feasible])


BUDGET = 3600  # robust design evaluations of the paper's study: 360 designs × 10 generations
REFERENCE_SEED = 1000
# label: algorithm settings (None: the field left out). The budget in 10, 20, 30 and 60
# generations, and the shipped split with 20-fold k-NN pre-screening of the offspring
# (solver/prescreen.py), with offspring from 20, 40 or 80 inner generations on quadratic
# surrogates (solver/surrogate.py; inner population 3 × the population unless given), or
# with the search of a study that names none
CONFIGURATIONS = {
    "360 × 10, default search": dict(population=360, surrogate_generations=None),
    "360 × 10": dict(population=360),
    "180 × 20": dict(population=180),
    "120 × 30": dict(population=120),
    "60 × 60": dict(population=60),
    "360 × 10, prescreen 20": dict(population=360, prescreen=20),
    "360 × 10, surrogate_generations 20": dict(population=360, surrogate_generations=20),
    "360 × 10, surrogate_generations 40": dict(population=360, surrogate_generations=40),
    "360 × 10, surrogate_generations 80": dict(population=360, surrogate_generations=80),
    "360 × 10, surrogate_generations 40, surrogate_population 2": dict(
        population=360, surrogate_generations=40, surrogate_population=2
    ),
    "360 × 10, default search, ridge 1e-4": dict(population=360, surrogate_generations=None, surrogate_ridge=1e-4),
}


def initial_spread(result) -> tuple[np.ndarray, np.ndarray]:
    """The normalisation the run itself reports (solver/recorder.py): the objective range of
    the initial population's evaluated designs, fixed at the study's start."""
    first = result.history[0]
    F, G = np.array(first.F), np.array(first.G)
    F = F[G[:, -1] <= 0.0]
    return F.min(axis=0), F.max(axis=0)


def variant(**changes) -> dict:
    """The shipped study, system inline, with ``section__field=value`` changes (None: the
    field left out, e.g. ``algorithm__surrogate_generations=None`` names no search)."""
    data = json.loads(STUDY.read_text())
    data["system"] = json.loads((ROOT / "examples" / data["system"]).read_text())
    for key, value in changes.items():
        section, field = key.split("__")
        if value is None:
            data[section].pop(field, None)
        else:
            data[section][field] = value
    return data


LAST_CPU_S = [0.0]  # CPU time of the last timed() run, s


def timed(data: dict):
    """(result, wall s) of a run of ``data``; the process's CPU time (all threads, s) of the
    last run in ``LAST_CPU_S[0]``."""
    study = load_study(copy.deepcopy(data))
    t, c = time.perf_counter(), time.process_time()
    result = run_study(study)
    LAST_CPU_S[0] = time.process_time() - c
    return result, time.perf_counter() - t


def reestimates(evaluator: RobustEvaluator, X: np.ndarray, seed: int) -> np.ndarray:
    """Objectives (n, n_obj) of the designs X (n, n_var) re-estimated on the re-estimation
    sample set of a run of ``seed`` (its final stream, as solver/runner.py draws it)."""
    n = evaluator.study.spec.settings.reevaluation_samples
    samples = evaluator.scatter.draw(generation_rng(seed, 0, FINAL_STREAM), n, X)
    return evaluator.evaluate(X, samples).F


def front_designs(result) -> np.ndarray:
    """Variables (n, n_var) of the feasible Pareto designs of ``result``, in the study's
    variable order (``ParetoDesign.x`` is keyed in it)."""
    return np.array([list(p.x.values()) for p in result.pareto if p.feasible])


def common_reestimates(evaluator: RobustEvaluator, result) -> np.ndarray:
    """Objectives (n, n_obj) of the feasible Pareto designs of ``result`` re-estimated on
    the reference run's own re-estimation sample set, so that every front compared is
    re-estimated on the same samples: one run's 200 samples may raise a heavy-tailed STDV
    for all its designs alike (tra_index STDV of the nominal design: 1.0-3.6 over seeds)."""
    return reestimates(evaluator, front_designs(result), REFERENCE_SEED)


def ratios(fronts: list[np.ndarray], ref_fronts: list[np.ndarray], lower: np.ndarray, upper: np.ndarray) -> list[float]:
    """HV(front)/HV(its reference front) per pair; NaN where the reference's front lies
    wholly beyond the reference point (a heavy sample set can put it there), so the ratio is
    undefined. A reference front repeated in ``ref_fronts`` (equal values) is measured once."""
    ref_hv: dict[tuple, float] = {}
    keys = [(r.shape, r.tobytes()) for r in ref_fronts]
    for key, r in zip(keys, ref_fronts):
        if key not in ref_hv:
            ref_hv[key] = normalised_hypervolume(r, lower, upper)
    return [
        normalised_hypervolume(f, lower, upper) / ref_hv[key] if ref_hv[key] > 0.0 else float("nan")
        for f, key in zip(fronts, keys)
    ]


def compare(
    split: str, runs: list, commons: list | None, ref: dict, ref_label: str, paired: list | None = None
) -> None:
    """Print HV(run)/HV(reference) per seed, the median and the worst, for the estimates,
    the runs' own re-estimates, (``commons``, given) the re-estimates on the reference's
    sample set and (``paired``, given: per run, the reference's front re-estimated on that
    run's own samples) the runs' own re-estimates against the reference on the same
    samples; on the two fixed normalisations (the reference's initial population, and the
    bounds of all the fronts compared). ``ref``: :func:`reference_fronts`."""
    n = len(runs)
    measures = [
        ("optimisation estimates", [front(r) for r in runs], [ref["estimates"]] * n),
        ("200-sample re-estimates", [front(r, True) for r in runs], [ref["reestimates"]] * n),
    ]
    if commons is not None:
        measures.append(("200-sample re-estimates on the reference's samples", commons, [ref["reestimates"]] * n))
    if paired is not None:
        measures.append(
            (
                "200-sample re-estimates on each run's own samples, the reference's too",
                [front(r, True) for r in runs],
                paired,
            )
        )
    for label, fronts, ref_fronts in measures:
        everything = np.vstack(fronts + ref_fronts)
        for bounds_label, (lower, upper) in (
            ("bounds of all fronts", (everything.min(axis=0), everything.max(axis=0))),
            ("bounds of the initial population", ref["start"]),
        ):
            values = ratios(fronts, ref_fronts, lower, upper)
            defined = [v for v in values if not np.isnan(v)]
            undefined = (
                f" ({len(values) - len(defined)} undefined: the reference's HV is 0)"
                if len(defined) < len(values)
                else ""
            )
            print(
                f"## front quality, {split} vs {ref_label} ({label}, {bounds_label}): "
                f"HV/HV(reference) per seed {', '.join(f'{r:.3f}' for r in values)}; "
                f"median {statistics.median(defined):.3f}; worst {min(defined):.3f}{undefined}",
                flush=True,
            )


def reference_fronts(result) -> dict:
    """What the comparison needs of a reference run: its fronts and normalisation."""
    return {
        "estimates": front(result),
        "reestimates": front(result, True),
        "start": initial_spread(result),
        "designs": front_designs(result),
    }


def cached_reference(data: dict, cache: Path | None, label: str) -> dict:
    """:func:`reference_fronts` of a run of ``data``, read from ``cache`` when it holds the
    same study, else run (and written there)."""
    key = json.dumps(data, sort_keys=True)
    if cache is not None and cache.exists():
        saved = json.loads(cache.read_text())
        if saved.get("study") == key and "designs" in saved["fronts"]:
            print(f"reference: {label}, from {cache}", flush=True)
            return {k: np.array(v) if k != "start" else tuple(map(np.array, v)) for k, v in saved["fronts"].items()}
    result, w = timed(data)
    ref = reference_fronts(result)
    print(f"reference: {label}, {len(ref['estimates'])} designs, {w:.1f} s", flush=True)
    if cache is not None:
        fronts = {k: [a.tolist() for a in v] if k == "start" else v.tolist() for k, v in ref.items()}
        cache.write_text(json.dumps({"study": key, "fronts": fronts}))
    return ref


def estimate_gaps(result) -> dict[str, float]:
    names = result.objective_names
    return {n: float(np.mean([abs(p.objectives[n] - p.reevaluated[n]) for p in result.pareto])) for n in names}


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=positive_int, default=5, help="seeds per budget split")
    parser.add_argument("--first-seed", type=int, default=1, help="the first of them (default 1)")
    parser.add_argument(
        "--repeat",
        type=positive_int,
        default=5,
        metavar="N",
        help="runs of the shipped study for its wall time (at least 1)",
    )
    parser.add_argument("--reference-factor", type=int, default=10)
    parser.add_argument("--skip-reference", action="store_true")
    parser.add_argument(
        "--skip-same-algorithm",
        action="store_true",
        help="compare the surrogate rows with the plain reference only, not with their own algorithm at 10×",
    )
    parser.add_argument(
        "--reference-cache",
        type=Path,
        metavar="FILE",
        help="keep the reference runs' fronts in FILE (JSON) and reuse them while their study is unchanged",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=list(CONFIGURATIONS),
        default=list(CONFIGURATIONS),
        help="the budget splits to compare with the reference (default: all)",
    )
    args = parser.parse_args()

    # 1. The shipped study, as it is (kernels already compiled by a warm-up run), run
    # ``--repeat`` times: this machine's speed varies by 10-20 % from run to run.
    run_study(
        load_study(variant(algorithm__generations=1, algorithm__population=8, algorithm__surrogate_generations=2))
    )
    walls = []
    for _ in range(args.repeat):
        study = load_study_file(STUDY)
        t = time.perf_counter()
        result = run_study(study)
        walls.append(time.perf_counter() - t)
    last = result.history[-1]
    print(
        f"## paper study: {last.n_evals:,} robust evaluations ({last.n_systems:,} systems) in "
        f"{statistics.median(walls):.2f} s wall (median of {len(walls)}; {min(walls):.2f}-{max(walls):.2f} s) "
        f"incl. re-evaluation of {len(result.pareto)} designs × 200 samples; "
        f"optimisation loop {last.elapsed_s:.2f} s = {last.n_systems / last.elapsed_s:,.0f} systems/s (last run); "
        f"final normalised HV {last.hypervolume:.4f}",
        flush=True,
    )

    # 2. Front quality at the paper's budget vs ten times the budget, fixed bounds.
    if not args.skip_reference:
        generations = 10 * args.reference_factor
        cache = args.reference_cache
        ref = cached_reference(
            variant(algorithm__generations=generations, algorithm__seed=REFERENCE_SEED),
            cache,
            f"plain NSGA-II, {generations} generations",
        )
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        for split in args.only:
            settings = {f"algorithm__{k}": v for k, v in CONFIGURATIONS[split].items()}
            runs, commons, paired, walls, cpus = [], [], [], [], []
            evaluator = None  # the system and its scatter are the same for every seed
            for seed in seeds:
                data = variant(
                    algorithm__seed=seed, algorithm__generations=BUDGET // settings["algorithm__population"], **settings
                )
                r, w = timed(data)
                runs.append(r)
                if evaluator is None:
                    evaluator = RobustEvaluator(load_study(copy.deepcopy(data)))
                commons.append(common_reestimates(evaluator, r))
                paired.append(reestimates(evaluator, ref["designs"], seed))
                walls.append(w)
                cpus.append(LAST_CPU_S[0])
                print(
                    f"{split}, seed {seed}: {len(front(r))} feasible Pareto designs, {w:.1f} s wall, "
                    f"{LAST_CPU_S[0]:.1f} s CPU",
                    flush=True,
                )
            print(
                f"{split}: wall per run median {statistics.median(walls):.1f} s, "
                f"{min(walls):.1f}-{max(walls):.1f} s over seeds {seeds.start}-{seeds.stop - 1}; CPU per run median "
                f"{statistics.median(cpus):.1f} s, {min(cpus):.1f}-{max(cpus):.1f} s",
                flush=True,
            )
            compare(split, runs, commons, ref, "plain NSGA-II × 10", paired)
            inner = CONFIGURATIONS[split].get("surrogate_generations", 0)
            if inner and not args.skip_same_algorithm:
                # the stricter yardstick: the same algorithm at ten times the budget
                same = cached_reference(
                    variant(algorithm__generations=generations, algorithm__seed=REFERENCE_SEED, **settings),
                    None if cache is None else cache.with_name(f"{cache.stem}-surrogate-{inner}{cache.suffix}"),
                    f"{split.split(', ')[1]}, {generations} generations",
                )
                compare(split, runs, None, same, "the same algorithm × 10")

    # 3. Robustness of the 20-sample estimates: MC against LHS.
    for method in ("mc", "lhs"):
        r, _ = timed(variant(uncertainty__sampling=method))
        gaps = estimate_gaps(r)
        print(
            f"## {method}: mean |20-sample − 200-sample| over {len(r.pareto)} designs: "
            + "; ".join(f"{k} {v:.4g}" for k, v in gaps.items()),
            flush=True,
        )


if __name__ == "__main__":
    main()
