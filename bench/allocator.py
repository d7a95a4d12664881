"""Page faults and kernel time of a run with and without the kept freed memory.

Each run is one seed of the shipped study with the default search (no named search), in a
fresh process on the run's own chunk threads, timed after a short warm-up run; "kept" is
as a run goes (:func:`solver.allocator.keep_freed_memory`), "returned" with that call
replaced by a no-op, so glibc's malloc keeps its defaults. The two alternate ``--repeat``
times, since the host's speed drifts. Usage: ``python bench/allocator.py [--repeat 3]
[--seed 4]``. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# One timed run in a fresh interpreter; argv: seed, "kept" or "returned". Prints JSON.
RUN = """
import json, os, resource, sys, time
seed, mode = int(sys.argv[1]), sys.argv[2]
import solver.parallel
if mode == "returned":
    solver.parallel.keep_freed_memory = lambda: False
sys.path.insert(0, "bench")
import paper_study
from solver.runner import run_study
from solver.study import load_study
run_study(load_study(paper_study.variant(algorithm__generations=2, algorithm__surrogate_generations=None)))
study = load_study(paper_study.variant(algorithm__seed=seed, algorithm__surrogate_generations=None))
r0, t0, w0 = resource.getrusage(resource.RUSAGE_SELF), os.times(), time.perf_counter()
run_study(study)
r1, t1, w1 = resource.getrusage(resource.RUSAGE_SELF), os.times(), time.perf_counter()
print(json.dumps(dict(wall=w1 - w0, user=t1.user - t0.user, sys=t1.system - t0.system,
                      faults=r1.ru_minflt - r0.ru_minflt, rss_mb=r1.ru_maxrss / 1024)))
"""


def one_run(seed: int, mode: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", RUN, str(seed), mode], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=4)
    args = parser.parse_args()
    runs: dict[str, list[dict]] = {"returned": [], "kept": []}
    for _ in range(max(args.repeat, 1)):
        for mode in runs:
            runs[mode].append(one_run(args.seed, mode))
    print(f"# seed {args.seed}, {args.repeat} alternations; medians, ranges in brackets")
    print("| freed memory | wall s | user CPU s | kernel CPU s | page faults | peak RSS MB |")
    print("|---|---:|---:|---:|---:|---:|")
    for mode, rows in runs.items():
        cells = []
        for key, fmt in (("wall", ".2f"), ("user", ".2f"), ("sys", ".2f"), ("faults", ",.0f"), ("rss_mb", ".0f")):
            values = [r[key] for r in rows]
            cells.append(f"{statistics.median(values):{fmt}} ({min(values):{fmt}}–{max(values):{fmt}})")
        print(f"| {mode} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
