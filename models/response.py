"""Forced order-2 response of the 12-DOF powertrain-on-chassis system.

Notes
-----
docs/physics.md, 6–7::

    Z(ω) = Σ_mounts Bᵀ R diag(β k_t (1 + iη)) Rᵀ B + Σ_corners Tᵀ (K + iωC) T
           − ω² blkdiag(M_p, M_c),        B = [T_p | −T_c]

Coordinates: powertrain 0–5, chassis 6–11, then one per body mode (effects). ``chassis_ke(ω) = ½ ω² Re(X_cᴴ M_c X_c)``; a
point's acceleration phasor is ``−ω² T X`` (its magnitude ``ω²|T X|``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import SystemBatch
from .excitation import ORDER, engine_speed_rad, force_coefficients
from .kernels import sweep_solve
from .mounts import mount_gains, stiffness_congruence
from .rigid import point_map
from .statics import idle_point


@dataclass(frozen=True)
class DynamicMatrices:
    """Frequency-independent parts of ``Z(ω) = A + iωC − ω²M + Σ_t g_t(ω) b_t b_tᵀ``.

    stiffness : (N, n, n) complex A; damping : (N, n, n) real C; mass : (N, n, n) real M;
    term_vectors : (N, T, n) local maps of the frequency-dependent mount axes, then the
    powertrain-side and the body-side parts of those with a bracket node mass
    (:func:`term_gains` gives their g_t). n = 12 + B (B body modes, unit modal mass).
    """

    stiffness: np.ndarray
    damping: np.ndarray
    mass: np.ndarray
    term_vectors: np.ndarray


def mount_maps_full(batch: SystemBatch, maps: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Local deflection maps on all coordinates, ``l = [D_p | −D_c | −Rᵀφ] q``: (N, m, 3, n);
    maps the batch's ``mount_maps()`` if the caller has them."""
    d_p, d_c = batch.mount_maps() if maps is None else maps
    modal = np.einsum("nmji,nbmj->nmib", batch.mount_rot, batch.mode_mount_phi)  # Rᵀφ per mode
    return np.concatenate([d_p, -d_c, -modal], axis=-1)


def dynamic_matrices(
    batch: SystemBatch, tangent: np.ndarray, body_maps: tuple[np.ndarray, np.ndarray] | None = None
) -> DynamicMatrices:
    """Assemble A, C, M and the frequency-dependent terms from the idle tangent (N, m, 3),
    N/m; body_maps the batch's ``mount_maps()`` if the caller has them."""
    maps = mount_maps_full(batch, body_maps)
    n_batch, n_dof = batch.size, maps.shape[-1]
    constant = np.where(batch.freq_axes, 0.0, batch.beta * tangent * (1.0 + 1j * batch.eta))
    stiffness = stiffness_congruence(maps, constant)
    # A corner's chassis end moves with the chassis and with the body modes: [T_c | φ_c].
    corner_maps = np.concatenate([batch.corner_maps(), np.einsum("nbsa->nsab", batch.mode_corner_phi)], axis=-1)
    stiffness[:, 6:, 6:] += stiffness_congruence(corner_maps, batch.susp_k)
    damping = np.zeros((n_batch, n_dof, n_dof))
    damping[:, 6:, 6:] = stiffness_congruence(corner_maps, batch.susp_c)
    mass = np.zeros((n_batch, n_dof, n_dof))
    mass[:, :6, :6] = batch.mp
    mass[:, 6:12, 6:12] = batch.mc
    modes = np.arange(12, n_dof)
    omega_b = 2 * np.pi * batch.mode_freq
    stiffness[:, modes, modes] += omega_b**2
    damping[:, modes, modes] += 2 * batch.mode_zeta * omega_b
    mass[:, modes, modes] = 1.0
    return DynamicMatrices(stiffness, damping, mass, np.ascontiguousarray(_term_vectors(batch, maps)))


def _term_vectors(batch: SystemBatch, maps: np.ndarray) -> np.ndarray:
    through = maps[:, batch.freq_axes]  # (N, T, n)
    if not batch.bracket_mass_axes.any():
        return through
    powertrain_side, body_side = maps.copy(), -maps
    powertrain_side[..., 6:] = 0.0
    body_side[..., :6] = 0.0
    node = batch.bracket_mass_axes
    return np.concatenate([through, powertrain_side[:, node], body_side[:, node]], axis=1)


def term_gains(batch: SystemBatch, tangent: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The gains g_t(ω) of :attr:`DynamicMatrices.term_vectors`: (N, W, T) for omega (N, W)."""
    if not batch.freq_axes.any():  # no frequency-dependent mount: skip the (N, W, m, 3) stiffness array
        return np.zeros(omega.shape + (0,), dtype=complex)
    g = mount_gains(batch, tangent, omega)
    through = g.series[:, :, batch.freq_axes]
    if g.powertrain_node is None:
        return through
    node = batch.bracket_mass_axes
    assert g.body_node is not None  # both nodes or neither
    return np.concatenate([through, g.powertrain_node[:, :, node], g.body_node[:, :, node]], axis=-1)


def sweep_inputs(batch: SystemBatch, matrices: DynamicMatrices, tangent: np.ndarray, rpm: np.ndarray) -> tuple:
    """The arguments of :func:`models.kernels.sweep_solve` for engine speeds rpm (N, W) at
    the working point of the tangent stiffnesses (N, m, 3), N/m."""
    n_dof = matrices.mass.shape[-1]
    pad = lambda f: np.concatenate([f, np.zeros((f.shape[0], n_dof - 6), dtype=f.dtype)], axis=1)
    f_q, f_c = (pad(f) for f in force_coefficients(batch))
    omega = ORDER * engine_speed_rad(rpm)
    gains = term_gains(batch, tangent, omega)
    chassis_mass = np.zeros_like(matrices.mass)
    chassis_mass[:, 6:12, 6:12] = batch.mc
    return (
        np.ascontiguousarray(matrices.stiffness),
        np.ascontiguousarray(matrices.damping),
        np.ascontiguousarray(matrices.mass),
        np.ascontiguousarray(omega),
        f_q,
        f_c,
        chassis_mass,
        matrices.term_vectors,
        np.ascontiguousarray(gains),
    )


def forced_response(
    batch: SystemBatch, matrices: DynamicMatrices, tangent: np.ndarray, rpm: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement phasors X (N, W, n) at engine speeds rpm (N, W), and the chassis
    kinetic energy ``½ω² Re(X_cᴴ M_c X_c)`` (N, W), J, of its rigid-body motion."""
    return sweep_solve(*sweep_inputs(batch, matrices, tangent, rpm))


def idle_impedance(batch: SystemBatch, rpm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The dense dynamic stiffness and force of a batch of one system at its idle working
    point: ``Z(ω)`` (W, n, n), N/m, ``F(ω)`` (W, n), N, at engine speeds ``rpm`` (W,), with
    the order-2 angular frequencies ω (W,), rad/s, and the idle tangent stiffnesses (M,).

    Notes
    -----
    ``Z(ω) = A + iωC − ω²M + Σ_t g_t(ω) b_t b_tᵀ`` (:class:`DynamicMatrices`) and
    ``F(ω) = ω² f_q + f_c`` on the powertrain's six coordinates: what :func:`forced_response`
    solves, assembled as matrices for a caller that changes them (the model-gap foils)."""
    tangent = idle_point(batch).tangent[:, 0]
    mats = dynamic_matrices(batch, tangent)
    omega = ORDER * engine_speed_rad(np.asarray(rpm, dtype=float))
    n = mats.mass.shape[-1]
    z = (
        mats.stiffness[0][None]
        + 1j * omega[:, None, None] * mats.damping[0][None]
        - omega[:, None, None] ** 2 * mats.mass[0][None]
    )
    gains = term_gains(batch, tangent, omega[None])[0]  # (W, T)
    b = mats.term_vectors[0]  # (T, n)
    z = z + np.einsum("wt,ti,tj->wij", gains, b, b)
    f_q, f_c = force_coefficients(batch)
    f = np.zeros((len(omega), n), dtype=complex)
    f[:, :6] = omega[:, None] ** 2 * f_q[0][None] + f_c[0][None]
    return z, f, omega, tangent


def point_accelerations(batch: SystemBatch, x: np.ndarray, rpm: np.ndarray) -> np.ndarray:
    """Acceleration phasors ``−ω² T X`` of the response points, m/s².

    x: (N, W, 12), rpm: (N, W) -> (N, W, p, 3) complex, global x, y, z
    """
    omega = ORDER * engine_speed_rad(rpm)
    on_chassis = batch.point_on_chassis
    cg = np.where(on_chassis[None, :, None], batch.cg_c[:, None, :], batch.cg_p[:, None, :])
    t = point_map(batch.point_pos - cg)  # (N, p, 3, 6)
    body_x = np.where(on_chassis[None, None, :, None], x[..., None, 6:12], x[..., None, :6])  # (N, W, p, 6)
    disp = np.einsum("npai,nwpi->nwpa", t, body_x) + np.einsum("nbpa,nwb->nwpa", batch.mode_point_phi, x[..., 12:])
    return -(omega**2)[..., None, None] * disp


def to_db(magnitude: np.ndarray) -> np.ndarray:
    """20·log10 of a magnitude re 1 (m/s² for accelerations)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(magnitude))
