"""The measurement that would tell two rival explanations apart.

Two fitted models that agree on every measured channel within the noise may still differ on
a channel that was not measured, or outside the measured speed range. Both are simulated on
every channel the system allows (triaxial accelerations at both sides of every mount and at
every point, the force of every mount along every local axis) over the measured sweep and an
extended one, and the channels are ranked by how far apart the two predictions are in units
of the noise such a channel would have.

Notes
-----
The noise of an unmeasured channel is taken as the measurement's typical relative noise,
``σ_c = r · rms_w |m_c|`` with ``r`` the median over the measured complex channels of
``mean_w σ / rms_w |y|``. The separation of channel c at speed w is
``s_cw = |m_a − m_b| / σ_c``; a channel's score is ``sqrt(Σ_w s_cw²)`` over the measured sweep
(the same test, one more sensor) and, separately, over the extended sweep.
"""

from __future__ import annotations

import numpy as np

from models.channels import ChannelSpec, simulate_channels
from models.layout import batch_from_spec
from models.mount_specs import RodMount
from models.system import SystemSpec

from .residuals import Target

#: The extended sweep, rpm: idle to the speeds of a drive-away test (order 2: 17-100 Hz).
EXTENDED_RPM = (500.0, 3000.0)
SEPARATION_SIGMA = 3.0  # a speed range is reported where the predictions differ by this many σ


def candidate_channels(spec: SystemSpec) -> list[tuple[str, ChannelSpec]]:
    """Every channel the system can carry, named as a test engineer would place it."""
    out: list[tuple[str, ChannelSpec]] = []
    for m in spec.mounts:
        for body in ("powertrain", "chassis"):
            for d in "xyz":
                out.append(
                    (f"{m.name} {body} side, {d}", ChannelSpec("acceleration", body=body, location=m.name, direction=d))
                )
        axes = ("axial",) if isinstance(m, RodMount) else ("u", "v", "w")
        for a in axes:
            out.append((f"{m.name} force, {a}", ChannelSpec("mount_force", mount=m.name, axis=a)))
    for p in spec.points:
        for d in "xyz":
            out.append(
                (f"{p.name} ({p.body}), {d}", ChannelSpec("acceleration", body=p.body, location=p.name, direction=d))
            )
    return out


def _relative_noise(target: Target) -> float:
    cx = ~target.mag
    if not cx.any():
        cx = np.ones_like(target.mag)
    rms = np.sqrt(np.mean(np.abs(target.data[cx]) ** 2, axis=1))
    return float(np.median(target.sigma[cx].mean(axis=1) / np.maximum(rms, 1e-300)))


def _speed_range(rpm: np.ndarray, s: np.ndarray) -> list[float] | None:
    """The contiguous rpm range around the largest separation where it exceeds SEPARATION_SIGMA."""
    k = int(np.argmax(s))
    if s[k] < SEPARATION_SIGMA:
        return None
    lo = hi = k
    while lo > 0 and s[lo - 1] >= SEPARATION_SIGMA:
        lo -= 1
    while hi < len(s) - 1 and s[hi + 1] >= SEPARATION_SIGMA:
        hi += 1
    return [float(rpm[lo]), float(rpm[hi])]


def discriminating_measurements(target: Target, spec_a: SystemSpec, spec_b: SystemSpec, top: int = 3) -> dict:
    """Where the rival models ``spec_a`` and ``spec_b`` differ most.

    Returns ``{"in_sweep": [...], "extended": [...]}``, each the ``top`` channels, best
    first, as ``{"channel", "measured", "separation_sigma", "rpm_range"}``: the score
    ``sqrt(Σ_w s²)`` over the measured sweep (``in_sweep``) or over ``EXTENDED_RPM`` with the
    measured sweep's step (``extended``), whether the channel was measured, and the speed range
    where the predictions differ by more than ``SEPARATION_SIGMA`` noise levels.
    """
    chans = candidate_channels(spec_a)
    specs = [c for _, c in chans]
    measured = {(s.quantity, s.body, s.location, s.direction, s.mount, s.axis) for s in target.specs}
    r = _relative_noise(target)
    rpm = np.asarray(target.rpm, dtype=float)
    step = float(np.median(np.diff(rpm))) if len(rpm) > 1 else 10.0
    wide = np.arange(min(EXTENDED_RPM[0], rpm[0]), max(EXTENDED_RPM[1], rpm[-1]) + step / 2, step)
    out: dict[str, list] = {}
    for key, grid in (("in_sweep", rpm), ("extended", wide)):
        m_a = simulate_channels(batch_from_spec(spec_a), specs, grid)[0]
        m_b = simulate_channels(batch_from_spec(spec_b), specs, grid)[0]
        scale = np.sqrt(0.5 * (np.mean(np.abs(m_a) ** 2, axis=1) + np.mean(np.abs(m_b) ** 2, axis=1)))
        sigma = np.maximum(r * scale, 1e-300)[:, None]
        sep = np.abs(m_a - m_b) / sigma  # (C, W)
        score = np.sqrt(np.sum(sep**2, axis=1))
        rows = []
        for c in np.argsort(-score)[:top]:
            s = specs[c]
            rows.append(
                {
                    "channel": chans[c][0],
                    "measured": (s.quantity, s.body, s.location, s.direction, s.mount, s.axis) in measured,
                    "separation_sigma": float(score[c]),
                    "rpm_range": _speed_range(grid, sep[c]),
                }
            )
        out[key] = rows
    return out
