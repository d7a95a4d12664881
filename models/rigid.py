"""Rigid-body kinematics and mass matrices (ISO 8855 axes, SI units).

Each body has the coordinates ``q = [ux, uy, uz, rx, ry, rz]`` at its nominal CG, in
global axes, with small rotations. All functions broadcast over leading batch axes.
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.80665  # m/s², standard gravity (ISO 80000-3)


def skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(r) @ x == cross(r, x)``.

    r: (..., 3) -> (..., 3, 3)
    """
    r = np.asarray(r, dtype=float)
    out = np.zeros(r.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out


def point_map(r: np.ndarray) -> np.ndarray:
    """Point-map matrix ``T(r) = [I3 | -skew(r)]``, so a point at offset r moves by ``T(r) q``.

    r: (..., 3) offset from the body's CG, m -> (..., 3, 6)
    """
    r = np.asarray(r, dtype=float)
    out = np.zeros(r.shape[:-1] + (3, 6))
    out[..., :, :3] = np.eye(3)
    out[..., :, 3:] = -skew(r)
    return out


def rigid_mass_matrix(mass: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Mass matrix about the CG, ``blkdiag(m I3, J)``.

    mass: (...,) kg; inertia: (..., 3, 3) kg·m² tensor about the CG -> (..., 6, 6)
    """
    mass = np.asarray(mass, dtype=float)
    out = np.zeros(mass.shape + (6, 6))
    out[..., :3, :3] = mass[..., None, None] * np.eye(3)
    out[..., 3:, 3:] = inertia
    return out


def add_point_mass(mass_matrix: np.ndarray, dm: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Add a point mass δm at offset r: ``M + δm T(r)ᵀ T(r)``.

    mass_matrix: (..., 6, 6); dm: (...,) kg (may be negative); r: (..., 3) m -> (..., 6, 6)

    Notes
    -----
    The kinetic energy of a point mass moving with ``T(r) q̇`` is ``½ δm q̇ᵀ TᵀT q̇``. The
    coordinates stay at the nominal CG, so the result has translation-rotation coupling.
    """
    t = point_map(r)
    return mass_matrix + np.asarray(dm)[..., None, None] * np.einsum("...ki,...kj->...ij", t, t)


def is_positive_definite(matrix: np.ndarray) -> np.ndarray:
    """True where a symmetric matrix is positive definite. matrix: (..., n, n) -> (...,) bool"""
    return np.linalg.eigvalsh(matrix)[..., 0] > 0.0
