#!/usr/bin/env python3
"""Outside-lab measurement generator for the mountopt model-gap workflow.

Written independently of the mountopt implementation, from the design spec
(docs/physics.md 1-6 and docs/measurement-file.md) only. numpy only, deterministic.

Run from /work/main:
    .venv/bin/python tests/data/gap/external/generate.py

It writes, beside this script, one ``mountopt.measurement/1`` file per case (``A-*.json`` on
examples/fwd-diesel-i4.json, ``B-*.json`` on b-segment-petrol-i4.json in this folder) and
``truth.json`` (the hidden effects, in this lab's terms and, where comparable, in the
library's terms).

Forward model (per docs/physics.md): rigid powertrain (q_p, 6 DOF at its nominal CG) and rigid
chassis (q_c, 6 DOF), plus the extra degrees of freedom the hidden effects need (fluid mass,
bracket node, body-mode coordinate, absorber masses, ...).  Working point by Newton on the
nonlinear mount law with the chassis fixed (weight + idle mean torque), tangent stiffness,
dynamic stiffness beta*k_t*(1 + i tan(phi)), order-2 excitation of an in-line four,
X = Z(omega)^-1 F, accelerations -omega^2 T(r) X, mount forces beta k_t (1+i eta) l.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
G = 9.80665
EXAMPLES = HERE.parents[3] / "examples"          # /work/main/examples


# ------------------------------------------------------------------------------------------
# Geometry helpers
# ------------------------------------------------------------------------------------------

def skew(r):
    r = np.asarray(r, float)
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def tmap(r):
    """3x6 point map T(r) = [I | -skew(r)]."""
    return np.hstack([np.eye(3), -skew(r)])


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def rigid_mass(m, J, d=(0.0, 0.0, 0.0)):
    """6x6 mass matrix about a reference point, CG at offset d from it, J about the CG."""
    S = skew(d)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = np.asarray(J, float) - m * S @ S
    return M


def b3(x):
    a = np.asarray(x, float)
    return np.broadcast_to(a, (3,)).copy() if a.ndim == 0 else a


# ------------------------------------------------------------------------------------------
# System parsing (only what the forward model needs)
# ------------------------------------------------------------------------------------------

class Mount:
    def __init__(self, d):
        self.name = d["name"]
        self.kind = d["kind"]
        self.pos = np.asarray(d["position"], float)
        if self.kind == "rubber":
            u = unit(d["axes"]["u"])
            w = unit(d["axes"]["w"])
            v = np.cross(w, u)
            self.R = np.column_stack([u, v, w])          # 3x3, columns u v w
            self.axes = ["u", "v", "w"]
            self.k0, self.lmax, self.fmax = b3(d["k0"]), b3(d["lmax"]), b3(d["fmax"])
            self.n = b3(d["n"])
        elif self.kind == "rod":
            self.R = unit(d["axis"])[:, None]            # 3x1
            self.axes = ["axial"]
            self.k0 = np.array([float(d["k0"])])
            self.lmax = np.array([float(d["lmax"])])
            self.fmax = np.array([float(d["fmax"])])
            self.n = np.array([float(d["n"])])
        else:
            raise ValueError(f"mount kind {self.kind} not modelled by this lab")
        self.beta = float(d["beta"])
        self.phi = np.broadcast_to(np.radians(np.asarray(d["loss_angle_deg"], float)),
                                   (len(self.axes),)).copy()
        self.a = (self.fmax - self.k0 * self.lmax) / self.lmax ** self.n

    def force(self, l):
        return self.k0 * l + self.a * np.sign(l) * np.abs(l) ** self.n

    def tangent(self, l):
        return self.k0 + self.n * self.a * np.abs(l) ** (self.n - 1)

    def axis_index(self, ax):
        return self.axes.index(ax)


class System:
    def __init__(self, d):
        self.raw = d
        pt, ch = d["powertrain"], d["chassis"]
        self.mp, self.cgp, self.Jp = float(pt["mass"]), np.asarray(pt["cg"], float), np.asarray(pt["inertia"], float)
        self.crank = unit(pt["crank_axis"])
        self.mc, self.cgc, self.Jc = float(ch["mass"]), np.asarray(ch["cg"], float), np.asarray(ch["inertia"], float)
        self.mounts = [Mount(m) for m in d["mounts"]]
        self.mount_by_name = {m.name: m for m in self.mounts}
        self.corners = [(np.asarray(s["position"], float), np.asarray(s["k"], float), np.asarray(s["c"], float))
                        for s in d["suspension"]]
        e = d["engine"]
        self.mrec, self.rcrank, self.lam = float(e["reciprocating_mass"]), float(e["crank_radius"]), float(e["rod_ratio"])
        self.centre, self.cyl = np.asarray(e["centre"], float), unit(e["cylinder_axis"])
        self.tgas, self.tgas_phase = float(e["gas_torque_order2"]), math.radians(float(e.get("gas_torque_phase_deg", 0.0)))
        self.idle_torque = float(e["idle_mean_torque"])
        self.points = {p["name"]: (p["body"], np.asarray(p["position"], float)) for p in d.get("points", [])}


# ------------------------------------------------------------------------------------------
# Working point (docs/physics.md 1-3)
# ------------------------------------------------------------------------------------------

def working_point(sysm: System, Mp, torque, springs=()):
    """Newton on the nonlinear law, chassis fixed.  Returns {mount: local deflection}.
    ``springs``: extra linear springs (position, k xyz) that carry load too (diagnostics)."""
    Kl = np.zeros((6, 6))
    for pos, k in springs:
        T = tmap(np.asarray(pos, float) - sysm.cgp)
        Kl += T.T @ (np.asarray(k, float)[:, None] * T)
    Fext = np.zeros(6)
    Fext += Mp[:, :3] @ (-G * np.array([0.0, 0.0, 1.0]))
    Fext[3:] += torque * sysm.crank
    maps = {m.name: m.R.T @ tmap(m.pos - sysm.cgp) for m in sysm.mounts}   # (d x 6)
    q = np.zeros(6)
    for it in range(200):
        r = Fext - Kl @ q
        K = Kl.copy()
        for m in sysm.mounts:
            A = maps[m.name]
            l = A @ q
            r -= A.T @ m.force(l)
            K += A.T @ (m.tangent(l)[:, None] * A)
        dq = np.linalg.solve(K, r)
        # step halving on the residual norm
        step = 1.0
        for _ in range(30):
            qn = q + step * dq
            rn = Fext - Kl @ qn
            for m in sysm.mounts:
                A = maps[m.name]
                rn -= A.T @ m.force(A @ qn)
            if np.linalg.norm(rn) <= np.linalg.norm(r) * (1 - 1e-4 * step) or np.linalg.norm(r) < 1e-9:
                break
            step *= 0.5
        dl = max(np.max(np.abs(maps[m.name] @ (step * dq))) for m in sysm.mounts)
        q = qn
        if dl < 1e-12:
            break
    else:
        raise RuntimeError("working point did not converge")
    return {m.name: maps[m.name] @ q for m in sysm.mounts}


# ------------------------------------------------------------------------------------------
# Hidden effects (this lab's own models)
# ------------------------------------------------------------------------------------------

def beam_ff1(xi):
    """First free-free bending mode of a uniform beam, xi in [0, 1]; int_0^1 psi^2 = 1."""
    bl = 4.730040744862704
    sig = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    x = bl * xi
    return np.cosh(x) + np.cos(x) - sig * (np.sinh(x) + np.sin(x))


def beam_ff1_slope(xi):
    bl = 4.730040744862704
    sig = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    x = bl * xi
    return bl * (np.sinh(x) - np.sin(x) - sig * (np.cosh(x) + np.cos(x)))


def make_shape(spec):
    """Mode-shape field phi(position) -> 3-vector (m per unit modal coordinate, unit modal mass).
    ``z_only: true`` (diagnostics only) drops the in-plane components."""
    phi0 = _make_shape(spec)
    if spec.get("z_only"):
        return lambda p: phi0(p) * np.array([0.0, 0.0, 1.0])
    return phi0


def _make_shape(spec):
    if spec["shape"] == "bending":
        x_front, x_rear, m_eff, z_na = spec["x_front"], spec["x_rear"], spec["beam_mass"], spec["z_neutral"]
        L = x_front - x_rear
        s = 1.0 / math.sqrt(m_eff)

        def phi(p):
            xi = (x_front - p[0]) / L
            uz = s * beam_ff1(xi)
            # plane sections stay plane: fore-aft motion from the section rotation
            dz_dx = -s * beam_ff1_slope(xi) / L
            ux = -(p[2] - z_na) * dz_dx
            return np.array([ux, 0.0, uz])
        return phi
    if spec["shape"] == "torsion":
        x_front, x_rear, Ix, z_ax = spec["x_front"], spec["x_rear"], spec["Ixx"], spec["z_axis"]
        L = x_front - x_rear
        s = math.sqrt(2.0 / Ix)                 # first free-free torsion mode, cos(pi xi)

        def phi(p):
            xi = (x_front - p[0]) / L
            th = s * math.cos(math.pi * xi)     # twist angle about x per unit modal coordinate
            return np.array([0.0, -(p[2] - z_ax) * th, p[1] * th])
        return phi
    raise ValueError(spec["shape"])


class Model:
    """Forward model of one tested vehicle with hidden effects."""

    def __init__(self, sysd, hidden=None):
        self.sys = System(sysd)
        self.h = hidden or {}
        s = self.sys
        # ---- powertrain mass (true) ----
        pi = self.h.get("powertrain_inertia")
        if pi:
            mp = s.mp * pi.get("mass_scale", 1.0)
            Jp = s.Jp * pi.get("inertia_scale", 1.0)
            self.Mp = rigid_mass(mp, Jp, pi.get("cg_offset", (0, 0, 0)))
        else:
            self.Mp = rigid_mass(s.mp, s.Jp)
        self.Mc = rigid_mass(s.mc, s.Jc)
        # ---- working point and dynamic stiffness ----
        springs = [(ep["position"], ep["k"]) for ep in self.h.get("extra_paths", []) if ep.get("in_statics")]
        self.l0 = working_point(s, self.Mp, s.idle_torque, springs)
        # ---- degrees of freedom ----
        self.n = 12
        self.extra_mass = []          # (cols, mass)
        self.body_modes = []          # (col, phi, f, zeta)
        for bm in self.h.get("body_modes", []):
            self.body_modes.append((self._add(1), make_shape(bm), bm["frequency_hz"], bm["damping_ratio"]))
        self.hydro = {}          # only the "absolute_mass" form needs an extra DOF
        if "hydraulic" in self.h and self.h["hydraulic"].get("form", "two_terminal") == "absolute_mass":
            hy = self.h["hydraulic"]
            col = self._add(1)
            self.hydro[hy["mount"]] = (col, hy)
            self.extra_mass.append(([col], hy["fluid_mass"]))
        self.bracket = {}
        if "bracket" in self.h:
            br = self.h["bracket"]
            c0 = self._add(3)
            self.bracket[br["mount"]] = (list(range(c0, c0 + 3)), br)
            self.extra_mass.append((list(range(c0, c0 + 3)), br["mass"]))
        self.absorbers = []
        for ab in self.h.get("absorbers", []):
            c0 = self._add(1)
            self.absorbers.append((c0, ab))
            self.extra_mass.append(([c0], ab["mass"]))
        self.resonators = []
        for rs in self.h.get("pt_resonators", []):
            c0 = self._add(3)
            self.resonators.append((list(range(c0, c0 + 3)), rs))
            self.extra_mass.append((list(range(c0, c0 + 3)), rs["mass"]))

    def _add(self, k):
        c = self.n
        self.n += k
        return c

    # point maps (3 x N)
    def pt_map(self, p):
        A = np.zeros((3, self.n))
        A[:, 0:6] = tmap(p - self.sys.cgp)
        return A

    def ch_map(self, p):
        A = np.zeros((3, self.n))
        A[:, 6:12] = tmap(p - self.sys.cgc)
        for col, phi, _, _ in self.body_modes:
            A[:, col] = phi(p)
        return A

    def mount_chassis_side(self, m):
        """Map of the mount's chassis-side elastic centre (a bracket node if there is one)."""
        if m.name in self.bracket:
            cols, _ = self.bracket[m.name]
            A = np.zeros((3, self.n))
            A[:, cols] = np.eye(3)
            return A
        return self.ch_map(m.pos)

    def mount_kd(self, m, f):
        """Complex dynamic stiffness per local axis, shape (nf, d)."""
        l = self.l0[m.name]
        kt = m.tangent(l)
        phi = m.phi.copy()
        dmp = self.h.get("damping")
        if dmp and dmp["mount"] == m.name:
            phi = phi + math.radians(dmp["loss_angle_delta_deg"])
        kd = m.beta * kt * (1 + 1j * np.tan(phi))
        kd = np.broadcast_to(kd, (len(f), len(kd))).astype(complex)
        sc = self.h.get("stiffness_scale")
        if sc and sc["mount"] == m.name:
            kd = kd.copy()
            kd[:, m.axis_index(sc["axis"])] *= sc["scale"]
        fs = self.h.get("freq_stiffening")
        if fs and fs["mount"] == m.name:
            kd = kd * stiffening_factor(fs, f)[:, None]
        hy = self.h.get("hydraulic")
        if hy and hy["mount"] == m.name and hy.get("form", "two_terminal") == "two_terminal":
            kd = kd.copy()
            kd[:, m.axis_index(hy.get("axis", "w"))] += hydraulic_two_terminal(hy, f)
        return kd

    def assemble(self, f):
        s = self.sys
        w = 2 * np.pi * f
        nf, N = len(f), self.n
        Z = np.zeros((nf, N, N), complex)

        def add(A, k):                      # A (d x N) real, k (nf, d) complex
            Z[...] += np.einsum("ia,fi,ib->fab", A, k, A)

        # mounts
        for m in s.mounts:
            A = m.R.T @ (self.pt_map(m.pos) - self.mount_chassis_side(m))
            add(A, self.mount_kd(m, f))
            if m.name in self.hydro:
                col, hy = self.hydro[m.name]
                wv = m.R[:, 2]
                e = np.zeros((1, N)); e[0, col] = 1.0
                A1 = wv @ self.pt_map(m.pos) - e[0]
                A2 = e[0] - wv @ self.mount_chassis_side(m)
                add(A1[None, :], np.full((nf, 1), hy["k_upper"] * (1 + 1j * hy.get("eta_upper", 0.0)), complex))
                add(A2[None, :], (hy["k_lower"] + 1j * w * hy["track_damping"])[:, None])
            if m.name in self.bracket:
                cols, br = self.bracket[m.name]
                E = np.zeros((3, N)); E[:, cols] = np.eye(3)
                Ab = m.R.T @ (E - self.ch_map(m.pos))           # bracket spring in mount axes
                kb = b3(br["stiffness_local"]) * (1 + 1j * math.tan(math.radians(br.get("loss_angle_deg", 0.0))))
                add(Ab, np.broadcast_to(kb, (nf, 3)).astype(complex))
        # suspension corners
        for pos, k, c in s.corners:
            add(self.ch_map(pos), k[None, :] + 1j * w[:, None] * c[None, :])
        # body modes (unit modal mass)
        for col, phi, fb, zeta in self.body_modes:
            wb = 2 * np.pi * fb
            Z[:, col, col] += wb ** 2 + 2j * zeta * wb * w
        # extra path
        for ep in self.h.get("extra_paths", []):
            p = np.asarray(ep["position"], float)
            A = self.pt_map(p) - self.ch_map(p)
            k = np.asarray(ep["k"], float) * (1 + 1j * math.tan(math.radians(ep.get("loss_angle_deg", 0.0))))
            add(A, np.broadcast_to(k, (nf, 3)).astype(complex))
        # absorbers on the chassis (1 DOF along a direction)
        for col, ab in self.absorbers:
            e = unit(ab["direction"])
            row = np.zeros(N); row[col] = 1.0
            row -= e @ self.ch_map(np.asarray(ab["position"], float))
            wa = 2 * np.pi * ab["frequency_hz"]
            ka, ca = ab["mass"] * wa ** 2, 2 * ab["damping_ratio"] * ab["mass"] * wa
            add(row[None, :], (ka + 1j * w * ca)[:, None])
        # resonators on the powertrain (3-DOF mass on an orthotropic spring)
        for cols, rs in self.resonators:
            E = np.zeros((3, N)); E[:, cols] = np.eye(3)
            A = E - self.pt_map(np.asarray(rs["position"], float))
            wr = 2 * np.pi * np.asarray(rs["frequency_hz"], float)
            kr = rs["mass"] * wr ** 2
            cr = 2 * rs["damping_ratio"] * rs["mass"] * wr
            add(A, kr[None, :] + 1j * w[:, None] * cr[None, :])
        # mass
        M = np.zeros((N, N))
        M[0:6, 0:6] = self.Mp
        M[6:12, 6:12] = self.Mc
        for col, *_ in self.body_modes:
            M[col, col] = 1.0
        for cols, m in self.extra_mass:
            for c in cols:
                M[c, c] += m
        Z -= (w ** 2)[:, None, None] * M[None]
        return Z

    def excitation(self, rpm):
        s = self.sys
        Om = 2 * np.pi * rpm / 60.0
        nf = len(rpm)
        F = np.zeros((nf, self.n), complex)
        shake = 4 * s.mrec * s.rcrank * s.lam * Om ** 2
        F[:, 0:6] += shake[:, None] * (tmap(s.centre - s.cgp).T @ s.cyl)[None, :]
        ex = self.h.get("excitation", {})
        tg = s.tgas * ex.get("gas_torque_scale", 1.0) * np.exp(1j * (s.tgas_phase + math.radians(ex.get("gas_phase_delta_deg", 0.0))))
        torque = tg - 2 * s.mrec * s.rcrank ** 2 * Om ** 2
        F[:, 3:6] += torque[:, None] * s.crank[None, :]
        for cf in self.h.get("const_forces", []):
            fr = 2 * Om / (2 * np.pi)
            amp = cf["amplitude"] * (fr / cf.get("f_ref", 30.0)) ** cf.get("exponent", 0.0)
            vec = unit(cf["direction"])
            ph = np.exp(1j * math.radians(cf.get("phase_deg", 0.0)))
            F[:, 0:6] += (amp * ph)[:, None] * (tmap(np.asarray(cf["position"], float) - s.cgp).T @ vec)[None, :]
        return F

    def simulate(self, rpm, channels):
        """channels: list of dicts in the file's format (without values). Returns (nch, nf) complex."""
        rpm = np.asarray(rpm, float)
        f = 2 * rpm / 60.0
        w = 2 * np.pi * f
        Z = self.assemble(f)
        F = self.excitation(rpm)
        X = np.linalg.solve(Z, F[..., None])[..., 0]           # (nf, N)
        out = []
        s = self.sys
        for ch in channels:
            if ch["quantity"] == "acceleration":
                e = {"x": 0, "y": 1, "z": 2}[ch["direction"]]
                pt, body = ch["point"], ch["body"]
                if pt in s.mount_by_name:
                    m = s.mount_by_name[pt]
                    if body == "powertrain":
                        A = self.pt_map(m.pos)
                    else:
                        A = self.accel_map_chassis_side(m)
                else:
                    b, p = s.points[pt]
                    assert b == body
                    A = self.pt_map(p) if body == "powertrain" else self.ch_map(p)
                out.append(-(w ** 2) * (X @ A[e]))
            else:
                m = s.mount_by_name[ch["mount"]]
                i = m.axis_index(ch["axis"])
                A = m.R.T @ (self.pt_map(m.pos) - self.mount_chassis_side(m))
                kd = self.mount_kd(m, f)[:, i]
                val = kd * (X @ A[i])
                if m.name in self.hydro and ch["axis"] == "w":
                    col, hy = self.hydro[m.name]
                    rel = X[:, col] - X @ (m.R[:, 2] @ self.mount_chassis_side(m))
                    val = val + (hy["k_lower"] + 1j * w * hy["track_damping"]) * rel
                out.append(val)
        return np.array(out)

    def accel_map_chassis_side(self, m):
        if m.name in self.bracket and self.bracket[m.name][1].get("accelerometer", "bracket") == "bracket":
            return self.mount_chassis_side(m)
        return self.ch_map(m.pos)


def hydraulic_two_terminal(hy, f):
    """Fluid path of the seed paper's lumped model, eqs. (1)-(3) (decoupler closed):
    continuity in the upper and lower chambers and momentum of the inertia-track fluid, driven
    by the relative displacement x of the two sides.  With y the track volume in piston units,
    k1 = A_p^2/C1, k2 = A_p^2/C2, m = A_p^2 I_i, c = A_p^2 R_i:
        k1 (x - y) - k2 y = m y'' + c y',   F = A_p p1 = k1 (x - y)
    so  k_f = k1 (k2 + i w c - w^2 m) / (k1 + k2 + i w c - w^2 m), the same force on both
    sides.  k1 may carry a small loss (upper-chamber bulge hysteresis, eta_upper)."""
    w = 2 * np.pi * np.asarray(f, float)
    k1 = hy["k_upper"] * (1 + 1j * hy.get("eta_upper", 0.0))
    zc = hy["k_lower"] + 1j * w * hy["track_damping"] - w ** 2 * hy["fluid_mass"]
    return k1 * zc / (k1 + zc)


def stiffening_factor(fs, f):
    f = np.asarray(f, float)
    law = fs["law"]
    if law == "power":            # k (f / f_ref)^alpha, magnitude only
        return (f / fs["f_ref"]) ** fs["exponent"]
    if law == "fractional_zener":  # (1 + r (i f/fc)^a) / (1 + (i f/fc)^a), |.| = 1 at f_norm
        def h(ff):
            z = (1j * ff / fs["f_c"]) ** fs["alpha"]
            return (1 + fs["ratio"] * z) / (1 + z)
        return h(f) / abs(h(np.array([fs["f_norm"]]))[0])
    if law == "sls":               # standard linear solid, |.| = 1 at f_norm
        def h(ff):
            z = 1j * ff / fs["f_c"]
            return (1 + fs["ratio"] * z) / (1 + z)
        return h(f) / abs(h(np.array([fs["f_norm"]]))[0])
    raise ValueError(law)


# ------------------------------------------------------------------------------------------
# Channel sets, grids, noise
# ------------------------------------------------------------------------------------------

def channels_for(sysd, kind, mag_only=()):
    s = System(sysd)
    chs = []

    def acc(name, body, point, d):
        chs.append({"name": name, "quantity": "acceleration", "body": body, "point": point, "direction": d, "unit": "m/s^2"})

    def frc(name, mount, axis):
        chs.append({"name": name, "quantity": "mount_force", "mount": mount, "axis": axis, "unit": "N"})

    chassis_pts = [n for n, (b, _) in s.points.items() if b == "chassis"]
    pt_pts = [n for n, (b, _) in s.points.items() if b == "powertrain"]
    if kind == "full":
        for m in s.mounts:
            for d in "xyz":
                acc(f"{m.name}_P{d}", "powertrain", m.name, d)
                acc(f"{m.name}_B{d}", "chassis", m.name, d)
            for ax in m.axes:
                frc(f"F{m.name}{ax}", m.name, ax)
        for p in chassis_pts:
            for d in "xyz":
                acc(f"{p}:{d}", "chassis", p, d)
    elif kind == "no_rod_forces":           # load cells only in the rubber mounts
        for m in s.mounts:
            for d in "xyz":
                acc(f"{m.name}_P{d}", "powertrain", m.name, d)
                acc(f"{m.name}_B{d}", "chassis", m.name, d)
            if m.kind == "rubber":
                for ax in m.axes:
                    frc(f"F{m.name}{ax}", m.name, ax)
        for p in chassis_pts:
            for d in "xyz":
                acc(f"{p}:{d}", "chassis", p, d)
        for p in pt_pts:
            for d in "xyz":
                acc(f"{p}:{d}", "powertrain", p, d)
    elif kind == "vertical":                 # uniaxial (z) accelerometers, w load cells
        for m in s.mounts:
            acc(f"{m.name}_Pz", "powertrain", m.name, "z")
            acc(f"{m.name}_Bz", "chassis", m.name, "z")
            frc(f"F{m.name}{m.axes[-1] if m.kind == 'rubber' else 'axial'}", m.name, m.axes[-1])
        for p in chassis_pts:
            acc(f"{p}:z", "chassis", p, "z")
    elif kind == "seat_and_pt":              # no body-side mount sensors, no load cells
        for m in s.mounts:
            for d in "xyz":
                acc(f"{m.name}_P{d}", "powertrain", m.name, d)
        for p in chassis_pts:
            for d in "xyz":
                acc(f"{p}:{d}", "chassis", p, d)
    elif kind == "body_side":                # body-side triaxials + forces, no powertrain side
        for m in s.mounts:
            for d in "xyz":
                acc(f"{m.name}_B{d}", "chassis", m.name, d)
            for ax in m.axes:
                frc(f"F{m.name}{ax}", m.name, ax)
        for p in chassis_pts:
            for d in "xyz":
                acc(f"{p}:{d}", "chassis", p, d)
    else:
        raise ValueError(kind)
    for c in chs:
        if c["quantity"] == "mount_force" and (c["mount"] in mag_only or "ALL_FORCES" in mag_only):
            c["magnitude_only"] = True
    return chs


GRIDS = {
    "G1": lambda: np.arange(600.0, 1200.0 + 1e-9, 10.0),            # 61 pts, 20-40 Hz
    "G2": lambda: np.arange(700.0, 1600.0 + 1e-9, 15.0),            # 61 pts, 23.3-53.3 Hz
    "G3": lambda: np.arange(650.0, 1400.0 + 1e-9, 25.0),            # 31 pts, 21.7-46.7 Hz
    "G4": lambda: np.round(np.geomspace(620.0, 1800.0, 80), 1),     # 80 pts, run-up, log spaced
    "G5": lambda: np.arange(750.0, 1500.0 + 1e-9, 12.5),            # 61 pts
}


def fmt(x):
    return float(f"{x:.7g}")


def make_file(case, sysd, sys_ref):
    model = Model(sysd, case.get("hidden"))
    rpm = GRIDS[case["grid"]]()
    chs = channels_for(sysd, case["channels"], case.get("mag_only", ()))
    truth = model.simulate(rpm, chs)
    rng = np.random.default_rng(case["seed"])
    rel = case["noise"]
    out_ch = []
    for c, m in zip(chs, truth):
        rms = math.sqrt(float(np.mean(np.abs(m) ** 2)))
        if case.get("per_rpm_noise"):
            # order-tracking noise floor rising with engine speed (broadband level) plus a
            # signal-proportional part; normalised so the mean sigma is rel * rms
            prof = 0.4 + 0.6 * (rpm / rpm.mean()) ** 1.5
            sig = rel * rms * prof / prof.mean()
        else:
            sig = np.full(len(rpm), rel * rms)
        y = m + sig * (rng.standard_normal(len(rpm)) + 1j * rng.standard_normal(len(rpm)))
        d = {k: v for k, v in c.items() if k != "magnitude_only"}
        if c.get("magnitude_only"):
            d["magnitude"] = [fmt(v) for v in np.abs(y)]
        else:
            d["re"] = [fmt(v) for v in y.real]
            d["im"] = [fmt(v) for v in y.imag]
        d["noise_std"] = [fmt(v) for v in sig] if case.get("per_rpm_noise") else fmt(sig[0])
        out_ch.append(d)
    meas = {
        "format": "mountopt.measurement/1",
        "name": case["name"],
        "notes": case.get("notes", "") + " Measured by an outside test lab (tests/data/gap/external); "
                 "the hidden cause, if any, is in truth.json, not here.",
        "system": sys_ref,
        "sweep": {"order": 2, "rpm": [fmt(r) for r in rpm]},
        "channels": out_ch,
    }
    return meas


# ------------------------------------------------------------------------------------------
# The cases
# ------------------------------------------------------------------------------------------

SYS_A = "fwd-diesel-i4.json"          # resolved by mountopt in examples/
SYS_B = "b-segment-petrol-i4.json"    # beside the measurement files


def hydraulic_resonance(hy):
    return math.sqrt((hy["k_upper"] + hy["k_lower"]) / hy["fluid_mass"]) / (2 * math.pi)


def cases():
    C = []

    def add(name, system, grid, channels, noise, seed, hidden=None, expected=None, notes="", **kw):
        C.append(dict(name=name, system=system, grid=grid, channels=channels, noise=noise, seed=seed,
                      hidden=hidden or {}, expected=expected or {"verdict": "none"}, notes=notes, **kw))

    # ---------------- nulls ----------------
    add("A-null-00-check", "A", "G1", "full", 0.001, 7, notes="Nominal check, 0.1 % noise.")
    add("A-null-01", "A", "G1", "full", 0.01, 101)
    add("A-null-02", "A", "G1", "full", 0.03, 102)
    add("A-null-03", "A", "G3", "vertical", 0.05, 103)
    add("A-null-04", "A", "G2", "seat_and_pt", 0.02, 104, per_rpm_noise=True)
    add("A-null-05", "A", "G4", "full", 0.02, 105, mag_only=("ALL_FORCES",))
    add("B-null-00-check", "B", "G1", "full", 0.001, 8, notes="Nominal check, 0.1 % noise.")
    add("B-null-01", "B", "G1", "full", 0.01, 201)
    add("B-null-02", "B", "G2", "no_rod_forces", 0.03, 202)
    add("B-null-03", "B", "G3", "vertical", 0.04, 203, mag_only=("LTR",))
    add("B-null-04", "B", "G4", "full", 0.02, 204, per_rpm_noise=True)
    add("B-null-05", "B", "G5", "body_side", 0.05, 205)

    # ---------------- library effects, system A ----------------
    add("A-stiff-RHMw", "A", "G1", "full", 0.02, 111,
        hidden={"stiffness_scale": {"mount": "RHM", "axis": "w", "scale": 1.22}},
        expected={"verdict": "effect", "type": "mount_stiffness_scale", "mount": "RHM", "axis": "w",
                  "main": {"name": "scale", "value": 1.22}, "comparable": True},
        notes="In-vehicle vertical stiffness of RHM 22 % above the lab value (preload).")
    hyA = {"mount": "LHM", "k_upper": 2.3e5, "k_lower": 5.0e3, "fluid_mass": 8.5, "track_damping": 260.0}
    add("A-hydro-LHMw", "A", "G1", "full", 0.02, 112, hidden={"hydraulic": hyA},
        expected={"verdict": "effect", "type": "hydraulic_mount", "mount": "LHM", "axis": "w",
                  "main": {"name": "resonance_hz", "value": hydraulic_resonance(hyA)}, "comparable": True})
    add("A-bracket-LHM", "A", "G1", "full", 0.02, 113,
        hidden={"bracket": {"mount": "LHM", "stiffness_local": 9.0e5, "mass": 0.6, "loss_angle_deg": 1.0,
                            "accelerometer": "bracket"}},
        expected={"verdict": "effect", "type": "bracket_compliance", "mount": "LHM",
                  "main": {"name": "stiffness", "value": 9.0e5}, "comparable": True},
        notes="Body-side accelerometers of LHM sit on the bracket, next to the rubber (passive side).")
    add("A-fstiff-RHM-power", "A", "G2", "full", 0.02, 114,
        hidden={"freq_stiffening": {"mount": "RHM", "law": "power", "f_ref": 10.0, "exponent": 0.12}},
        expected={"verdict": "effect", "type": "frequency_stiffening", "mount": "RHM",
                  "main": {"name": "exponent", "value": 0.12}, "comparable": True})
    add("A-fstiff-LHM-fraczener", "A", "G1", "no_rod_forces", 0.02, 115,
        hidden={"freq_stiffening": {"mount": "LHM", "law": "fractional_zener", "ratio": 1.8, "alpha": 0.4,
                                    "f_c": 80.0, "f_norm": 10.0}},
        expected={"verdict": "effect", "type": "frequency_stiffening", "mount": "LHM",
                  "main": {"name": "exponent", "value": None}, "comparable": False})
    add("A-damping-LTR", "A", "G1", "full", 0.01, 116,
        hidden={"damping": {"mount": "LTR", "loss_angle_delta_deg": 6.0}},
        expected={"verdict": "effect", "type": "damping", "mount": "LTR",
                  "main": {"name": "loss_angle_delta_deg", "value": 6.0}, "comparable": True})
    add("A-inertia", "A", "G1", "no_rod_forces", 0.03, 117,
        hidden={"powertrain_inertia": {"mass_scale": 1.04, "inertia_scale": 1.12}},
        expected={"verdict": "effect", "type": "powertrain_inertia", "mount": None,
                  "main": {"name": "inertia_scale", "value": 1.12}, "comparable": True},
        notes="Dressed powertrain (fluids, accessories) heavier than the CAD estimate.")
    add("A-gas", "A", "G5", "vertical", 0.02, 118,
        hidden={"excitation": {"gas_torque_scale": 1.3}},
        expected={"verdict": "effect", "type": "excitation", "mount": None,
                  "main": {"name": "gas_torque_scale", "value": 1.3}, "comparable": True})
    add("A-extrapath-exhaust", "A", "G1", "full", 0.01, 119,
        hidden={"extra_paths": [{"name": "exhaust_hanger", "position": [-0.40, 0.15, 0.30],
                                 "k": [2.5e4, 1.5e4, 4.0e4], "loss_angle_deg": 10.0}]},
        expected={"verdict": "effect", "type": "extra_path", "mount": None,
                  "main": {"name": "k", "value": [2.5e4, 1.5e4, 4.0e4]}, "comparable": True})
    add("A-bodymode-bending", "A", "G1", "full", 0.015, 120,
        hidden={"body_modes": [{"shape": "bending", "x_front": 0.85, "x_rear": -3.55, "beam_mass": 1180.0,
                                "z_neutral": 0.5, "frequency_hz": 31.0, "damping_ratio": 0.025}]},
        expected={"verdict": "effect", "type": "body_mode", "mount": None,
                  "main": {"name": "frequency_hz", "value": 31.0}, "comparable": True})
    # ---------------- out of the library, system A ----------------
    add("A-ool-absorber-front", "A", "G1", "full", 0.02, 121,
        hidden={"absorbers": [{"position": [0.62, 0.0, 0.45], "direction": [0, 0, 1], "mass": 8.0,
                               "frequency_hz": 27.0, "damping_ratio": 0.05}]},
        expected={"verdict": "unexplained"},
        notes="Idle-shake absorber on the front cross member (not a measured point).")
    add("A-ool-pt-resonator", "A", "G1", "full", 0.02, 122,
        hidden={"pt_resonators": [{"position": [-0.20, -0.15, 0.38], "mass": 6.0,
                                   "frequency_hz": [34.0, 60.0, 41.0], "damping_ratio": 0.03}]},
        expected={"verdict": "unexplained"},
        notes="Close-coupled catalyst on a flexible bracket: a second powertrain-side resonance.")
    add("A-ool-constforce", "A", "G3", "full", 0.02, 123,
        hidden={"const_forces": [{"position": [0.30, -0.38, 0.45], "direction": [0.0, 0.3, 1.0],
                                  "amplitude": 40.0, "phase_deg": 60.0}]},
        expected={"verdict": "unexplained"},
        notes="Order-2 accessory-drive force of constant amplitude (belt / compressor).")

    # ---------------- library effects, system B ----------------
    add("B-stiff-LTR", "B", "G1", "full", 0.02, 211,
        hidden={"stiffness_scale": {"mount": "LTR", "axis": "axial", "scale": 1.4}},
        expected={"verdict": "effect", "type": "mount_stiffness_scale", "mount": "LTR", "axis": "axial",
                  "main": {"name": "scale", "value": 1.4}, "comparable": True})
    hyB = {"mount": "RHM", "k_upper": 3.2e5, "k_lower": 8.0e3, "fluid_mass": 7.5, "track_damping": 180.0,
           "eta_upper": 0.03}
    add("B-hydro-RHMw", "B", "G2", "no_rod_forces", 0.03, 212, hidden={"hydraulic": hyB},
        expected={"verdict": "effect", "type": "hydraulic_mount", "mount": "RHM", "axis": "w",
                  "main": {"name": "resonance_hz", "value": hydraulic_resonance(hyB)}, "comparable": True})
    add("B-bracket-RHM", "B", "G1", "full", 0.02, 213,
        hidden={"bracket": {"mount": "RHM", "stiffness_local": 1.5e6, "mass": 0.4, "loss_angle_deg": 1.0,
                            "accelerometer": "body"}},
        expected={"verdict": "effect", "type": "bracket_compliance", "mount": "RHM",
                  "main": {"name": "stiffness", "value": 1.5e6}, "comparable": True},
        notes="Body-side accelerometers of RHM sit on the body at the bracket foot.")
    add("B-fstiff-LHM-sls", "B", "G4", "full", 0.02, 214,
        hidden={"freq_stiffening": {"mount": "LHM", "law": "sls", "ratio": 1.35, "f_c": 60.0, "f_norm": 10.0}},
        expected={"verdict": "effect", "type": "frequency_stiffening", "mount": "LHM",
                  "main": {"name": "exponent", "value": None}, "comparable": False})
    add("B-damping-LHM", "B", "G1", "full", 0.01, 215,
        hidden={"damping": {"mount": "LHM", "loss_angle_delta_deg": -3.0}},
        expected={"verdict": "effect", "type": "damping", "mount": "LHM",
                  "main": {"name": "loss_angle_delta_deg", "value": -3.0}, "comparable": True})
    add("B-inertia", "B", "G5", "full", 0.02, 216,
        hidden={"powertrain_inertia": {"mass_scale": 1.0, "inertia_scale": 0.88, "cg_offset": [0.02, 0.0, -0.015]}},
        expected={"verdict": "effect", "type": "powertrain_inertia", "mount": None,
                  "main": {"name": "inertia_scale", "value": 0.88}, "comparable": True})
    add("B-gas", "B", "G1", "no_rod_forces", 0.02, 217,
        hidden={"excitation": {"gas_torque_scale": 0.8}},
        expected={"verdict": "effect", "type": "excitation", "mount": None,
                  "main": {"name": "gas_torque_scale", "value": 0.8}, "comparable": True})
    add("B-extrapath-driveshaft", "B", "G1", "full", 0.02, 218,
        hidden={"extra_paths": [{"name": "rh_driveshaft", "position": [0.0, -0.25, 0.32],
                                 "k": [8.0e3, 5.0e4, 8.0e3], "loss_angle_deg": 4.0}]},
        expected={"verdict": "effect", "type": "extra_path", "mount": None,
                  "main": {"name": "k", "value": [8.0e3, 5.0e4, 8.0e3]}, "comparable": True},
        notes="Right driveshaft (plunging joint) axial stiffness seen by the powertrain.")
    add("B-bodymode-torsion", "B", "G1", "full", 0.02, 219,
        hidden={"body_modes": [{"shape": "torsion", "x_front": 0.8, "x_rear": -3.2, "Ixx": 340.0,
                                "z_axis": 0.45, "frequency_hz": 27.0, "damping_ratio": 0.03}]},
        expected={"verdict": "effect", "type": "body_mode", "mount": None,
                  "main": {"name": "frequency_hz", "value": 27.0}, "comparable": True})
    # ---------------- out of the library, system B ----------------
    add("B-ool-absorber-rear", "B", "G1", "full", 0.02, 221,
        hidden={"absorbers": [{"position": [-2.95, 0.0, 0.40], "direction": [0, 0, 1], "mass": 6.0,
                               "frequency_hz": 29.0, "damping_ratio": 0.04}]},
        expected={"verdict": "unexplained"},
        notes="Spare-wheel-well absorber.")
    add("B-ool-constforce", "B", "G2", "full", 0.02, 222,
        hidden={"const_forces": [{"position": [0.28, -0.30, 0.42], "direction": [0.25, 0.0, 1.0],
                                  "amplitude": 25.0, "phase_deg": -40.0}]},
        expected={"verdict": "unexplained"})
    return C


def system_dict(tag):
    if tag == "A":
        return json.loads((EXAMPLES / SYS_A).read_text()), SYS_A
    return json.loads((HERE / SYS_B).read_text()), SYS_B


def diagnostic_cases():
    """Variants that switch off one of this lab's 'richer' features at a time, to tell which
    feature a verdict depends on.  Not part of the acceptance set (written to diagnostics/)."""
    base = {c["name"]: c for c in cases()}
    D = []

    def var(src, name, notes, **changes):
        c = json.loads(json.dumps(base[src]))
        for path, val in changes.items():
            d = c["hidden"]
            keys = path.split("__")
            for k in keys[:-1]:
                d = d[int(k)] if isinstance(d, list) else d[k]
            d[keys[-1]] = val
        c["name"] = name
        c["notes"] = notes
        D.append(c)

    var("A-hydro-LHMw", "D-A-hydro-absmass", "Seed paper Figure-3 form: fluid mass as an absolute mass.",
        hydraulic__form="absolute_mass")
    var("B-hydro-RHMw", "D-B-hydro-absmass", "Seed paper Figure-3 form: fluid mass as an absolute mass.",
        hydraulic__form="absolute_mass")
    var("A-bracket-LHM", "D-A-bracket-accel-body", "Body-side LHM accelerometers on the body, not the bracket.",
        bracket__accelerometer="body")
    var("A-bracket-LHM", "D-A-bracket-ideal", "Massless, loss-free bracket; accelerometers on the body.",
        bracket__accelerometer="body", bracket__mass=0.0, bracket__loss_angle_deg=0.0)
    var("B-bracket-RHM", "D-B-bracket-ideal", "Massless, loss-free bracket.",
        bracket__mass=0.0, bracket__loss_angle_deg=0.0)
    var("A-extrapath-exhaust", "D-A-extrapath-noloss", "Hanger without loss.", extra_paths__0__loss_angle_deg=0.0)
    var("B-extrapath-driveshaft", "D-B-extrapath-noloss", "Driveshaft path without loss.",
        extra_paths__0__loss_angle_deg=0.0)
    var("A-extrapath-exhaust", "D-A-extrapath-noloss-statics", "Hanger without loss, carrying load in the working point.",
        extra_paths__0__loss_angle_deg=0.0, extra_paths__0__in_statics=True)
    var("B-extrapath-driveshaft", "D-B-extrapath-noloss-statics", "Path without loss, carrying load in the working point.",
        extra_paths__0__loss_angle_deg=0.0, extra_paths__0__in_statics=True)
    var("A-extrapath-exhaust", "D-A-extrapath-statics", "Hanger with its 10 deg loss, carrying load in the working point.",
        extra_paths__0__in_statics=True)
    var("A-bodymode-bending", "D-A-bodymode-zonly", "Same mode, in-plane components of the shape dropped.",
        body_modes__0__z_only=True)
    var("B-bodymode-torsion", "D-B-bodymode-zonly", "Same mode, in-plane components of the shape dropped.",
        body_modes__0__z_only=True)
    return D


def main():
    import sys
    diag = "--diagnostics" in sys.argv
    outdir = HERE / "diagnostics" if diag else HERE
    outdir.mkdir(exist_ok=True)
    truth = {"format": "external-lab-truth/1", "generator": "generate.py" + (" --diagnostics" if diag else ""),
             "files": {}}
    for case in (diagnostic_cases() if diag else cases()):
        sysd, ref = system_dict(case["system"])
        if diag and case["system"] == "B":
            ref = sysd                      # inline system (diagnostics live one folder down)
        meas = make_file(case, sysd, ref)
        fn = case["name"] + ".json"
        (outdir / fn).write_text(json.dumps(meas, separators=(",", ":")) + "\n")
        hid = {k: v for k, v in case["hidden"].items()}
        truth["files"][fn] = {
            "system": ref, "grid": case["grid"], "n_rpm": len(meas["sweep"]["rpm"]),
            "channels": case["channels"], "n_channels": len(meas["channels"]),
            "noise_rel": case["noise"], "per_rpm_noise": bool(case.get("per_rpm_noise")),
            "magnitude_only": list(case.get("mag_only", ())), "seed": case["seed"],
            "hidden": hid, "expected": case["expected"], "notes": case["notes"],
        }
        print(f"{fn:32s} {len(meas['channels']):3d} ch x {len(meas['sweep']['rpm']):3d} rpm")
    (outdir / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")


if __name__ == "__main__":
    main()
