"""Variance-based sensitivity of one design's metrics to the study's manufacturing scatter.

Which tolerance makes each metric scatter? The first-order and total Sobol' indices of every
metric the study uses (its objectives and its constrained statistics) with respect to its
uncertain inputs, at three levels (docs/sensitivity.md):

``parameter``
    each scattered scalar: ``mounts.LHM.k0[2]``, and each point mass's three position
    coordinates and its mass (``point_masses.powertrain.position[0]``, ``...mass``);
``group``
    an ``uncertainty.parameters`` entry on one mount or other list item, all its axes
    together: ``mounts.LHM.k0``; a point mass is one group, ``point_masses.powertrain``;
``tolerance``
    an ``uncertainty.parameters`` entry as written (``mounts.*.k0``) or a point mass.

The inputs are the study's own standardised scatter (:mod:`solver.uncertainty`): one unit-cube
dimension per uncertain parameter and four per point mass, mapped onto the design exactly as
the studies map their sample sets. The Saltelli design on that unit cube is SALib's
(``SALib.sample.sobol``, built as whole arrays by :mod:`solver.saltelli`), and SALib
estimates the indices with bootstrap intervals (``SALib.analyze.sobol``); the samples of
all levels are evaluated as one set of systems through the studies' batched physics
(:meth:`solver.robust.RobustEvaluator.design_metrics`).

Notes
-----
With ``A``, ``B`` two independent (N, D) unit-cube matrices and ``A_B^(i)`` the matrix ``A``
with the columns of factor i taken from ``B``, SALib estimates (Saltelli et al. 2010, CPC 181)

    S1_i = mean(f(B) · (f(A_B^(i)) − f(A))) / V
    ST_i = mean((f(A) − f(A_B^(i)))²) / (2 V)            (Jansen 1999)

with ``V`` the variance of ``f`` over the rows of ``A`` and ``B``. ``S1_i`` is the share of
the metric's variance that factor i explains alone, ``ST_i`` the share it is involved in
(alone and in interactions): fixing a factor with ``ST_i ≈ 0`` leaves the variance unchanged.
The intervals are ``z · sd`` of the estimates over bootstrap resamples of the N base rows
(SALib), at ``conf_level`` (z = 1.96 at 95 %).
"""

from __future__ import annotations

import difflib
import re
import time
import warnings
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Callable

import numpy as np

from .parallel import in_process_mapper
from .robust import DEFAULT_CHUNK, RobustEvaluator
from .saltelli import distinct_sorted_rows, saltelli_design
from .study import MAX_SYSTEMS_PER_GENERATION, Study
from .uncertainty import SampleSet

FORMAT = "mountopt.sensitivity/1"
LEVELS = ("tolerance", "group", "parameter")
DEFAULT_BASE_SAMPLES = 1024  # N: the Saltelli design has N·(D_level + 2) rows per level
DEFAULT_RESAMPLES = 200  # bootstrap resamples of the N base rows for the intervals
CONF_LEVEL = 0.95
MAX_BASE_SAMPLES = 2**16
MAX_SYSTEMS = MAX_SYSTEMS_PER_GENERATION  # unit-cube rows of one analysis, over all levels

#: The unit of each metric (docs/study-file.md, "objectives[] and constraints[]").
METRIC_UNITS = {
    "tra_index": "-",
    "chassis_ke_rms": "J",
    "point_accel_db": "dB re 1 m/s²",
    "bounce_hz": "Hz",
    "max_mount_deflection": "m",
    "max_rotation_deg": "°",
}
_TRAILING_INDEX = re.compile(r"(\[\d+\])+$")


class DesignError(ValueError):
    """A design that cannot be evaluated; ``errors`` has one ``"path: reason"`` line each."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("; ".join(self.errors))


# -- the factors: the study's uncertain inputs, in the order of the unit cube ------------------
@dataclass(frozen=True)
class Factor:
    """One dimension of the study's unit cube of scatter (:class:`solver.uncertainty.Scatter`).

    name : the single parameter, ``mounts.LHM.k0[2]`` or ``point_masses.powertrain.mass``
    group : its entry on one list item, ``mounts.LHM.k0`` (``point_masses.powertrain``)
    tolerance : its ``uncertainty.parameters`` entry's glob, ``mounts.*.k0`` (``point_masses.powertrain``)
    kind : ``"normal"`` (z = Φ⁻¹(u)) or ``"uniform"`` (a point-mass position in its cube)
    """

    name: str
    group: str
    tolerance: str
    kind: str

    def label(self, level: str) -> str:
        return self.name if level == "parameter" else getattr(self, level)


def _owning_entries(study: Study) -> dict[int, int]:
    """Layout column -> the ``uncertainty.parameters`` entry that sets its scatter (the last
    entry that matches it, as :mod:`solver.study` applies them)."""
    owner: dict[int, int] = {}
    for i, par in enumerate(study.spec.uncertainty.parameters):
        for col in study.layout.match(par.match):
            owner[col] = i
    return owner


def scatter_factors(study: Study) -> list[Factor]:
    """The factors of ``study``, one per unit-cube dimension of its scatter: the uncertain
    columns (``study.uncertain_columns``, in that order), then four per point mass
    (position x, y, z uniform in its cube, then its mass)."""
    layout, entries = study.layout, study.spec.uncertainty.parameters
    owner = _owning_entries(study)
    cols = [int(c) for c in study.uncertain_columns]
    # the columns of each (entry, item) group, to name a group by its prefix only when it is whole
    by_group: dict[tuple[int, str], list[int]] = {}
    for col in cols:
        by_group.setdefault((owner[col], _TRAILING_INDEX.sub("", layout.paths[col])), []).append(col)
    factors = []
    for col in cols:
        prefix = _TRAILING_INDEX.sub("", layout.paths[col])
        members = by_group[(owner[col], prefix)]
        whole = sorted(members) == sorted(layout.match(prefix)) and len(members) > 1
        group = prefix if whole else "+".join(layout.paths[c] for c in members)
        factors.append(Factor(layout.paths[col], group, entries[owner[col]].match, "normal"))
    for pm in study.spec.uncertainty.point_masses:
        name = f"point_masses.{pm.body}"
        for axis in range(3):
            factors.append(Factor(f"{name}.position[{axis}]", name, name, "uniform"))
        factors.append(Factor(f"{name}.mass", name, name, "normal"))
    return factors


def level_groups(factors: list[Factor]) -> dict[str, list[str]]:
    """Per level, the name of each factor's group at that level (SALib's ``groups``)."""
    return {level: [f.label(level) for f in factors] for level in LEVELS}


def saltelli_rows(n_factors: int, groups: dict[str, list[str]], base_samples: int) -> int:
    """Rows of the Saltelli designs of every level: Σ N·(D_level + 2), before duplicates go."""
    return sum(base_samples * (len(dict.fromkeys(g)) + 2) for g in groups.values())


# -- the estimator: SALib, wrapped for any vectorised model on the unit cube -------------------
@dataclass
class LevelIndices:
    """Sobol' indices of every output at one level.

    names : (F,) the factors of the level
    S1, S1_conf, ST, ST_conf : (n_out, F) first-order and total indices and the half-widths
        of their bootstrap intervals (dimensionless shares of the output's variance)
    """

    names: list[str]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray


@dataclass
class SobolRun:
    """What :func:`sobol_indices` measured.

    levels : level name -> :class:`LevelIndices`
    mean, std : (n_out,) mean and standard deviation (ddof = 1) of each output over the
        2·used rows of A and B
    used : (n_out,) base rows used per output (a base row is left out, at every level, where
        any of its evaluations failed)
    constant : (n_out,) True where the output did not vary (its indices are reported as 0)
    rows : rows of the Saltelli designs of all levels; evaluated : distinct rows evaluated;
    failed : distinct rows with a non-finite output
    """

    levels: dict[str, LevelIndices]
    mean: np.ndarray
    std: np.ndarray
    used: np.ndarray
    constant: np.ndarray
    base_samples: int
    rows: int
    evaluated: int
    failed: int
    resamples: int
    conf_level: float


def _bootstrap_seed(seed: int) -> int:
    """A positive seed for SALib's bootstrap (SALib treats 0 as "unseeded")."""
    return int(np.random.SeedSequence([seed, 1]).generate_state(1)[0]) or 1


def sobol_indices(
    model: Callable[[np.ndarray], np.ndarray],
    names: list[str],
    groups: dict[str, list[str] | None],
    base_samples: int = DEFAULT_BASE_SAMPLES,
    seed: int = 0,
    resamples: int = DEFAULT_RESAMPLES,
    conf_level: float = CONF_LEVEL,
) -> SobolRun:
    """First-order and total Sobol' indices of a vectorised model on the unit cube.

    Parameters
    ----------
    model : callable
        ``model(U) -> Y``: U (M, D) points of [0, 1)^D, Y (M, n_out), NaN where an
        evaluation failed. It is called once, with every distinct row of every level.
    names : list of str
        (D,) the factors, in the order of U's columns.
    groups : dict
        level name -> (D,) the group of each factor at that level, or None for one group per
        factor. Each level gets its own Saltelli design (``SALib.sample.sobol.sample``'s, as
        :func:`solver.saltelli.saltelli_design` builds it); the
        designs share their A and B matrices (same seed), so rows repeated between levels are
        evaluated once.
    base_samples : int
        N, a power of 2 (the balance of the Sobol' sequence).
    seed : int
        Seed of the scrambled Sobol' sequence and, derived from it, of the bootstrap.
    resamples, conf_level
        Bootstrap resamples and level of the intervals (``SALib.analyze.sobol.analyze``).

    Returns
    -------
    SobolRun
        Indices per level, first-order by Saltelli et al. (2010), total by Jansen (1999).
    """
    from SALib.analyze import sobol as sobol_analyze

    D = len(names)
    problems, designs, factor_names = {}, {}, {}
    for level, member in groups.items():
        problem: dict[str, Any] = {"num_vars": D, "names": list(names), "bounds": [[0.0, 1.0]] * D}
        if member is not None:
            problem["groups"] = list(member)
        designs[level] = saltelli_design(problem, base_samples, seed)
        factor_names[level] = list(dict.fromkeys(problem.get("groups", names)))
        if len(factor_names[level]) == 1:
            # SALib reads one group of several factors as no groups; its rows A, A_B = B, B
            # are those of a problem of one factor
            problem = {"num_vars": 1, "names": factor_names[level], "bounds": [[0.0, 1.0]]}
        problems[level] = problem
    stacked = np.concatenate(list(designs.values()), axis=0)
    unique, inverse = distinct_sorted_rows(stacked)
    y_unique = np.asarray(model(unique), dtype=float)
    if y_unique.ndim == 1:
        y_unique = y_unique[:, None]
    n_out = y_unique.shape[1]
    y_all = y_unique[inverse.ravel()]

    # Split back per level: (N, step, n_out), step = D_level + 2 (SALib's row order).
    blocks, start = {}, 0
    for level, X in designs.items():
        y = y_all[start : start + X.shape[0]]
        start += X.shape[0]
        blocks[level] = y.reshape(base_samples, -1, n_out)
    bad = np.zeros((base_samples, n_out), dtype=bool)
    for y in blocks.values():
        bad |= ~np.isfinite(y).all(axis=1)

    levels = {}
    mean, std = np.full(n_out, np.nan), np.full(n_out, np.nan)
    constant = np.zeros(n_out, dtype=bool)
    used = (~bad).sum(axis=0)
    for level, y in blocks.items():
        problem = problems[level]
        shape = (n_out, len(factor_names[level]))
        out = {key: np.full(shape, np.nan) for key in ("S1", "S1_conf", "ST", "ST_conf")}
        for k in range(n_out):
            keep = ~bad[:, k]
            if keep.sum() < 2:
                continue
            yk = y[keep, :, k]
            ab = np.concatenate([yk[:, 0], yk[:, -1]])  # the rows of A and B
            if level == next(iter(blocks)):
                mean[k], std[k] = ab.mean(), ab.std(ddof=1)
            if np.ptp(yk) <= 1e-12 * max(np.abs(yk).max(), 1e-300):  # no variance to share out
                constant[k] = True
                for key in out:
                    out[key][k] = 0.0
                continue
            with warnings.catch_warnings():  # SALib's note on nearly constant bootstrap resamples
                warnings.simplefilter("ignore", UserWarning)
                res = sobol_analyze.analyze(
                    problem,
                    yk.ravel(),
                    calc_second_order=False,
                    num_resamples=resamples,
                    conf_level=conf_level,
                    seed=_bootstrap_seed(seed),
                )
            for key in out:
                out[key][k] = res[key]
        levels[level] = LevelIndices(factor_names[level], out["S1"], out["S1_conf"], out["ST"], out["ST_conf"])
    return SobolRun(
        levels=levels,
        mean=mean,
        std=std,
        used=used,
        constant=constant,
        base_samples=base_samples,
        rows=stacked.shape[0],
        evaluated=unique.shape[0],
        failed=int((~np.isfinite(y_unique).all(axis=1)).sum()),
        resamples=resamples,
        conf_level=conf_level,
    )


# -- the physics: sample sets of one design through the studies' batched evaluation ------------
def _chunk_metrics(evaluator: RobustEvaluator, samples: SampleSet, design: np.ndarray) -> np.ndarray:
    """Metrics (S, n_metric) of one design (1, n_var) under a chunk of samples; NaN for a
    sample whose perturbed mass matrix is not positive definite (not evaluated)."""
    ok = evaluator.scatter.mass_ok(samples, design)
    out = np.full((samples.size, len(evaluator.metrics)), np.nan)
    if ok.all():
        return evaluator.design_metrics(design, samples)[0]
    if ok.any():
        part = SampleSet(samples.z[ok], samples.mass_pos[ok], samples.mass_z[ok], 0)
        out[ok] = evaluator.design_metrics(design, part)[0]
    return out


def sample_metrics(
    evaluator: RobustEvaluator, x: np.ndarray, samples: SampleSet, chunk: int = DEFAULT_CHUNK
) -> np.ndarray:
    """Metrics of the design ``x`` (n_var,) under every sample of ``samples``: (S, n_metric)
    in the order of ``evaluator.metrics``, NaN where a sample failed (statics not converged,
    a non-finite metric, a mass matrix not positive definite).

    The sample set is one batch of S systems, built and evaluated ``chunk`` systems per
    physics call (memory: ~5 kB of phasors per system and frequency), the chunks on the
    threads of :func:`solver.parallel.in_process_mapper`."""
    design = np.asarray(x, dtype=float)[None, :]
    chunks = [
        SampleSet(samples.z[i : i + chunk], samples.mass_pos[i : i + chunk], samples.mass_z[i : i + chunk], 0)
        for i in range(0, samples.size, chunk)
    ]
    func = partial(_chunk_metrics, evaluator)
    parts = in_process_mapper()(func, chunks, design)
    return np.concatenate(parts, axis=0) if parts else np.zeros((0, len(evaluator.metrics)))


def metric_labels(evaluator: RobustEvaluator) -> list[str]:
    """The labels of the study's distinct metrics, ``tra_index``, ``point_accel_db[LHSF.z]``."""
    return [m.label for m in evaluator.metrics]


def metric_uses(study: Study, label: str) -> list[str]:
    """The objective statistics and constraint bounds of ``study`` on the metric ``label``."""
    uses = [f"{o.label}.{s}" for o in study.spec.objectives if o.label == label for s in o.stats]
    uses += [n for n in study.constraint_names if n.startswith(f"{label}.")]
    return uses


def select_metrics(evaluator: RobustEvaluator, wanted: list[str] | None) -> list[int]:
    """Indices into ``evaluator.metrics`` of the labels ``wanted`` (all for None or []);
    DesignError naming an unknown label."""
    labels = metric_labels(evaluator)
    if not wanted:
        return list(range(len(labels)))
    unknown = [w for w in wanted if w not in labels]
    if unknown:
        raise DesignError([f"no metric {w!r} in the study (its metrics: {', '.join(labels)})" for w in unknown])
    return [labels.index(w) for w in dict.fromkeys(wanted)]


# -- the design ----------------------------------------------------------------------------------
def design_from_values(study: Study, values: dict[str, Any]) -> np.ndarray:
    """The design vector (n_var,) of ``values`` (design-variable path -> number); a variable
    left out keeps its nominal value. DesignError lines ``path: reason`` for an unknown path,
    a value that is not a finite number or lies outside the variable's bounds."""
    x = study.nominal_x.astype(float).copy()
    paths = study.variable_paths
    errors = []
    for path, value in values.items():
        if path not in paths:
            near = ", ".join(difflib.get_close_matches(path, paths, n=4, cutoff=0.0))
            errors.append(f"{path}: not a design variable of the study (near it: {near})")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            errors.append(f"{path}: must be a finite number (got {value!r})")
            continue
        i = paths.index(path)
        lo, hi = float(study.lower[i]), float(study.upper[i])
        if not lo <= value <= hi:
            errors.append(f"{path}: {value:g} is outside the study's bounds [{lo:g}, {hi:g}]")
            continue
        x[i] = float(value)
    if errors:
        raise DesignError(errors)
    return x


def pareto_design(study: Study, pareto: Any, k: int) -> np.ndarray:
    """Design ``k`` of a run's ``pareto.json`` (:func:`solver.outputs.write_outputs`) as a
    design vector of ``study``; DesignError if the file is of another study or has no design k."""
    designs = pareto.get("pareto") if isinstance(pareto, dict) else None
    if not isinstance(designs, list):
        raise DesignError(["pareto: missing (not a pareto.json of `mountopt study run`)"])
    chosen = [d for d in designs if isinstance(d, dict) and d.get("index") == k]
    if not chosen:
        raise DesignError([f"pareto: no design {k} (the front has designs 0..{len(designs) - 1})"])
    x = chosen[0].get("x")
    if not isinstance(x, dict) or sorted(x) != sorted(study.variable_paths):
        raise DesignError([f"pareto[{k}].x: its variables are not the study's (a run of another study?)"])
    try:
        return design_from_values(study, x)
    except DesignError as exc:
        raise DesignError([f"pareto[{k}].x.{e}" for e in exc.errors]) from None


# -- the analysis of a design --------------------------------------------------------------------
@dataclass
class SensitivityResult:
    """Sobol' indices of one design's metrics (see :func:`design_sensitivity`)."""

    study: str
    design: dict[str, float]
    design_source: dict[str, Any]
    factors: list[Factor]
    metrics: list[str]
    units: list[str]
    uses: list[list[str]]
    run: SobolRun
    seed: int
    elapsed_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    def level_members(self, level: str) -> list[dict[str, Any]]:
        names = self.run.levels[level].names
        return [{"name": n, "parameters": [f.name for f in self.factors if f.label(level) == n]} for n in names]

    def to_dict(self) -> dict[str, Any]:
        """The document of ``sensitivity.json`` (docs/sensitivity.md); NaN becomes None."""
        from .outputs import finite

        run = self.run
        entries = []
        for k, label in enumerate(self.metrics):
            entry: dict[str, Any] = {
                "metric": label,
                "unit": self.units[k],
                "used_as": self.uses[k],
                "mean": float(run.mean[k]),
                "std": float(run.std[k]),
                "constant": bool(run.constant[k]),
                "samples_used": int(run.used[k]),
            }
            for level in LEVELS:
                ind = run.levels[level]
                values = {
                    "S1": ind.S1[k].tolist(),
                    "S1_conf": ind.S1_conf[k].tolist(),
                    "ST": ind.ST[k].tolist(),
                    "ST_conf": ind.ST_conf[k].tolist(),
                }
                if level == "parameter":
                    entry.update({"parameters": list(ind.names), **values})
                else:
                    entry[level + "s"] = {"names": list(ind.names), **values}
            entries.append(entry)
        return finite(
            {
                "format": FORMAT,
                "study": self.study,
                "design": {**self.design_source, "x": self.design},
                "method": {
                    "sampling": "Saltelli design on scrambled Sobol' points (SALib.sample.sobol)",
                    "first_order": "Saltelli et al. 2010 (SALib.analyze.sobol)",
                    "total_order": "Jansen 1999 (SALib.analyze.sobol)",
                    "intervals": "bootstrap over the base samples: z · sd of the resampled estimates",
                    "conf_level": run.conf_level,
                    "resamples": run.resamples,
                    "seed": self.seed,
                },
                "samples": {
                    "base": run.base_samples,
                    "rows": run.rows,
                    "systems": run.evaluated,
                    "failed": run.failed,
                },
                "elapsed_s": self.elapsed_s,
                "groups": self.level_members("group"),
                "tolerances": self.level_members("tolerance"),
                "metrics": entries,
            }
        )

    def csv_rows(self) -> list[list[Any]]:
        """``sensitivity.csv``: metric, level, name, S1, S1_conf, ST, ST_conf per row."""
        rows: list[list[Any]] = [["metric", "level", "name", "S1", "S1_conf", "ST", "ST_conf"]]
        for k, label in enumerate(self.metrics):
            for level in LEVELS:
                ind = self.run.levels[level]
                for j, name in enumerate(ind.names):
                    rows.append(
                        [label, level, name]
                        + [_cell(getattr(ind, key)[k, j]) for key in ("S1", "S1_conf", "ST", "ST_conf")]
                    )
        return rows


def _cell(value: float) -> str:
    return "" if not np.isfinite(value) else repr(float(value))


def design_sensitivity(
    study: Study,
    x: np.ndarray | None = None,
    *,
    base_samples: int = DEFAULT_BASE_SAMPLES,
    seed: int | None = None,
    resamples: int = DEFAULT_RESAMPLES,
    conf_level: float = CONF_LEVEL,
    metrics: list[str] | None = None,
    chunk: int = DEFAULT_CHUNK,
    design_source: dict[str, Any] | None = None,
) -> SensitivityResult:
    """Sobol' indices of the metrics of the design ``x`` (n_var,; default the study system's
    nominal design) with respect to the study's scatter, at every level of :data:`LEVELS`.

    The unit-cube rows of the Saltelli designs become one sample set through the study's own
    mapping (``Scatter._from_uniform``: z = Φ⁻¹(u) for a normal factor, a position uniform in
    the point mass's cube), evaluated by :func:`sample_metrics`. ``seed`` defaults to the
    study's ``algorithm.seed``; ``metrics`` (labels) to all the study's metrics. Raises
    DesignError for an unknown metric or a design the study has no room for, ValueError for
    a base sample count that is not a power of 2 or a design too large to evaluate.
    """
    started = time.perf_counter()
    evaluator = RobustEvaluator(study, chunk=chunk)
    chosen = select_metrics(evaluator, metrics)
    factors = scatter_factors(study)
    if not factors:
        raise DesignError(["uncertainty: the study has no scatter (no parameters, no point masses)"])
    check_base_samples(base_samples)
    groups = level_groups(factors)
    rows = saltelli_rows(len(factors), groups, base_samples)
    if rows > MAX_SYSTEMS:
        raise ValueError(
            f"{base_samples:,} base samples × the {len(factors)} factors' levels = {rows:,} systems exceed "
            f"the limit of {MAX_SYSTEMS:,}"
        )
    design = study.nominal_x.astype(float) if x is None else np.asarray(x, dtype=float)
    seed = study.spec.algorithm.seed if seed is None else int(seed)
    scatter = evaluator.scatter

    def model(u: np.ndarray) -> np.ndarray:
        z, pos, mz = scatter._from_uniform(u)
        return sample_metrics(evaluator, design, SampleSet(z, pos, mz, 0), chunk)[:, chosen]

    run = sobol_indices(
        model,
        [f.name for f in factors],
        {level: (None if level == "parameter" else g) for level, g in groups.items()},
        base_samples=base_samples,
        seed=seed,
        resamples=resamples,
        conf_level=conf_level,
    )
    labels = metric_labels(evaluator)
    names = [labels[i] for i in chosen]
    return SensitivityResult(
        study=study.name,
        design={p: float(v) for p, v in zip(study.variable_paths, design)},
        design_source=design_source or {"source": "nominal" if x is None else "values"},
        factors=factors,
        metrics=names,
        units=[METRIC_UNITS[evaluator.metrics[i].metric] for i in chosen],
        uses=[metric_uses(study, n) for n in names],
        run=run,
        seed=seed,
        elapsed_s=time.perf_counter() - started,
    )


def check_base_samples(n: int) -> None:
    """ValueError unless ``n`` is a power of 2 between 4 and :data:`MAX_BASE_SAMPLES`."""
    if n < 4 or n > MAX_BASE_SAMPLES or n & (n - 1):
        raise ValueError(
            f"{n} is not a power of 2 between 4 and {MAX_BASE_SAMPLES} (the Sobol' points are balanced only "
            "for powers of 2; e.g. 1024)"
        )


def ranked(result: SensitivityResult, level: str, k: int) -> list[tuple[str, float, float, float, float]]:
    """Metric ``k``'s factors at ``level`` as (name, ST, ST_conf, S1, S1_conf), largest ST first."""
    ind = result.run.levels[level]
    rows = [(n, ind.ST[k, j], ind.ST_conf[k, j], ind.S1[k, j], ind.S1_conf[k, j]) for j, n in enumerate(ind.names)]
    return sorted(rows, key=lambda r: -np.nan_to_num(r[1], nan=-np.inf))
