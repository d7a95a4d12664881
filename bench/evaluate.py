"""Full evaluations per second at batch sizes 1, 100 and 10,000.

One full evaluation = every load case (static Newton), the idle working point, the six
on-ground modes with the energy table, the TRA index, the 61-point order-2 sweep and the
idle point. Usage: ``python bench/evaluate.py [--repeat 5]``. Prints a Markdown table row set.
``--sweep-kernel`` times instead the sweep's compiled solve alone
(:func:`models.kernels.sweep_solve`) on one thread, for 3,600 systems × 62 frequencies.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from models import kernels, response
from models.evaluate import EvaluationSettings, evaluate, evaluate_statics, response_speeds
from models.layout import ParameterLayout
from models.system import parse_system

ROOT = Path(__file__).resolve().parent.parent


def batch_of(layout: ParameterLayout, n: int, rng: np.random.Generator):
    """n distinct systems: the example with 5 % scatter on every k0 (so no caching helps)."""
    values = layout.matrix(n)
    cols = layout.match("mounts.*.k0")
    values[:, cols] *= 1 + 0.05 * rng.standard_normal((n, len(cols)))
    return layout.assemble(values)


def sweep_kernel(layout: ParameterLayout, repeat: int, rng: np.random.Generator) -> None:
    """Median and best time of the sweep kernel alone on one thread, on the inputs that
    :func:`evaluate` gives it for 3,600 systems."""
    batch = batch_of(layout, 3600, rng)
    tangent = evaluate_statics(batch).idle.tangent[:, 0]
    matrices = response.dynamic_matrices(batch, tangent)
    inputs = response.sweep_inputs(batch, matrices, tangent, response_speeds(batch, EvaluationSettings().sweep()))
    numba.set_num_threads(1)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        kernels.sweep_solve(*inputs)
        times.append(time.perf_counter() - t)
    n_solves = inputs[3].size  # systems × frequencies
    print(
        f"# sweep kernel, one thread, SWEEP_LANES = {kernels.SWEEP_LANES}, {n_solves:,} solves of {inputs[0].shape[1]}×{inputs[0].shape[1]}"
    )
    print(
        f"| median {np.median(times) * 1e3:.1f} ms | best {min(times) * 1e3:.1f} ms | {min(times) / n_solves * 1e6:.3f} µs per solve |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="*", default=[1, 100, 10_000])
    parser.add_argument("--sweep-kernel", action="store_true", help="time the sweep kernel alone")
    args = parser.parse_args()
    spec = parse_system(json.loads((ROOT / "examples/fwd-diesel-i4.json").read_text()))
    layout = ParameterLayout.from_spec(spec)
    rng = np.random.default_rng(0)
    if args.sweep_kernel:
        sweep_kernel(layout, max(args.repeat, 1), rng)
        return
    t0 = time.perf_counter()
    evaluate(batch_of(layout, 2, rng))  # compile or load the cached kernels
    print(f"# first call (kernel load/compile): {time.perf_counter() - t0:.2f} s")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}")
    print("| batch | best of | seconds per batch | evaluations/s |")
    print("|---:|---:|---:|---:|")
    for n in args.sizes:
        batch = batch_of(layout, n, rng)
        times = []
        for _ in range(args.repeat if n < 10_000 else max(2, args.repeat // 2)):
            t = time.perf_counter()
            evaluate(batch)
            times.append(time.perf_counter() - t)
        best = min(times)
        print(f"| {n:,} | {len(times)} | {best:.4f} | {n / best:,.0f} |")


if __name__ == "__main__":
    main()
