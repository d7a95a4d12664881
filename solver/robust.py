"""Robust evaluation: every design under a common sample set, reduced to MEAN and STDV.

This is the vectorised core of the optimisation: designs (P, n_var) become P·S systems in
batched physics calls of at most ``chunk`` systems, then metric arrays (P, S, n_metric), then
the objective matrix F and constraint matrix G.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import partial
from typing import Sequence

import numpy as np

from models.evaluate import Evaluation, EvaluationSettings, StaticEvaluation, evaluate, evaluate_statics

from . import stopping
from .parallel import in_process_mapper
from .study import Metric, Study
from .uncertainty import SampleSet, Scatter

DEFAULT_CHUNK = 4096  # systems per physics call: ~20 MB of phasors per 62 frequencies
FAILED_OBJECTIVE = 1e30  # F of a design with no valid sample; finite so sorting stays defined
#: The results of the forced response (chassis_ke_rms, point_accel_db among them): what
#: :class:`Evaluation` holds beyond :func:`models.evaluate.evaluate_statics`.
RESPONSE_METRICS = frozenset(f.name for f in fields(Evaluation)) - frozenset(f.name for f in fields(StaticEvaluation))


def metric_values(study: Study, ev: StaticEvaluation, metric: Metric) -> np.ndarray:
    """Metric per system: (N,) from an evaluation."""
    if metric.metric == "point_accel_db":
        assert isinstance(ev, Evaluation), "a response metric needs the full evaluation"
        assert metric.point is not None and metric.direction is not None  # Metric requires them
        p = [pt.name for pt in study.system.points].index(metric.point)
        return ev.point_accel_db[:, p, "xyz".index(metric.direction)]
    if metric.metric == "bounce_hz":
        return ev.modes.bounce_hz
    return getattr(ev, metric.metric)


@dataclass(frozen=True)
class RobustResult:
    """values : (P, S, n_metric) per-sample metrics (NaN where a sample failed);
    F : (P, n_obj); G : (P, n_con + 1), the last column is the failed-sample share;
    stats : (P, n_metric, 2) mean and std per metric."""

    values: np.ndarray
    F: np.ndarray
    G: np.ndarray
    stats: np.ndarray
    redraws: int


#: The statistics' index in RobustEvaluator's stats (…, 2) and constraint_terms.
STAT_INDEX = {"mean": 0, "std": 1}


def constraint_g(value: np.ndarray, sign: float, bound: float) -> np.ndarray:
    """A constraint term's g = sign·(value − bound)/|bound| (≤ 0 feasible; a bound of 0 is
    taken as 1e-12)."""
    return sign * (value - bound) / max(abs(bound), 1e-12)


class RobustEvaluator:
    """Evaluates designs of one study under sample sets (see :mod:`solver.uncertainty`)."""

    def __init__(self, study: Study, chunk: int = DEFAULT_CHUNK, map_chunks=None):
        self.study = study
        self.scatter = Scatter(study)
        self.chunk = chunk
        self.map_chunks = map_chunks  # optional parallel map over design chunks (solver/parallel.py)
        s = study.spec.settings
        self.settings = EvaluationSettings(tra_frequency_hz=s.tra_frequency_hz, sweep_rpm=s.sweep_rpm)
        # One list of distinct metrics; objectives and constraints point into it.
        metrics: list[Metric] = []
        for m in list(study.spec.objectives) + list(study.spec.constraints):
            if m.label not in [x.label for x in metrics]:
                metrics.append(Metric(metric=m.metric, point=m.point, direction=m.direction))
        self.metrics = metrics
        labels = [m.label for m in metrics]
        self.objective_index = [(labels.index(o.label), STAT_INDEX[s]) for o in study.spec.objectives for s in o.stats]
        self.constraint_terms = []  # (metric, stat, sign, bound): g = sign·(value − bound)/scale
        for c in study.spec.constraints:
            if c.min is not None:
                self.constraint_terms.append((labels.index(c.label), STAT_INDEX[c.stat], -1.0, c.min))
            if c.max is not None:
                self.constraint_terms.append((labels.index(c.label), STAT_INDEX[c.stat], 1.0, c.max))

    def __getstate__(self):
        state = self.__dict__.copy()
        state["map_chunks"] = None  # belongs to the process that drives the run (e.g. a Dask client)
        return state

    # -- physics -----------------------------------------------------------------------
    def sample_metrics(
        self, designs: np.ndarray, samples: SampleSet, columns: Sequence[int] | None = None
    ) -> np.ndarray:
        """Metrics of designs (P, n_var) under one sample set: (P, S, n_metric), or only
        the metrics ``columns`` of ``self.metrics`` (P, S, len(columns)).

        The designs go in chunks of whole designs, cut and run by the chunk mapper
        (:mod:`solver.parallel`): ``map_chunks``, or the threads of this process
        (:func:`solver.parallel.in_process_mapper`). On those threads or in the calling
        thread a chunk holds at most ``min(chunk, QUEUED_CHUNK)`` systems, and the chunks
        come from one queue; on processes or Dask, at most ``chunk`` systems, in waves of
        one chunk per worker. :func:`solver.stopping.check` runs between chunks or waves. A
        chunk carries only its design rows and the sample set; the systems are built where
        the chunk runs. A design's metrics do not depend on the chunk it is in.
        """
        mapper = self.map_chunks if self.map_chunks is not None else in_process_mapper()
        metrics_of = self.design_metrics if columns is None else partial(self.design_metrics, columns=tuple(columns))
        if designs.shape[0] == 0:
            return np.zeros((0, samples.size, len(self.metrics) if columns is None else len(columns)))
        chunks = mapper.split(designs, samples.size, self.chunk)
        return np.concatenate(mapper.map_checked(metrics_of, chunks, samples, stopping.check), axis=0)

    def design_metrics(
        self, designs: np.ndarray, samples: SampleSet, columns: Sequence[int] | None = None
    ) -> np.ndarray:
        """Metrics of designs (p, n_var) under samples: (p, S, n_metric), or only the
        metrics ``columns`` of ``self.metrics``; NaN where a sample's statics did not
        converge or a metric is not finite. Without a response metric among them, the
        forced response is not solved (:data:`RESPONSE_METRICS`)."""
        chosen = self.metrics if columns is None else [self.metrics[c] for c in columns]
        values = self.scatter.parameters(designs, samples)
        batch = self.scatter.apply_point_masses(self.study.layout.assemble(values), values, samples)
        needs_response = any(m.metric in RESPONSE_METRICS for m in chosen)
        ev = evaluate(batch, self.settings) if needs_response else evaluate_statics(batch, self.settings)
        out = np.stack([metric_values(self.study, ev, m) for m in chosen], axis=1)
        out[~ev.statics_converged] = np.nan
        out[~np.isfinite(out)] = np.nan
        return out.reshape(designs.shape[0], samples.size, -1)

    # -- statistics ------------------------------------------------------------------------
    def evaluate(self, designs: np.ndarray, samples: SampleSet) -> RobustResult:
        """Robust statistics of designs (P, n_var) under one sample set. Identical designs
        are evaluated once and share their result."""
        unique, inverse = np.unique(designs, axis=0, return_inverse=True)
        metrics = self.sample_metrics(unique, samples)[inverse.ravel()]
        valid = np.isfinite(metrics)
        count = valid.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.nansum(metrics, axis=1) / count
            dev = np.where(valid, metrics - mean[:, None, :], 0.0)
            # ddof = 1 needs two valid samples: with none, 0/(0 - 1) would be -0, the best STDV
            std = np.where(count > 1, np.sqrt(np.sum(dev**2, axis=1) / np.maximum(count - 1, 1)), np.nan)
        stats = np.stack([mean, std], axis=-1)
        F = np.stack([stats[:, m, k] for m, k in self.objective_index], axis=1)
        failed = 1.0 - valid.all(axis=2).mean(axis=1)  # share of samples with any failed metric
        g_terms = [constraint_g(stats[:, m, k], sign, bound) for m, k, sign, bound in self.constraint_terms]
        G = np.stack(g_terms + [failed], axis=1)
        F = np.where(np.isfinite(F), F, FAILED_OBJECTIVE)
        G = np.where(np.isfinite(G), G, FAILED_OBJECTIVE)
        return RobustResult(metrics, F, G, stats, samples.redraws)
