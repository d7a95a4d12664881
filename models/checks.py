"""Physical checks that need the model: can the mounts carry the powertrain at all?

Field-level checks live in :mod:`models.system` and the modules it builds on; these run on a parsed system.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .layout import batch_from_spec
from .modal import DOF_NAMES, generalized_modes
from .mounts import linear_carrying_stiffness
from .statics import load_case_points
from .system import SystemFileError, SystemSpec, parse_system

# A mode of the linear mount system this much softer (in ω²) than the stiffest one has, in
# effect, no stiffness: the mounts leave that motion free.
SINGULAR_RATIO = 1e-10


def physical_errors(spec: SystemSpec) -> list[str]:
    """One "path: reason" line per physical impossibility of a valid system file."""
    batch = batch_from_spec(spec)
    try:
        modes = generalized_modes(linear_carrying_stiffness(batch), batch.mp)
    except np.linalg.LinAlgError as exc:  # numbers the field checks let through but no solver can use
        return [
            f"mounts: the system's stiffness and mass matrices cannot be solved ({exc}): check the "
            "positions, stiffnesses and inertias for extreme values"
        ]
    eig = (2 * np.pi * modes.frequencies_hz[0]) ** 2
    if eig[0] <= SINGULAR_RATIO * eig[-1]:
        free = DOF_NAMES[int(np.argmax(np.abs(modes.energy_fraction[0, :, 0])))]
        return [
            f"mounts: the mounts cannot carry the powertrain: their stiffness matrix is "
            f"singular (no stiffness against motion in {free})"
        ]
    cases = load_case_points(batch)
    return [
        f"load_cases[{i}]: static working point of {name!r} did not converge"
        for i, name in enumerate(batch.names.load_cases)
        if not cases.converged[0, i]
    ]


def parse_and_check(data: Any) -> SystemSpec:
    """Parse a decoded system file and run the physical checks; raises SystemFileError."""
    spec = parse_system(data)
    errors = physical_errors(spec)
    if errors:
        raise SystemFileError(errors)
    return spec
