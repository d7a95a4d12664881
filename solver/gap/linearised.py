"""The model's response linearised for one added term, and lines of action for foils.

The foils of the model-gap workflow (:mod:`.resonator`, :mod:`.force`) add one term to the
model's equations ``Z(ω) x = f``. Either adds a rank-one stiffness or a force along one line
of action g, so the response follows from ``Z⁻¹`` and the unperturbed ``x₀ = Z⁻¹ f``, and the
channels are linear in x. Both are built once per measurement.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from models.channels import channels_from_response
from models.layout import batch_from_spec
from models.response import idle_impedance
from models.system import SystemSpec

from .residuals import Target

MOMENT_M = 10.0  # |μ| bound per component, m
TILT = 20.0  # |a|, |b| bound: the direction within 87° of the start's
REFINE = 6  # best grid starts refined by least squares
CHUNK = 512  # trials per batched evaluation


class Linearised:
    """``Z⁻¹`` (W, n, n), ``x₀`` (W, n), the channel map L (C, W, n) with ``model = L·x``,
    the angular frequencies (W,), the band (Hz) and both bodies' CGs of ``spec``."""

    def __init__(self, target: Target, spec: SystemSpec):
        self.target, self.spec = target, spec
        batch = batch_from_spec(spec)
        z, f, self.omega, tangent = idle_impedance(batch, target.rpm)
        self.zinv = np.linalg.inv(z)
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
        )
        self.cg_chassis, self.cg_powertrain = batch.cg_c[0], batch.cg_p[0]
        band = self.omega / (2 * np.pi)
        self.band = (float(band.min()), float(band.max()))
        self.base = self.channels(self.x0[None])  # the model's own channels (1, C, W)

    def channels(self, x: np.ndarray) -> np.ndarray:
        """Channel phasors (N, C, W) of displacement phasors (N, W, n)."""
        return np.einsum("cwj,nwj->ncw", self.channel_map, x)

    def chi2(self, model: np.ndarray) -> np.ndarray:
        r = self.target.residuals(model)
        return np.einsum("nk,nk->n", r, r)


def directions() -> np.ndarray:
    """Lines along the axes, the face diagonals and the body diagonals: (13, 3), unit."""
    axes = list(np.eye(3))
    faces = [np.array(v, dtype=float) for v in ((1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1))]
    bodies = [np.array(v, dtype=float) for v in ((1, 1, 1), (1, 1, -1), (1, -1, 1), (-1, 1, 1))]
    return np.array([v / np.linalg.norm(v) for v in axes + faces + bodies])


def frame_of(d: np.ndarray) -> np.ndarray:
    """An orthonormal frame (3, 3) whose first column is the unit vector d."""
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    a1 = np.cross(d, helper)
    a1 /= np.linalg.norm(a1)
    return np.stack([d, a1, np.cross(d, a1)], axis=1)


def line(frame: np.ndarray, a: np.ndarray, b: np.ndarray, p1: np.ndarray, p2: np.ndarray):
    """Unit direction e and moment μ ⊥ e (N, 3) each, from a frame (3, 3) and (N,)
    coordinates: ``e ∝ frame·[1, a, b]``, μ = p1·u1 + p2·u2 across e."""
    v = np.stack([np.ones_like(a), a, b], axis=-1) @ frame.T
    e = v / np.linalg.norm(v, axis=-1, keepdims=True)
    u1 = frame[:, 1][None] - (e @ frame[:, 1])[:, None] * e
    u1 /= np.linalg.norm(u1, axis=-1, keepdims=True)
    u2 = np.cross(e, u1)
    return e, p1[:, None] * u1 + p2[:, None] * u2


def refine(target: Target, model, dirs, moments, scalars, chi2, lo, hi):
    """Least squares from the REFINE grid starts of lowest ``chi2`` (S,): lines along
    ``dirs`` with ``moments`` (S, 3) and each start's leading parameters ``scalars`` (S, k),
    the line's four coordinates after them (θ = [scalars, a, b, p1, p2]). ``model(frame,
    thetas (N, p))`` gives channel phasors (N, C, W). Returns the best χ², θ, its frame and
    its line's direction e and moment μ (3,) each."""
    starts = []
    for i in np.argsort(chi2)[:REFINE]:
        frame, mu = frame_of(dirs[i]), moments[i]
        starts.append((frame, np.concatenate([scalars[i], [0.0, 0.0, mu @ frame[:, 1], mu @ frame[:, 2]]])))
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for frame, start in starts:

        def jacobian(theta, fr=frame):  # forward differences, the p + 1 vectors in one batch
            h = 1e-6 * np.maximum(1.0, np.abs(theta))
            h = np.where(theta + h > hi, -h, h)
            p = len(theta)
            rows = np.repeat(theta[None], p + 1, axis=0)
            rows[1 + np.arange(p), np.arange(p)] += h
            r = target.residuals(model(fr, rows))
            return ((r[1:] - r[:1]) / h[:, None]).T

        res = least_squares(
            lambda t, fr=frame: target.residuals(model(fr, t[None]))[0],
            np.clip(start, lo, hi),
            jac=jacobian,
            bounds=(lo, hi),
            method="trf",
            x_scale="jac",
            max_nfev=200,
        )
        if best is None or 2.0 * res.cost < best[0]:
            best = (float(2.0 * res.cost), res.x, frame)
    assert best is not None
    value, theta, frame = best
    e, mu = (v[0] for v in line(frame, theta[-4:-3], theta[-3:-2], theta[-2:-1], theta[-1:]))
    return value, theta, frame, e, mu
