"""A batch of N parameter sets (designs × samples) of one system topology, as arrays.

Every array has the batch axis first. Axis orders: mounts ``m``, suspension corners ``s``,
response points ``p``, load cases ``L``, local mount axes ``(u, v, w)`` or, for a rod,
``(axial, -, -)``. Units are SI.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .rigid import add_point_mass, point_map, rigid_mass_matrix

if TYPE_CHECKING:
    from .system import SystemSpec


CURVE_FORMS = ("power_law", "logarithmic", "sigmoid_net")  # codes 1, 2, 3; 0 = no curve
CURVE_PARAMS = 23  # b1, b2, s1, s2, d1[6], d2[6], d3[6], d4


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def mount_rotation(u: np.ndarray, w: np.ndarray, is_rod: np.ndarray) -> np.ndarray:
    """Local axes ``R = [u v w]`` (columns), with ``v = w × u``.

    u, w: (N, m, 3); is_rod: (m,) -> (N, m, 3, 3). For a rod, u is its axis and the two
    transverse columns are any orthonormal completion (they carry no stiffness).
    """
    u = _unit(u)
    w = w.copy()
    if is_rod.any():
        ur = u[:, is_rod]
        # Completion: the global axis least aligned with the rod, orthogonalised.
        helper = np.eye(3)[np.argmin(np.abs(ur), axis=-1)]
        w[:, is_rod] = helper - np.sum(helper * ur, axis=-1, keepdims=True) * ur
    w = _unit(w)
    v = np.cross(w, u)
    return np.stack([u, v, w], axis=-1)


@dataclass(frozen=True)
class BatchNames:
    """Names along the non-batch axes of a SystemBatch."""

    mounts: tuple[str, ...]
    corners: tuple[str, ...]
    points: tuple[str, ...]
    load_cases: tuple[str, ...]
    body_modes: tuple[str, ...] = ()

    @classmethod
    def from_spec(cls, spec: SystemSpec) -> "BatchNames":
        return cls(
            mounts=tuple(m.name for m in spec.mounts),
            corners=tuple(c.name for c in spec.suspension),
            points=tuple(p.name for p in spec.points),
            load_cases=tuple(c.name for c in spec.load_cases),
        )


@dataclass(frozen=True)
class SystemBatch:
    """N powertrain-on-chassis systems of one topology.

    Attributes (shapes)
    -------------------
    mp, mc : (N, 6, 6) mass matrices of powertrain and chassis about their nominal CGs
    cg_p, cg_c : (N, 3) nominal CGs, m
    crank_axis : (N, 3) unit crank axis
    mount_pos : (N, m, 3) elastic centres, m; mount_rot : (N, m, 3, 3) local axes [u v w]
    k0, lmax, fmax, n_exp : (N, m, 3) force law per local axis (N/m, m, N, -)
    beta, eta : (N, m, 3) dynamic stiffening (times any in-vehicle scale) and loss factor tan(φ)
    susp_pos, susp_k, susp_c : (N, s, 3) corner positions, stiffness N/m, damping N·s/m
    rec_mass, crank_radius, rod_ratio, gas_torque, gas_phase, idle_rpm, idle_torque : (N,)
    engine_centre, cylinder_axis : (N, 3)
    point_pos : (N, p, 3); point_on_chassis : (p,) bool
    lc_torque : (N, L) N·m; lc_accel_g : (N, L, 3) in g

    Frequency-dependent mount effects (``models.effects``), per local axis (N, m, 3):
    stiff_exponent and stiff_ref_hz (k ∝ (f/f_ref)^α), zener_strength (0 = none), zener_hz and
    zener_order (fractional Zener law; zener_complex (m, 3) marks a law normalised by the
    complex Z(f_ref), else by its magnitude), viscous_ref_hz (0 = hysteretic),
    hyd_mass, hyd_damping, hyd_chamber (complex), hyd_lower (0 = no fluid path), bracket_k (complex, 0 = rigid),
    bracket_mass (kg at the bracket node; bracket_mass_axes (m, 3) marks the axes that have one),
    sensors_on_bracket (m,): the mount's chassis-side accelerations are the bracket node's;
    freq_axes (m, 3) marks the axes that have any of them. is_mount (m,) is False
    for added paths, which are not mounts: they carry no static load (installed on the
    settled powertrain) and count for no mount deflection. extra_force (N, 3): order-2 force ratio at the
    engine centre. Body modes: mode_freq, mode_zeta (N, B); mode_mount_phi (N, B, m, 3),
    mode_point_phi (N, B, p, 3) and mode_corner_phi (N, B, s, 3) mode shapes at the chassis
    side of mounts, at points and at the chassis side of suspension corners, m.
    """

    mp: np.ndarray
    mc: np.ndarray
    cg_p: np.ndarray
    cg_c: np.ndarray
    crank_axis: np.ndarray
    mount_pos: np.ndarray
    mount_rot: np.ndarray
    is_rod: np.ndarray
    k0: np.ndarray
    lmax: np.ndarray
    fmax: np.ndarray
    n_exp: np.ndarray
    beta: np.ndarray
    eta: np.ndarray
    susp_pos: np.ndarray
    susp_k: np.ndarray
    susp_c: np.ndarray
    rec_mass: np.ndarray
    crank_radius: np.ndarray
    rod_ratio: np.ndarray
    engine_centre: np.ndarray
    cylinder_axis: np.ndarray
    gas_torque: np.ndarray
    gas_phase: np.ndarray
    idle_rpm: np.ndarray
    idle_torque: np.ndarray
    point_pos: np.ndarray
    point_on_chassis: np.ndarray
    lc_torque: np.ndarray
    lc_accel_g: np.ndarray
    names: BatchNames
    stiff_exponent: np.ndarray
    stiff_ref_hz: np.ndarray
    zener_strength: np.ndarray
    zener_hz: np.ndarray
    zener_order: np.ndarray
    zener_complex: np.ndarray
    viscous_ref_hz: np.ndarray
    hyd_mass: np.ndarray
    hyd_damping: np.ndarray
    hyd_chamber: np.ndarray
    hyd_lower: np.ndarray
    bracket_k: np.ndarray
    bracket_mass: np.ndarray
    bracket_mass_axes: np.ndarray
    sensors_on_bracket: np.ndarray
    freq_axes: np.ndarray
    is_mount: np.ndarray
    extra_force: np.ndarray
    mode_freq: np.ndarray
    mode_zeta: np.ndarray
    mode_mount_phi: np.ndarray
    mode_point_phi: np.ndarray
    mode_corner_phi: np.ndarray
    curve_form_k: np.ndarray
    curve_form_c: np.ndarray
    curve_k: np.ndarray
    curve_c: np.ndarray

    STATIC_FIELDS = (
        "is_rod",
        "point_on_chassis",
        "names",
        "freq_axes",
        "zener_complex",
        "bracket_mass_axes",
        "sensors_on_bracket",
        "is_mount",
        "curve_form_k",
        "curve_form_c",
    )

    @classmethod
    def build(
        cls,
        *,
        pt_mass,
        pt_cg,
        pt_inertia,
        crank_axis,
        ch_mass,
        ch_cg,
        ch_inertia,
        mount_pos,
        mount_u,
        mount_w,
        is_rod,
        k0,
        lmax,
        fmax,
        n_exp,
        beta,
        loss_angle_deg,
        susp_pos,
        susp_k,
        susp_c,
        rec_mass,
        crank_radius,
        rod_ratio,
        engine_centre,
        cylinder_axis,
        gas_torque,
        gas_phase_deg,
        idle_rpm,
        idle_torque,
        point_pos,
        point_on_chassis,
        lc_torque,
        lc_accel_g,
        names,
    ) -> "SystemBatch":
        n_batch, n_mount, n_point = pt_mass.shape[0], k0.shape[1], point_pos.shape[1]
        per_axis = np.zeros((n_batch, n_mount, 3))
        return cls(
            mp=rigid_mass_matrix(pt_mass, pt_inertia),
            mc=rigid_mass_matrix(ch_mass, ch_inertia),
            cg_p=pt_cg,
            cg_c=ch_cg,
            crank_axis=_unit(crank_axis),
            mount_pos=mount_pos,
            mount_rot=mount_rotation(mount_u, mount_w, is_rod),
            is_rod=is_rod,
            k0=k0,
            lmax=lmax,
            fmax=fmax,
            n_exp=n_exp,
            beta=np.repeat(beta[..., None], 3, axis=-1),
            eta=np.repeat(np.tan(np.radians(loss_angle_deg))[..., None], 3, axis=-1),
            susp_pos=susp_pos,
            susp_k=susp_k,
            susp_c=susp_c,
            rec_mass=rec_mass,
            crank_radius=crank_radius,
            rod_ratio=rod_ratio,
            engine_centre=engine_centre,
            cylinder_axis=_unit(cylinder_axis),
            gas_torque=gas_torque,
            gas_phase=np.radians(gas_phase_deg),
            idle_rpm=idle_rpm,
            idle_torque=idle_torque,
            point_pos=point_pos,
            point_on_chassis=point_on_chassis,
            lc_torque=lc_torque,
            lc_accel_g=lc_accel_g,
            names=names,
            stiff_exponent=per_axis,
            stiff_ref_hz=per_axis + 1.0,
            zener_strength=per_axis,
            zener_hz=per_axis + 1.0,
            zener_order=per_axis + 1.0,
            zener_complex=np.zeros((n_mount, 3), dtype=bool),
            viscous_ref_hz=per_axis,
            hyd_mass=per_axis,
            hyd_damping=per_axis,
            hyd_chamber=per_axis + 0j,
            hyd_lower=per_axis,
            bracket_k=per_axis + 0j,
            bracket_mass=per_axis,
            bracket_mass_axes=np.zeros((n_mount, 3), dtype=bool),
            sensors_on_bracket=np.zeros(n_mount, dtype=bool),
            freq_axes=np.zeros((n_mount, 3), dtype=bool),
            is_mount=np.ones(n_mount, dtype=bool),
            extra_force=np.zeros((n_batch, 3)),
            mode_freq=np.zeros((n_batch, 0)),
            mode_zeta=np.zeros((n_batch, 0)),
            mode_mount_phi=np.zeros((n_batch, 0, n_mount, 3)),
            mode_point_phi=np.zeros((n_batch, 0, n_point, 3)),
            mode_corner_phi=np.zeros((n_batch, 0, susp_pos.shape[1], 3)),
            curve_form_k=np.zeros((n_mount, 3), dtype=int),
            curve_form_c=np.zeros((n_mount, 3), dtype=int),
            curve_k=np.zeros((n_batch, n_mount, 3, CURVE_PARAMS)),
            curve_c=np.zeros((n_batch, n_mount, 3, CURVE_PARAMS)),
        )

    @property
    def size(self) -> int:
        return self.mp.shape[0]

    def with_point_masses(self, dm_p: np.ndarray, r_p: np.ndarray, dm_c: np.ndarray, r_c: np.ndarray) -> "SystemBatch":
        """Add one point mass per body: δm (N,) kg at offset r (N, 3) m from the nominal CG."""
        return replace(self, mp=add_point_mass(self.mp, dm_p, r_p), mc=add_point_mass(self.mc, dm_c, r_c))

    def take(self, index: Any) -> "SystemBatch":
        """Sub-batch along the batch axis (index: slice, int array or bool mask)."""
        fields: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name in self.STATIC_FIELDS:
                fields[name] = value
            else:
                fields[name] = value[index]
        return SystemBatch(**fields)

    # -- kinematic maps ---------------------------------------------------------------
    def mount_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Local deflection maps: ``l = D_p q_p − D_c q_c`` with ``D = Rᵀ T(r)``.

        -> D_p, D_c : (N, m, 3, 6)
        """
        rt = np.swapaxes(self.mount_rot, -1, -2)
        d_p = rt @ point_map(self.mount_pos - self.cg_p[:, None, :])
        d_c = rt @ point_map(self.mount_pos - self.cg_c[:, None, :])
        return d_p, d_c

    def corner_maps(self) -> np.ndarray:
        """Suspension corner maps ``T_c(r)``: (N, s, 3, 6)."""
        return point_map(self.susp_pos - self.cg_c[:, None, :])
