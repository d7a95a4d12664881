"""Wall time of ``mountopt sensitivity`` on the shipped study at the default sample count.

Runs the real CLI as a user would (process start, the study file, the Saltelli designs of
the three levels, the physics, SALib's analysis and the two output files), ``--repeat``
times, and prints a Markdown table: the wall time per run (median and range), the time the
command itself reports (``elapsed_s`` of sensitivity.json: sampling, evaluation, analysis),
the systems evaluated and the rate. Also ``mountopt what-if`` once, for scale. Usage:

    python bench/sensitivity.py [--repeat 3] [--samples 1024]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "examples" / "robust-study.json"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def timed(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--samples", type=int, default=None, help="base samples (default: the command's)")
    args = parser.parse_args()
    mountopt = str(Path(sys.executable).parent / "mountopt")
    extra = ["--samples", str(args.samples)] if args.samples else []
    print(
        f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, {cpu_model()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} -->"
    )
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [mountopt, "evaluate", str(STUDY.parent / "fwd-diesel-i4.json")], check=True, capture_output=True
        )
        walls, inner = [], []
        doc: dict = {}
        for i in range(args.repeat):
            out = Path(tmp) / f"s{i}"
            walls.append(timed([mountopt, "sensitivity", str(STUDY), "--out", str(out), "--quiet", *extra]))
            doc = json.loads((out / "sensitivity.json").read_text())
            inner.append(doc["elapsed_s"])
        what_if = timed([mountopt, "what-if", str(STUDY), "--scale", "mounts.*.k0=0.5", "--quiet"])
    s = doc["samples"]
    n_factors = len(doc["metrics"][0]["parameters"])
    print("| quantity | value |")
    print("|---|---|")
    print(
        f"| `mountopt sensitivity`, wall per run | **{statistics.median(walls):.1f} s** "
        f"(median of {len(walls)}; {min(walls):.1f}–{max(walls):.1f} s) |"
    )
    print(f"| of which sampling, physics and analysis (`elapsed_s`) | {statistics.median(inner):.1f} s |")
    print(
        f"| base samples; factors, groups, tolerances | {s['base']:,}; {n_factors}, {len(doc['groups'])}, "
        f"{len(doc['tolerances'])} |"
    )
    print(f"| Saltelli rows of the three levels; distinct systems evaluated | {s['rows']:,}; {s['systems']:,} |")
    print(f"| systems per second of `elapsed_s` | {s['systems'] / statistics.median(inner):,.0f} |")
    print(f"| `mountopt what-if --scale 'mounts.*.k0=0.5'` (1,024 samples, wall) | {what_if:.1f} s |")


if __name__ == "__main__":
    main()
