"""Manufacturing scatter: standardized sample sets and their mapping onto designs.

A *sample set* is drawn once per generation from the study's seeded stream and shared by
every design of that generation (common random numbers), so two copies of one design get
identical statistics and differences between designs are not sampling noise.

Notes
-----
Uniform points ``U ∈ [0,1)^(S×D)`` come from ``scipy.stats.qmc`` (``lhs``, ``sobol``) or a
plain generator (``mc``). Normal dimensions use ``z = Φ⁻¹(U)``: a parameter becomes
``x + std·z`` (absolute) or ``x·(1 + relative_std·z)``. Each point mass uses four more
dimensions: its position uniform in a cube of side ``a`` about the nominal CG, and its mass
``δm = relative_mass_std · m · z``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import norm, qmc

from models.batch import SystemBatch
from models.rigid import add_point_mass, is_positive_definite

from .study import Study

_TINY = 1e-12  # keeps Φ⁻¹ finite at the edges of the unit cube
MAX_REDRAW_ROUNDS = 1000


@dataclass(frozen=True)
class SampleSet:
    """z : (S, n_unc) standard normals; mass_pos : (S, n_pm, 3) offsets, m;
    mass_z : (S, n_pm) standard normals of the point masses; redraws : samples redrawn."""

    z: np.ndarray
    mass_pos: np.ndarray
    mass_z: np.ndarray
    redraws: int

    @property
    def size(self) -> int:
        return self.z.shape[0]


def uniform_points(rng: np.random.Generator, n: int, dim: int, method: str) -> np.ndarray:
    """(n, dim) points in [0, 1) by ``mc``, ``lhs`` or scrambled ``sobol``."""
    if dim == 0:
        return np.zeros((n, 0))
    if method == "mc":
        return rng.random((n, dim))
    engine = qmc.LatinHypercube(d=dim, rng=rng) if method == "lhs" else qmc.Sobol(d=dim, scramble=True, rng=rng)
    with warnings.catch_warnings():  # Sobol balance warning for n not a power of 2
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(n)


def generation_rng(seed: int, generation: int, stream: int = 0) -> np.random.Generator:
    """The study's seeded stream for one generation (stream 1 = final re-evaluation)."""
    return np.random.default_rng(np.random.SeedSequence([seed, stream, generation]))


class Scatter:
    """Draws sample sets for a study and applies them to designs."""

    def __init__(self, study: Study):
        self.study = study
        self.point_masses = study.spec.uncertainty.point_masses
        self.method = study.spec.uncertainty.sampling
        self.n_unc = len(study.uncertain_columns)
        # Only designs that change a body's mass or inertia need their own mass check.
        self.designs_change_mass = any(
            p.split(".")[0] in ("powertrain", "chassis") and p.split(".")[1].startswith(("mass", "inertia"))
            for p in study.variable_paths
        )

    @property
    def dimension(self) -> int:
        return self.n_unc + 4 * len(self.point_masses)

    def _from_uniform(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = np.clip(u, _TINY, 1 - _TINY)
        z = norm.ppf(u[:, : self.n_unc])
        pm = u[:, self.n_unc :].reshape(u.shape[0], len(self.point_masses), 4)
        sides = np.array([p.cube_side for p in self.point_masses]).reshape(1, -1, 1)
        return z, (pm[..., :3] - 0.5) * sides, norm.ppf(pm[..., 3])

    def draw(self, rng: np.random.Generator, n: int, designs: np.ndarray) -> SampleSet:
        """A sample set of size n; samples whose mass matrix is not positive definite for any
        of ``designs`` (P, n_var) are redrawn from the same stream and counted."""
        z, pos, mz = self._from_uniform(uniform_points(rng, n, self.dimension, self.method))
        if not self.designs_change_mass:
            designs = self.study.nominal_x[None, :]
        redraws = 0
        for _ in range(MAX_REDRAW_ROUNDS):
            bad = ~self.mass_ok(SampleSet(z, pos, mz, 0), designs)
            if not bad.any():
                return SampleSet(z, pos, mz, redraws)
            redraws += int(bad.sum())
            # Fresh plain-MC rows: stratification of the few redrawn rows cannot be kept.
            z2, pos2, mz2 = self._from_uniform(rng.random((int(bad.sum()), self.dimension)))
            z[bad], pos[bad], mz[bad] = z2, pos2, mz2
        raise ValueError(
            "uncertainty.point_masses: could not draw positive-definite mass matrices "
            f"after {MAX_REDRAW_ROUNDS} rounds; the point-mass scatter is too large"
        )

    # -- applying a sample set ------------------------------------------------------------
    def parameters(self, designs: np.ndarray, samples: SampleSet) -> np.ndarray:
        """Parameter matrix of every design × sample: designs (P, n_var) -> (P·S, n_par),
        design-major (row p·S + s is design p under sample s)."""
        st = self.study
        n_design, n_sample = designs.shape[0], samples.size
        base = np.repeat(st.layout.nominal[None, :], n_design, axis=0)
        base[:, st.variable_columns] = designs
        values = np.repeat(base, n_sample, axis=0)
        if self.n_unc:
            z = np.tile(samples.z, (n_design, 1))
            cols = st.uncertain_columns
            values[:, cols] = values[:, cols] * (1.0 + st.uncertain_relative * z) + st.uncertain_std * z
        return values

    def apply_point_masses(self, batch: SystemBatch, values: np.ndarray, samples: SampleSet) -> SystemBatch:
        """Add the sample set's point masses to a batch laid out as in :meth:`parameters`."""
        if not self.point_masses:
            return batch
        repeats = batch.size // samples.size
        mp, mc = batch.mp, batch.mc
        layout = self.study.layout
        for k, pm in enumerate(self.point_masses):
            body_mass = values[:, layout.index(f"{pm.body}.mass")]
            dm = pm.relative_mass_std * body_mass * np.tile(samples.mass_z[:, k], repeats)
            r = np.tile(samples.mass_pos[:, k], (repeats, 1))
            if pm.body == "powertrain":
                mp = add_point_mass(mp, dm, r)
            else:
                mc = add_point_mass(mc, dm, r)
        return replace(batch, mp=mp, mc=mc)

    def mass_ok(self, samples: SampleSet, designs: np.ndarray) -> np.ndarray:
        """(S,) True where every design's perturbed mass matrices are positive definite."""
        if not self.point_masses:
            return np.ones(samples.size, dtype=bool)
        values = self.parameters(designs, samples)
        batch = self.apply_point_masses(self.study.layout.assemble(values), values, samples)
        ok = is_positive_definite(batch.mp) & is_positive_definite(batch.mc)
        return ok.reshape(designs.shape[0], samples.size).all(axis=0)
