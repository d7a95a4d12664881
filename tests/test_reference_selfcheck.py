"""Sanity checks of the independent reference (tests/reference/design_md.py) against closed forms.

These only exercise the reference; they never touch the project packages.  Each test states the
derivation of the closed form it checks.
"""

from __future__ import annotations

import glob
import json
import math
import os

import numpy as np
import pytest

from tests.reference.design_md import G, reference_evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SYSTEM_FILES = [os.path.join(ROOT, "examples", "fwd-diesel-i4.json")] + sorted(
    glob.glob(os.path.join(ROOT, "tests", "data", "systems", "*.json"))
)


def _point_system(
    m_p=100.0,
    m_c=1000.0,
    k=(2.0e5, 3.0e5, 4.0e5),
    lmax=0.01,
    fmax=None,
    n=3,
    beta=1.3,
    loss_angle_deg=0.0,
    mount_offsets=((0.0, 0.0, 0.0),),
    corner_k=(1.0e6, 1.0e6, 5.0e4),
    corner_c=(0.0, 0.0, 0.0),
    powertrain_inertia=(0.01, 0.01, 0.01),
):
    """A hand-made system: both bodies have their CG at P = (0, 0, 0.5).

    Rubber mounts with global-aligned axes (u = x, w = z, hence v = w x u = y) sit at
    P + offset; one suspension corner sits at P.  By default fmax = k0 lmax, so a = 0 and the
    force law is linear.  The excitation force acts at P along z; the gas torque is zero.
    """
    cg = [0.0, 0.0, 0.5]
    k0 = [float(x) for x in k]
    lm = [lmax] * 3
    fm = [ki * lmax for ki in k0] if fmax is None else [float(x) for x in fmax]
    mounts = []
    for i, off in enumerate(mount_offsets):
        mounts.append(
            {
                "name": f"M{i}",
                "kind": "rubber",
                "position": [cg[j] + off[j] for j in range(3)],
                "axes": {"u": [1, 0, 0], "w": [0, 0, 1]},
                "k0": k0,
                "lmax": lm,
                "fmax": fm,
                "n": n,
                "beta": beta,
                "loss_angle_deg": loss_angle_deg,
            }
        )
    return {
        "format": "mountopt.system/1",
        "name": "closed-form test system",
        "powertrain": {
            "mass": m_p,
            "cg": cg,
            "inertia": np.diag(powertrain_inertia).tolist(),
            "crank_axis": [0.0, 1.0, 0.0],
        },
        "chassis": {"mass": m_c, "cg": cg, "inertia": np.diag([10.0, 10.0, 10.0]).tolist()},
        "mounts": mounts,
        "suspension": [{"name": "C", "position": cg, "k": list(corner_k), "c": list(corner_c)}],
        "engine": {
            "cylinders": 4,
            "reciprocating_mass": 0.9,
            "crank_radius": 0.045,
            "rod_ratio": 0.3,
            "centre": cg,
            "cylinder_axis": [0.0, 0.0, 1.0],
            "gas_torque_order2": 0.0,
            "gas_torque_phase_deg": 0.0,
            "idle_rpm": 800,
            "idle_mean_torque": 0.0,
        },
        "points": [{"name": "P", "body": "chassis", "position": cg}],
        "load_cases": [
            {"name": "static", "torque": 0.0, "accel_g": [0, 0, 0]},
            {"name": "braking", "torque": 0.0, "accel_g": [-0.5, 0, 0]},
        ],
    }


def test_single_linear_mount_static_deflection_and_modes():
    # Derivation: a point-like powertrain (mass m, mount at its CG, so T = [I3 | 0]) on one linear
    # mount (fmax = k0 lmax => a = 0, f = k0 l) with R = I.  Equilibrium k_z l_z = F_z = -m g
    # gives l_z = -m g / k_z.  For braking (accel_g = -0.5 e_x) F_x = -m g (-0.5) = +0.5 m g,
    # so l_x = 0.5 m g / k_x.  The mount at the CG has no rotational stiffness, so on-ground K_pp
    # = blkdiag(beta diag(k), 0): three zero (free rotation) modes and three translational modes
    # f_i = sqrt(beta k_i / m) / (2 pi), each with energy fraction 1 in its own coordinate.  The
    # bounce mode is the z mode: bounce_hz = sqrt(beta k_z / m) / (2 pi).
    m, k, beta = 100.0, (2.0e5, 3.0e5, 4.0e5), 1.3
    res = reference_evaluate(_point_system(m_p=m, k=k, beta=beta))

    static = res["load_cases"]["static"]
    np.testing.assert_allclose(static["translation_m"], [0.0, 0.0, -m * G / k[2]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(static["rotation_rad"], [0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(static["mount_deflection_m"]["M0"], [0.0, 0.0, -m * G / k[2]], rtol=1e-12, atol=1e-15)
    braking = res["load_cases"]["braking"]
    np.testing.assert_allclose(
        braking["translation_m"], [0.5 * m * G / k[0], 0.0, -m * G / k[2]], rtol=1e-12, atol=1e-15
    )
    assert res["max_mount_deflection_m"] == pytest.approx(m * G / k[2], rel=1e-12)
    assert res["max_rotation_deg"] == pytest.approx(0.0, abs=1e-12)

    f = np.asarray(res["modes"]["frequencies_hz"])
    expected = sorted(math.sqrt(beta * ki / m) / (2 * math.pi) for ki in k)
    np.testing.assert_allclose(f[:3], 0.0, atol=1e-3)
    np.testing.assert_allclose(f[3:], expected, rtol=1e-10)
    assert res["modes"]["bounce_hz"] == pytest.approx(math.sqrt(beta * k[2] / m) / (2 * math.pi), rel=1e-10)
    frac = np.asarray(res["modes"]["energy_fraction"])
    np.testing.assert_allclose(frac[:3, 3:], np.eye(3), atol=1e-10)  # k_x < k_y < k_z: x, y, z modes
    np.testing.assert_allclose(frac.sum(axis=0), 1.0, atol=1e-12)


def test_single_hardening_mount_static_deflection_and_tangent_mode():
    # Derivation: same point-like system, but fmax > k0 lmax so a = (fmax - k0 lmax)/lmax^3 > 0.
    # Vertical equilibrium: k0 |l| + a |l|^3 = m g (l < 0), a depressed cubic with a single real
    # root solved here with numpy.roots.  The idle tangent is k_t = k0 + 3 a l^2, so the bounce
    # frequency is sqrt(beta k_t / m) / (2 pi) (docs/physics.md, 1, 3, 4).
    m, k0z, lmax, fmaxz, beta = 150.0, 1.0e5, 0.01, 2.5e3, 1.25
    k = (2.0e5, 3.0e5, k0z)
    fmax = (k[0] * lmax, k[1] * lmax, fmaxz)
    res = reference_evaluate(_point_system(m_p=m, k=k, lmax=lmax, fmax=fmax, beta=beta))
    a = (fmaxz - k0z * lmax) / lmax**3
    roots = np.roots([a, 0.0, k0z, -m * G])
    s = float(roots[np.argmin(np.abs(roots.imag))].real)  # |l|
    assert res["load_cases"]["static"]["translation_m"][2] == pytest.approx(-s, rel=1e-10)
    kt = k0z + 3 * a * s**2
    assert res["modes"]["bounce_hz"] == pytest.approx(math.sqrt(beta * kt / m) / (2 * math.pi), rel=1e-9)


def test_per_axis_exponent_list():
    # Derivation: n given per axis ([3, 3, 2]).  On the z axis with n = 2 the law is
    # k0 |l| + a l^2 = m g (a quadratic), so |l| = (-k0 + sqrt(k0^2 + 4 a m g)) / (2 a) and
    # k_t = k0 + 2 a |l|.
    m, k0z, lmax, fmaxz, beta = 150.0, 1.0e5, 0.01, 2.5e3, 1.0
    k = (2.0e5, 3.0e5, k0z)
    fmax = (k[0] * lmax, k[1] * lmax, fmaxz)
    res = reference_evaluate(_point_system(m_p=m, k=k, lmax=lmax, fmax=fmax, n=[3, 3, 2], beta=beta))
    a = (fmaxz - k0z * lmax) / lmax**2
    s = (-k0z + math.sqrt(k0z**2 + 4 * a * m * G)) / (2 * a)
    assert res["load_cases"]["static"]["translation_m"][2] == pytest.approx(-s, rel=1e-10)
    kt = k0z + 2 * a * s
    assert res["modes"]["bounce_hz"] == pytest.approx(math.sqrt(beta * kt / m) / (2 * math.pi), rel=1e-9)


def test_four_symmetric_mounts_decoupled_modes_and_tra():
    # Derivation: four identical linear mounts (R = I, stiffness D = diag(kx, ky, kz)) at
    # CG + (+-a, +-b, 0).  With T(r) = [I | -skew(r)], the block T^T D T has translational part D,
    # coupling -D skew(r) (linear in r, cancels over the symmetric set) and rotational part
    # skew(r)^T D skew(r) = [[kz y^2, -kz x y, 0], [-kz x y, kz x^2, 0], [0, 0, kx y^2 + ky x^2]]
    # for r = (x, y, 0); the xy terms cancel too.  So with diagonal J, K_pp is diagonal:
    # beta * diag(4kx, 4ky, 4kz, 4kz b^2, 4kz a^2, 4(kx b^2 + ky a^2)), f_i = sqrt(K_ii/M_ii)/2pi.
    # Static sag is m g / (4 kz) at each mount.  TRA: J diagonal and crank = e_y give theta = e_y;
    # (K - w^2 M) q = (K_ry - w^2 J_yy) e_ry, so index = |K_ry - w^2 J_yy| / (w^2 J_yy).
    m, kx, ky, kz, a, b, beta = 120.0, 1.5e5, 1.0e5, 2.0e5, 0.3, 0.2, 1.2
    J = (4.0, 3.0, 5.0)
    offsets = [(sa * a, sb * b, 0.0) for sa in (1, -1) for sb in (1, -1)]
    system = _point_system(m_p=m, k=(kx, ky, kz), beta=beta, mount_offsets=offsets, powertrain_inertia=J)
    res = reference_evaluate(system, tra_frequency_hz=10.5)
    K = beta * np.array([4 * kx, 4 * ky, 4 * kz, 4 * kz * b**2, 4 * kz * a**2, 4 * (kx * b**2 + ky * a**2)])
    Mdiag = np.array([m, m, m, *J])
    expected = np.sqrt(K / Mdiag) / (2 * math.pi)
    order = np.argsort(expected)
    np.testing.assert_allclose(res["modes"]["frequencies_hz"], expected[order], rtol=1e-10)
    frac = np.asarray(res["modes"]["energy_fraction"])
    np.testing.assert_allclose(frac, np.eye(6)[:, order], atol=1e-10)
    assert res["modes"]["bounce_hz"] == pytest.approx(expected[2], rel=1e-10)
    for name in ("M0", "M1", "M2", "M3"):
        assert res["load_cases"]["static"]["mount_deflection_m"][name][2] == pytest.approx(-m * G / (4 * kz), rel=1e-10)
    wt2 = (2 * math.pi * 10.5) ** 2
    np.testing.assert_allclose(res["tra"]["direction"], [0.0, 1.0, 0.0], atol=1e-15)
    assert res["tra"]["index"] == pytest.approx(abs(K[4] - wt2 * J[1]) / (wt2 * J[1]), rel=1e-10)


def test_vertical_two_dof_forced_response():
    # Derivation: point-like powertrain and chassis share the point P, with one mount and one
    # suspension corner at P, so every T is [I | 0] and the z direction decouples:
    #   [kd - w^2 m_p, -kd; -kd, kd + kc + i w c - w^2 m_c] [Xp; Xc] = [F; 0],
    # kd = beta kz (1 + i tan(phi)) (docs/physics.md, 3, 6), F = 4 m_rec r lambda Omega^2 along z at P.
    # Eliminating Xp: Xc = kd F / ((kd - w^2 m_p)(kd + kc + i w c - w^2 m_c) - kd^2).
    # The crank torque only turns the powertrain (no rotational stiffness at P), so the chassis
    # moves in z only: chassis_ke = 1/2 w^2 m_c |Xc|^2 (docs/physics.md, 7) and the point accel at P is
    # a_z = w^2 |Xc|, accel_db = 20 log10(w^2 |Xc|).
    m_p, m_c, kz, beta, phi_deg, kc, cc = 100.0, 1000.0, 4.0e5, 1.3, 6.0, 5.0e4, 1.5e3
    system = _point_system(
        m_p=m_p,
        m_c=m_c,
        k=(2e5, 3e5, kz),
        beta=beta,
        loss_angle_deg=phi_deg,
        corner_k=(1e6, 1e6, kc),
        corner_c=(1e3, 1e3, cc),
    )
    res = reference_evaluate(system)
    eng = system["engine"]
    kd = beta * kz * (1 + 1j * math.tan(math.radians(phi_deg)))

    def closed_form(rpm):
        Omega = 2 * math.pi * rpm / 60
        w = 2 * Omega
        F = 4 * eng["reciprocating_mass"] * eng["crank_radius"] * eng["rod_ratio"] * Omega**2
        Xc = kd * F / ((kd - w**2 * m_p) * (kd + kc + 1j * w * cc - w**2 * m_c) - kd**2)
        return w, Xc

    rpms = np.linspace(600.0, 1200.0, 61)
    ke = []
    for rpm in rpms:
        w, Xc = closed_form(rpm)
        ke.append(0.5 * w**2 * m_c * abs(Xc) ** 2)
    ke = np.asarray(ke)
    np.testing.assert_allclose(res["response"]["sweep"]["rpm"], rpms, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["response"]["sweep"]["chassis_ke"], ke, rtol=1e-9)
    assert res["response"]["chassis_ke_rms"] == pytest.approx(math.sqrt(np.mean(ke**2)), rel=1e-9)
    w, Xc = closed_form(eng["idle_rpm"])
    assert res["response"]["points"]["P"]["accel_db"]["z"] == pytest.approx(20 * math.log10(w**2 * abs(Xc)), abs=1e-9)


@pytest.mark.parametrize("path", SYSTEM_FILES, ids=os.path.basename)
def test_shipped_and_variant_systems_are_consistent(path):
    # Derivation: sum_k phi_kr (M phi_r)_k = phi_r^T M phi_r, so every energy-fraction column sums
    # to exactly 1 (docs/physics.md, 4).  theta = J^-1 e_c with J positive definite gives
    # e_c . theta = e_c^T J^-1 e_c > 0 (docs/physics.md, 5).  The sweep is 600..1200 rpm in 61 points.
    with open(path) as fh:
        system = json.load(fh)
    res = reference_evaluate(system)
    frac = np.asarray(res["modes"]["energy_fraction"])
    assert frac.shape == (6, 6)
    np.testing.assert_allclose(frac.sum(axis=0), 1.0, atol=1e-10)
    f = np.asarray(res["modes"]["frequencies_hz"])
    assert np.all(np.diff(f) >= 0) and f[0] > 0
    crank = np.asarray(system["powertrain"]["crank_axis"], dtype=float)
    d = np.asarray(res["tra"]["direction"])
    assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-12) and d @ crank > 0
    assert len(res["response"]["sweep"]["rpm"]) == 61
    assert res["response"]["sweep"]["rpm"][0] == 600.0 and res["response"]["sweep"]["rpm"][-1] == 1200.0
    assert set(res["load_cases"]) == {c["name"] for c in system["load_cases"]}
    for point in system["points"]:
        assert all(math.isfinite(v) for v in res["response"]["points"][point["name"]]["accel_db"].values())
