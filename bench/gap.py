"""Wall time of the model-gap workflow per measurement, and where it goes.

Runs ``run_gap`` on the example measurements (``examples/measurement-*.json``, 38 or 12
channels × 61 rpm) and on a synthetic 12-channel × 61-rpm one with a hidden bracket (the
issue's speed case), ``--repeat`` times each, on one thread as the workflow runs. Prints a
Markdown table: verdict, searches, median/min/max seconds, and the median share of the time
spent screening and refining candidates. Usage: ``python bench/gap.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

from solver.gap import naming
from solver.gap.measurement import load_measurement_file, parse_measurement
from solver.gap.synth import synthesize
from solver.gap.workflow import run_gap

ROOT = Path(__file__).resolve().parent.parent


class StageClock:
    """Adds up the time spent in FitProblem.screen and FitProblem.refine."""

    def __init__(self):
        self.seconds = {"screen": 0.0, "refine": 0.0}
        for stage in self.seconds:
            setattr(naming.FitProblem, stage, self._timed(stage, getattr(naming.FitProblem, stage)))

    def _timed(self, stage, method):
        def wrapper(problem, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return method(problem, *args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - t0

        return wrapper

    def reset(self):
        for stage in self.seconds:
            self.seconds[stage] = 0.0


def measurements() -> list[tuple[str, object]]:
    out = [(p.name, load_measurement_file(p)) for p in sorted((ROOT / "examples").glob("measurement-*.json"))]
    system = json.loads((ROOT / "examples" / "fwd-diesel-i4.json").read_text())
    twelve = synthesize(
        system,
        {"type": "bracket_compliance", "mount": "LHM", "stiffness": 8.0e5},
        noise=0.02,
        seed=7,
        compact=True,
        name="12 channels, hidden bracket",
    )
    out.append(("synthetic 12 ch, bracket LHM", parse_measurement(twelve, base_dir=ROOT / "examples")))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    clock = StageClock()
    print(
        f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} -->"
    )
    print("| measurement | channels × rpm | verdict | searches | median s | min–max s | screening | refining |")
    print("|---|---|---|---|---|---|---|---|")
    for name, measurement in measurements():
        times, shares = [], []
        for _ in range(args.repeat):
            clock.reset()
            t0 = time.perf_counter()
            report = run_gap(measurement)
            times.append(time.perf_counter() - t0)
            shares.append({k: v / times[-1] for k, v in clock.seconds.items()})
        print(
            f"| {name} | {report['n_channels']} × {report['n_rpm']} | {report['verdict']} | {len(report['steps'])} | "
            f"{statistics.median(times):.2f} | {min(times):.2f}–{max(times):.2f} | "
            f"{statistics.median(s['screen'] for s in shares):.0%} | {statistics.median(s['refine'] for s in shares):.0%} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
