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
TILT = 20.0  # |a|, |b| bound: the direction within 87° of the start's
START_MASSES_KG = (3.0, 30.0)
START_FREQUENCIES = 10  # log-spaced from 0.7× the band's lowest to 1.6× its highest
REFINE = 6  # best grid starts refined by least squares
CHUNK = 512  # trials per batched evaluation


def _directions() -> np.ndarray:
    """Lines along the axes, the face diagonals and the body diagonals: (13, 3), unit."""
    axes = list(np.eye(3))
    faces = [np.array(v, dtype=float) for v in ((1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1))]
    bodies = [np.array(v, dtype=float) for v in ((1, 1, 1), (1, 1, -1), (1, -1, 1), (-1, 1, 1))]
    return np.array([v / np.linalg.norm(v) for v in axes + faces + bodies])


def _frame_of(d: np.ndarray) -> np.ndarray:
    """An orthonormal frame (3, 3) whose first column is the unit vector d."""
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    a1 = np.cross(d, helper)
    a1 /= np.linalg.norm(a1)
    return np.stack([d, a1, np.cross(d, a1)], axis=1)


def line(frame: np.ndarray, a: np.ndarray, b: np.ndarray, p1: np.ndarray, p2: np.ndarray):
    """Unit direction e and moment μ ⊥ e (N, 3) each, from a frame (3, 3) and (N,) coordinates."""
    v = np.stack([np.ones_like(a), a, b], axis=-1) @ frame.T
    e = v / np.linalg.norm(v, axis=-1, keepdims=True)
    u1 = frame[:, 1][None] - (e @ frame[:, 1])[:, None] * e
    u1 /= np.linalg.norm(u1, axis=-1, keepdims=True)
    u2 = np.cross(e, u1)
    return e, p1[:, None] * u1 + p2[:, None] * u2


class ChassisResonatorFoil:
    """Residuals of the model plus one resonator on the rigid chassis (module docstring)."""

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
        self.band = (float(band.min()), float(band.max()))
        lo_f, hi_f = np.log(0.3 * self.band[0]), np.log(3.0 * self.band[1])
        self.lo = np.array([np.log(MASS_KG[0]), lo_f, np.log(DAMPING[0]), -TILT, -TILT, -MOMENT_M, -MOMENT_M])
        self.hi = np.array([np.log(MASS_KG[1]), hi_f, np.log(DAMPING[1]), TILT, TILT, MOMENT_M, MOMENT_M])

    def response(self, mass, f_hz, zeta, e, mu) -> np.ndarray:
        """Channel phasors (N, C, W) of N resonators: mass kg, f_hz, zeta (N,); e, μ (N, 3)."""
        mass, wr, zeta = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (mass, 2 * np.pi * np.asarray(f_hz), zeta))
        g = np.zeros((mass.shape[0], self.n))
        g[:, 6:9] = np.atleast_2d(e)
        g[:, 9:12] = np.atleast_2d(mu)
        k = (mass * wr**2)[:, None] + 1j * self.omega[None] * (2 * zeta * mass * wr)[:, None]  # (N, W)
        z_r = -(self.omega**2)[None] * mass[:, None] * k / (k - (self.omega**2)[None] * mass[:, None])
        h = np.einsum("wij,nj->nwi", self.zinv, g)
        gx = np.einsum("nj,wj->nw", g, self.x0)
        gh = np.einsum("nj,nwj->nw", g, h)
        x = self.x0[None] - h * (z_r * gx / (1.0 + z_r * gh))[..., None]
        return np.einsum("cwj,nwj->ncw", self.channel_map, x)

    def _model(self, frame: np.ndarray, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(theta)
        e, mu = line(frame, theta[:, 3], theta[:, 4], theta[:, 5], theta[:, 6])
        return self.response(np.exp(theta[:, 0]), np.exp(theta[:, 1]), np.exp(theta[:, 2]), e, mu)

    def _grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start lines through every measured chassis location along 13 directions, at
        START_FREQUENCIES frequencies and two masses: directions (S, 3), moments (S, 3) and
        ln m, ln f, ln ζ (S, 3)."""
        freqs = np.geomspace(0.7 * self.band[0], 1.6 * self.band[1], START_FREQUENCIES)
        dirs, moments, scalars = [], [], []
        for position in measured_chassis_locations(self.spec).values():
            d = np.asarray(position, dtype=float) - self.cg
            for e in _directions():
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
                _chi2(self.target, self.response(mass[c], f_hz[c], zeta[c], dirs[c], moments[c]))
                for c in (slice(i, i + CHUNK) for i in range(0, len(dirs), CHUNK))
            ]
        )
        best: tuple[float, np.ndarray, np.ndarray] | None = None
        for i in np.argsort(chi2)[:REFINE]:
            frame = _frame_of(dirs[i])
            mu = moments[i]
            start = np.clip(
                np.concatenate([scalars[i], [0.0, 0.0, mu @ frame[:, 1], mu @ frame[:, 2]]]), self.lo, self.hi
            )
            res = least_squares(
                lambda t, fr=frame: self.target.residuals(self._model(fr, t))[0],
                start,
                jac=lambda t, fr=frame: self._jacobian(fr, t),
                bounds=(self.lo, self.hi),
                method="trf",
                x_scale="jac",
                max_nfev=200,
            )
            value = float(res.cost * 2.0)
            if best is None or value < best[0]:
                best = (value, res.x, frame)
        assert best is not None
        value, theta, frame = best
        e, mu = (v[0] for v in line(frame, theta[3:4], theta[4:5], theta[5:6], theta[6:7]))
        return {
            "chi2": value,
            "n_parameters": N_PARAMETERS,
            "mass_kg": float(np.exp(theta[0])),
            "frequency_hz": float(np.exp(theta[1])),
            "damping_ratio": float(np.exp(theta[2])),
            "direction": [float(v) for v in e],
            "position": [float(v) for v in self.cg + np.cross(e, mu)],  # the line's point nearest the CG
        }, self._model(frame, theta)[0]

    def _jacobian(self, frame: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Forward differences of the residuals, all 8 vectors in one batched evaluation: (n, 7)."""
        h = 1e-6 * np.maximum(1.0, np.abs(theta))
        h = np.where(theta + h > self.hi, -h, h)
        rows = np.repeat(theta[None], N_PARAMETERS + 1, axis=0)
        rows[1 + np.arange(N_PARAMETERS), np.arange(N_PARAMETERS)] += h
        r = self.target.residuals(self._model(frame, rows))
        return ((r[1:] - r[:1]) / h[:, None]).T


def _chi2(target: Target, model: np.ndarray) -> np.ndarray:
    r = target.residuals(model)
    return np.einsum("nk,nk->n", r, r)


def fit_chassis_resonator(target: Target, spec: SystemSpec) -> tuple[dict, np.ndarray]:
    """Fit one resonator on the rigid chassis of ``spec`` (module docstring): its parameters
    and its channel phasors (C, W)."""
    return ChassisResonatorFoil(target, spec).fit()
