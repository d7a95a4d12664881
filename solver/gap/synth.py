"""Synthetic measurements with a hidden effect, for tests and demos.

``synthesize(system, effect, noise, seed)`` simulates the tested system with the hidden
effect, adds Gaussian noise of ``noise`` × the channel's RMS magnitude to each of Re and Im
(``noise_std`` in the file is exactly that σ) and writes a ``mountopt.measurement/1`` object
whose ``system`` is the *nominal* system (the workflow is never told the effect).

Hidden effects:

- any library ``effects[]`` entry (added to the system and simulated by the library);
- ``flexible_body`` (named ``body_mode`` by the library, generated richer): the chassis as
  a free-free beam in bending or torsion (:mod:`.beam`), whose first two (``modes``)
  flexible modes are all added, with shape fields at every point, mount and suspension
  corner; the library fits one mode with free participations;
- ``tuned_absorber`` (out of the library): a mass on a spring and damper at a chassis point
  or mount (``at``) along ``direction``, tuned to ``frequency_hz`` with ``damping_ratio``;
- ``force_component`` (out of the library): an extra order-2 force of constant amplitude
  ``amplitude`` N (times ``(f/reference_hz)^exponent``, default exponent 0, where the
  library's force components grow as speed²) along ``direction`` at ``position`` on the
  powertrain, with phase ``phase_deg``.

The responses of the richer models come from the library's matrices plus the extra terms,
solved here with numpy (``solve_augmented``); without extra terms this reproduces
``models.channels.simulate_channels`` to round-off (tests/test_gap_synth.py).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from models.channels import ChannelSpec, channels_from_response
from models.layout import batch_from_spec
from models.response import idle_impedance
from models.rigid import point_map
from models.effect_specs import EFFECT_TYPES
from models.mount_specs import RodMount
from models.system import parse_system

from .beam import beam_body_modes

OUT_OF_LIBRARY = ("tuned_absorber", "force_component")
RICHER = {"flexible_body": "body_mode"}
DEFAULT_RPM = np.linspace(600.0, 1200.0, 61)


def default_channels(spec, compact: bool = False) -> list[dict]:
    """A usual in-vehicle channel set.

    Full (default): triaxial accelerations at the powertrain side and the body side of every
    mount, the mount forces on every local axis (rods: axial) and triaxial accelerations at
    every chassis point (seat floors). Compact (12 channels for 4 mounts): vertical
    accelerations at both sides of each mount and one force per mount (w or axial).
    """
    out = []
    dirs = "z" if compact else "xyz"
    for m in spec.mounts:
        for d in dirs:
            out.append(
                {
                    "name": f"{m.name}_pt_{d}",
                    "quantity": "acceleration",
                    "body": "powertrain",
                    "point": m.name,
                    "direction": d,
                }
            )
            out.append(
                {
                    "name": f"{m.name}_body_{d}",
                    "quantity": "acceleration",
                    "body": "chassis",
                    "point": m.name,
                    "direction": d,
                }
            )
        axes = ["axial"] if isinstance(m, RodMount) else (["w"] if compact else ["u", "v", "w"])
        for a in axes:
            out.append({"name": f"F_{m.name}_{a}", "quantity": "mount_force", "mount": m.name, "axis": a})
    if not compact:
        for p in spec.points:
            if p.body == "chassis":
                for d in "xyz":
                    out.append(
                        {
                            "name": f"{p.name}_{d}",
                            "quantity": "acceleration",
                            "body": "chassis",
                            "point": p.name,
                            "direction": d,
                        }
                    )
    return out


def _spec_of(ch: dict) -> ChannelSpec:
    if ch["quantity"] == "acceleration":
        return ChannelSpec("acceleration", body=ch["body"], location=ch["point"], direction=ch["direction"])
    return ChannelSpec("mount_force", mount=ch["mount"], axis=ch["axis"])


def solve_augmented(batch, rpm, extra=()):
    """Response of a batch of one with extra terms. ``extra`` is a list of callables
    ``term(omega) -> (dZ (W, n', n'), dF (W, n'))`` on an enlarged coordinate set
    (n' >= n, new coordinates appended); returns x (1, W, n'), tangent."""
    z, f, omega, tangent = idle_impedance(batch, rpm)
    for term in extra:
        dz, df = term(omega)
        m = dz.shape[-1]
        if m > z.shape[-1]:
            zz = np.zeros((len(omega), m, m), dtype=complex)
            zz[:, : z.shape[1], : z.shape[2]] = z
            ff = np.zeros((len(omega), m), dtype=complex)
            ff[:, : f.shape[1]] = f
            z, f = zz, ff
        z[:, :m, :m] += dz
        f[:, :m] += df
    x = np.linalg.solve(z, f[..., None])[..., 0]
    return x[None], tangent


def _location(spec, batch, name):
    points = {p.name: p for p in spec.points}
    if name in points:
        return np.asarray(points[name].position, dtype=float)
    return np.asarray(spec.mount_by_name(name).position, dtype=float)


def simulate_hidden(system: dict, effect: dict | None, channels: list[dict], rpm) -> np.ndarray:
    """Noise-free channel phasors (C, W) of ``system`` with the hidden ``effect``."""
    data = copy.deepcopy(system)
    kind = (effect or {}).get("type")
    specs = [_spec_of(c) for c in channels]
    if effect is None or kind in EFFECT_TYPES or kind == "flexible_body":
        if effect is not None and kind == "flexible_body":  # the beam's modes, simulated by the library
            data["effects"] = list(data.get("effects", [])) + beam_body_modes(parse_system(data), effect)
        elif effect is not None:
            data["effects"] = list(data.get("effects", [])) + [effect]
        batch = batch_from_spec(parse_system(data))
        x, tangent = solve_augmented(batch, rpm)
        return channels_from_response(batch, specs, rpm, x, tangent)[0]
    spec = parse_system(data)
    batch = batch_from_spec(spec)
    n = 12 + batch.mode_freq.shape[1]
    if kind == "tuned_absorber":
        pos = _location(spec, batch, effect["at"])
        e = np.asarray(effect.get("direction", [0, 0, 1]), dtype=float)
        e = e / np.linalg.norm(e)
        ma = float(effect["mass"])
        wa = 2 * math.pi * float(effect["frequency_hz"])
        ka, ca = ma * wa**2, 2 * float(effect["damping_ratio"]) * ma * wa
        b = np.zeros(n + 1)
        b[6:12] = -e @ point_map(pos - batch.cg_c[0])
        b[n] = 1.0

        def absorber(omega):
            dz = (ka + 1j * omega * ca)[:, None, None] * np.outer(b, b)[None]
            dz[:, n, n] -= omega**2 * ma
            return dz.astype(complex), np.zeros((len(omega), n + 1), dtype=complex)

        x, tangent = solve_augmented(batch, rpm, [absorber])
    elif kind == "force_component":
        pos = np.asarray(effect["position"], dtype=float)
        e = np.asarray(effect["direction"], dtype=float)
        e = e / np.linalg.norm(e)
        gen = point_map(pos - batch.cg_p[0]).T @ e  # (6,)
        amp = float(effect["amplitude"]) * np.exp(1j * math.radians(float(effect.get("phase_deg", 0.0))))
        expo, ref = float(effect.get("exponent", 0.0)), float(effect.get("reference_hz", 30.0))

        def force(omega):
            df = np.zeros((len(omega), n), dtype=complex)
            df[:, :6] = (amp * (omega / (2 * math.pi) / ref) ** expo)[:, None] * gen[None]
            return np.zeros((len(omega), n, n), dtype=complex), df

        x, tangent = solve_augmented(batch, rpm, [force])
    else:
        raise ValueError(
            f"effect.type: unknown hidden effect {kind!r} (library: {', '.join(EFFECT_TYPES)}; "
            f"also flexible_body, tuned_absorber, force_component)"
        )
    return channels_from_response(batch, specs, rpm, x, tangent)[0]


def synthesize(
    system: dict,
    effect: dict | None = None,
    *,
    noise: float = 0.02,
    seed: int = 0,
    rpm=None,
    channels: list[dict] | None = None,
    compact: bool = False,
    magnitude_only: tuple[str, ...] = (),
    name: str | None = None,
) -> dict:
    """A ``mountopt.measurement/1`` object (see the module doc); ``noise`` relative (> 0)."""
    if not (noise > 0 and math.isfinite(noise)):
        raise ValueError("noise: must be a finite number > 0")
    spec = parse_system(system)
    rpm = DEFAULT_RPM if rpm is None else np.asarray(rpm, dtype=float)
    channels = channels or default_channels(spec, compact)
    clean = simulate_hidden(system, effect, channels, rpm)
    rng = np.random.default_rng(seed)
    out_channels = []
    for c, ch in enumerate(channels):
        sigma = noise * float(np.sqrt(np.mean(np.abs(clean[c]) ** 2)))
        y = clean[c] + sigma * (rng.standard_normal(len(rpm)) + 1j * rng.standard_normal(len(rpm)))
        entry = dict(ch)
        if ch["name"] in magnitude_only:
            entry["magnitude"] = [float(v) for v in np.abs(y)]
        else:
            entry["re"] = [float(v) for v in y.real]
            entry["im"] = [float(v) for v in y.imag]
        entry["noise_std"] = sigma
        entry["unit"] = "m/s^2" if ch["quantity"] == "acceleration" else "N"
        out_channels.append(entry)
    return {
        "format": "mountopt.measurement/1",
        "name": name or f"synthetic measurement of {spec.name}",
        "notes": f"synthetic (mountopt synth-measurement), relative noise {noise:g}, seed {seed}",
        "system": system,
        "sweep": {"order": 2, "rpm": [float(r) for r in rpm]},
        "channels": out_channels,
    }
