#!/usr/bin/env python3
"""Clean-room test-data generator for the model-gap tool.

    python generate.py --out DIR [--seed 20261223] [--limit N] [--jobs 2]

Writes DIR/case_NNNN.json (``mountopt.measurement/1``, the ``system`` field is the NOMINAL
vehicle inline) and DIR/manifest.json.  Each case draws a hidden truth (a list of physical
effects) from the prior below, simulates it with ``forward.py`` (independent of the project
code), adds Gaussian noise and writes the file.  Deterministic for a given seed: every case
has its own random stream ``default_rng([seed, case_number])``, so ``--limit`` and ``--jobs``
do not change the content of a case.

Units: SI inside (m, kg, N, N/m, rad, s); frequencies in Hz; rpm for the sweep.
See README.md for the prior, the channel set and the manifest fields.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", ".."))  # the repository, for tests/reference

import forward as fw  # noqa: E402
from tests.reference import design_md as ref  # noqa: E402

RPM = np.arange(600.0, 1200.0 + 1e-9, 10.0)  # 61 values, order 2 -> 20..40 Hz
ORDER = 2
VEHICLES = ("fwd-diesel-i4", "rwd-petrol-i4")

LIBRARY_TYPES = (
    "mount_stiffness_scale",
    "frequency_stiffening",
    "damping",
    "hydraulic_mount",
    "bracket_compliance",
    "powertrain_inertia",
    "excitation",
    "extra_path",
    "body_mode",
)
OOL_FAMILIES = ("resonator_chassis", "resonator_powertrain", "force_power_law", "force_delay")

# Case plan: (class, family, count).  265 cases in all.
PLAN = (
    [("null", "null", 32)]
    + [("library", t, 21) for t in LIBRARY_TYPES]
    + [("library", "two_effects", 16)]
    + [("out_of_library", f, 7) for f in OOL_FAMILIES]
)


# ------------------------------------------------------------------------------------------
# Small helpers
# ------------------------------------------------------------------------------------------


def log_uniform(rng, lo, hi):
    """One draw, log-uniform on [lo, hi] (lo, hi > 0)."""
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def signed_log_factor(rng, lo, hi):
    """A factor exp(±|x|) with |x| log-uniform so that the factor's distance from 1 spans
    [lo, hi] (e.g. lo=1.02, hi=2.5 gives factors in [0.4, 0.98] U [1.02, 2.5])."""
    mag = log_uniform(rng, math.log(lo), math.log(hi))
    return float(math.exp(mag if rng.random() < 0.5 else -mag))


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def to_jsonable(x):
    """numpy -> plain Python, recursively."""
    if isinstance(x, dict):
        return {k: to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def g7(x):
    """Round to 7 significant digits for compact files (far below the noise)."""
    return float(f"{x:.7g}")


class Vehicle:
    """Nominal vehicle facts used by the prior (names, kinds, geometry)."""

    def __init__(self, name):
        self.name = name
        with open(os.path.join(HERE, "vehicles", name + ".json")) as fh:
            self.system = json.load(fh)
        s = self.system
        self.mounts = [m["name"] for m in s["mounts"]]
        self.kind = {m["name"]: m["kind"] for m in s["mounts"]}
        self.rubber = [m for m in self.mounts if self.kind[m] == "rubber"]
        self.pos = {m["name"]: np.asarray(m["position"], float) for m in s["mounts"]}
        self.cg_p = np.asarray(s["powertrain"]["cg"], float)
        self.cg_c = np.asarray(s["chassis"]["cg"], float)
        self.m_p = float(s["powertrain"]["mass"])
        self.m_c = float(s["chassis"]["mass"])
        self.J_p = np.asarray(s["powertrain"]["inertia"], float)
        self.J_c = np.asarray(s["chassis"]["inertia"], float)
        self.points = [p for p in s["points"] if p.get("body", "chassis") == "chassis"]
        xs = [c["position"][0] for c in s["suspension"]]
        self.x_front = max(xs) + 0.85  # front bumper beam, m
        self.x_rear = min(xs) - 0.95  # rear end, m
        nom = fw.Forward(s)
        self.nominal_tangents = nom.tangents
        self.nominal_dyn = {
            mt.name: mt.beta * kt for mt, kt in zip(nom.mounts, nom.tangents)
        }  # beta*k_t per local axis, N/m


# ------------------------------------------------------------------------------------------
# Prior: one draw per library type.  Each returns (effects, expected_entry, main, variant).
# ------------------------------------------------------------------------------------------


def draw_mount_stiffness_scale(rng, V):
    """Force-law scale (k0 and fmax) on one mount or on all rubber mounts, all local axes or
    one.  Reason: rubber hardness/compound batch, ageing, preload, wrong catalogue value."""
    s = signed_log_factor(rng, 1.02, 2.5)
    compound = rng.random() < 0.35
    per_axis = rng.random() < 0.4
    if compound:
        mounts = list(V.rubber)
        target = "compound"
    else:
        m = str(rng.choice(V.mounts))
        mounts, target = [m], m
        if V.kind[m] == "rod":
            per_axis = False
    axis = str(rng.choice(["u", "v", "w"])) if per_axis else None
    effects = []
    for m in mounts:
        if V.kind[m] == "rod":
            sc = [s]
        else:
            sc = [s if (axis is None or a == axis) else 1.0 for a in "uvw"]
        effects.append({"kind": "mount_scale", "mount": m, "scales": sc})
    exp = {"type": "mount_stiffness_scale", "target": target, "mounts": mounts, "axis": axis}
    variant = f"{'compound' if compound else 'single'}-{'axis' if axis else 'isotropic'}"
    return effects, exp, {"name": "scale", "value": s}, variant


def _mount_group(rng, V, p_compound=0.4):
    if rng.random() < p_compound:
        if rng.random() < 0.7 or len(V.rubber) == len(V.mounts):
            return "compound", list(V.rubber)
        return "compound", list(V.mounts)
    m = str(rng.choice(V.mounts))
    return m, [m]


def draw_frequency_stiffening(rng, V):
    """Dynamic stiffness magnitude rising with frequency, equal to the model at an anchor
    frequency f_a in 5..100 Hz (where the catalogue value was measured).  Laws: fractional
    Zener (causal; adds its own loss angle) or a power law |k| ~ f^p (phase unchanged).
    Reason: rubber viscoelasticity (filled elastomers stiffen ~10-40 % per decade)."""
    target, mounts = _mount_group(rng, V)
    anchor = log_uniform(rng, 5.0, 100.0)
    if rng.random() < 0.6:
        law = {
            "type": "fractional_zener",
            "anchor_hz": anchor,
            "f_relax_hz": log_uniform(rng, 3.0, 300.0),
            "alpha": float(rng.uniform(0.2, 0.8)),
            "k_ratio": log_uniform(rng, 1.15, 4.0),
        }
    else:
        law = {"type": "power", "anchor_hz": anchor, "p": log_uniform(rng, 0.01, 0.35)}
    ratio = abs(fw.stiffening_ratio(2 * math.pi * 40.0, law) / fw.stiffening_ratio(2 * math.pi * 20.0, law))
    effects = [{"kind": "stiffening", "mounts": mounts, "law": law}]
    exp = {"type": "frequency_stiffening", "target": target, "mounts": mounts, "axis": None}
    return effects, exp, {"name": "stiffening_ratio", "value": float(ratio)}, law["type"]


def draw_damping(rng, V):
    """Loss angle differs from the model (storage stiffness unchanged): tan(phi) replaced.
    |delta| log-uniform 0.4..12 deg, true loss angle kept in [0.5, 30] deg.
    Reason: compound damping, temperature, amplitude dependence at the test level."""
    target, mounts = _mount_group(rng, V)
    phis = [float(m["loss_angle_deg"]) for m in V.system["mounts"] if m["name"] in mounts]
    d = log_uniform(rng, 0.4, 12.0)
    sign = 1.0 if rng.random() < 0.6 else -1.0
    if sign < 0 and min(phis) - d < 0.5:
        sign = 1.0
    d = sign * d
    effects = [{"kind": "loss_angle", "mounts": mounts, "delta_deg": d}]
    exp = {"type": "damping", "target": target, "mounts": mounts, "axis": None}
    return effects, exp, {"name": "loss_angle_delta_deg", "value": d}, "compound" if target == "compound" else "single"


def hydraulic_resonance(V, eff):
    """Frequency (Hz) of the peak loss angle of the total w-axis stiffness of the hydromount
    (rubber beta*k_t*(1+i eta) + fluid path), searched on 1..200 Hz."""
    m = next(x for x in V.system["mounts"] if x["name"] == eff["mount"])
    f = np.exp(np.linspace(0.0, math.log(200.0), 4000))
    w = 2 * math.pi * f
    kr = V.nominal_dyn[eff["mount"]][eff["axis_index"]] * (1 + 1j * math.tan(math.radians(m["loss_angle_deg"])))
    k = kr + fw.hydraulic_stiffness(w, eff)
    return float(f[np.argmax(np.angle(k))])


def draw_hydraulic_mount(rng, V):
    """A rubber mount is really a hydromount: an inertia-track fluid column in parallel with
    the rubber on the main (w) axis.  Column resonance sqrt((k1+k2)/m)/2pi log-uniform
    10..60 Hz, bulge stiffness k1 = 0.05..1.2 (log-uniform) x the rubber's beta*k_t, bellows k2 = 3..15 % of
    k1, column damping ratio 0.08..0.35.  The model is right at low frequency (fluid path
    adds only k1 k2/(k1+k2) there); a notch then a loss-angle peak appear near resonance."""
    m = str(rng.choice(V.rubber))
    kw = V.nominal_dyn[m][2]
    f_col = log_uniform(rng, 10.0, 60.0)
    k1 = log_uniform(rng, 0.05, 1.2) * kw
    k2 = float(rng.uniform(0.03, 0.15)) * k1
    mass = (k1 + k2) / (2 * math.pi * f_col) ** 2
    zeta = float(rng.uniform(0.08, 0.35))
    c = 2 * zeta * math.sqrt((k1 + k2) * mass)
    eff = {"kind": "hydraulic", "mount": m, "axis_index": 2, "k1": k1, "k2": k2, "m": mass, "c": c,
           "column_hz": f_col, "column_zeta": zeta}
    f_res = hydraulic_resonance(V, eff)
    exp = {"type": "hydraulic_mount", "target": m, "mounts": [m], "axis": "w"}
    return [eff], exp, {"name": "resonance_hz", "value": f_res}, "w-axis"


def draw_bracket_compliance(rng, V):
    """A flexible bracket (mass 0.3..2.5 kg, loss factor 0.01..0.05) in series between the
    mount's rubber and the chassis.  Smallest local stiffness log-uniform 3e5..1e7 N/m;
    isotropic or per-axis (other axes x1..6).  Rods: axial only.
    Reason: cast/pressed brackets and subframe arms are only 2..50x stiffer than the rubber."""
    m = str(rng.choice(V.mounts))
    kmin = log_uniform(rng, 3e5, 1e7)
    if V.kind[m] == "rod":
        k = [kmin]
        variant = "rod-axial"
    elif rng.random() < 0.5:
        k = [kmin] * 3
        variant = "isotropic"
    else:
        f = [log_uniform(rng, 1.0, 6.0) for _ in range(3)]
        f[int(rng.integers(3))] = 1.0
        k = [kmin * x for x in f]
        variant = "per-axis"
    eff = {"kind": "bracket", "mount": m, "k": k, "eta": float(rng.uniform(0.01, 0.05)),
           "node_mass": float(rng.uniform(0.3, 2.5))}
    exp = {"type": "bracket_compliance", "target": m, "mounts": [m], "axis": None}
    return [eff], exp, {"name": "min_stiffness", "value": float(min(k))}, variant


def inertia_ratio(J_nom, J_true):
    """Along the nominal principal axes e_i: e_i^T J_true e_i / lambda_i, the one with the
    largest |ln| (the main quantity of inertia-only truths)."""
    lam, E = np.linalg.eigh(J_nom)
    r = np.array([E[:, i] @ J_true @ E[:, i] / lam[i] for i in range(3)])
    return float(r[np.argmax(np.abs(np.log(r)))])


def draw_powertrain_inertia(rng, V):
    """Powertrain mass properties differ.  'inertia': principal moments x exp(U(-a, a)),
    a log-uniform 0.01..0.4, axes rotated by 0..8 deg (same mass and CG).  'point_mass': an
    unmodelled (or double-counted) lump of ±0.5..20 % of the mass, anywhere in a 0.4 m cube
    around the CG (changes mass, CG and inertia consistently; docs/physics.md point-mass form).
    The true body is checked physical: positive definite, triangle inequality."""
    for _ in range(100):
        if rng.random() < 0.6:
            a = log_uniform(rng, 0.01, 0.4)
            eff = {"kind": "powertrain_inertia",
                   "inertia": {"principal_factors": np.exp(rng.uniform(-a, a, 3)).tolist(),
                               "rotation_axis": random_unit(rng).tolist(),
                               "rotation_deg": float(rng.uniform(0.0, 8.0))},
                   "point_mass": None}
            variant = "inertia"
        else:
            dm = V.m_p * signed_log_factor(rng, 1.005, 1.2) - V.m_p
            eff = {"kind": "powertrain_inertia", "inertia": None,
                   "point_mass": {"mass": float(dm), "offset": rng.uniform(-0.2, 0.2, 3).tolist()}}
            variant = "point_mass"
        M, J, m_t, c = fw.powertrain_mass_matrix(V.system["powertrain"], eff)
        if np.linalg.eigvalsh(M)[0] > 0 and fw.physical_rigid_body(J):
            break
    eff["derived"] = {"mass": m_t, "cg_offset": c.tolist(), "inertia_cg": J.tolist()}
    if variant == "inertia":
        main = {"name": "inertia_ratio", "value": inertia_ratio(V.J_p, J)}
    else:
        main = {"name": "mass_ratio", "value": m_t / V.m_p}
    exp = {"type": "powertrain_inertia", "target": None, "mounts": [], "axis": None}
    return [eff], exp, main, variant


def draw_excitation(rng, V):
    """Order-2 gas torque amplitude x s (same Omega-independent law, same phase), s in
    [0.4, 0.98] U [1.02, 2.5].  Reason: calibration, combustion phasing, fuel quality."""
    s = signed_log_factor(rng, 1.02, 2.5)
    eff = {"kind": "gas_torque", "scale": s, "phase_delta_deg": 0.0}
    exp = {"type": "excitation", "target": None, "mounts": [], "axis": None}
    return [eff], exp, {"name": "gas_torque_scale", "value": s}, "scale"


def draw_extra_path(rng, V):
    """An unmodelled spring (loss factor 0.05..0.3) between powertrain and chassis at a point
    of the powertrain envelope (exhaust hanger, hoses, gear-shift cable, harness).  Largest
    axis stiffness log-uniform 5e3..3e5 N/m; isotropic or one dominant axis (others x0.03..0.5).
    Installed at the loaded position (no static preload)."""
    pos = V.cg_p + np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3)])
    kmax = log_uniform(rng, 5e3, 3e5)
    if rng.random() < 0.4:
        k = [kmax] * 3
        variant = "isotropic"
    else:
        k = [kmax * log_uniform(rng, 0.03, 0.5) for _ in range(3)]
        k[int(rng.integers(3))] = kmax
        variant = "dominant-axis"
    eff = {"kind": "extra_path", "position": pos.tolist(), "k": k, "eta": float(rng.uniform(0.05, 0.3))}
    exp = {"type": "extra_path", "target": None, "mounts": [], "axis": None}
    return [eff], exp, {"name": "k_max", "value": kmax}, variant


def draw_body_mode(rng, V):
    """One flexible-chassis mode in or near the band: first vertical bending or first torsion
    of a free-free beam along x spanning the body (front/rear ends from the suspension
    geometry), frequency log-uniform 15..80 Hz, damping ratio 0.01..0.05.  Bending beam mass
    0.4..1.0 x the chassis mass (modal mass 1/4 of it, end-normalised shape); torsion modal
    inertia 0.5 x (0.5..1.2) x J_xx.  Reason: body-in-white bending/torsion, subframe modes."""
    f = log_uniform(rng, 15.0, 80.0)
    bending = rng.random() < 0.6
    eff = {"kind": "flex_chassis", "x_front": V.x_front, "length": V.x_front - V.x_rear,
           "axis_z": float(V.cg_c[2]), "f_bend1_hz": f, "f_tors1_hz": f,
           "n_bending": 1 if bending else 0, "n_torsion": 0 if bending else 1,
           "bending_mass": float(rng.uniform(0.4, 1.0)) * V.m_c,
           "torsion_inertia": float(rng.uniform(0.5, 1.2)) * float(V.J_c[0, 0]),
           "zeta": float(rng.uniform(0.01, 0.05))}
    exp = {"type": "body_mode", "target": None, "mounts": [], "axis": None}
    return [eff], exp, {"name": "frequency_hz", "value": f}, "bending" if bending else "torsion"


DRAW = {
    "mount_stiffness_scale": draw_mount_stiffness_scale,
    "frequency_stiffening": draw_frequency_stiffening,
    "damping": draw_damping,
    "hydraulic_mount": draw_hydraulic_mount,
    "bracket_compliance": draw_bracket_compliance,
    "powertrain_inertia": draw_powertrain_inertia,
    "excitation": draw_excitation,
    "extra_path": draw_extra_path,
    "body_mode": draw_body_mode,
}


# ------------------------------------------------------------------------------------------
# Out-of-library truths (expected = [])
# ------------------------------------------------------------------------------------------


def nominal_inertia_force(V, rpm):
    """|4 m_rec r lambda Omega^2| at rpm (N), the model's order-2 free force."""
    e = V.system["engine"]
    Om = 2 * math.pi * rpm / 60.0
    return 4 * e["reciprocating_mass"] * e["crank_radius"] * e["rod_ratio"] * Om**2


def draw_ool(rng, V, family):
    """Resonators tuned inside 20..40 Hz, or an extra order-2 force with a non-Omega^2 law /
    a frequency-dependent delay.  Returns (effects, variant)."""
    if family == "resonator_chassis":
        # battery, radiator pack, spare wheel, exhaust silencer on a soft mount (body side)
        pos = [rng.uniform(V.x_rear + 0.3, V.x_front - 0.2), rng.uniform(-0.7, 0.7), rng.uniform(0.3, 1.1)]
        d = np.eye(3)[int(rng.integers(3))] if rng.random() < 0.7 else random_unit(rng)
        eff = {"kind": "resonator", "body": "chassis", "position": pos, "direction": d.tolist(),
               "mass": log_uniform(rng, 2.0, 30.0), "f_hz": float(rng.uniform(20.0, 40.0)),
               "zeta": float(rng.uniform(0.02, 0.1))}
        return [eff], "xyz"[int(np.argmax(np.abs(d)))]
    if family == "resonator_powertrain":
        # alternator / AC compressor / pipe bracket resonance on the engine
        pos = V.cg_p + rng.uniform(-0.3, 0.3, 3)
        d = np.eye(3)[int(rng.integers(3))] if rng.random() < 0.7 else random_unit(rng)
        eff = {"kind": "resonator", "body": "powertrain", "position": pos.tolist(), "direction": d.tolist(),
               "mass": log_uniform(rng, 0.5, 6.0), "f_hz": float(rng.uniform(20.0, 40.0)),
               "zeta": float(rng.uniform(0.02, 0.08))}
        return [eff], "xyz"[int(np.argmax(np.abs(d)))]
    # extra order-2 force on the powertrain at a point of its envelope
    pos = V.cg_p + rng.uniform(-0.3, 0.3, 3)
    d = random_unit(rng)
    amp = log_uniform(rng, 0.03, 1.0) * nominal_inertia_force(V, 900.0)
    if family == "force_power_law":
        p = float(rng.choice([0.0, 1.0, 3.0]))  # belt/accessory drive, unbalanced pulley...
        delay = 0.0
        variant = f"Omega^{p:g}"
    else:
        p = float(rng.choice([0.0, 2.0]))
        delay = log_uniform(rng, 3e-3, 15e-3)  # s: a transport/filter delay
        variant = f"Omega^{p:g}-delay"
    eff = {"kind": "extra_force", "position": pos.tolist(), "direction": d.tolist(), "amp_ref": amp,
           "rpm_ref": 900.0, "power": p, "phase_deg": float(rng.uniform(-180, 180)), "delay_s": delay}
    return [eff], variant


# ------------------------------------------------------------------------------------------
# Channels
# ------------------------------------------------------------------------------------------


def channel_specs(rng, V, coordinate_points):
    """Usual in-vehicle set.  Returns (forward specs, file channel headers).

    Triax x, y, z at the powertrain side and the chassis side of every mount; one force per
    mount (u for rubber, axial for rods); seat floor z and x at the vehicle's chassis points.
    With coordinate_points, the mount triaxes are given as [x, y, z] at the elastic centre
    plus a placement offset of up to 3 cm (the truth is computed at those coordinates), and
    the seat points as their coordinates."""
    specs, heads = [], []
    for m in V.mounts:
        for body, tag in (("powertrain", "pt"), ("chassis", "ch")):
            xyz = V.pos[m].copy()
            if coordinate_points:
                off = random_unit(rng) * 0.03 * rng.uniform(0.3, 1.0) ** (1 / 3)
                xyz = xyz + off
            for d in "xyz":
                specs.append({"quantity": "acceleration", "body": body, "point_xyz": xyz, "direction": d})
                heads.append({"name": f"{m}_{tag}_{d}", "quantity": "acceleration", "body": body,
                              "point": [g7(v) for v in xyz] if coordinate_points else m, "direction": d,
                              "unit": "m/s^2"})
    for m in V.mounts:
        ax = "axial" if V.kind[m] == "rod" else "u"
        specs.append({"quantity": "mount_force", "mount": m, "axis": ax})
        heads.append({"name": f"{m}_F_{ax}", "quantity": "mount_force", "mount": m, "axis": ax, "unit": "N"})
    for p in V.points:
        xyz = np.asarray(p["position"], float)
        for d in "zx":
            specs.append({"quantity": "acceleration", "body": "chassis", "point_xyz": xyz, "direction": d})
            heads.append({"name": f"{p['name']}_{d}", "quantity": "acceleration", "body": "chassis",
                          "point": [g7(v) for v in xyz] if coordinate_points else p["name"], "direction": d,
                          "unit": "m/s^2"})
    return specs, heads


def simulate(V, effects, specs):
    """(n_channels, n_rpm) complex phasors of the truth."""
    y, _ = fw.Forward(V.system, effects).channels(RPM, specs)
    return y


def chi2(y, y0, sigma):
    return float(np.sum(np.abs(y - y0) ** 2 / sigma[:, None] ** 2))


def chi2_phase_free(y, y0, sigma):
    """min over a common phase psi of sum |y e^{i psi} - y0|^2 / sigma^2."""
    w = 1.0 / sigma[:, None] ** 2
    a = np.sum(w * np.abs(y) ** 2) + np.sum(w * np.abs(y0) ** 2)
    c = np.sum(w * np.conj(y0) * y)
    return float(max(a - 2 * abs(c), 0.0))


# ------------------------------------------------------------------------------------------
# One case
# ------------------------------------------------------------------------------------------


def build_case(seed, number, cls, family, vehicle_name, vehicles):
    """Draw, simulate and serialise one case.  Returns (measurement dict, manifest entry)."""
    rng = np.random.default_rng([seed, number])
    V = vehicles[vehicle_name]
    noise_rel = float(rng.uniform(0.01, 0.05))
    unknown_phase = bool(rng.random() < 0.3)
    coord = bool(rng.random() < 0.3)
    specs, heads = channel_specs(rng, V, coord)
    y0 = simulate(V, [], specs)

    expected, variant = [], None
    main = None
    if cls == "null":
        effects, variant = [], "nominal"
    elif cls == "out_of_library":
        effects, variant = draw_ool(rng, V, family)
    elif family == "two_effects":
        t1, t2 = rng.choice(LIBRARY_TYPES, size=2, replace=False)
        parts = []
        for t in (t1, t2):
            e, x, mn, var = DRAW[str(t)](rng, V)
            parts.append((e, x, mn, var, simulate(V, e, specs)))
        y_alone = [p[4] for p in parts]
        effects = parts[0][0] + parts[1][0]
    else:
        effects, x, main, variant = DRAW[family](rng, V)
        expected = [x]

    y = simulate(V, effects, specs)
    rms = np.sqrt(np.mean(np.abs(y) ** 2, axis=1))
    sigma = noise_rel * rms
    if family == "two_effects":
        # order by the size of each effect alone (signal chi2 against the nominal)
        sizes = [chi2(ya, y0, sigma) for ya in y_alone]
        order = np.argsort(sizes)[::-1]
        parts = [parts[i] for i in order]
        expected = [p[1] for p in parts]
        main = parts[0][2]
        variant = f"{parts[0][1]['type']}+{parts[1][1]['type']}"
        alone = [float(sizes[i]) for i in order]
    noise = sigma[:, None] * (rng.normal(size=y.shape) + 1j * rng.normal(size=y.shape))
    ym = y + noise
    psi = float(rng.uniform(-math.pi, math.pi)) if unknown_phase else 0.0
    ym = ym * np.exp(1j * psi)

    cid = f"case_{number:04d}"
    channels = []
    for h, row, s in zip(heads, ym, sigma):
        ch = dict(h)
        ch["re"] = [g7(v) for v in row.real]
        ch["im"] = [g7(v) for v in row.imag]
        ch["noise_std"] = g7(s)
        channels.append(ch)
    meas = {
        "format": "mountopt.measurement/1",
        "name": f"clean-room {cid} ({V.system['name'].split(',')[0]})",
        "notes": "Synthetic in-vehicle order-2 run-up, clean-room generator (tests/data/gap/cleanroom).",
        "system": copy.deepcopy(V.system),
        "sweep": {"order": ORDER, "rpm": [float(r) for r in RPM]},
        "phase_reference": "unknown" if unknown_phase else "excitation",
        "channels": channels,
    }
    truth = {"effects": effects}
    if family == "two_effects":
        truth["signal_chi2_alone"] = alone
    entry = {
        "id": cid,
        "file": cid + ".json",
        "vehicle": vehicle_name,
        "split": None,
        "class": cls,
        "family": family,
        "variant": variant,
        "noise_rel": noise_rel,
        "phase_reference": meas["phase_reference"],
        "phase_offset_deg": math.degrees(psi),
        "coordinate_points": coord,
        "n_channels": len(channels),
        "n_data": 2 * y.size,
        "signal_chi2": chi2(y, y0, sigma),
        "signal_chi2_phase_free": chi2_phase_free(y, y0, sigma),
        "expected": expected,
        "main": main,
        "truth": truth,
    }
    return to_jsonable(meas), to_jsonable(entry)


# ------------------------------------------------------------------------------------------
# Plan, split, driver
# ------------------------------------------------------------------------------------------


def make_plan(seed):
    """List of (number, class, family, vehicle, split).  Vehicles alternate within a family
    (random start); split is stratified by (class, family): half dev, half test."""
    rng = np.random.default_rng([seed, 999_999])
    plan, number = [], 1
    for cls, fam, count in PLAN:
        start = int(rng.integers(2))
        veh = [VEHICLES[(start + i) % 2] for i in range(count)]
        sp = np.array(["dev"] * (count // 2) + ["test"] * (count - count // 2))
        if count % 2 and rng.random() < 0.5:
            sp = np.array(["dev"] * (count - count // 2) + ["test"] * (count // 2))
        sp = sp[rng.permutation(count)]
        for i in range(count):
            plan.append((number, cls, fam, veh[i], str(sp[i])))
            number += 1
    return plan


def _worker(args):
    seed, out, items = args
    vehicles = {v: Vehicle(v) for v in VEHICLES}
    entries = []
    for number, cls, fam, veh, split in items:
        meas, entry = build_case(seed, number, cls, fam, veh, vehicles)
        entry["split"] = split
        with open(os.path.join(out, entry["file"]), "w") as fh:
            json.dump(meas, fh, separators=(",", ":"))
        entries.append(entry)
    return entries


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--seed", type=int, default=20261223)
    ap.add_argument("--limit", type=int, default=None, help="write only N cases (a seeded, class-mixed subset)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes")
    a = ap.parse_args(argv)
    t0 = time.time()
    os.makedirs(a.out, exist_ok=True)
    plan = make_plan(a.seed)
    if a.limit is not None:
        perm = np.random.default_rng([a.seed, 424242]).permutation(len(plan))
        plan = sorted((plan[i] for i in perm[: a.limit]), key=lambda p: p[0])
    chunks = [plan[i :: max(a.jobs, 1)] for i in range(max(a.jobs, 1))]
    if a.jobs > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(a.jobs) as pool:
            results = pool.map(_worker, [(a.seed, a.out, c) for c in chunks])
    else:
        results = [_worker((a.seed, a.out, chunks[0]))]
    entries = sorted((e for r in results for e in r), key=lambda e: e["id"])
    with open(os.path.join(a.out, "manifest.json"), "w") as fh:
        json.dump(entries, fh, indent=1)
    print(f"wrote {len(entries)} cases to {a.out} in {time.time() - t0:.1f} s")


if __name__ == "__main__":
    main()
