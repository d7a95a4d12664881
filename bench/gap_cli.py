"""Wall time of the ``mountopt gap`` command per measurement, on clean-room cases.

Generates the clean-room set (tests/data/gap/cleanroom/generate.py) into a temporary folder,
takes ``--per-family`` development cases of every family (the first ones of the manifest),
and runs the real CLI on each, one at a time, as a user would: process start, file parsing,
the workflow and the report files. Prints a Markdown table per family (median and max
seconds) and the overall maximum. Usage:

    python bench/gap_cli.py [--per-family 2] [--split dev]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from solver.gap.cleanroom import generate  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--per-family", type=int, default=2)
    parser.add_argument("--split", choices=("dev", "test"), default="dev")
    args = parser.parse_args()
    mountopt = Path(sys.executable).parent / "mountopt"
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "cases"
        data.mkdir()
        manifest = generate(data)
        picked: dict[str, list[dict]] = defaultdict(list)
        for case in manifest:
            if case["split"] == args.split and len(picked[case["family"]]) < args.per_family:
                picked[case["family"]].append(case)
        print(
            f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
            f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} -->"
        )
        print("| family | cases | channels | median s | max s |")
        print("|---|---:|---:|---:|---:|")
        worst = 0.0
        for family, cases in sorted(picked.items()):
            times = []
            for case in cases:
                t0 = time.perf_counter()
                subprocess.run(
                    [str(mountopt), "gap", str(data / case["file"]), "--out", str(Path(tmp) / case["id"]), "--quiet"],
                    check=True,
                    cwd=ROOT,
                )
                times.append(time.perf_counter() - t0)
            worst = max(worst, *times)
            print(
                f"| {family} | {len(cases)} | {cases[0]['n_channels']} | {statistics.median(times):.1f} | {max(times):.1f} |",
                flush=True,
            )
        print(f"\nmax {worst:.1f} s per measurement")


if __name__ == "__main__":
    main()
