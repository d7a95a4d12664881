"""A resonator on the rigid chassis, fitted as a foil to named body modes.

A mass ``m`` on a spring and damper attached to the rigid chassis along a line (a tuned
absorber, a heavy part on a soft bracket) is not a library effect, and a body mode fitted to
its data can come out with a shape that deforms the chassis: eliminating the resonator's
coordinate gives the chassis a rank-one dynamic stiffness ``Z_r(ω) g gᵀ``, which equals a
body mode of rigid shape *plus* a rigid added mass along ``g``. A free-shape body mode has
no added mass, so it bends its shape to make up for it, and the deformation test
(:mod:`.deformation`) then sees a deformation that is not there. The workflow therefore also
fits this resonator in place of the named body modes and does not name them when it fits
about as well (docs/model-gap.md, "A resonator on the rigid chassis").

Notes
-----
With ``Z(ω)`` (n × n) and ``f`` the model's dynamic stiffness and force (body modes and the
named effects other than body modes included), the resonator's line of action through the
chassis (unit direction ``e``, moment ``μ = d × e`` about the chassis CG, ``d`` any point of
the line less the CG) gives ``g = [0₆, e, μ, 0…]`` on the chassis coordinates, and

    Z_r(ω) = −ω² m (k + iωc) / (k + iωc − ω² m),   k = m ω_r²,  c = 2 ζ m ω_r

    x = x₀ − Z⁻¹g · Z_r gᵀx₀ / (1 + Z_r gᵀZ⁻¹g),   x₀ = Z⁻¹ f      (Sherman–Morrison)

exactly (the resonator's own coordinate carries no force). The channels are linear in x, so
one channel map ``L`` (C, W, n) serves every trial: each evaluation costs a few
``(N, W, n)`` products, vectorised over the N trials. Seven parameters are fitted: ln m,
ln f_r, ln ζ, the direction (two coordinates ``a, b`` of ``e ∝ R·[1, a, b]``, R a frame
whose first axis is the start's direction, so no start sits at a pole of the angles) and
μ's two components across ``e`` (the position along the line is not observable).
"""

from __future__ import annotations

import numpy as np

from models.system import SystemSpec

from .deformation import measured_chassis_locations
from .linearised import CHUNK, MOMENT_M, TILT, Linearised, directions, line, refine
from .residuals import Target

N_PARAMETERS = 7
MASS_KG = (0.05, 1000.0)
DAMPING = (0.003, 0.5)
START_MASSES_KG = (3.0, 30.0)
START_FREQUENCIES = 10  # log-spaced from 0.7× the band's lowest to 1.6× its highest


class ChassisResonatorFoil:
    """The model plus one resonator on the rigid chassis (module docstring)."""

    def __init__(self, target: Target, spec: SystemSpec, lin: Linearised | None = None):
        self.target, self.spec = target, spec
        self.lin = lin or Linearised(target, spec)
        self.cg = self.lin.cg_chassis
        lo_f, hi_f = np.log(0.3 * self.lin.band[0]), np.log(3.0 * self.lin.band[1])
        self.lo = np.array([np.log(MASS_KG[0]), lo_f, np.log(DAMPING[0]), -TILT, -TILT, -MOMENT_M, -MOMENT_M])
        self.hi = np.array([np.log(MASS_KG[1]), hi_f, np.log(DAMPING[1]), TILT, TILT, MOMENT_M, MOMENT_M])

    def response(self, mass, f_hz, zeta, e, mu) -> np.ndarray:
        """Channel phasors (N, C, W) of N resonators: mass kg, f_hz, zeta (N,); e, μ (N, 3)."""
        lin = self.lin
        mass, wr, zeta = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (mass, 2 * np.pi * np.asarray(f_hz), zeta))
        g = np.zeros((mass.shape[0], lin.n))
        g[:, 6:9] = np.atleast_2d(e)
        g[:, 9:12] = np.atleast_2d(mu)
        w2 = (lin.omega**2)[None]
        k = (mass * wr**2)[:, None] + 1j * lin.omega[None] * (2 * zeta * mass * wr)[:, None]  # (N, W)
        z_r = -w2 * mass[:, None] * k / (k - w2 * mass[:, None])
        h = np.einsum("wij,nj->nwi", lin.zinv, g)
        gx = np.einsum("nj,wj->nw", g, lin.x0)
        gh = np.einsum("nj,nwj->nw", g, h)
        return lin.channels(lin.x0[None] - h * (z_r * gx / (1.0 + z_r * gh))[..., None])

    def _model(self, frame: np.ndarray, theta: np.ndarray) -> np.ndarray:
        e, mu = line(frame, theta[:, 3], theta[:, 4], theta[:, 5], theta[:, 6])
        return self.response(np.exp(theta[:, 0]), np.exp(theta[:, 1]), np.exp(theta[:, 2]), e, mu)

    def _grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start lines through every measured chassis location along 13 directions, at
        START_FREQUENCIES frequencies and two masses: directions (S, 3), moments (S, 3) and
        ln m, ln f, ln ζ (S, 3)."""
        freqs = np.geomspace(0.7 * self.lin.band[0], 1.6 * self.lin.band[1], START_FREQUENCIES)
        dirs, moments, scalars = [], [], []
        for position in measured_chassis_locations(self.spec).values():
            d = np.asarray(position, dtype=float) - self.cg
            for e in directions():
                for f in freqs:
                    for m in START_MASSES_KG:
                        dirs.append(e)
                        moments.append(np.cross(d, e))
                        scalars.append([np.log(m), np.log(f), np.log(0.05)])
        return np.array(dirs), np.array(moments), np.array(scalars)

    def fit(self) -> tuple[dict, np.ndarray]:
        """The best resonator (``chi2``, ``n_parameters`` and the physical parameters) and its
        channel phasors (C, W)."""
        dirs, moments, scalars = self._grid()
        mass, f_hz, zeta = np.exp(scalars).T
        chi2 = np.concatenate(
            [
                self.lin.chi2(self.response(mass[c], f_hz[c], zeta[c], dirs[c], moments[c]))
                for c in (slice(i, i + CHUNK) for i in range(0, len(dirs), CHUNK))
            ]
        )
        value, theta, frame, e, mu = refine(self.target, self._model, dirs, moments, scalars, chi2, self.lo, self.hi)
        return {
            "kind": "resonator on the rigid chassis",
            "chi2": value,
            "n_parameters": N_PARAMETERS,
            "mass_kg": float(np.exp(theta[0])),
            "frequency_hz": float(np.exp(theta[1])),
            "damping_ratio": float(np.exp(theta[2])),
            "direction": [float(v) for v in e],
            "position": [float(v) for v in self.cg + np.cross(e, mu)],  # the line's point nearest the CG
        }, self._model(frame, theta[None])[0]


def fit_chassis_resonator(target: Target, spec: SystemSpec, lin: Linearised | None = None) -> tuple[dict, np.ndarray]:
    """Fit one resonator on the rigid chassis of ``spec`` (module docstring): its parameters
    and its channel phasors (C, W)."""
    return ChassisResonatorFoil(target, spec, lin).fit()
