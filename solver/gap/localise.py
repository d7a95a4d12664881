"""Where the gap lies: normalised residuals summarised per channel, frequency band, side
(powertrain accelerations, chassis accelerations, mount forces) and mount, and the in-situ
complex stiffness of mounts whose force and both-side accelerations were measured.

Figures
-------
- ``chi2_per_dof``: Σ residual² / degrees of freedom (2 per rpm for a phasor, 1 for a
  magnitude); about 1 where the model agrees within the noise.
- ``db_error``: RMS over the rpm points of ``20·log10(|model| / |measured|)``, dB.
- ``excess``: χ² − dof, the part of the misfit that the noise does not explain; the
  ranking of channels, bands, sides and mounts uses it.

In-situ stiffness
-----------------
For a mount force F along local axis a (unit vector e_a in global axes) with triaxial
accelerations at the powertrain side a_p and the body side a_c of the same mount:
relative displacement ``d = e_aᵀ (a_p − a_c) / (−ω²)`` and ``k = F / d`` per rpm. It is
compared with the model's ``models.mounts.dynamic_stiffness`` of that axis (with the
system's effects). The 1-σ relative uncertainty of |k| is ``sqrt((σ_F/|F|)² + (σ_d/|d|)²)``
by linear propagation; the summary is the inverse-variance weighted mean of the ratio
|k_meas|/|k_model| and of the loss-angle difference.
"""

from __future__ import annotations

import numpy as np

from models.channels import MOUNT_AXES
from models.excitation import ORDER, engine_speed_rad
from models.layout import batch_from_spec
from models.mounts import dynamic_stiffness
from models.statics import idle_point

from .residuals import SMOOTH_ALPHA, Target, runs_z, smooth_structure

N_BANDS = 3


def bands(freq_hz: np.ndarray, n: int = N_BANDS) -> list[tuple[str, np.ndarray]]:
    """Split the sweep into n bands of equal width in frequency: (label, bool mask)."""
    edges = np.linspace(freq_hz.min(), freq_hz.max(), n + 1)
    out = []
    for b in range(n):
        mask = (freq_hz >= edges[b]) & ((freq_hz < edges[b + 1]) if b < n - 1 else (freq_hz <= edges[b + 1]))
        out.append((f"{edges[b]:.1f}-{edges[b + 1]:.1f} Hz", mask))
    return out


def db_error(target: Target, model: np.ndarray) -> np.ndarray:
    """20·log10(|model|/|measured|) per channel and rpm (C, W); model (C, W)."""
    meas = np.abs(target.data)
    mod = np.abs(model)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 20 * np.log10(np.maximum(mod, 1e-300) / np.maximum(meas, 1e-300))
    return out


def gap_table(target: Target, model: np.ndarray) -> dict:
    """Per channel × band: χ²/dof and RMS dB error; model (C, W)."""
    chi = target.chi2_map(model[None])[0]
    dof = target.dof_cw
    db = db_error(target, model)
    bl = bands(target.measurement.frequency_hz)
    rows = []
    for c, name in enumerate(target.names):
        per_band = {
            label: {
                "chi2_per_dof": float(chi[c, mask].sum() / dof[c, mask].sum()),
                "db_error": float(np.sqrt(np.mean(db[c, mask] ** 2))),
            }
            for label, mask in bl
        }
        rows.append(
            {
                "channel": name,
                "chi2_per_dof": float(chi[c].sum() / dof[c].sum()),
                "db_error": float(np.sqrt(np.mean(db[c] ** 2))),
                "bands": per_band,
            }
        )
    totals = {
        label: {
            "chi2_per_dof": float(chi[:, mask].sum() / dof[:, mask].sum()),
            "db_error": float(np.sqrt(np.mean(db[:, mask] ** 2))),
        }
        for label, mask in bl
    }
    return {"channels": rows, "bands": totals, "band_labels": [b[0] for b in bl]}


def _group_stats(chi, dof, mask_c) -> dict:
    c2, d = float(chi[mask_c].sum()), float(dof[mask_c].sum())
    return {"chi2_per_dof": c2 / d if d else float("nan"), "excess": c2 - d, "dof": int(d)}


def localise(target: Target, model: np.ndarray, n_parameters: int = 0) -> dict:
    """Summary of the gap between ``model`` (C, W) and the measurement."""
    meas = target.measurement
    chi = target.chi2_map(model[None])[0]
    dof = target.dof_cw.astype(float)
    chi2 = float(chi.sum())
    nu = target.n - target.nuisance - n_parameters
    re, im = target.residual_parts(model[None])
    z_runs, z_ch = runs_z(re[0], im[0], target.mag)
    p_smooth, smooth_chi2, smooth_p = smooth_structure(re[0], im[0], target.mag, meas.frequency_hz)
    channels = [
        {
            "channel": n,
            **_group_stats(chi, dof, np.arange(len(target.names)) == c),
            "runs_z": float(z_ch[c]),
            "smooth_chi2": float(smooth_chi2[c]),
            "smooth_p": float(smooth_p[c]),
        }
        for c, n in enumerate(target.names)
    ]
    groups = np.array([c.group for c in meas.channels])
    sides = {g: _group_stats(chi, dof, groups == g) for g in ("powertrain", "chassis", "mount") if (groups == g).any()}
    owners = np.array([c.mount or "" for c in meas.channels])
    mounts = {m.name: _group_stats(chi, dof, owners == m.name) for m in meas.system.mounts if (owners == m.name).any()}
    band_stats = {}
    for label, mask in bands(meas.frequency_hz):
        c2, d = float(chi[:, mask].sum()), float(dof[:, mask].sum())
        band_stats[label] = {"chi2_per_dof": c2 / d, "excess": c2 - d, "dof": int(d)}
    rank = lambda d: sorted(d, key=lambda k: -d[k]["excess"])
    worst = sorted(channels, key=lambda r: -r["excess"])
    return {
        "chi2": chi2,
        "nu": int(nu),
        "reduced_chi2": chi2 / max(nu, 1),
        "runs_z": z_runs,
        "smooth_p": p_smooth,
        "structured_channels": [
            n for c, n in enumerate(target.names) if smooth_p[c] * len(target.names) < SMOOTH_ALPHA
        ],
        "channels": channels,
        "sides": sides,
        "mounts": mounts,
        "bands": band_stats,
        "where": {
            "channels": [r["channel"] for r in worst[:5] if r["excess"] > 0],
            "bands": [b for b in rank(band_stats) if band_stats[b]["excess"] > 0],
            "side": rank(sides)[0] if sides else None,
            "mount": rank(mounts)[0] if mounts else None,
        },
    }


def in_situ_stiffness(target: Target, spec) -> list[dict]:
    """Mount stiffness from force and both-side accelerations, against the model (see doc)."""
    meas = target.measurement
    batch = batch_from_spec(spec)
    tangent = idle_point(batch).tangent[:, 0]
    omega = ORDER * engine_speed_rad(meas.rpm)
    k_model = dynamic_stiffness(batch, tangent, omega[None])[0]  # (W, m, 3)
    names = list(batch.names.mounts)
    index = {}
    for c, ch in enumerate(meas.channels):
        s = ch.spec
        if s.quantity == "acceleration" and ch.mount is not None and not ch.magnitude_only:
            index[(s.location, s.body, s.direction)] = c
    out = []
    for c, ch in enumerate(meas.channels):
        s = ch.spec
        if s.quantity != "mount_force" or ch.magnitude_only or s.mount is None or s.axis is None:
            continue
        need = [(s.mount, b, d) for b in ("powertrain", "chassis") for d in "xyz"]
        if not all(k in index for k in need):
            continue
        j, a = names.index(s.mount), MOUNT_AXES[s.axis]
        e = batch.mount_rot[0, j][:, a]
        ap = np.stack([target.data[index[(s.mount, "powertrain", d)]] for d in "xyz"])
        ac = np.stack([target.data[index[(s.mount, "chassis", d)]] for d in "xyz"])
        sp = np.stack([target.sigma[index[(s.mount, "powertrain", d)]] for d in "xyz"])
        sc = np.stack([target.sigma[index[(s.mount, "chassis", d)]] for d in "xyz"])
        d = (e @ (ap - ac)) / (-(omega**2))
        sd = np.sqrt(e**2 @ (sp**2 + sc**2)) / omega**2
        force = target.data[c]
        # a zero force or deflection (a dead channel) leaves k undefined there: weight 0
        defined = (np.abs(force) > 0) & (np.abs(d) > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(defined, force / d, np.nan)
            rel = np.where(defined, np.sqrt((target.sigma[c] / np.abs(force)) ** 2 + (sd / np.abs(d)) ** 2), np.inf)
        km = k_model[:, j, a]
        ratio = np.abs(k) / np.abs(km)
        dloss = np.degrees(np.angle(k) - np.angle(km))
        w = np.where(defined, 1.0 / np.maximum(rel, 1e-6) ** 2, 0.0)
        total = float(np.sum(w))
        out.append(
            {
                "mount": s.mount,
                "axis": s.axis,
                "channel": ch.name,
                "rpm": meas.rpm.tolist(),
                "k_measured_re": k.real.tolist(),
                "k_measured_im": k.imag.tolist(),
                "k_model_re": km.real.tolist(),
                "k_model_im": km.imag.tolist(),
                "relative_std": rel.tolist(),
                "magnitude_ratio": float(np.sum(w * np.nan_to_num(ratio)) / total) if total else None,
                "magnitude_ratio_std": float(1 / np.sqrt(total)) if total else None,
                "loss_angle_difference_deg": float(np.sum(w * np.nan_to_num(dloss)) / total) if total else None,
                "loss_angle_difference_std_deg": float(np.degrees(1 / np.sqrt(total))) if total else None,
                "reliable": bool(total and np.median(rel) < 0.3),
            }
        )
    return out
