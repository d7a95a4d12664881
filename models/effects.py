"""Added physical effects (the system file's ``effects[]``) applied to a batch.

Every effect parameter is a column of the parameter layout (``effects[i].scale`` …), so
studies can vary or scatter it and the model-gap workflow can fit it in batches. Effects
that change parameters act here; the frequency-dependent ones set the per-axis arrays that
:func:`models.mounts.dynamic_stiffness` reads, and body modes add modal coordinates to the
forced response (``models.response``).

Notes
-----
- ``powertrain_inertia``: ``M_p = s_m·m·T(d)ᵀT(d) + blkdiag(0, s_J·J)``, the mass matrix
  about the nominal CG of a body whose CG is at offset d (coordinates stay put).
- ``extra_path``: a linear spring (global axes) appended to the mounts for the dynamics. It
  carries no static load (a driveshaft or an exhaust is connected to the powertrain after it
  has settled on its mounts) and is not a mount for ``max_mount_deflection``.
- ``mount_stiffness_scale`` multiplies β of the chosen axes (the dynamic stiffness at the
  working point), or with ``static`` the force law's k0 and fmax, so that the working point
  is solved anew; ``damping`` adds to the loss angle or makes the loss viscous.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from .batch import SystemBatch, mount_rotation
from .rigid import point_map, skew
from .effect_specs import (
    BodyMode,
    BracketCompliance,
    Damping,
    Excitation,
    ExtraPath,
    FrequencyStiffening,
    HydraulicMount,
    MountStiffnessScale,
    MountTarget,
    PowertrainInertia,
)
from .mount_specs import AXES_OF, LOCAL_AXES


def _axes(effect, is_rod: bool) -> list[int]:
    """Indices of the local axes ``effect`` acts on (a rod's one axis is index 0)."""
    if is_rod:
        return [0]
    return [LOCAL_AXES.index(a) for a in AXES_OF[getattr(effect, "axis", "all")]]


def apply_effects(batch: SystemBatch, effects, column: Callable[[str], np.ndarray | None]) -> SystemBatch:
    """Return ``batch`` with ``effects`` applied; ``column(key)`` gives the effect parameters
    as (N,) or (N, 3) arrays (keys ``effect{i}.{field}``)."""
    names = list(batch.names.mounts)
    arrays = {
        k: getattr(batch, k).copy()
        for k in (
            "k0",
            "fmax",
            "beta",
            "eta",
            "stiff_exponent",
            "stiff_ref_hz",
            "zener_strength",
            "zener_hz",
            "zener_order",
            "zener_complex",
            "viscous_ref_hz",
            "hyd_mass",
            "hyd_damping",
            "hyd_chamber",
            "hyd_lower",
            "bracket_k",
            "bracket_mass",
            "bracket_mass_axes",
            "sensors_on_bracket",
            "freq_axes",
            "gas_torque",
            "gas_phase",
            "extra_force",
            "mp",
        )
    }
    modes: list[tuple] = []
    paths: list[tuple[int, ExtraPath]] = []
    for i, effect in enumerate(effects):
        col = lambda key: column(f"effect{i}.{key}")
        if isinstance(effect, ExtraPath):
            paths.append((i, effect))
            continue
        if isinstance(effect, (PowertrainInertia, Excitation)):
            _apply_body_or_excitation(batch, arrays, effect, col)
            continue
        if isinstance(effect, BodyMode):
            modes.append((i, effect))
            continue
        for name in effect.targets if isinstance(effect, MountTarget) else [effect.mount]:
            _apply_to_mount(batch, arrays, effect, names.index(name), col)
    out = replace(batch, **arrays)
    if paths:
        out = _append_paths(out, paths, column)
    if modes:
        out = _add_body_modes(out, modes, column)
    return out


def _apply_to_mount(batch: SystemBatch, arrays: dict, effect, j: int, col) -> None:
    """Apply a mount effect to mount ``j`` (for a group, to each member with the same values)."""
    ax = _axes(effect, bool(batch.is_rod[j]))
    if isinstance(effect, MountStiffnessScale):
        target = ("k0", "fmax") if effect.static else ("beta",)
        for key in target:
            arrays[key][:, j, ax] *= col("scale")[:, None]
    elif isinstance(effect, Damping):
        phi = np.arctan(arrays["eta"][:, j, ax]) + np.radians(col("loss_angle_delta_deg"))[:, None]
        arrays["eta"][:, j, ax] = np.tan(np.clip(phi, 0.0, np.radians(89.9)))
        if effect.model == "viscous":
            arrays["viscous_ref_hz"][:, j, ax] = col("reference_hz")[:, None]
            arrays["freq_axes"][j, ax] = True
    elif isinstance(effect, FrequencyStiffening):
        arrays["beta"][:, j, ax] *= col("scale")[:, None]
        arrays["stiff_ref_hz"][:, j, ax] = col("reference_hz")[:, None]
        if effect.model == "fractional_zener":
            arrays["zener_strength"][:, j, ax] = col("strength")[:, None]
            arrays["zener_hz"][:, j, ax] = col("relaxation_hz")[:, None]
            arrays["zener_order"][:, j, ax] = col("order")[:, None]
            arrays["zener_complex"][j, ax] = effect.anchor == "complex"
        else:
            arrays["stiff_exponent"][:, j, ax] = col("exponent")[:, None]
        arrays["freq_axes"][j, ax] = True
    elif isinstance(effect, HydraulicMount):
        arrays["hyd_mass"][:, j, ax] = col("fluid_mass")[:, None]
        arrays["hyd_damping"][:, j, ax] = col("track_damping")[:, None]
        arrays["hyd_chamber"][:, j, ax] = (
            col("chamber_stiffness") * (1 + 1j * np.tan(np.radians(col("chamber_loss_angle_deg"))))
        )[:, None]
        arrays["hyd_lower"][:, j, ax] = col("lower_chamber_stiffness")[:, None]
        arrays["freq_axes"][j, ax] = True
    elif isinstance(effect, BracketCompliance):
        k = col("stiffness") * (1 + 1j * np.tan(np.radians(col("loss_angle_deg"))))[:, None]
        arrays["bracket_k"][:, j, :] = k[:, ax[0]][:, None] if batch.is_rod[j] else k
        arrays["freq_axes"][j, :] = True
        if effect.mass > 0:  # the node mass adds body-side terms (models.response)
            arrays["bracket_mass"][:, j, :] = col("mass")[:, None]
            arrays["bracket_mass_axes"][j, ax] = True
        arrays["sensors_on_bracket"][j] = effect.body_side_sensors == "bracket"


def _apply_body_or_excitation(batch, arrays, effect, col) -> None:
    if isinstance(effect, PowertrainInertia):
        mass = batch.mp[:, 0, 0] * col("mass_scale")
        inertia = corrected_inertia(
            batch.mp[:, 3:, 3:], col("second_moment_scales"), col("principal_axes_rotation_deg"), col("inertia_scale")
        )
        t = point_map(col("cg_offset"))
        mp = mass[:, None, None] * np.einsum("nki,nkj->nij", t, t)
        mp[:, 3:, 3:] += inertia
        arrays["mp"] = mp
    else:
        arrays["gas_torque"] = arrays["gas_torque"] * col("gas_torque_scale")
        arrays["gas_phase"] = arrays["gas_phase"] + np.radians(col("gas_phase_delta_deg"))
        arrays["extra_force"] = arrays["extra_force"] + col("extra_force_ratio")


def corrected_inertia(
    inertia: np.ndarray, scales: np.ndarray, rotation_deg: np.ndarray, factor: np.ndarray
) -> np.ndarray:
    """The powertrain_inertia correction of tensors (N, 3, 3): principal second moments
    scaled (``scales`` (N, 3)), then turned by the rotation vector ``rotation_deg`` (N, 3),
    then scaled as a whole by ``factor`` (N,)."""
    turn = rotation_matrices(np.radians(rotation_deg))
    return np.einsum("nij,njk,nlk->nil", turn, principal_corrected(inertia, scales), turn) * factor[:, None, None]


def rotation_matrices(vector: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3), rad (Rodrigues' formula)."""
    angle = np.linalg.norm(vector, axis=-1)
    axis = vector / np.where(angle > 0, angle, 1.0)[:, None]
    k = skew(axis)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * np.einsum("nij,njk->nik", k, k)


def principal_corrected(inertia: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """Inertia tensors (N, 3, 3) with their principal second moments scaled.

    ``scales`` (N, 3) multiply ``S_i = (λ_j + λ_k − λ_i)/2`` along the principal axes of
    ``inertia``, in ascending order of its principal moments λ; the result has
    ``λ'_i = s_j S_j + s_k S_k``. Positive factors keep it physical (positive definite and
    meeting the triangle inequality), since ``J = tr(S)·I − S`` with ``S ⪰ 0``.
    """
    lam, vec = np.linalg.eigh(inertia)
    second = 0.5 * (lam.sum(axis=1, keepdims=True) - 2.0 * lam)
    second = second * scales
    lam_new = second.sum(axis=1, keepdims=True) - second
    corrected = np.einsum("nij,nj,nkj->nik", vec, lam_new, vec)
    unscaled = np.all(scales == 1.0, axis=1)[:, None, None]  # exactly the file's tensor, not its round-off
    return np.where(unscaled, inertia, corrected)


def _append_paths(batch: SystemBatch, paths, column) -> SystemBatch:
    """Extra paths become linear 'mounts' with global axes (n = 1, so a = 0)."""
    n = batch.size
    pos = np.stack([column(f"effect{i}.position") for i, _ in paths], axis=1)  # (N, e, 3)
    k = np.stack([column(f"effect{i}.k") for i, _ in paths], axis=1)
    loss = np.stack([column(f"effect{i}.loss_angle_deg") for i, _ in paths], axis=1)
    e = len(paths)
    ones = np.ones((n, e, 3))
    rot = mount_rotation(
        np.broadcast_to([1.0, 0.0, 0.0], (n, e, 3)),
        np.broadcast_to([0.0, 0.0, 1.0], (n, e, 3)),
        np.zeros(e, dtype=bool),
    )
    cat = lambda a, b: np.concatenate([a, b], axis=1)
    zeros = np.zeros((n, e, 3))
    names = replace(batch.names, mounts=batch.names.mounts + tuple(f"path:{p.name}" for _, p in paths))
    return replace(
        batch,
        names=names,
        mount_pos=cat(batch.mount_pos, pos),
        mount_rot=cat(batch.mount_rot, rot),
        is_rod=np.concatenate([batch.is_rod, np.zeros(e, dtype=bool)]),
        k0=cat(batch.k0, k),
        lmax=cat(batch.lmax, ones),
        fmax=cat(batch.fmax, k),
        n_exp=cat(batch.n_exp, ones),
        beta=cat(batch.beta, ones),
        eta=cat(batch.eta, np.repeat(np.tan(np.radians(loss))[..., None], 3, axis=-1)),
        stiff_exponent=cat(batch.stiff_exponent, zeros),
        stiff_ref_hz=cat(batch.stiff_ref_hz, ones),
        zener_strength=cat(batch.zener_strength, zeros),
        zener_hz=cat(batch.zener_hz, ones),
        zener_order=cat(batch.zener_order, ones),
        zener_complex=np.concatenate([batch.zener_complex, np.zeros((e, 3), bool)]),
        viscous_ref_hz=cat(batch.viscous_ref_hz, zeros),
        hyd_mass=cat(batch.hyd_mass, zeros),
        hyd_damping=cat(batch.hyd_damping, zeros),
        hyd_chamber=cat(batch.hyd_chamber, zeros + 0j),
        hyd_lower=cat(batch.hyd_lower, zeros),
        bracket_k=cat(batch.bracket_k, zeros + 0j),
        bracket_mass=cat(batch.bracket_mass, zeros),
        bracket_mass_axes=np.concatenate([batch.bracket_mass_axes, np.zeros((e, 3), bool)]),
        sensors_on_bracket=np.concatenate([batch.sensors_on_bracket, np.zeros(e, dtype=bool)]),
        freq_axes=np.concatenate([batch.freq_axes, np.zeros((e, 3), bool)]),
        is_mount=np.concatenate([batch.is_mount, np.zeros(e, dtype=bool)]),
        mode_mount_phi=np.concatenate(
            [batch.mode_mount_phi, np.zeros(batch.mode_mount_phi.shape[:2] + (e, 3))], axis=2
        ),
        curve_form_k=np.concatenate([batch.curve_form_k, np.zeros((e, 3), int)]),
        curve_form_c=np.concatenate([batch.curve_form_c, np.zeros((e, 3), int)]),
        curve_k=cat(batch.curve_k, np.zeros((n, e, 3, batch.curve_k.shape[-1]))),
        curve_c=cat(batch.curve_c, np.zeros((n, e, 3, batch.curve_c.shape[-1]))),
    )


def _add_body_modes(batch: SystemBatch, modes, column) -> SystemBatch:
    n = batch.size
    mounts, points, corners = list(batch.names.mounts), list(batch.names.points), list(batch.names.corners)
    freq = np.stack([column(f"effect{i}.frequency_hz") for i, _ in modes], axis=1)
    zeta = np.stack([column(f"effect{i}.damping_ratio") for i, _ in modes], axis=1)
    mount_phi = np.zeros((n, len(modes), len(mounts), 3))
    point_phi = np.zeros((n, len(modes), len(points), 3))
    corner_phi = np.zeros((n, len(modes), len(corners), 3))
    for b, (i, effect) in enumerate(modes):
        for name in effect.participation:
            shape = column(f"effect{i}.participation.{name}")
            if name in mounts:
                mount_phi[:, b, mounts.index(name)] = shape
            if name in points:
                point_phi[:, b, points.index(name)] = shape
            if name in corners:
                corner_phi[:, b, corners.index(name)] = shape
    names = replace(batch.names, body_modes=tuple(f"body_mode[{i}]" for i, _ in modes))
    return replace(
        batch,
        names=names,
        mode_freq=freq,
        mode_zeta=zeta,
        mode_mount_phi=mount_phi,
        mode_point_phi=point_phi,
        mode_corner_phi=corner_phi,
    )
