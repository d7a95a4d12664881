"""Independent, per-design reference implementation of docs/physics.md definitions 1-7.

This module is deliberately plain: loops over mounts and frequencies, small dense matrices,
one design at a time.  It must NOT import anything from the project packages ``models``,
``solver`` or ``app``; it exists to cross-check their vectorised physics.

Conventions (docs/physics.md, "Conventions"):

* ISO 8855 axes (x forward, y left, z up), SI units, frequencies in Hz at the interface.
* Each rigid body has generalised coordinates ``q = [ux, uy, uz, rx, ry, rz]`` at its own
  nominal CG, in global axes, with small rotations.  Full-system order: powertrain 0-5,
  chassis 6-11.
* A point at offset ``r = p - cg`` moves by ``u + theta x r = T(r) q`` with
  ``T(r) = [I3 | -skew(r)]`` (shape 3x6).
* Body mass matrix ``blkdiag(m I3, J)`` with J the full inertia tensor about the CG.

Physics (docs/physics.md, 1-7):

1. Mount force law per local axis: ``f(l) = k0 l + a sign(l)|l|^n``,
   ``a = (fmax - k0 lmax)/lmax^n``; tangent ``k_t = k0 + n a |l|^(n-1)``.
   Rubber: ``R = [u v w]``, ``v = w x u``.  Rod: stiff only along its unit axis.
2. Working point: chassis fixed; powertrain load ``F = M[:, :3] (-g (accel_g + e_z))`` plus the
   crank torque about the unit crank axis; nonlinear equilibrium solved by Newton.
3. Dynamic stiffness at the idle working point: ``beta k_t (1 + i tan(loss_angle))``.
4. On-ground modes: ``eig(K_pp, M_p)``, K_pp from ``beta k_t``; kinetic-energy fractions.
5. TRA: ``theta = J^-1 e_crank`` normalised; decoupling index at f_TRA.
6. Forced response of the 12-DOF system, I4 order-2 excitation.
7. Indices: chassis_ke(w), chassis_ke_rms, point accel dB, bounce_hz, max deflection/rotation.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.optimize

G = 9.80665  # m/s^2, standard gravity
E_Z = np.array([0.0, 0.0, 1.0])
AXES = ("x", "y", "z")

STEP_TOL_M = 1e-12  # Newton step tolerance (docs/physics.md, 2: "to 1e-12 m")
RESIDUAL_TOL_N = 1e-9  # equilibrium residual that counts as converged


# --------------------------------------------------------------------------------------------
# Small geometric helpers
# --------------------------------------------------------------------------------------------


def unit(v) -> np.ndarray:
    """Return ``v`` (3,) normalised to unit length; raises on a zero vector."""
    v = np.asarray(v, dtype=float).reshape(3)
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise ValueError("zero-length direction vector")
    return v / norm


def skew(r) -> np.ndarray:
    """Cross-product matrix: ``skew(r) @ x == np.cross(r, x)``.  Shape (3, 3)."""
    x, y, z = np.asarray(r, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def point_map(r) -> np.ndarray:
    """``T(r) = [I3 | -skew(r)]`` (3, 6): displacement of a point at offset ``r`` from the CG.

    ``T(r) @ [u, theta] = u + theta x r`` because ``theta x r = -r x theta = -skew(r) theta``.
    """
    return np.hstack([np.eye(3), -skew(r)])


def body_mass_matrix(body: dict) -> np.ndarray:
    """``blkdiag(m I3, J)`` (6, 6) in kg and kg m^2 for a body dict (mass, inertia)."""
    m = float(body["mass"])
    J = np.asarray(body["inertia"], dtype=float).reshape(3, 3)
    if m <= 0.0:
        raise ValueError("mass must be positive")
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[3:, 3:] = J
    return M


def _per_axis(value, count: int) -> np.ndarray:
    """Broadcast a scalar or a list to an array of ``count`` floats."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(count, float(arr))
    arr = arr.reshape(-1)
    if arr.size != count:
        raise ValueError(f"expected {count} values, got {arr.size}")
    return arr


def _any_perpendicular(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing the unit vector ``a`` to a right-handed orthonormal frame."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    b = np.cross(helper, a)
    b /= np.linalg.norm(b)
    c = np.cross(a, b)
    return b, c


# --------------------------------------------------------------------------------------------
# Mounts and the force law (definition 1)
# --------------------------------------------------------------------------------------------


class Mount:
    """One mount in plain form.

    Attributes
    ----------
    R : (3, n_local) columns are the unit local axes that carry stiffness, in global axes.
        Rubber: ``[u, v, w]`` (n_local = 3).  Rod: ``[axis]`` (n_local = 1).
    R_report : (3, 3) frame used to report the local deflection.  Rubber: ``[u, v, w]``.
        Rod: ``[axis, b, c]`` with b, c any perpendicular pair (only the axial one counts).
    k0 (N/m), lmax (m), fmax (N), n (-) : (n_local,) per local stiff axis.
    beta (-), eta = tan(loss_angle) (-) : scalars.
    """

    def __init__(self, spec: dict):
        self.name = str(spec["name"])
        self.kind = str(spec["kind"])
        self.position = np.asarray(spec["position"], dtype=float).reshape(3)
        if self.kind == "rubber":
            u = unit(spec["axes"]["u"])
            w = unit(spec["axes"]["w"])
            if abs(float(u @ w)) > 1e-6:
                raise ValueError(f"mount {self.name}: u and w are not perpendicular")
            v = np.cross(w, u)  # docs/physics.md, 1: v = w x u
            self.R = np.column_stack([u, v, w])
            self.R_report = self.R
            count = 3
        elif self.kind == "rod":
            a = unit(spec["axis"])
            self.R = a.reshape(3, 1)
            b, c = _any_perpendicular(a)
            self.R_report = np.column_stack([a, b, c])
            count = 1
        else:
            raise ValueError(f"mount {self.name}: unknown kind {self.kind!r}")
        self.k0 = _per_axis(spec["k0"], count)
        self.lmax = _per_axis(spec["lmax"], count)
        self.fmax = _per_axis(spec["fmax"], count)
        self.n = _per_axis(spec["n"], count)
        self.beta = float(spec["beta"])
        self.eta = math.tan(math.radians(float(spec["loss_angle_deg"])))
        # a = (fmax - k0 lmax) / lmax^n, per local axis
        self.a = (self.fmax - self.k0 * self.lmax) / self.lmax**self.n

    def force_and_tangent(self, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force law per stiff local axis.

        l : (n_local,) local deflection in m (powertrain side relative to chassis side).
        Returns f (N) and k_t (N/m), both (n_local,):
        ``f = k0 l + a sign(l)|l|^n``, ``k_t = k0 + n a |l|^(n-1)``.
        """
        f = np.zeros_like(l)
        kt = np.zeros_like(l)
        for j in range(l.size):
            lj = float(l[j])
            f[j] = self.k0[j] * lj + self.a[j] * math.copysign(abs(lj) ** self.n[j], lj)
            if lj == 0.0 and self.n[j] < 1.0:
                raise ValueError("exponent n < 1 has no tangent at l = 0")
            kt[j] = self.k0[j] + self.n[j] * self.a[j] * abs(lj) ** (self.n[j] - 1.0)
        return f, kt


# --------------------------------------------------------------------------------------------
# Static working point (definition 2)
# --------------------------------------------------------------------------------------------


class WorkingPoint:
    """Result of a static solve: powertrain q (6,), per mount local l and k_t (n_local,)."""

    def __init__(self, q, local_deflections, tangents, residual):
        self.q = q
        self.local_deflections = local_deflections
        self.tangents = tangents
        self.residual = residual


def _mount_terms(mounts, cg_p, q):
    """Internal force vector (6,), tangent stiffness (6,6), per-mount l and k_t at q.

    The mount force f on the chassis is +R f(l); on the powertrain it is -R f(l), so the
    powertrain equilibrium reads ``sum_m T_m^T R f(R^T T_m q) = F``.
    """
    internal = np.zeros(6)
    K = np.zeros((6, 6))
    ls, kts = [], []
    for mount in mounts:
        T = point_map(mount.position - cg_p)
        l = mount.R.T @ (T @ q)
        f, kt = mount.force_and_tangent(l)
        internal += T.T @ (mount.R @ f)
        K += T.T @ mount.R @ np.diag(kt) @ mount.R.T @ T
        ls.append(l)
        kts.append(kt)
    return internal, K, ls, kts


def powertrain_load(M_p: np.ndarray, crank_unit: np.ndarray, torque: float, accel_g) -> np.ndarray:
    """``F = M_p[:, :3] (-g (accel_g + e_z))`` plus ``torque * e_crank`` on rotations. (6,) N, N m."""
    F = M_p[:, :3] @ (-G * (np.asarray(accel_g, dtype=float).reshape(3) + E_Z))
    F = F.copy()
    F[3:] += float(torque) * crank_unit
    return F


def static_working_point(mounts, cg_p, M_p, crank_unit, torque, accel_g) -> WorkingPoint:
    """Solve the nonlinear powertrain equilibrium with the chassis fixed.

    Newton's method with a backtracking line search, started from the unloaded state q = 0,
    stopping when the step is below 1e-12 (m / rad) and the residual below 1e-9 N.  A
    least-squares step is used so that rotations which no mount restrains (only possible in
    hand-made test systems) simply stay at zero.  If Newton does not converge, scipy's hybrid
    root finder is tried from the last iterate.  The result is checked: residual < 1e-9 N.
    """
    F = powertrain_load(M_p, crank_unit, torque, accel_g)

    def residual(q):
        internal, _, _, _ = _mount_terms(mounts, cg_p, q)
        return F - internal

    q = np.zeros(6)
    r = residual(q)
    for _ in range(500):
        _, K, _, _ = _mount_terms(mounts, cg_p, q)
        dq = np.linalg.lstsq(K, r, rcond=None)[0]
        step = 1.0
        r_norm = np.linalg.norm(r)
        for _ in range(60):
            q_try = q + step * dq
            r_try = residual(q_try)
            if np.linalg.norm(r_try) < r_norm or np.linalg.norm(r_try) <= RESIDUAL_TOL_N:
                break
            step *= 0.5
        q, r = q_try, r_try
        if np.max(np.abs(step * dq)) < STEP_TOL_M and np.max(np.abs(r)) < RESIDUAL_TOL_N:
            break
    if not np.max(np.abs(r)) < RESIDUAL_TOL_N:
        sol = scipy.optimize.root(
            residual,
            q,
            jac=lambda x: -_mount_terms(mounts, cg_p, x)[1],
            method="hybr",
            options={"xtol": 1e-15},
        )
        q = sol.x
        r = residual(q)
    if not np.max(np.abs(r)) < RESIDUAL_TOL_N:
        raise RuntimeError(f"static equilibrium did not converge: residual {np.max(np.abs(r)):.3e} N")
    _, _, ls, kts = _mount_terms(mounts, cg_p, q)
    return WorkingPoint(q, ls, kts, r)


# --------------------------------------------------------------------------------------------
# Modes (definition 4), TRA (definition 5)
# --------------------------------------------------------------------------------------------


def dynamic_stiffness_pp(mounts, cg_p, tangents) -> np.ndarray:
    """Real on-ground stiffness ``K_pp = sum T^T R diag(beta k_t) R^T T`` (6, 6) N/m, N m/rad."""
    K = np.zeros((6, 6))
    for mount, kt in zip(mounts, tangents):
        T = point_map(mount.position - cg_p)
        K += T.T @ mount.R @ np.diag(mount.beta * kt) @ mount.R.T @ T
    return K


def modes(K_pp: np.ndarray, M_p: np.ndarray):
    """Frequencies (6,) Hz ascending, energy fractions (6, 6) [coordinate, mode], bounce Hz."""
    lam, phi = scipy.linalg.eigh(K_pp, M_p)
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    freqs = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)
    fractions = np.zeros((6, 6))
    for r in range(6):
        phi_r = phi[:, r]
        m_phi = M_p @ phi_r
        modal_mass = float(phi_r @ m_phi)
        for k in range(6):
            fractions[k, r] = phi_r[k] * m_phi[k] / modal_mass
    bounce_mode = int(np.argmax(fractions[2, :]))
    return freqs, fractions, float(freqs[bounce_mode])


def tra(K_pp: np.ndarray, M_p: np.ndarray, crank_unit: np.ndarray, f_tra_hz: float):
    """TRA direction (3,) (unit, dot with the crank axis >= 0) and the decoupling index (-)."""
    J = M_p[3:, 3:]
    theta = np.linalg.solve(J, crank_unit)
    theta = theta / np.linalg.norm(theta)
    if float(theta @ crank_unit) < 0.0:
        theta = -theta
    q = np.concatenate([np.zeros(3), theta])
    w_t = 2.0 * math.pi * f_tra_hz
    index = np.linalg.norm((K_pp - w_t**2 * M_p) @ q) / np.linalg.norm(w_t**2 * M_p @ q)
    return theta, float(index)


# --------------------------------------------------------------------------------------------
# Forced response (definitions 6, 7)
# --------------------------------------------------------------------------------------------


def impedance(omega, mounts, tangents, cg_p, cg_c, M_p, M_c, corners) -> np.ndarray:
    """12-DOF dynamic stiffness Z(omega) (12, 12) complex, order [powertrain 0-5, chassis 6-11]."""
    Z = np.zeros((12, 12), dtype=complex)
    for mount, kt in zip(mounts, tangents):
        B = np.hstack([point_map(mount.position - cg_p), -point_map(mount.position - cg_c)])
        D = np.diag(mount.beta * kt * (1.0 + 1j * mount.eta))
        Z += B.T @ mount.R @ D @ mount.R.T @ B
    for corner in corners:
        T = point_map(np.asarray(corner["position"], dtype=float) - cg_c)
        KC = np.diag(np.asarray(corner["k"], dtype=float)) + 1j * omega * np.diag(np.asarray(corner["c"], dtype=float))
        Z[6:, 6:] += T.T @ KC @ T
    Z[:6, :6] -= omega**2 * M_p
    Z[6:, 6:] -= omega**2 * M_c
    return Z


def excitation(rpm: float, engine: dict, cg_p, crank_unit) -> tuple[float, np.ndarray]:
    """Order-2 I4 excitation at ``rpm``: returns (omega rad/s, F (12,) complex N and N m).

    Omega = 2 pi rpm/60, omega = 2 Omega.  Force ``4 m_rec r lambda Omega^2`` along the unit
    cylinder axis at engine.centre (phase 0); torque ``T_gas e^{i phi} - 2 m_rec r^2 Omega^2``
    about the unit crank axis.  Both act on the powertrain.
    """
    Omega = 2.0 * math.pi * float(rpm) / 60.0
    omega = 2.0 * Omega
    m_rec = float(engine["reciprocating_mass"])
    r = float(engine["crank_radius"])
    lam = float(engine["rod_ratio"])
    cyl = unit(engine["cylinder_axis"])
    centre = np.asarray(engine["centre"], dtype=float)
    force = 4.0 * m_rec * r * lam * Omega**2 * cyl
    phase = math.radians(float(engine.get("gas_torque_phase_deg", 0.0)))
    torque = float(engine["gas_torque_order2"]) * complex(math.cos(phase), math.sin(phase))
    torque -= 2.0 * m_rec * r**2 * Omega**2
    F = np.zeros(12, dtype=complex)
    F[:6] += point_map(centre - cg_p).T @ force
    F[3:6] += torque * crank_unit
    return omega, F


def _db(magnitude: float) -> float:
    """``20 log10(magnitude)`` re 1 (m/s^2); ``-inf`` for an exactly zero magnitude."""
    return float(20.0 * math.log10(magnitude)) if magnitude > 0.0 else -math.inf


# --------------------------------------------------------------------------------------------
# The whole evaluation
# --------------------------------------------------------------------------------------------


def reference_evaluate(system: dict, tra_frequency_hz: float = 10.5, sweep_rpm=(600.0, 1200.0, 61)) -> dict:
    """Evaluate one system dict (json.load of a ``mountopt.system/1`` file) per docs/physics.md 1-7.

    Returns nested dicts shaped like ``mountopt evaluate --json``:
    ``modes.{frequencies_hz (6,) Hz, energy_fraction (6x6) rows x,y,z,rx,ry,rz cols modes,
    bounce_hz}``, ``tra.{direction (3,), index}``, ``load_cases.<name>.{rotation_rad (3,),
    translation_m (3,), mount_deflection_m.<mount> (3,) local}``, ``response.{chassis_ke_rms J,
    points.<name>.accel_db.{x,y,z} dB re 1 m/s^2 at idle_rpm, sweep.{rpm, chassis_ke J}}``,
    ``max_mount_deflection_m`` m and ``max_rotation_deg`` deg.
    """
    if system.get("effects"):
        raise NotImplementedError("the reference implements docs/physics.md 1-7 only, without effects[]")
    pt = system["powertrain"]
    ch = system["chassis"]
    cg_p = np.asarray(pt["cg"], dtype=float)
    cg_c = np.asarray(ch["cg"], dtype=float)
    M_p = body_mass_matrix(pt)
    M_c = body_mass_matrix(ch)
    crank_unit = unit(pt["crank_axis"])
    mounts = [Mount(spec) for spec in system["mounts"]]
    corners = list(system.get("suspension", []))
    engine = system["engine"]

    # Load cases (definition 2)
    load_cases = {}
    max_defl = 0.0
    max_rot = 0.0
    for case in system.get("load_cases", []):
        wp = static_working_point(mounts, cg_p, M_p, crank_unit, case["torque"], case["accel_g"])
        deflections = {}
        for mount in mounts:
            T = point_map(mount.position - cg_p)
            l_report = mount.R_report.T @ (T @ wp.q)
            deflections[mount.name] = [float(x) for x in l_report]
            counted = l_report[:1] if mount.kind == "rod" else l_report
            max_defl = max(max_defl, float(np.max(np.abs(counted))))
        max_rot = max(max_rot, float(np.max(np.abs(wp.q[3:]))))
        load_cases[str(case["name"])] = {
            "rotation_rad": [float(x) for x in wp.q[3:]],
            "translation_m": [float(x) for x in wp.q[:3]],
            "mount_deflection_m": deflections,
        }

    # Idle working point (definition 3)
    idle = static_working_point(mounts, cg_p, M_p, crank_unit, float(engine["idle_mean_torque"]), [0.0, 0.0, 0.0])
    K_pp = dynamic_stiffness_pp(mounts, cg_p, idle.tangents)

    # Modes (definition 4) and TRA (definition 5)
    freqs, fractions, bounce_hz = modes(K_pp, M_p)
    tra_dir, tra_index = tra(K_pp, M_p, crank_unit, tra_frequency_hz)

    # Forced response (definitions 6, 7)
    def solve(rpm):
        omega, F = excitation(rpm, engine, cg_p, crank_unit)
        Z = impedance(omega, mounts, idle.tangents, cg_p, cg_c, M_p, M_c, corners)
        X = np.linalg.solve(Z, F)
        return omega, X

    lo, hi, count = sweep_rpm
    rpms = np.linspace(float(lo), float(hi), int(count))
    kes = []
    for rpm in rpms:
        omega, X = solve(rpm)
        X_c = X[6:]
        kes.append(0.5 * omega**2 * float(np.real(np.conj(X_c) @ (M_c @ X_c))))
    kes = np.asarray(kes)
    ke_rms = float(np.sqrt(np.mean(kes**2)))

    omega_idle, X_idle = solve(float(engine["idle_rpm"]))
    points = {}
    for point in system.get("points", []):
        body = point.get("body", "chassis")
        if body == "chassis":
            cg, X_body = cg_c, X_idle[6:]
        elif body == "powertrain":
            cg, X_body = cg_p, X_idle[:6]
        else:
            raise ValueError(f"point {point['name']}: unknown body {body!r}")
        a = omega_idle**2 * (point_map(np.asarray(point["position"], dtype=float) - cg) @ X_body)
        points[str(point["name"])] = {"accel_db": {AXES[j]: _db(abs(a[j])) for j in range(3)}}

    return {
        "modes": {
            "frequencies_hz": [float(x) for x in freqs],
            "energy_fraction": [[float(x) for x in row] for row in fractions],
            "bounce_hz": bounce_hz,
        },
        "tra": {"direction": [float(x) for x in tra_dir], "index": tra_index},
        "load_cases": load_cases,
        "response": {
            "chassis_ke_rms": ke_rms,
            "points": points,
            "sweep": {"rpm": [float(x) for x in rpms], "chassis_ke": [float(x) for x in kes]},
        },
        "max_mount_deflection_m": max_defl,
        "max_rotation_deg": math.degrees(max_rot),
    }


if __name__ == "__main__":  # pragma: no cover - convenience for a quick look
    import json
    import sys

    with open(sys.argv[1]) as fh:
        print(json.dumps(reference_evaluate(json.load(fh)), indent=2))
