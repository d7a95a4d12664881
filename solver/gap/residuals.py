"""Simulated channels of a measurement and normalised residuals.

Noise model
-----------
Complex channels: each of Re and Im of the measured phasor carries independent Gaussian
noise of standard deviation ``noise_std``, so the residuals ``Re(y − m)/σ`` and
``Im(y − m)/σ`` are standard normal when the model is right (2 degrees of freedom per rpm).

Magnitude-only channels: |y| of such a phasor is Rice distributed. For a signal-to-noise
ratio ``|m|/σ`` above about 3 it is close to normal with mean ``sqrt(|m|² + σ²)`` (the Rice
mean to first order in σ²/|m|²) and standard deviation σ; the residual is
``(|y| − sqrt(|m|² + σ²))/σ`` (1 degree of freedom per rpm). Below that SNR the residual is
biased low in spread (down to 0.66 σ at zero signal), which errs on the side of "no gap".
"""

from __future__ import annotations

from contextlib import contextmanager

import numba
import numpy as np

from models.channels import simulate_channels

from .measurement import Measurement


@contextmanager
def single_thread():
    """Run the compiled kernels on one thread (batches here are small; oversubscribing the
    cores with numba's parallel loops costs 10× on a loaded machine)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


class Target:
    """The measured data as arrays, and the residual map of a batch of model predictions."""

    def __init__(self, measurement: Measurement):
        self.measurement = measurement
        self.rpm = measurement.rpm
        self.specs = [c.spec for c in measurement.channels]
        self.data = np.stack([c.data for c in measurement.channels])  # (C, W)
        self.sigma = np.stack([c.noise for c in measurement.channels])  # (C, W)
        self.mag = np.array([c.magnitude_only for c in measurement.channels])
        self.names = [c.name for c in measurement.channels]
        self.dof_cw = np.where(self.mag[:, None], 1, 2) * np.ones_like(self.sigma, dtype=int)
        self.n = int(self.dof_cw.sum())
        # an unknown phase reference is one more fitted parameter, common to every model
        self.phase_fitted = bool(measurement.phase_unknown and (~self.mag).any())
        self.nuisance = int(self.phase_fitted)

    def referred(self, model: np.ndarray) -> np.ndarray:
        """The model (N, C, W) turned by the common phase that fits the data best when the
        phase reference is unknown: ``ψ = arg Σ conj(m)·y/σ²`` over the complex channels,
        which minimises ``Σ |y − e^{iψ} m|²/σ²`` (magnitude channels do not see it)."""
        if not self.phase_fitted:
            return model
        cx = ~self.mag
        w = self.data[cx][None] / self.sigma[cx][None] ** 2
        c = np.einsum("ncw,ncw->n", np.conj(model[:, cx]), w)
        turn = np.where(np.abs(c) > 0, c / np.where(np.abs(c) > 0, np.abs(c), 1.0), 1.0)
        return model * turn[:, None, None]

    def simulate(self, batch) -> np.ndarray:
        """Model phasors (N, C, W) of a SystemBatch."""
        return simulate_channels(batch, self.specs, self.rpm)

    def residual_parts(self, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, C, W) real and imaginary normalised residuals; for magnitude channels the
        first holds the magnitude residual and the second is 0."""
        model = self.referred(model)
        z = (self.data[None] - model) / self.sigma[None]
        re, im = z.real.copy(), z.imag.copy()
        if self.mag.any():
            m = model[:, self.mag]
            s = self.sigma[self.mag][None]
            re[:, self.mag] = (np.abs(self.data[self.mag])[None] - np.sqrt(np.abs(m) ** 2 + s**2)) / s
            im[:, self.mag] = 0.0
        return re, im

    def residuals(self, model: np.ndarray) -> np.ndarray:
        """Stacked normalised residual vectors (N, n)."""
        re, im = self.residual_parts(model)
        cx = ~self.mag
        parts = [re.reshape(re.shape[0], -1)]
        if cx.any():
            parts.append(im[:, cx].reshape(im.shape[0], -1))
        return np.concatenate(parts, axis=1)

    def chi2_map(self, model: np.ndarray) -> np.ndarray:
        """Per channel and rpm χ² contributions (N, C, W)."""
        re, im = self.residual_parts(model)
        return re**2 + im**2

    def magnitude_model(self, model: np.ndarray) -> np.ndarray:
        """What a measured magnitude is compared with (see the noise model): (N, C, W)."""
        out = np.abs(model)
        if self.mag.any():
            out[:, self.mag] = np.sqrt(out[:, self.mag] ** 2 + self.sigma[self.mag][None] ** 2)
        return out


def reduced_chi2_bounds(nu: int) -> tuple[float, float]:
    """The band ``1 ± 3·sqrt(2/ν)`` of reduced χ² consistent with the noise."""
    half = 3.0 * np.sqrt(2.0 / max(nu, 1))
    return 1.0 - half, 1.0 + half


def runs_z(re: np.ndarray, im: np.ndarray, mag: np.ndarray) -> tuple[float, np.ndarray]:
    """Wald–Wolfowitz runs test on the residual signs along rpm, per channel and part.

    re, im: (C, W). Returns the combined z (Stouffer over all sequences; strongly negative =
    too few sign changes = structured residuals) and the per-channel z (C,).
    """
    zs = []
    per_channel = np.zeros(re.shape[0])
    for c in range(re.shape[0]):
        seqs = [re[c]] if mag[c] else [re[c], im[c]]
        zc = [_runs_one(s) for s in seqs]
        zs.extend(zc)
        per_channel[c] = float(np.sum(zc) / np.sqrt(len(zc)))
    total = float(np.sum(zs) / np.sqrt(len(zs))) if zs else 0.0
    return total, per_channel


def _runs_one(x: np.ndarray) -> float:
    s = x > 0
    n1, n2 = int(s.sum()), int((~s).sum())
    n = n1 + n2
    if n1 == 0 or n2 == 0:
        return -np.sqrt(n - 1.0) if n > 1 else 0.0  # one run only: maximally structured
    runs = 1 + int(np.count_nonzero(s[1:] != s[:-1]))
    mean = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    return (runs - mean) / np.sqrt(var) if var > 0 else 0.0


# Family-wise false-alarm probability of the smooth-structure test per measurement. With
# about 100 measurements in the test matrix, 1e-4 keeps the chance of one false "structured"
# verdict on correct models in the whole matrix near 1 %.
SMOOTH_ALPHA = 1e-4


def smooth_structure(
    re: np.ndarray, im: np.ndarray, mag: np.ndarray, freq_hz: np.ndarray, degree: int = 2
) -> tuple[float, np.ndarray, np.ndarray]:
    """Per-channel test for smooth structure left in the residuals.

    For each channel, fit a polynomial of ``degree`` in frequency to the normalised residual
    (Re and Im separately; magnitude channels: one part) and take the χ² it explains: under
    the noise model it is χ² with ``(degree + 1)·parts`` degrees of freedom. Returns the
    smallest Bonferroni-corrected p-value over the channels (family-wise; structured when
    below ``SMOOTH_ALPHA``), the per-channel explained χ² and the per-channel p-values.
    """
    from scipy import stats

    x = (freq_hz - freq_hz.mean()) / (np.ptp(freq_hz) / 2 or 1.0)
    basis = np.vander(x, degree + 1)
    q, _ = np.linalg.qr(basis)
    explained = np.zeros(re.shape[0])
    pvals = np.ones(re.shape[0])
    for c in range(re.shape[0]):
        parts = [re[c]] if mag[c] else [re[c], im[c]]
        e = sum(float(np.sum((q.T @ p) ** 2)) for p in parts)
        explained[c] = e
        pvals[c] = stats.chi2.sf(e, (degree + 1) * len(parts))
    p_family = float(min(1.0, pvals.min() * len(pvals))) if len(pvals) else 1.0
    return p_family, explained, pvals
