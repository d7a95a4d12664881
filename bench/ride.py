"""Seconds per full-vehicle ride scenario: the 20 s HEM case of seed 001 (2 kHz, 5 s warm-up).

Target: under 5 s a scenario. Usage: ``python bench/ride.py [--repeat 5]``. Prints the
median, minimum and maximum wall time and exits 1 when the median misses the target.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from models.ride import full_vehicle as fv
from models.ride.scenario import expand_cases

ROOT = Path(__file__).resolve().parent.parent
TARGET_S = 5.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    scenario = json.loads((ROOT / "examples" / "ride-seed001-rem-vs-hem.json").read_text())
    case = expand_cases(scenario)[1]  # HEM, 20 s at 2 kHz after a 5 s warm-up
    fv.run_case(case)  # warm-up: imports and first-call set-up
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        fv.run_case(case)
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    print(f"| 20 s HEM scenario | {median:.3f} s | {min(times):.3f}–{max(times):.3f} s | target < {TARGET_S:g} s |")
    return 0 if median < TARGET_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
