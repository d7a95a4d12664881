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
``(N, W, n)`` products, vectorised over the N parameter vectors. Seven parameters are
fitted: ln m, ln f_r, ln ζ, the direction's polar and azimuth angles, and μ's two components
across ``e`` (the position along the line is not observable).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from models.channels import channels_from_response
from models.layout import batch_from_spec
from models.system import SystemSpec

from .deformation import measured_chassis_locations
from .residuals import Target
from .synth import assembled

N_PARAMETERS = 7
MASS_KG = (0.05, 1000.0)
DAMPING = (0.003, 0.5)
MOMENT_M = 10.0  # |μ| bound per component, m
START_MASSES_KG = (3.0, 30.0)
REFINE = 4  # best grid starts refined by least squares


class ChassisResonatorFoil:
    """Residuals of the model plus one resonator on the rigid chassis, for batches of the
    internal parameter vectors (N, 7) described in the module docstring."""

    def __init__(self, target: Target, spec: SystemSpec):
        self.target, self.spec = target, spec
        batch = batch_from_spec(spec)
        z, f, self.omega, tangent = assembled(batch, target.rpm)
        self.zinv = np.linalg.inv(z)  # (W, n, n)
        self.x0 = np.einsum("wij,wj->wi", self.zinv, f)
        w, n = f.shape
        self.n = n
        eye = np.eye(n, dtype=complex)
        self.channel_map = np.stack(
            [
                channels_from_response(batch, target.specs, target.rpm, np.broadcast_to(eye[j], (1, w, n)), tangent)[0]
                for j in range(n)
            ],
            axis=-1,
        )  # (C, W, n)
        self.cg = batch.cg_c[0]
        band = self.omega / (2 * np.pi)
        self.f_bounds = (0.3 * band.min(), 3.0 * band.max())
        self.lo = np.array(
            [np.log(MASS_KG[0]), np.log(self.f_bounds[0]), np.log(DAMPING[0]), 0.0, -np.pi, -MOMENT_M, -MOMENT_M]
        )
        self.hi = np.array(
            [np.log(MASS_KG[1]), np.log(self.f_bounds[1]), np.log(DAMPING[1]), np.pi, np.pi, MOMENT_M, MOMENT_M]
        )

    @staticmethod
    def frame(polar: np.ndarray, azimuth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit direction e (N, 3) and two unit vectors across it (N, 3) each."""
        st, ct, sp, cp = np.sin(polar), np.cos(polar), np.sin(azimuth), np.cos(azimuth)
        e = np.stack([st * cp, st * sp, ct], axis=-1)
        u1 = np.stack([ct * cp, ct * sp, -st], axis=-1)
        u2 = np.stack([-sp, cp, np.zeros_like(sp)], axis=-1)
        return e, u1, u2

    def model(self, theta: np.ndarray) -> np.ndarray:
        """Channel phasors (N, C, W) for internal parameter vectors (N, 7)."""
        theta = np.atleast_2d(theta)
        mass, wr, zeta = np.exp(theta[:, 0]), 2 * np.pi * np.exp(theta[:, 1]), np.exp(theta[:, 2])
        e, u1, u2 = self.frame(theta[:, 3], theta[:, 4])
        g = np.zeros((theta.shape[0], self.n))
        g[:, 6:9] = e
        g[:, 9:12] = theta[:, 5:6] * u1 + theta[:, 6:7] * u2
        k = (mass * wr**2)[:, None] + 1j * self.omega[None] * (2 * zeta * mass * wr)[:, None]  # (N, W)
        z_r = -(self.omega**2)[None] * mass[:, None] * k / (k - (self.omega**2)[None] * mass[:, None])
        h = np.einsum("wij,nj->nwi", self.zinv, g)
        gx = np.einsum("nj,wj->nw", g, self.x0)
        gh = np.einsum("nj,nwj->nw", g, h)
        x = self.x0[None] - h * (z_r * gx / (1.0 + z_r * gh))[..., None]
        return np.einsum("cwj,nwj->ncw", self.channel_map, x)

    def chi2(self, theta: np.ndarray) -> np.ndarray:
        r = self.target.residuals(self.model(theta))
        return np.einsum("nk,nk->n", r, r)

    def starts(self) -> np.ndarray:
        """Lines along each global axis through each measured chassis location, at band
        frequencies and two masses: (S, 7)."""
        rows = []
        band = self.omega / (2 * np.pi)
        freqs = np.geomspace(0.8 * band.min(), 1.5 * band.max(), 6)
        for position in measured_chassis_locations(self.spec).values():
            d = np.asarray(position, dtype=float) - self.cg
            for polar, azimuth in ((np.pi / 2, 0.0), (np.pi / 2, np.pi / 2), (0.0, 0.0)):
                e, u1, u2 = (v[0] for v in self.frame(np.array([polar]), np.array([azimuth])))
                mu = np.cross(d, e)
                for f in freqs:
                    for m in START_MASSES_KG:
                        rows.append([np.log(m), np.log(f), np.log(0.05), polar, azimuth, mu @ u1, mu @ u2])
        return np.clip(np.array(rows), self.lo, self.hi)

    def fit(self) -> tuple[dict, np.ndarray]:
        """The best resonator (``chi2``, ``n_parameters`` and the physical parameters) and its
        channel phasors (C, W)."""
        grid = self.starts()
        chi2 = self.chi2(grid)
        best: tuple[float, np.ndarray] | None = None
        for i in np.argsort(chi2)[:REFINE]:
            res = least_squares(
                lambda t: self.target.residuals(self.model(t))[0],
                grid[i],
                bounds=(self.lo, self.hi),
                method="trf",
                x_scale="jac",
                max_nfev=200,
            )
            value = float(res.cost * 2.0)
            if best is None or value < best[0]:
                best = (value, res.x)
        assert best is not None
        value, theta = best
        e, u1, u2 = (v[0] for v in self.frame(theta[3:4], theta[4:5]))
        mu = theta[5] * u1 + theta[6] * u2
        return {
            "chi2": value,
            "n_parameters": N_PARAMETERS,
            "mass_kg": float(np.exp(theta[0])),
            "frequency_hz": float(np.exp(theta[1])),
            "damping_ratio": float(np.exp(theta[2])),
            "direction": [float(v) for v in e],
            "position": [float(v) for v in self.cg + np.cross(e, mu)],  # the line's point nearest the CG
        }, self.model(theta)[0]


def fit_chassis_resonator(target: Target, spec: SystemSpec) -> tuple[dict, np.ndarray]:
    """Fit one resonator on the rigid chassis of ``spec`` (module docstring): its parameters
    and its channel phasors (C, W)."""
    return ChassisResonatorFoil(target, spec).fit()
