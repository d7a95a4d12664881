"""The install step's compilation of the inner search's kernels (``compile_inner_kernels`` in
solver/surrogate.py, called by tasks.py): afterwards a surrogate search of another size, in
another process, loads every kernel from numba's cache and compiles none.

Each process gets the same empty ``NUMBA_CACHE_DIR``, so the test does not depend on what an
earlier run left in the source tree's ``__pycache__``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# A search of the paper's size class: 30 variables, 6 objectives, 4 constraints and the
# failed share, a failed share on some designs (the k-NN's kernel runs only then).
SEARCH = """
import json
import numba
import numpy as np
from solver import _inner_kernels
from solver.surrogate import RobustSurrogate, surrogate_search

rng = np.random.default_rng(7)
n, n_var = 400, 30
xl, xu = np.full(n_var, -2.0), np.full(n_var, 3.0)
X = xl + rng.random((n, n_var)) * (xu - xl)
F = np.column_stack([np.sin(X[:, k]) + X[:, k + 1] ** 2 for k in range(6)])
G = np.column_stack([X[:, :4] - 2.5, np.where(X[:, 5] > 2.0, 0.1, 0.0)])
surrogate_search(RobustSurrogate(xl, xu, X, F, G), X[:90], xl, xu, 3, rng, 180)
stats = {
    name: [sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values())]
    for name, kernel in vars(_inner_kernels).items()
    if isinstance(kernel, numba.core.registry.CPUDispatcher) and not name.startswith("_")
}
print(json.dumps(stats))
"""


def _run(code: str, cache: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_a_search_after_the_install_step_compiles_no_inner_kernel(tmp_path):
    _run("from solver.surrogate import compile_inner_kernels; compile_inner_kernels()", tmp_path)
    stats = json.loads(_run(SEARCH, tmp_path).strip().splitlines()[-1])
    assert set(stats) == {
        "count_closer",
        "crowding_terms",
        "pareto_fronts",
        "pm_apply",
        "pm_bases",
        "sbx_betas",
        "sbx_children",
    }
    assert {name: misses for name, (_, misses) in stats.items() if misses} == {}
    assert {name: hits for name, (hits, _) in stats.items() if hits != 1} == {}
