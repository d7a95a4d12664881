"""Simulated measurement channels: order-2 phasors of accelerations and mount forces.

The model-gap workflow compares these with measured channels. A channel is an
acceleration at a named point, or at a mount's elastic centre on one body, along a global
direction; or the force of one mount along one local axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import SystemBatch
from .excitation import ORDER, engine_speed_rad
from .mounts import mount_gains
from .response import dynamic_matrices, forced_response, mount_maps_full
from .rigid import point_map
from .statics import idle_point
from .mount_specs import LOCAL_AXES

DIRECTIONS = {"x": 0, "y": 1, "z": 2}
MOUNT_AXES = {**{a: i for i, a in enumerate(LOCAL_AXES)}, "axial": 0}


@dataclass(frozen=True)
class ChannelSpec:
    """quantity 'acceleration' (body, location = point or mount name, direction x|y|z) or
    'mount_force' (mount, axis u|v|w|axial)."""

    quantity: str
    body: str | None = None
    location: str | None = None
    direction: str | None = None
    mount: str | None = None
    axis: str | None = None


def response_at(batch: SystemBatch, rpm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forced response at engine speeds rpm (W,): X (N, W, n) and the idle tangent (N, m, 3)."""
    tangent = idle_point(batch).tangent[:, 0]
    matrices = dynamic_matrices(batch, tangent)
    rpm_batch = np.ascontiguousarray(np.broadcast_to(np.asarray(rpm, dtype=float), (batch.size, len(rpm))))
    x, _ = forced_response(batch, matrices, tangent, rpm_batch)
    return x, tangent


def simulate_channels(batch: SystemBatch, channels: list[ChannelSpec], rpm: np.ndarray) -> np.ndarray:
    """Complex phasors (N, C, W) in m/s² and N, phase reference the model's excitation."""
    x, tangent = response_at(batch, rpm)
    return channels_from_response(batch, channels, rpm, x, tangent)


def channels_from_response(
    batch: SystemBatch, channels: list[ChannelSpec], rpm: np.ndarray, x: np.ndarray, tangent: np.ndarray
) -> np.ndarray:
    """Channel phasors (N, C, W) from displacement phasors x (N, W, n'), of which the first
    12 + B coordinates are the model's (any further ones, of a richer model, are ignored)."""
    omega = ORDER * engine_speed_rad(np.asarray(rpm, dtype=float))  # (W,)
    points, mounts = list(batch.names.points), list(batch.names.mounts)
    x = x[..., : 12 + batch.mode_freq.shape[1]]
    terms: dict = {}

    def mount_terms():  # local maps and mount gains, built once if a channel needs them
        if not terms:
            terms["maps"] = mount_maps_full(batch)
            terms["gains"] = mount_gains(batch, tangent, np.broadcast_to(omega, (batch.size, len(rpm))))
        return terms

    out = np.empty((batch.size, len(channels), len(rpm)), dtype=complex)
    moved: dict[tuple[str, str], np.ndarray] = {}  # a triax's three channels share one displacement

    def displacement(body: str, location: str) -> np.ndarray:  # (N, W, 3), global axes
        key = (body, location)
        if key not in moved:
            on_chassis = body == "chassis"
            if location in points:
                pos = batch.point_pos[:, points.index(location)]
                phi = batch.mode_point_phi[:, :, points.index(location)]
            else:
                j = mounts.index(location)
                pos, phi = batch.mount_pos[:, j], batch.mode_mount_phi[:, :, j]
            cg = batch.cg_c if on_chassis else batch.cg_p
            body_x = x[..., 6:12] if on_chassis else x[..., :6]
            disp = np.matmul(body_x, np.swapaxes(point_map(pos - cg), 1, 2))
            if on_chassis:
                disp = disp + np.matmul(x[..., 12:], phi)
                if location not in points and batch.sensors_on_bracket[j]:
                    disp = disp + _bracket_deflection(batch, mount_terms(), j, x)
            moved[key] = disp
        return moved[key]

    for c, ch in enumerate(channels):  # loop over channels, vectorised over N and W
        if ch.quantity == "acceleration":
            assert (
                ch.body is not None and ch.location is not None and ch.direction is not None
            )  # ChannelSpec's contract
            out[:, c] = -(omega**2) * displacement(ch.body, ch.location)[..., DIRECTIONS[ch.direction]]
        else:
            t = mount_terms()
            assert ch.mount is not None and ch.axis is not None  # ChannelSpec's contract
            j, a = mounts.index(ch.mount), MOUNT_AXES[ch.axis]
            g = t["gains"]
            out[:, c] = g.series[:, :, j, a] * np.matmul(x, t["maps"][:, j, a, :, None])[..., 0]
            if batch.bracket_mass_axes[j, a]:  # the force between rubber and bracket
                out[:, c] += g.powertrain_node[:, :, j, a] * np.matmul(x[..., :6], t["maps"][:, j, a, :6, None])[..., 0]
    return out


def _bracket_deflection(batch: SystemBatch, terms: dict, j: int, x: np.ndarray) -> np.ndarray:
    """Global displacement (N, W, 3) of mount j's bracket node relative to the body: the force
    through the bracket over its stiffness, ``(g_s (u_p − u_c) − g_c u_c)/k_b`` per local axis."""
    maps, g = terms["maps"][:, j], terms["gains"]  # maps (N, 3, n)
    through = g.series[:, :, j] * np.einsum("nai,nwi->nwa", maps, x)
    if g.body_node is not None:
        body_side = -np.einsum("nai,nwi->nwa", maps[..., 6:], x[..., 6:])
        through = through - g.body_node[:, :, j] * body_side
    kb = batch.bracket_k[:, None, j]
    local = np.where(kb != 0, through / np.where(kb != 0, kb, 1.0), 0.0)
    return np.einsum("nij,nwj->nwi", batch.mount_rot[:, j], local)
