"""Torque roll axis (TRA) and the decoupling index.

Notes
-----
docs/physics.md, 5. The TRA direction is ``θ = J⁻¹ e_crank``, normalised, through the CG,
and the decoupling index is ``‖(K − ω_t² M) q‖₂ / ‖ω_t² M q‖₂`` with ``q = [0, 0, 0, θ]``
in coordinates at the CG: zero exactly when the TRA is a mode at f_TRA.

The coordinates stay at the nominal CG, while a scatter point mass or a ``cg_offset`` moves
the actual one to ``c``, with ``M[:3, 3:] = −m·skew(c)``. Read at the actual CG, as the
definition is written:

- the axis is the free body's response to a pure torque, ``q = M⁻¹ [0; e_crank]``: a rotation
  ``θ = J_c⁻¹ e_crank`` about the actual CG, so ``q = [c × θ, θ]`` at the nominal one;
- the residual wrench ``(f, m_o)`` is taken about the actual CG, ``m_c = m_o − c × f``
  (``ω_t² M q`` is a pure torque, the same about any point).

With ``c = 0`` both are the nominal formulas. Taken about the nominal CG instead, a 5 %
point mass in a 0.5 m cube gave the example an index of 4.62 ± 0.74 against 5.39 ± 1.53 at
the actual CG, correlated 0.007: the MEAN and STDV objectives measured the reference point.
"""

from __future__ import annotations

import numpy as np


def actual_cg(mass: np.ndarray) -> np.ndarray:
    """The CG's offset from the coordinates' origin (m): mass (N, 6, 6) -> (N, 3)."""
    s = -mass[:, :3, 3:] / mass[:, :1, :1]  # skew(c)
    return np.stack([s[:, 2, 1], s[:, 0, 2], s[:, 1, 0]], axis=-1)


def tra_motion(mass: np.ndarray, crank_axis: np.ndarray) -> np.ndarray:
    """The motion along the TRA, a unit rotation about the actual CG:
    mass (N, 6, 6), crank_axis (N, 3) -> q (N, 6) = [c × θ, θ].

    ``θ = J_c⁻¹ e`` with J_c positive definite, so ``θ · e > 0``: it points along the crank axis."""
    torque = np.concatenate([np.zeros_like(crank_axis), crank_axis], axis=-1)[..., None]
    q = np.linalg.solve(mass, torque)[..., 0]
    return q / np.linalg.norm(q[:, 3:], axis=-1, keepdims=True)


def tra_angle_deg(direction: np.ndarray, crank_axis: np.ndarray) -> np.ndarray:
    """Angle between the TRA and the crank axis, degrees: (N,)"""
    cos = np.clip(np.abs(np.sum(direction * crank_axis, axis=-1)), 0.0, 1.0)
    return np.degrees(np.arccos(cos))


def decoupling_index(stiffness: np.ndarray, mass: np.ndarray, motion: np.ndarray, f_tra_hz: float) -> np.ndarray:
    """TRA decoupling index (dimensionless), the residual wrench about the actual CG:
    stiffness, mass (N, 6, 6), motion (N, 6) from :func:`tra_motion` -> (N,)"""
    q = motion[..., None]
    w2 = (2 * np.pi * f_tra_hz) ** 2
    inertial = (w2 * (mass @ q))[..., 0]
    residual = (stiffness @ q)[..., 0] - inertial
    force = residual[:, :3]
    moment = residual[:, 3:] - np.cross(actual_cg(mass), force)
    return np.sqrt(np.sum(force**2, axis=-1) + np.sum(moment**2, axis=-1)) / np.linalg.norm(inertial, axis=-1)
