"""On-ground modes of the powertrain (chassis fixed) and their kinetic-energy distribution.

Notes
-----
docs/physics.md, 4. Solve ``K φ = λ M φ`` with ``K = Σ D_pᵀ diag(β k_t) D_p`` at the idle
working point. With ``M = L Lᵀ`` (Cholesky), ``A = L⁻¹ K L⁻ᵀ`` is symmetric and
``φ = L⁻ᵀ y`` for its orthonormal eigenvectors y, so ``φᵀ M φ = I``
(:func:`models.eigen_kernel.generalized_eigh`). The kinetic-energy
fraction of coordinate k in mode r is ``φ_kr (M φ_r)_k / (φ_rᵀ M φ_r)``; each column sums
to 1, and with a coupled M single entries can be slightly negative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .eigen_kernel import generalized_eigh

DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class Modes:
    """frequencies_hz : (N, 6) ascending; shapes : (N, 6, 6) mass-normalised, columns = modes;
    energy_fraction : (N, 6, 6) rows x,y,z,rx,ry,rz, columns = modes; bounce_index : (N,)"""

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    energy_fraction: np.ndarray
    bounce_index: np.ndarray

    @property
    def bounce_hz(self) -> np.ndarray:
        return np.take_along_axis(self.frequencies_hz, self.bounce_index[:, None], axis=1)[:, 0]

    @property
    def dominant_dof(self) -> np.ndarray:
        """Index of the coordinate with the largest energy share, per mode: (N, 6)."""
        return np.argmax(self.energy_fraction, axis=1)


def generalized_modes(stiffness: np.ndarray, mass: np.ndarray) -> Modes:
    """Modes of ``(K, M)``: stiffness, mass (N, 6, 6) symmetric, M positive definite; an item
    whose M is not, or whose K is not finite, gets NaN frequencies and shapes."""
    eigvals, shapes = generalized_eigh(
        np.ascontiguousarray(stiffness, dtype=float), np.ascontiguousarray(mass, dtype=float)
    )
    # Fix each mode's sign so its largest component is positive (reproducible output).
    biggest = np.argmax(np.abs(shapes), axis=1)
    sign = np.sign(np.take_along_axis(shapes, biggest[:, None, :], axis=1))
    shapes = shapes * np.where(sign == 0, 1.0, sign)
    frequencies = np.sqrt(np.clip(eigvals, 0.0, None)) / (2 * np.pi)
    m_phi = mass @ shapes
    energy = shapes * m_phi / np.einsum("nkr,nkr->nr", shapes, m_phi)[:, None, :]
    return Modes(frequencies, shapes, energy, np.argmax(energy[:, 2, :], axis=1))
