"""Plain-data summary of one evaluated system: the ``mountopt evaluate --json`` document."""

from __future__ import annotations

from typing import Any

import numpy as np

from .batch import SystemBatch
from .evaluate import Evaluation, deflection_axes, mount_kinds, plausibility_warnings
from .modal import DOF_NAMES

_AXES = ("x", "y", "z")


def evaluation_dict(batch: SystemBatch, ev: Evaluation, item: int = 0) -> dict[str, Any]:
    """Summary of batch item ``item`` with SI values (docs/physics.md defines them)."""
    names = batch.names
    kinds = mount_kinds(batch)
    modes = ev.modes
    energy = modes.energy_fraction[item]
    cases = {}
    for c, case in enumerate(names.load_cases):
        cases[case] = {
            "translation_m": ev.load_cases.q[item, c, :3].tolist(),
            "rotation_rad": ev.load_cases.q[item, c, 3:].tolist(),
            "mount_deflection_m": {
                m: ev.load_cases.deflection[item, c, j].tolist() for j, m in enumerate(names.mounts)
            },
            "newton_iterations": int(ev.load_cases.iterations[item, c]),
            "converged": bool(ev.load_cases.converged[item, c]),
        }
    points = {}
    for p, point in enumerate(names.points):
        points[point] = {
            "body": "chassis" if batch.point_on_chassis[p] else "powertrain",
            "accel_db": dict(zip(_AXES, ev.point_accel_db[item, p].tolist())),
            "accel_re": dict(zip(_AXES, ev.point_accel[item, p].real.tolist())),
            "accel_im": dict(zip(_AXES, ev.point_accel[item, p].imag.tolist())),
        }
    return {
        "modes": {
            "frequencies_hz": modes.frequencies_hz[item].tolist(),
            "energy_fraction": energy.tolist(),
            "dofs": list(DOF_NAMES),
            "dominant_dof": [DOF_NAMES[k] for k in modes.dominant_dof[item]],
            "bounce_hz": float(modes.bounce_hz[item]),
            "bounce_mode": int(modes.bounce_index[item]),
        },
        "tra": {
            "direction": ev.tra_direction[item].tolist(),
            "angle_to_crank_deg": float(ev.tra_angle_deg[item]),
            "index": float(ev.tra_index[item]),
        },
        "load_cases": cases,
        "idle": {
            "rpm": float(batch.idle_rpm[item]),
            "translation_m": ev.idle.q[item, 0, :3].tolist(),
            "rotation_rad": ev.idle.q[item, 0, 3:].tolist(),
            "mount_deflection_m": {m: ev.idle.deflection[item, 0, j].tolist() for j, m in enumerate(names.mounts)},
            "dynamic_stiffness_n_per_m": {
                m: (
                    batch.beta[item, j] * ev.idle.tangent[item, 0, j] * np.where(batch.is_rod[j], [1.0, 0.0, 0.0], 1.0)
                ).tolist()
                for j, m in enumerate(names.mounts)
            },
        },
        "response": {
            "chassis_ke_rms": float(ev.chassis_ke_rms[item]),
            "points": points,
            "sweep": {"rpm": ev.sweep_rpm.tolist(), "chassis_ke": ev.chassis_ke[item].tolist()},
        },
        "max_mount_deflection_m": float(ev.max_mount_deflection[item]),
        "max_rotation_deg": float(ev.max_rotation_deg[item]),
        # a rod's mount_deflection_m is [axial, -, -]: its other two components lie along
        # arbitrary completion axes and carry no force (deflection_axes gives None there)
        "mount_kind": kinds,
        "mount_deflection_axes": {m: deflection_axes(kind) for m, kind in kinds.items()},
        "warnings": plausibility_warnings(batch, ev, item),
    }
