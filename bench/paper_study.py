"""The reference paper's study as shipped: 30 variables, 6 objectives, population 360,
10 generations, 20 samples (72,000 robust evaluations = 1.44 M system evaluations).

Reports (see docs/benchmarks.md):
1. wall time, evaluations/s and final hypervolume of ``examples/robust-study.json``;
2. front quality: hypervolume at the paper's budget (3,600 robust evaluations, spent as
   360 × 10 as shipped and as 180 × 20, 120 × 30, 60 × 60; and 360 × 10 with 20-fold k-NN
   pre-screening of the offspring, or with offspring from 20, 40 or 80 surrogate generations on
   quadratic response surfaces) against a reference run of ten
   times the budget (360 × 100), median over 5 seeds, on two fixed normalisations: the
   bounds of all fronts compared (strict: only the fronts' region counts) and the bounds of
   the reference run's initial population (what the run reports as its hypervolume);
3. robustness of the estimates: mean |20-sample − 200-sample| MEAN and STDV per objective
   over the re-evaluated Pareto designs, plain Monte Carlo against LHS.

Usage: ``python bench/paper_study.py [--repeat N] [--skip-reference] [--only LABEL ...] [--seeds N]``.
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
from solver.runner import run_study
from solver.study import load_study, load_study_file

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
# label: algorithm settings. The budget in 10, 20, 30 and 60 generations, and the shipped
# split with 20-fold k-NN pre-screening of the offspring (solver/prescreen.py) or with
# offspring from 20, 40 or 80 inner generations on quadratic surrogates (solver/surrogate.py)
CONFIGURATIONS = {
    "360 × 10": dict(population=360),
    "180 × 20": dict(population=180),
    "120 × 30": dict(population=120),
    "60 × 60": dict(population=60),
    "360 × 10, prescreen 20": dict(population=360, prescreen=20),
    "360 × 10, surrogate_generations 20": dict(population=360, surrogate_generations=20),
    "360 × 10, surrogate_generations 40": dict(population=360, surrogate_generations=40),
    "360 × 10, surrogate_generations 80": dict(population=360, surrogate_generations=80),
}


def initial_spread(result) -> tuple[np.ndarray, np.ndarray]:
    """The normalisation the run itself reports (solver/recorder.py): the objective range of
    the initial population's evaluated designs, fixed at the study's start."""
    first = result.history[0]
    F, G = np.array(first.F), np.array(first.G)
    F = F[G[:, -1] <= 0.0]
    return F.min(axis=0), F.max(axis=0)


def variant(**changes) -> dict:
    data = json.loads(STUDY.read_text())
    data["system"] = json.loads((ROOT / "examples" / data["system"]).read_text())
    for key, value in changes.items():
        section, field = key.split("__")
        data[section][field] = value
    return data


def timed(data: dict):
    study = load_study(copy.deepcopy(data))
    t = time.perf_counter()
    result = run_study(study)
    return result, time.perf_counter() - t


def compare(split: str, runs: list, ref, ref_label: str) -> None:
    """Print HV(run)/HV(reference) per seed and the median, for the estimates and the
    re-estimates, on the two fixed normalisations (the reference's initial population, and
    the bounds of all the fronts compared)."""
    start = initial_spread(ref)
    for reevaluated in (False, True):
        fronts = [front(r, reevaluated) for r in runs]
        ref_front = front(ref, reevaluated)
        everything = np.vstack(fronts + [ref_front])
        label = "200-sample re-estimates" if reevaluated else "optimisation estimates"
        for bounds_label, (lower, upper) in (
            ("bounds of all fronts", (everything.min(axis=0), everything.max(axis=0))),
            ("bounds of the initial population", start),
        ):
            ref_hv = normalised_hypervolume(ref_front, lower, upper)
            ratios = [normalised_hypervolume(f, lower, upper) / ref_hv for f in fronts]
            print(
                f"## front quality, {split} vs {ref_label} ({label}, {bounds_label}): "
                f"HV/HV(reference) per seed {', '.join(f'{r:.3f}' for r in ratios)}; "
                f"median {statistics.median(ratios):.3f}",
                flush=True,
            )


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
    parser.add_argument("--seeds", type=int, default=5)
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
        "--only",
        nargs="+",
        choices=list(CONFIGURATIONS),
        default=list(CONFIGURATIONS),
        help="the budget splits to compare with the reference (default: all)",
    )
    args = parser.parse_args()

    # 1. The shipped study, as it is (kernels already compiled by a warm-up run), run
    # ``--repeat`` times: this machine's speed varies by 10-20 % from run to run.
    run_study(load_study(variant(algorithm__generations=1, algorithm__population=8)))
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
        ref, w = timed(variant(algorithm__generations=generations, algorithm__seed=1000))
        print(f"reference: plain NSGA-II, {generations} generations, {len(front(ref))} designs, {w:.1f} s", flush=True)
        same_algorithm_refs = {}  # surrogate settings -> the same algorithm at ten times the budget
        for split in args.only:
            settings = {f"algorithm__{k}": v for k, v in CONFIGURATIONS[split].items()}
            runs, walls = [], []
            for seed in range(1, args.seeds + 1):
                r, w = timed(
                    variant(
                        algorithm__seed=seed,
                        algorithm__generations=BUDGET // settings["algorithm__population"],
                        **settings,
                    )
                )
                runs.append(r)
                walls.append(w)
                print(f"{split}, seed {seed}: {len(front(r))} feasible Pareto designs, {w:.1f} s", flush=True)
            print(f"{split}: median wall time {statistics.median(walls):.1f} s", flush=True)
            compare(split, runs, ref, "plain NSGA-II × 10")
            if "surrogate_generations" in CONFIGURATIONS[split]:
                # the stricter yardstick: the same algorithm at ten times the budget
                key = tuple(sorted(settings.items()))
                if key not in same_algorithm_refs:
                    same_algorithm_refs[key], w = timed(
                        variant(algorithm__generations=generations, algorithm__seed=1000, **settings)
                    )
                    print(
                        f"reference: {split.split(', ')[1]}, {generations} generations, "
                        f"{len(front(same_algorithm_refs[key]))} designs, {w:.1f} s",
                        flush=True,
                    )
                compare(split, runs, same_algorithm_refs[key], "the same algorithm × 10")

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
