"""What-if tolerances: one design's MEAN and STDV with chosen tolerances scaled.

``mounts.LHM.k0=0.5`` halves the scatter of LHM's three stiffnesses (its ``std`` or
``relative_std``), ``mounts.*.position[2]=0`` switches the vertical position scatter of every
mount off, ``point_masses.powertrain.mass=2`` doubles the point mass's spread. The design is
evaluated before and after on common random numbers: the same unit-cube draws, mapped once
with the study's scatter and once with the scaled one, so the change is the tolerances' and
not sampling noise (docs/sensitivity.md).

Notes
-----
A scattered parameter is ``x·(1 + r·z) + s·z`` (:mod:`solver.uncertainty`, r the relative and
s the absolute std); scaling its tolerance by c gives ``x·(1 + c·r·z) + c·s·z``, i.e. the same
draw with ``z → c·z``. A point mass's offset ``(u − ½)·a`` becomes ``c·(u − ½)·a`` (cube
side c·a) and its mass ``σ·z`` becomes ``c·σ·z``. With c = 1 every "after" system is its
"before" system and its metrics are identical; with c = 0 for every factor each sample is
the nominal design.

The intervals are percentile bootstrap intervals over the samples (resampled in pairs, so
the interval of the change uses the pairing):

    MEAN = Σ y_s / n,  STDV = sqrt(Σ (y_s − MEAN)² / (n − 1)),  Δ = after − before.

For ``lhs`` or ``sobol`` sampling the plain bootstrap ignores the stratification and so
overstates the spread of MEAN a little.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.layout import glob_match

from .robust import DEFAULT_CHUNK, RobustEvaluator
from .sensitivity import (
    METRIC_UNITS,
    DesignError,
    Factor,
    metric_labels,
    sample_metrics,
    scatter_factors,
    select_metrics,
)
from .study import MAX_SAMPLES, Study
from .uncertainty import SampleSet, uniform_points

FORMAT = "mountopt.what-if/1"
DEFAULT_SAMPLES = 1024
DEFAULT_RESAMPLES = 1000
CONF_LEVEL = 0.95
MAX_SCALE = 100.0
WHAT_IF_STREAM = 3  # the study's seeded streams: 0 generations, 1 final re-evaluation (solver/runner.py)


def factor_matches(pattern: str, factor: Factor) -> bool:
    """True if ``pattern`` names the factor: its single parameter, its group, its tolerance
    glob as written, or a glob over parameter names (``*`` one segment, ``**`` any run of
    them, a trailing index optional; :meth:`models.layout.ParameterLayout.match`)."""
    if pattern in (factor.name, factor.group, factor.tolerance):
        return True
    if factor.name.startswith(pattern + "."):  # point_masses.powertrain -> its position and mass
        return True
    return glob_match(pattern, factor.name)


def scale_vector(factors: list[Factor], scales: list[tuple[str, float]]) -> tuple[np.ndarray, list[str]]:
    """The scale of every factor (D,) from ``(pattern, scale)`` pairs, later pairs overriding
    earlier ones, and the names of the factors scaled. DesignError lines ``pattern: reason``
    for a pattern that names no factor or a scale that is negative, not finite or above
    :data:`MAX_SCALE`."""
    out = np.ones(len(factors))
    touched: dict[str, None] = {}
    errors = []
    for pattern, value in scales:
        if not np.isfinite(value) or value < 0 or value > MAX_SCALE:
            errors.append(f"{pattern}: the scale must be a number from 0 to {MAX_SCALE:g} (got {value!r})")
            continue
        hit = [i for i, f in enumerate(factors) if factor_matches(pattern, f)]
        if not hit:
            groups = ", ".join(dict.fromkeys(f.group for f in factors))
            errors.append(f"{pattern}: names no scattered parameter of the study (its groups: {groups})")
            continue
        out[hit] = value
        touched.update({factors[i].name: None for i in hit})
    if errors:
        raise DesignError(errors)
    return out, list(touched)


def scaled_samples(samples: SampleSet, scale: np.ndarray) -> SampleSet:
    """``samples`` with each factor's draw scaled (see the Notes above): scale (D,) in the
    order of :func:`solver.sensitivity.scatter_factors`."""
    n_unc = samples.z.shape[1]
    pm = scale[n_unc:].reshape(-1, 4) if scale.size > n_unc else np.ones((0, 4))
    return SampleSet(
        samples.z * scale[None, :n_unc],
        samples.mass_pos * pm[None, :, :3],
        samples.mass_z * pm[None, :, 3],
        0,
    )


def _rows(samples: SampleSet) -> np.ndarray:
    """One row per sample of everything that defines its system: (S, n_unc + 4·n_pm)."""
    return np.concatenate([samples.z, samples.mass_pos.reshape(samples.size, -1), samples.mass_z], axis=1)


def _take(samples: SampleSet, index: np.ndarray) -> SampleSet:
    return SampleSet(samples.z[index], samples.mass_pos[index], samples.mass_z[index], 0)


@dataclass
class Statistic:
    """A statistic before and after with its bootstrap interval: value, low, high each."""

    before: tuple[float, float, float]
    after: tuple[float, float, float]
    change: tuple[float, float, float]

    def to_dict(self) -> dict[str, Any]:
        keys = ("value", "low", "high")
        return {name: dict(zip(keys, getattr(self, name))) for name in ("before", "after", "change")}


@dataclass
class WhatIfResult:
    """MEAN and STDV of one design's metrics before and after the scaled tolerances."""

    study: str
    design: dict[str, float]
    design_source: dict[str, Any]
    scales: list[tuple[str, float]]
    scaled_parameters: dict[str, float]
    metrics: list[str]
    units: list[str]
    mean: list[Statistic]
    std: list[Statistic]
    used: list[int]
    samples: int
    sampling: str
    seed: int
    resamples: int
    conf_level: float
    elapsed_s: float
    before: np.ndarray  # (S, n_metric) per-sample metrics
    after: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """The document of ``what-if.json`` (docs/sensitivity.md); NaN becomes None."""
        from .outputs import finite

        return finite(
            {
                "format": FORMAT,
                "study": self.study,
                "design": {**self.design_source, "x": self.design},
                "scales": [{"match": p, "scale": s} for p, s in self.scales],
                "scaled_parameters": self.scaled_parameters,
                "samples": self.samples,
                "sampling": self.sampling,
                "seed": self.seed,
                "bootstrap": {"resamples": self.resamples, "conf_level": self.conf_level},
                "elapsed_s": self.elapsed_s,
                "metrics": [
                    {
                        "metric": m,
                        "unit": self.units[k],
                        "samples_used": self.used[k],
                        "mean": self.mean[k].to_dict(),
                        "std": self.std[k].to_dict(),
                    }
                    for k, m in enumerate(self.metrics)
                ],
            }
        )


def _statistics(
    before: np.ndarray, after: np.ndarray, rng: np.random.Generator, resamples: int, conf_level: float
) -> tuple[Statistic, Statistic]:
    """MEAN and STDV of paired samples (n,) before and after, with paired percentile
    bootstrap intervals."""
    n = before.size
    if n < 2:
        nan3 = (np.nan, np.nan, np.nan)
        return Statistic(nan3, nan3, nan3), Statistic(nan3, nan3, nan3)
    idx = rng.integers(0, n, size=(resamples, n))  # paired: one index row for before and after
    q = 100 * np.array([(1 - conf_level) / 2, (1 + conf_level) / 2])

    def triple(value: float, boot: np.ndarray) -> tuple[float, float, float]:
        low, high = np.percentile(boot, q)
        return float(value), float(low), float(high)

    out = []
    for ddof in (None, 1):  # MEAN, then STDV
        f = (lambda y: y.mean(axis=-1)) if ddof is None else (lambda y: y.std(axis=-1, ddof=1))
        b, a = float(f(before)), float(f(after))
        b_boot, a_boot = f(before[idx]), f(after[idx])
        out.append(Statistic(triple(b, b_boot), triple(a, a_boot), triple(a - b, a_boot - b_boot)))
    return out[0], out[1]


def what_if(
    study: Study,
    scales: list[tuple[str, float]],
    x: np.ndarray | None = None,
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int | None = None,
    resamples: int = DEFAULT_RESAMPLES,
    conf_level: float = CONF_LEVEL,
    metrics: list[str] | None = None,
    chunk: int = DEFAULT_CHUNK,
    design_source: dict[str, Any] | None = None,
) -> WhatIfResult:
    """MEAN and STDV of every metric of the design ``x`` (n_var,; default nominal) under the
    study's scatter and under the scatter with ``scales`` applied (``(pattern, scale)`` pairs,
    :func:`scale_vector`), on one set of ``samples`` draws of the study's ``sampling``
    method (common random numbers) seeded by ``seed`` (default ``algorithm.seed``).

    Both sample sets are evaluated as one batch, each distinct system once, so a factor
    scaled by 1 leaves its samples' metrics bitwise unchanged. A sample that fails before
    or after (statics not converged, mass matrix not positive definite) is left out of both.
    """
    started = time.perf_counter()
    evaluator = RobustEvaluator(study, chunk=chunk)
    chosen = select_metrics(evaluator, metrics)
    factors = scatter_factors(study)
    if not factors:
        raise DesignError(["uncertainty: the study has no scatter (no parameters, no point masses)"])
    scale, touched = scale_vector(factors, scales)
    if not 2 <= samples <= MAX_SAMPLES:
        raise ValueError(f"samples: must be 2..{MAX_SAMPLES:,} (got {samples})")
    design = study.nominal_x.astype(float) if x is None else np.asarray(x, dtype=float)
    seed = study.spec.algorithm.seed if seed is None else int(seed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, WHAT_IF_STREAM]))
    scatter = evaluator.scatter
    u = uniform_points(rng, samples, scatter.dimension, scatter.method)
    before = SampleSet(*scatter._from_uniform(u), 0)
    after = scaled_samples(before, scale)

    # Every distinct system once: both sets as one batch.
    rows = np.concatenate([_rows(before), _rows(after)], axis=0)
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    both = SampleSet(
        np.concatenate([before.z, after.z]),
        np.concatenate([before.mass_pos, after.mass_pos]),
        np.concatenate([before.mass_z, after.mass_z]),
        0,
    )
    values = sample_metrics(evaluator, design, _take(both, first), chunk)[inverse.ravel()][:, chosen]
    y_before, y_after = values[:samples], values[samples:]

    boot = np.random.default_rng(np.random.SeedSequence([seed, WHAT_IF_STREAM, 1]))
    means, stds, used = [], [], []
    for k in range(len(chosen)):
        ok = np.isfinite(y_before[:, k]) & np.isfinite(y_after[:, k])
        m, s = _statistics(y_before[ok, k], y_after[ok, k], boot, resamples, conf_level)
        means.append(m)
        stds.append(s)
        used.append(int(ok.sum()))
    labels = metric_labels(evaluator)
    scaled = {f.name: float(c) for f, c in zip(factors, scale) if f.name in touched}
    return WhatIfResult(
        study=study.name,
        design={p: float(v) for p, v in zip(study.variable_paths, design)},
        design_source=design_source or {"source": "nominal" if x is None else "values"},
        scales=list(scales),
        scaled_parameters=scaled,
        metrics=[labels[i] for i in chosen],
        units=[METRIC_UNITS[evaluator.metrics[i].metric] for i in chosen],
        mean=means,
        std=stds,
        used=used,
        samples=samples,
        sampling=scatter.method,
        seed=seed,
        resamples=resamples,
        conf_level=conf_level,
        elapsed_s=time.perf_counter() - started,
        before=y_before,
        after=y_after,
    )
