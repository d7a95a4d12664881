"""An order-2 force on the powertrain with a free amplitude law, fitted as a foil to named effects.

The library's force components grow as the shaking force does (Ω², in phase with it), at the
engine centre. A force of another law (constant amplitude, a delay, one from an accessory
off the engine centre) is outside the library, and the per-axis inertia correction can fit
its imprint within the noise, because both act on the powertrain. The workflow therefore
also fits such a force in place of the named effects and does not name them when it fits
about as well (docs/model-gap.md, "An order-2 force outside the library").

Notes
-----
With ``Z(ω)`` and ``x₀`` of the model (:mod:`.linearised`), a force of complex amplitude A
(N) along a line of the powertrain (unit direction e, moment μ = d × e about the powertrain
CG) gives the generalised force ``g = [e, μ, 0…]`` and

    x = x₀ + Z⁻¹g · A (f / f_ref)^p,   f_ref the band's geometric centre

Seven parameters are fitted: Re A, Im A, the exponent p and the line (two direction
coordinates, two of the moment, as for the resonator). The starts are lines through the
powertrain's mounts and its CG along 13 directions with p = 0, 1, 2, 3, each with the
amplitude of least squares on the complex channels.
"""

from __future__ import annotations

import numpy as np

from models.system import SystemSpec

from .linearised import CHUNK, MOMENT_M, TILT, Linearised, directions, line, refine
from .residuals import Target

N_PARAMETERS = 7
AMPLITUDE_N = 1e6  # |Re A|, |Im A| bound
EXPONENTS = (0.0, 1.0, 2.0, 3.0)
EXPONENT_BOUNDS = (-3.0, 6.0)


class PowertrainForceFoil:
    """The model plus one order-2 force on the powertrain (module docstring)."""

    def __init__(self, target: Target, spec: SystemSpec, lin: Linearised | None = None):
        self.target, self.spec = target, spec
        self.lin = lin or Linearised(target, spec)
        self.cg = self.lin.cg_powertrain
        self.f_ref = float(np.sqrt(self.lin.band[0] * self.lin.band[1]))
        self.lo = np.array([-AMPLITUDE_N, -AMPLITUDE_N, EXPONENT_BOUNDS[0], -TILT, -TILT, -MOMENT_M, -MOMENT_M])
        self.hi = -self.lo
        self.hi[2] = EXPONENT_BOUNDS[1]

    def unit_channels(self, exponent, e, mu) -> np.ndarray:
        """Channel phasors (N, C, W) of unit forces (A = 1): exponent (N,), e, μ (N, 3)."""
        lin = self.lin
        g = np.zeros((len(exponent), 6))
        g[:, :3], g[:, 3:] = e, mu
        law = (lin.omega / (2 * np.pi * self.f_ref))[None] ** np.asarray(exponent)[:, None]  # (N, W)
        dx = np.einsum("wij,nj->nwi", lin.zinv[:, :, :6], g) * law[..., None]
        return lin.channels(dx)

    def _model(self, frame: np.ndarray, theta: np.ndarray) -> np.ndarray:
        e, mu = line(frame, theta[:, 3], theta[:, 4], theta[:, 5], theta[:, 6])
        amplitude = theta[:, 0] + 1j * theta[:, 1]
        return self.lin.base + amplitude[:, None, None] * self.unit_channels(theta[:, 2], e, mu)

    def _grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start lines through the powertrain's mounts and CG along 13 directions, at each of
        EXPONENTS: directions (S, 3), moments (S, 3), exponents (S,)."""
        where = [np.asarray(m.position, dtype=float) for m in self.spec.mounts] + [self.cg]
        dirs, moments, exps = [], [], []
        for position in where:
            for e in directions():
                for p in EXPONENTS:
                    dirs.append(e)
                    moments.append(np.cross(position - self.cg, e))
                    exps.append(p)
        return np.array(dirs), np.array(moments), np.array(exps)

    def _best_amplitudes(self, unit: np.ndarray) -> np.ndarray:
        """The complex amplitude (N,) of least squares on the complex channels, a start."""
        t = self.target
        cx = ~t.mag
        base = self.lin.base[0]
        w = 1.0 / t.sigma[cx] ** 2
        u = unit[:, cx]
        num = np.einsum("ncw,cw->n", np.conj(u), (t.data[cx] - base[cx]) * w)
        den = np.einsum("ncw,cw->n", np.abs(u) ** 2, w)
        return num / np.where(den > 0, den, 1.0)

    def fit(self) -> tuple[dict, np.ndarray]:
        """The best force (``chi2``, ``n_parameters`` and the physical parameters) and its
        channel phasors (C, W)."""
        dirs, moments, exps = self._grid()
        thetas, chi2 = [], []
        for c in (slice(i, i + CHUNK) for i in range(0, len(dirs), CHUNK)):
            unit = self.unit_channels(exps[c], dirs[c], moments[c])
            a = np.clip(self._best_amplitudes(unit), -AMPLITUDE_N, AMPLITUDE_N)
            chi2.append(self.lin.chi2(self.lin.base + a[:, None, None] * unit))
            thetas.append(np.stack([a.real, a.imag, exps[c]], axis=1))
        start_scalars, values = np.concatenate(thetas), np.concatenate(chi2)
        value, theta, frame, e, mu = refine(
            self.target, self._model, dirs, moments, start_scalars, values, self.lo, self.hi
        )
        amplitude = complex(theta[0], theta[1])
        return {
            "kind": "order-2 force on the powertrain",
            "chi2": value,
            "n_parameters": N_PARAMETERS,
            "amplitude_n": abs(amplitude),
            "phase_deg": float(np.degrees(np.angle(amplitude))),
            "exponent": float(theta[2]),
            "reference_hz": self.f_ref,
            "direction": [float(v) for v in e],
            "position": [float(v) for v in self.cg + np.cross(e, mu)],  # the line's point nearest the CG
        }, self._model(frame, theta[None])[0]


def fit_powertrain_force(target: Target, spec: SystemSpec, lin: Linearised | None = None) -> tuple[dict, np.ndarray]:
    """Fit one order-2 force on the powertrain of ``spec`` (module docstring): its parameters
    and its channel phasors (C, W)."""
    return PowertrainForceFoil(target, spec, lin).fit()
