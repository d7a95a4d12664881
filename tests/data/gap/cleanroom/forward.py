"""Clean-room forward model: the 12-DOF powertrain + chassis system of docs/physics.md (physics 1-6)
plus hidden physical effects, each with its own extra degrees of freedom where needed.

Degrees of freedom: powertrain [ux, uy, uz, rx, ry, rz] at its nominal CG (0-5), chassis at its
nominal CG (6-11), then extra DOFs (bracket nodes in mount-local axes, resonator masses,
flexible-chassis modal coordinates).  Every element is written as a scalar complex
frequency law g(omega) times a real symmetric geometric matrix P = b^T b, so that

    Z(omega) = sum_e g_e(omega) P_e - omega^2 M

is assembled for all sweep frequencies at once.  Phasors x(t) = Re(X e^{i omega t}); an
acceleration phasor is -omega^2 X.  Units SI.

Only numpy, scipy and the plain per-design reference implementation
(tests/reference/design_md.py) are used.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from tests.reference import design_md as ref

G = ref.G
AXES = ("x", "y", "z")


# ------------------------------------------------------------------------------------------
# Effect laws (frequency functions)
# ------------------------------------------------------------------------------------------


def fractional_zener(omega, f_relax_hz, alpha, k_ratio):
    """Fractional standard linear solid, normalised so that G(0) = 1.

    G(i omega) = (1 + k_ratio (i omega tau)^alpha) / (1 + (i omega tau)^alpha),
    tau = 1/(2 pi f_relax).  |G| rises monotonically from 1 (omega -> 0) to k_ratio
    (omega -> inf); its phase (the loss angle it adds) peaks near f_relax.  Kramers-Kronig
    consistent (a causal relaxation law).
    """
    s = (1j * np.asarray(omega, dtype=float) / (2.0 * math.pi * f_relax_hz)) ** alpha
    return (1.0 + k_ratio * s) / (1.0 + s)


def stiffening_ratio(omega, law):
    """k_true(omega)/k_model(omega) (complex, shape of omega) for a rubber whose dynamic
    stiffness equals the model's (hysteretic, constant) one at the anchor f_a (Hz).

    law["type"] == "power": (omega/omega_a)^p, real (loss angle unchanged).
    otherwise (fractional Zener): G(omega)/G(omega_a), which also changes the loss angle.
    """
    w_a = 2.0 * math.pi * law["anchor_hz"]
    if law.get("type") == "power":
        return (np.asarray(omega, dtype=float) / w_a) ** law["p"] + 0j
    return fractional_zener(omega, law["f_relax_hz"], law["alpha"], law["k_ratio"]) / fractional_zener(
        w_a, law["f_relax_hz"], law["alpha"], law["k_ratio"]
    )


def hydraulic_stiffness(omega, h):
    """Complex stiffness of the inertia-track fluid path (parallel to the rubber).

    Lumped model: mount deflection x pumps the upper chamber (bulge stiffness k1 = A_p^2/C1);
    the fluid column (effective mass m = rho L A_p^2/A_t, viscous loss c) moves y against the
    lower chamber/bellows (k2 = A_p^2/C2):
        F = k1 (x - y),   (k1 + k2 + i omega c - omega^2 m) y = k1 x
        K_h(omega) = k1 - k1^2 / (k1 + k2 + i omega c - omega^2 m)
    Resonance of the column with the rubber held fixed: sqrt((k1 + k2)/m)/2 pi.
    """
    w = np.asarray(omega, dtype=float)
    k1, k2, m, c = h["k1"], h["k2"], h["m"], h["c"]
    return k1 - k1 * k1 / (k1 + k2 + 1j * w * c - w * w * m)


# ------------------------------------------------------------------------------------------
# Flexible chassis: free-free uniform beam along x (vertical bending + torsion)
# ------------------------------------------------------------------------------------------

BETA_L = (4.730040744862704, 7.853204624095838, 10.995607838001671)


def _bending_shape(xi, n):
    """Free-free Euler-Bernoulli mode n (0-based) at xi in [0, 1]: value and d/dxi, normalised
    to 1 at the ends (the raw shape is 2 there)."""
    b = BETA_L[n]
    sig = (math.cosh(b) - math.cos(b)) / (math.sinh(b) - math.sin(b))
    bx = b * xi
    phi = math.cosh(bx) + math.cos(bx) - sig * (math.sinh(bx) + math.sin(bx))
    dphi = b * (math.sinh(bx) - math.sin(bx) - sig * (math.cosh(bx) + math.cos(bx)))
    return 0.5 * phi, 0.5 * dphi


def flex_modes(flex):
    """List of modes (kind, index, f_hz, modal_mass, eta) for a flexible-chassis truth dict."""
    modes = []
    for n in range(flex["n_bending"]):
        f = flex["f_bend1_hz"] * (BETA_L[n] / BETA_L[0]) ** 2
        # <phi^2> = 1/4 for the end-normalised free-free shape; rotary inertia neglected
        modes.append(("bending", n, f, 0.25 * flex["bending_mass"], 2.0 * flex["zeta"]))
    for n in range(flex["n_torsion"]):
        f = flex["f_tors1_hz"] * (n + 1)
        # theta_n = cos((n+1) pi xi): <theta^2> = 1/2
        modes.append(("torsion", n, f, 0.5 * flex["torsion_inertia"], 2.0 * flex["zeta"]))
    return modes


def flex_shape(flex, kind, n, p):
    """Displacement (3,) at chassis point p per unit modal coordinate."""
    x0, L, za = flex["x_front"], flex["length"], flex["axis_z"]
    xi = (x0 - p[0]) / L  # 0 at the front end, 1 at the rear end
    dxi_dx = -1.0 / L
    if kind == "bending":
        phi, dphi = _bending_shape(xi, n)
        # plane sections stay plane: u_x = -(z - z_a) dw/dx
        return np.array([-(p[2] - za) * dphi * dxi_dx, 0.0, phi])
    th = math.cos((n + 1) * math.pi * xi)
    # rotation th about the beam axis (y = 0, z = z_a): e_x x (r - r_axis)
    return np.array([0.0, -th * (p[2] - za), th * p[1]])


# ------------------------------------------------------------------------------------------
# Powertrain inertia
# ------------------------------------------------------------------------------------------


def rotation_matrix(axis, angle_rad):
    a = ref.unit(axis)
    K = ref.skew(a)
    return np.eye(3) + math.sin(angle_rad) * K + (1.0 - math.cos(angle_rad)) * K @ K


def true_inertia(J_nom, inertia):
    """J about the (true) CG from per-principal-axis factors and a small rotation of the axes."""
    lam, E = np.linalg.eigh(J_nom)
    lam_t = lam * np.asarray(inertia["principal_factors"], dtype=float)
    Rr = rotation_matrix(inertia["rotation_axis"], math.radians(inertia["rotation_deg"]))
    E_t = Rr @ E
    return E_t @ np.diag(lam_t) @ E_t.T


def powertrain_mass_matrix(pt, eff):
    """True powertrain mass matrix (6, 6) in the NOMINAL-CG coordinates (kg, kg m, kg m^2).

    eff (a ``powertrain_inertia`` truth) may hold
      inertia    {principal_factors (3,), rotation_axis (3,), rotation_deg}: the tensor about
                 the CG is rebuilt from scaled principal moments on slightly rotated axes;
      point_mass {mass (kg, may be < 0), offset (3,) m from the nominal CG}: an unmodelled
                 (or over-modelled) lump, added as dm T(r)^T T(r) (docs/physics.md point masses), which
                 changes mass, CG and inertia consistently.
    Returns (M, J_cg_true, m_true, cg_offset_true (3,)).
    """
    m = float(pt["mass"])
    J_nom = np.asarray(pt["inertia"], dtype=float)
    J = true_inertia(J_nom, eff["inertia"]) if eff.get("inertia") else J_nom.copy()
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[3:, 3:] = J
    pm = eff.get("point_mass")
    if pm:
        T = ref.point_map(np.asarray(pm["offset"], dtype=float))
        M = M + float(pm["mass"]) * T.T @ T
    m_t = M[0, 0]
    # M[3:, :3] = m S(c)  ->  c from the skew part
    S = M[3:, :3] / m_t
    c = np.array([S[2, 1], S[0, 2], S[1, 0]])
    J_cg = M[3:, 3:] - m_t * ref.skew(c).T @ ref.skew(c)
    return M, J_cg, m_t, c


def physical_rigid_body(J):
    lam = np.linalg.eigvalsh(J)
    if lam[0] <= 0:
        return False
    return lam[2] <= lam[0] + lam[1] + 1e-12


# ------------------------------------------------------------------------------------------
# The model
# ------------------------------------------------------------------------------------------


class Forward:
    """Forward model of one vehicle with a list of hidden effects (truth dicts, see generate.py).

    effects: list of dicts with a "kind" key:
      mount_scale        {mount, scales (n_local,)}  (force law k0, fmax of the true mount x scale)
      stiffening         {mounts [...], law {anchor_hz, f_relax_hz, alpha, k_ratio}}
      loss_angle         {mounts [...], delta_deg}
      hydraulic          {mount, axis_index, k1, k2, m, c}  (fluid path in parallel, N/m, kg, N s/m)
      bracket            {mount, k (n_local,) N/m, eta, node_mass kg}
      powertrain_inertia {inertia {principal_factors, rotation_axis, rotation_deg} | None,
                          point_mass {mass, offset (3,)} | None}
      gas_torque         {scale, phase_delta_deg}
      extra_path         {position (3,), k (3,), eta}
      flex_chassis       {x_front, length, axis_z, f_bend1_hz, f_tors1_hz, n_bending, n_torsion, bending_mass, torsion_inertia, zeta}
      resonator          {body, position (3,), direction (3,), mass, f_hz, zeta}
      extra_force        {position (3,), direction (3,), amp_ref N at rpm_ref, power p (amplitude ~ Omega^p)
                          or law "const"|"omega"|"omega2", phase_deg, delay_s (phase -omega*delay)}
    """

    def __init__(self, system, effects=()):
        self.system = system
        self.effects = list(effects)
        pt, ch = system["powertrain"], system["chassis"]
        self.cg_p = np.asarray(pt["cg"], dtype=float)
        self.cg_c = np.asarray(ch["cg"], dtype=float)
        self.crank = ref.unit(pt["crank_axis"])
        self.M_c = ref.body_mass_matrix(ch)
        self.engine = copy.deepcopy(system["engine"])

        eff_by = {}
        for e in self.effects:
            eff_by.setdefault(e["kind"], []).append(e)
        self.eff_by = eff_by

        # true mounts: a stiffness scale multiplies the whole force law of that local axis
        # (k0 and fmax), so static and tangent stiffness scale together
        specs = copy.deepcopy(system["mounts"])
        for e in eff_by.get("mount_scale", []):
            for s in specs:
                if s["name"] == e["mount"]:
                    nl = 3 if s["kind"] == "rubber" else 1
                    sc = np.asarray(e["scales"], dtype=float).reshape(nl)
                    k0 = np.broadcast_to(np.asarray(s["k0"], dtype=float), (nl,)) * sc
                    fm = np.broadcast_to(np.asarray(s["fmax"], dtype=float), (nl,)) * sc
                    s["k0"] = k0.tolist() if nl == 3 else float(k0[0])
                    s["fmax"] = fm.tolist() if nl == 3 else float(fm[0])
        self.mounts = [ref.Mount(s) for s in specs]
        self.mount_index = {m.name: i for i, m in enumerate(self.mounts)}

        # powertrain mass matrix (true)
        if "powertrain_inertia" in eff_by:
            self.M_p = powertrain_mass_matrix(pt, eff_by["powertrain_inertia"][0])[0]
        else:
            self.M_p = ref.body_mass_matrix(pt)
        # static load: true powertrain plus the weight of powertrain-attached resonators
        M_static = self.M_p.copy()
        for e in eff_by.get("resonator", []):
            if e["body"] == "powertrain":
                T = ref.point_map(np.asarray(e["position"]) - self.cg_p)
                M_static = M_static + e["mass"] * T.T @ T
        self.M_static = M_static
        self.tangents = self._idle_tangents()

        for e in eff_by.get("gas_torque", []):
            self.engine["gas_torque_order2"] = float(self.engine["gas_torque_order2"]) * e["scale"]
            self.engine["gas_torque_phase_deg"] = float(self.engine.get("gas_torque_phase_deg", 0.0)) + e[
                "phase_delta_deg"
            ]

        # ---- DOF bookkeeping
        n = 12
        self.bracket_dofs = {}
        for e in eff_by.get("bracket", []):
            mi = self.mount_index[e["mount"]]
            nl = self.mounts[mi].R.shape[1]
            self.bracket_dofs[e["mount"]] = list(range(n, n + nl))
            n += nl
        self.res_dofs = []
        for e in eff_by.get("resonator", []):
            self.res_dofs.append(n)
            n += 1
        self.flex = eff_by["flex_chassis"][0] if "flex_chassis" in eff_by else None
        self.flex_list = flex_modes(self.flex) if self.flex else []
        self.flex_dofs = list(range(n, n + len(self.flex_list)))
        n += len(self.flex_list)
        self.n = n

    # ---- idle working point (docs/physics.md 2-3), brackets in series with their rubber
    def _idle_tangents(self):
        """Rubber tangent stiffness per mount (list of (n_local,) N/m) at the idle working point.

        Chassis fixed; load = weight of the true powertrain (plus powertrain-borne resonator
        masses) and the idle mean torque.  Without brackets this is ref.static_working_point.
        With a bracket of local stiffness k_b (N/m) between rubber and chassis, the unknowns
        are q (6) and the bracket-node displacements y (n_local, local axes); equations
            sum_m T^T R f(l_m) = F,   f(l_b) = k_b y,   l = R^T T q - y.
        Solved by Newton with backtracking to a 1e-9 N residual.
        """
        torque = float(self.engine["idle_mean_torque"])
        if not self.eff_by.get("bracket"):
            wp = ref.static_working_point(self.mounts, self.cg_p, self.M_static, self.crank, torque, [0.0, 0.0, 0.0])
            return wp.tangents
        F = ref.powertrain_load(self.M_static, self.crank, torque, [0.0, 0.0, 0.0])
        br = {e["mount"]: np.asarray(e["k"], dtype=float) for e in self.eff_by["bracket"]}
        slots, n = {}, 6
        for mt in self.mounts:
            if mt.name in br:
                slots[mt.name] = slice(n, n + mt.R.shape[1])
                n += mt.R.shape[1]

        def terms(x):
            q = x[:6]
            r = np.zeros(n)
            r[:6] = F
            J = np.zeros((n, n))
            kts = []
            for mt in self.mounts:
                T = ref.point_map(mt.position - self.cg_p)
                RT = mt.R.T @ T
                l = RT @ q
                if mt.name in slots:
                    l = l - x[slots[mt.name]]
                f, kt = mt.force_and_tangent(l)
                kts.append(kt)
                r[:6] -= RT.T @ f
                J[:6, :6] -= RT.T @ np.diag(kt) @ RT
                if mt.name in slots:
                    s = slots[mt.name]
                    J[:6, s] += RT.T @ np.diag(kt)
                    r[s] = f - br[mt.name] * x[s]
                    J[s, :6] = np.diag(kt) @ RT
                    J[s, s] = -np.diag(kt) - np.diag(br[mt.name])
            return r, J, kts

        x = np.zeros(n)
        r, J, kts = terms(x)
        for _ in range(200):
            dx = -np.linalg.lstsq(J, r, rcond=None)[0]
            step = 1.0
            for _ in range(60):
                r_try, J_try, k_try = terms(x + step * dx)
                if np.linalg.norm(r_try) < np.linalg.norm(r) or np.linalg.norm(r_try) < 1e-9:
                    break
                step *= 0.5
            x, r, J, kts = x + step * dx, r_try, J_try, k_try
            if np.max(np.abs(r)) < 1e-9 and np.max(np.abs(step * dx)) < 1e-12:
                break
        if not np.max(np.abs(r)) < 1e-8:
            raise RuntimeError(f"bracket static solve did not converge ({np.max(np.abs(r)):.2e} N)")
        return kts

    # ---- point maps (3, n)
    def Gp(self, p):
        A = np.zeros((3, self.n))
        A[:, 0:6] = ref.point_map(np.asarray(p, dtype=float) - self.cg_p)
        return A

    def Gc(self, p):
        p = np.asarray(p, dtype=float)
        A = np.zeros((3, self.n))
        A[:, 6:12] = ref.point_map(p - self.cg_c)
        for (kind, k, _f, _m, _eta), dof in zip(self.flex_list, self.flex_dofs):
            A[:, dof] = flex_shape(self.flex, kind, k, p)
        return A

    def G_body(self, body, p):
        return self.Gp(p) if body == "powertrain" else self.Gc(p)

    # ---- mount dynamic stiffness per local axis (n_local, n_omega)
    def mount_stiffness(self, i, omega):
        mt = self.mounts[i]
        kt = self.tangents[i]
        phi = math.degrees(math.atan(mt.eta))
        for e in self.eff_by.get("loss_angle", []):
            if mt.name in e["mounts"]:
                phi += e["delta_deg"]
        eta = math.tan(math.radians(phi))
        d = np.outer(mt.beta * kt * (1.0 + 1j * eta), np.ones(len(omega)))
        for e in self.eff_by.get("stiffening", []):
            if mt.name in e["mounts"]:
                d = d * stiffening_ratio(omega, e["law"])[None, :]
        for e in self.eff_by.get("hydraulic", []):
            if e["mount"] == mt.name:
                d[e["axis_index"]] = d[e["axis_index"]] + hydraulic_stiffness(omega, e)
        return d

    def mount_maps(self, i):
        """(pt-side map, other-side map) (3, n) each, for mount i."""
        mt = self.mounts[i]
        A = self.Gp(mt.position)
        if mt.name in self.bracket_dofs:
            B = np.zeros((3, self.n))
            B[:, self.bracket_dofs[mt.name]] = mt.R
        else:
            B = self.Gc(mt.position)
        return A, B

    # ---- assembly
    def impedance(self, omega):
        w = np.asarray(omega, dtype=float)
        nw = w.size
        Z = np.zeros((nw, self.n, self.n), dtype=complex)
        # mounts
        for i, mt in enumerate(self.mounts):
            A, B = self.mount_maps(i)
            d = self.mount_stiffness(i, w)
            for j in range(mt.R.shape[1]):
                b = mt.R[:, j] @ (A - B)
                Z += d[j][:, None, None] * np.outer(b, b)[None]
            if mt.name in self.bracket_dofs:
                e = next(x for x in self.eff_by["bracket"] if x["mount"] == mt.name)
                C = self.Gc(mt.position)
                for j in range(mt.R.shape[1]):
                    b = mt.R[:, j] @ (B - C)
                    Z += (e["k"][j] * (1.0 + 1j * e["eta"])) * np.outer(b, b)[None]
                dofs = self.bracket_dofs[mt.name]
                for dof in dofs:
                    Z[:, dof, dof] -= w**2 * e["node_mass"]
        # suspension
        for corner in self.system.get("suspension", []):
            T = self.Gc(corner["position"])
            K = T.T @ np.diag(np.asarray(corner["k"], dtype=float)) @ T
            C = T.T @ np.diag(np.asarray(corner["c"], dtype=float)) @ T
            Z += K[None] + 1j * w[:, None, None] * C[None]
        # rigid masses
        Z[:, 0:6, 0:6] -= w[:, None, None] ** 2 * self.M_p[None]
        Z[:, 6:12, 6:12] -= w[:, None, None] ** 2 * self.M_c[None]
        # extra path (global axes)
        for e in self.eff_by.get("extra_path", []):
            Dm = self.Gp(e["position"]) - self.Gc(e["position"])
            K = Dm.T @ np.diag(np.asarray(e["k"], dtype=float)) @ Dm
            Z += (1.0 + 1j * e["eta"]) * K[None]
        # resonators (one DOF along a unit direction)
        for e, dof in zip(self.eff_by.get("resonator", []), self.res_dofs):
            dvec = ref.unit(e["direction"])
            b = dvec @ self.G_body(e["body"], e["position"])
            b[dof] -= 1.0
            wr = 2.0 * math.pi * e["f_hz"]
            k = e["mass"] * wr**2
            c = 2.0 * e["zeta"] * e["mass"] * wr
            Z += (k + 1j * w * c)[:, None, None] * np.outer(b, b)[None]
            Z[:, dof, dof] -= w**2 * e["mass"]
        # flexible chassis modal coordinates (mass-orthogonal to the rigid motions)
        for (kind, k, f, mm, eta), dof in zip(self.flex_list, self.flex_dofs):
            wk = 2.0 * math.pi * f
            Z[:, dof, dof] += mm * wk**2 * (1.0 + 1j * eta) - w**2 * mm
        return Z

    def force_vector(self, rpm):
        rpm = np.asarray(rpm, dtype=float)
        F = np.zeros((rpm.size, self.n), dtype=complex)
        omega = np.zeros(rpm.size)
        for k, r in enumerate(rpm):
            om, F12 = ref.excitation(float(r), self.engine, self.cg_p, self.crank)
            omega[k] = om
            F[k, :12] = F12
        for e in self.eff_by.get("extra_force", []):
            Om = omega / 2.0
            Om_ref = 2.0 * math.pi * e["rpm_ref"] / 60.0
            p = float(e["power"]) if "power" in e else {"const": 0.0, "omega": 1.0, "omega2": 2.0}[e["law"]]
            amp = e["amp_ref"] * (Om / Om_ref) ** p
            ph = np.radians(e["phase_deg"]) - omega * e["delay_s"]
            f = amp * np.exp(1j * ph)
            Tm = ref.point_map(np.asarray(e["position"]) - self.cg_p)
            gen = Tm.T @ ref.unit(e["direction"])
            F[:, :6] += f[:, None] * gen[None, :]
        return omega, F

    def solve(self, rpm):
        omega, F = self.force_vector(rpm)
        Z = self.impedance(omega)
        X = np.linalg.solve(Z, F[..., None])[..., 0]
        return omega, X

    # ---- channels
    def channels(self, rpm, specs):
        """specs: list of dicts {quantity, body, point_xyz, direction} or {quantity, mount, axis}.
        Returns (n_channels, n_rpm) complex phasors (m/s^2 or N), and omega."""
        omega, X = self.solve(rpm)
        out = np.zeros((len(specs), omega.size), dtype=complex)
        for c, s in enumerate(specs):
            if s["quantity"] == "acceleration":
                row = self.G_body(s["body"], s["point_xyz"])[AXES.index(s["direction"])]
                out[c] = -(omega**2) * (X @ row)
            else:
                i = self.mount_index[s["mount"]]
                mt = self.mounts[i]
                j = 0 if s["axis"] == "axial" else "uvw".index(s["axis"])
                A, B = self.mount_maps(i)
                b = mt.R[:, j] @ (A - B)
                d = self.mount_stiffness(i, omega)[j]
                out[c] = d * (X @ b)
        return out, omega

    def chassis_ke(self, rpm):
        omega, X = self.solve(rpm)
        Xc = X[:, 6:12]
        return 0.5 * omega**2 * np.real(np.einsum("wi,ij,wj->w", Xc.conj(), self.M_c, Xc))
