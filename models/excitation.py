"""Order-2 excitation of an in-line four-cylinder engine.

Notes
-----
docs/physics.md, 6. At engine speed rpm, ``Ω = 2π·rpm/60`` and the order-2 circular
frequency is ``ω = 2Ω``. The shaking force acts along ``cylinder_axis`` at ``engine.centre``
with amplitude ``4·m_rec·r·λ·Ω²`` and phase 0. The roll torque about the crank axis is
``T_gas·e^{iφ} − 2·m_rec·r²·Ω²`` (the inertia torque opposes the gas torque). Phasors follow
``x(t) = Re(X e^{iωt})``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .batch import SystemBatch
from .rigid import point_map

ORDER = 2


def engine_speed_rad(rpm: npt.ArrayLike) -> np.ndarray:
    """Crank speed Ω, rad/s, from rpm (any shape)."""
    return 2 * np.pi * np.asarray(rpm, dtype=float) / 60.0


def force_coefficients(batch: SystemBatch) -> tuple[np.ndarray, np.ndarray]:
    """Generalised order-2 force on the powertrain as ``F(ω) = ω² f_q + f_c``.

    -> f_q (N, 6) in N·s² and N·m·s² per rad², f_c (N, 6) complex in N and N·m. With
    ``Ω = ω/2``, ``f_q = (4 m r λ Tᵀe_cyl − 2 m r² e_crank)/4`` and ``f_c = T_gas e^{iφ} e_crank``.
    """
    lever = point_map(batch.engine_centre - batch.cg_p)  # (N, 3, 6)
    generalised_axis = np.einsum("nki,nk->ni", lever, batch.cylinder_axis)  # Tᵀ e_cyl
    shaking = 4.0 * batch.rec_mass * batch.crank_radius * batch.rod_ratio
    inertia_torque = -2.0 * batch.rec_mass * batch.crank_radius**2
    # A missing force component (effects: excitation) adds ratio × the shaking amplitude.
    generalised_extra = np.einsum("nki,nk->ni", lever, batch.extra_force)
    per_crank_speed2 = shaking[:, None] * (generalised_axis + generalised_extra)
    per_crank_speed2[:, 3:] += inertia_torque[:, None] * batch.crank_axis
    gas = batch.gas_torque * np.exp(1j * batch.gas_phase)
    constant = np.zeros((batch.size, 6), dtype=complex)
    constant[:, 3:] = gas[:, None] * batch.crank_axis
    return per_crank_speed2 / ORDER**2 + 0j, constant
