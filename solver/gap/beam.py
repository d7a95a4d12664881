"""Flexible chassis modes from an explicit free-free beam, for synthetic measurements.

The hidden effect ``flexible_body`` is richer than the library's ``body_mode`` (one modal
coordinate with fitted participations): the chassis is a uniform free-free beam along x,
and its first ``modes`` flexible modes (default 2: the one in the band and the next one
above it) are all added, each with a shape *field* evaluated at every chassis point, every
mount's chassis side and every suspension corner's chassis end.

``shape: "bending"`` (vertical bending, plane sections about the neutral axis)::

    W_k(ξ) = cosh βξ + cos βξ − σ_k (sinh βξ + sin βξ),   σ_k = (cosh β − cos β)/(sinh β − sin β)
    β_1 = 4.7300, β_2 = 7.8532, β_3 = 10.9956;   f_k = f_1 (β_k/β_1)²
    φ_z = W_k(ξ)/√m,   φ_x = −(z − z_n) ∂φ_z/∂x = (z − z_n) W_k'(ξ)/(L √m)   (mean of W_k² is 1)

``shape: "torsion"`` (St-Venant torsion about the axis y = 0, z = z_n)::

    θ_k(ξ) = √2 cos(kπξ)/√I_xx,   f_k = k f_1,   φ_y = −(z − z_n) θ_k,   φ_z = y θ_k

with ξ = (x_front − x)/L ∈ [0, 1], L = x_front − x_rear, m the beam mass and I_xx its roll
inertia (defaults: the chassis mass and I_xx of the system, and x from the foremost to the
rearmost chassis location, z_n the chassis CG height). All modes share ``damping_ratio``.
The shapes are unit-modal-mass (Blevins, *Formulas for natural frequency and mode shape*,
Table 8-1 for β_k and σ_k).
"""

from __future__ import annotations

import math

import numpy as np

from models.system import SystemSpec

from .deformation import measured_chassis_locations

BENDING_BETA = (4.730040744862704, 7.853204624095838, 10.995607838001671)


def _bending_shape(k: int, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free-free bending mode k (1-based) and its ξ-derivative, normalised to mean square 1."""
    b = BENDING_BETA[k - 1]
    s = (math.cosh(b) - math.cos(b)) / (math.sinh(b) - math.sin(b))

    def w(x):
        return np.cosh(b * x) + np.cos(b * x) - s * (np.sinh(b * x) + np.sin(b * x))

    def dw(x):
        return b * (np.sinh(b * x) - np.sin(b * x) - s * (np.cosh(b * x) + np.cos(b * x)))

    grid = np.linspace(0.0, 1.0, 4001)
    norm = math.sqrt(float(np.trapezoid(w(grid) ** 2, grid)))
    return w(xi) / norm, dw(xi) / norm


def beam_body_modes(spec: SystemSpec, effect: dict) -> list[dict]:
    """The ``flexible_body`` effect as library ``body_mode`` entries, one per beam mode."""
    # every chassis location a body mode can name: mounts, chassis points, corners
    where = measured_chassis_locations(spec) | {c.name: c.position for c in spec.suspension}
    xs = np.array([r[0] for r in where.values()])
    x_front = float(effect.get("x_front", xs.max()))
    x_rear = float(effect.get("x_rear", xs.min()))
    length = x_front - x_rear
    if not length > 0:
        raise ValueError("effect.x_front: must lie ahead of x_rear")
    z_n = float(effect.get("z_neutral", spec.chassis.cg[2]))
    shape = effect.get("shape", "bending")
    n_modes = int(effect.get("modes", 2))
    if shape not in ("bending", "torsion") or not 1 <= n_modes <= 3:
        raise ValueError("effect.shape/modes: bending or torsion, 1 to 3 modes")
    f1 = float(effect["frequency_hz"])
    out = []
    for k in range(1, n_modes + 1):
        part = {}
        for name, (x, y, z) in where.items():
            xi = np.clip((x_front - x) / length, 0.0, 1.0)
            if shape == "bending":
                m = float(effect.get("mass", spec.chassis.mass))
                w, dw = _bending_shape(k, np.array(xi))
                # ξ grows rearwards: ∂/∂x = −(1/L) ∂/∂ξ
                part[name] = [float((z - z_n) * dw / length / math.sqrt(m)), 0.0, float(w / math.sqrt(m))]
            else:
                ixx = float(effect.get("roll_inertia", spec.chassis.inertia[0][0]))
                theta = math.sqrt(2.0) * math.cos(k * math.pi * xi) / math.sqrt(ixx)
                part[name] = [0.0, float(-(z - z_n) * theta), float(y * theta)]
        freq = f1 * (BENDING_BETA[k - 1] / BENDING_BETA[0]) ** 2 if shape == "bending" else f1 * k
        out.append(
            {
                "type": "body_mode",
                "frequency_hz": freq,
                "damping_ratio": float(effect["damping_ratio"]),
                "participation": part,
            }
        )
    return out
