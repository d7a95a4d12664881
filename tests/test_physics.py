"""Physics against closed forms. Each test names where its reference value comes from.

All systems here are built in the test, so every reference is independent of the shipped
example's numbers.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from models.evaluate import EvaluationSettings, evaluate
from models.layout import ParameterLayout
from models.modal import generalized_modes
from models.mounts import powertrain_stiffness
from models.rigid import GRAVITY
from models.system import parse_system
from models.rigid import point_map, skew
from models.tra import decoupling_index, tra_motion

from .study_helpers import example_system, rubber_mount, symmetric_system


def run(data):
    spec = parse_system(data)
    layout = ParameterLayout.from_spec(spec)
    batch = layout.assemble(layout.matrix(1))
    return batch, evaluate(batch)


def test_point_mass_on_one_linear_mount():
    # Single-DOF oscillator: f = sqrt(k/m)/2π (any vibrations text, e.g. Rao, Mechanical
    # Vibrations, eq. 2.15); the dynamic stiffness is β·k0 (docs/physics.md, 3).
    m, k, beta = 120.0, np.array([9.0e4, 1.6e5, 2.5e5]), 1.2
    data = symmetric_system(m=m)
    data["mounts"] = [rubber_mount("ONE", (0.0, 0.0, 0.0), k, beta=beta)]
    layout = ParameterLayout.from_spec(parse_system(data))
    batch = layout.assemble(layout.matrix(1))
    d_p, _ = batch.mount_maps()
    modes = generalized_modes(powertrain_stiffness(d_p, beta * batch.k0), batch.mp)
    expected = np.sqrt(beta * k / m) / (2 * np.pi)
    np.testing.assert_allclose(modes.frequencies_hz[0, 3:], np.sort(expected), rtol=1e-12)
    np.testing.assert_allclose(modes.frequencies_hz[0, :3], 0.0, atol=1e-6)  # free rotations


def test_symmetric_layout_decouples_with_analytic_frequencies():
    # Four mounts at (±a, ±b, 0): K = diag(4kx, 4ky, 4kz, 4kz b², 4kz a², 4(kx b² + ky a²))
    # from the point map u = θ × r (docs/physics.md, Conventions); f = sqrt(K_ii/M_ii)/2π.
    m, J, (kx, ky, kz), a, b, beta = 150.0, (4.0, 6.0, 8.0), (1.0e5, 1.4e5, 2.0e5), 0.3, 0.2, 1.3
    _, ev = run(symmetric_system(m, J, (kx, ky, kz), a, b, beta))
    stiff = beta * np.array([4 * kx, 4 * ky, 4 * kz, 4 * kz * b**2, 4 * kz * a**2, 4 * (kx * b**2 + ky * a**2)])
    inertia = np.array([m, m, m, *J])
    expected = np.sqrt(stiff / inertia) / (2 * np.pi)
    order = np.argsort(expected)
    np.testing.assert_allclose(ev.modes.frequencies_hz[0], expected[order], rtol=1e-10)
    np.testing.assert_allclose(ev.modes.energy_fraction[0], np.eye(6)[:, order], atol=1e-10)
    assert ev.modes.bounce_hz[0] == pytest.approx(expected[2], rel=1e-10)


def test_tra_of_diagonal_and_full_inertia_against_inverse_times_crank_axis():
    # θ = J⁻¹ e (docs/physics.md, 5). Diagonal: θ ∝ (e_x/Jxx, e_y/Jyy, e_z/Jzz). Full: the
    # inverse by the adjugate (Cramer's rule), written out here independently of numpy.
    e = np.array([0.2, 1.0, -0.1]) / np.linalg.norm([0.2, 1.0, -0.1])
    diag = np.diag([5.0, 3.0, 7.0])
    m = np.zeros((1, 6, 6))
    m[0, :3, :3] = 150.0 * np.eye(3)  # coordinates at the CG
    m[0, 3:, 3:] = diag
    expected = e / np.diag(diag)
    np.testing.assert_allclose(tra_motion(m, e[None])[0], [0, 0, 0, *(expected / np.linalg.norm(expected))], atol=1e-15)

    J = np.array([[6.1, 0.85, -0.62], [0.85, 3.05, 0.21], [-0.62, 0.21, 7.4]])
    adj = np.array(
        [
            [
                J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1],
                J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2],
                J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1],
            ],
            [
                J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2],
                J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0],
                J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2],
            ],
            [
                J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0],
                J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1],
                J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0],
            ],
        ]
    )
    theta = adj @ e  # det(J) > 0 only scales
    m[0, 3:, 3:] = J
    np.testing.assert_allclose(tra_motion(m, e[None])[0], [0, 0, 0, *(theta / np.linalg.norm(theta))], atol=1e-15)


def test_tra_and_index_do_not_depend_on_where_the_coordinates_are():
    # A scatter point mass or a cg_offset moves the CG to c while the coordinates stay at the
    # nominal one. The same body and mounts written about a point p = −c (the CG at c from
    # there) must give the TRA and the index of docs/physics.md, 5, written at the CG. The
    # change of coordinates, independently of the code: a point moves by T(c)·q_p there, so
    # q_cg = T_c q_p with T_c = [[I, −skew(c)], [0, I]], and M_p = T_cᵀ M_cg T_c (K alike).
    rng = np.random.default_rng(7)
    e = np.array([0.1, 1.0, 0.05]) / np.linalg.norm([0.1, 1.0, 0.05])
    J = np.array([[9.0, 0.8, -0.5], [0.8, 14.0, 0.3], [-0.5, 0.3, 12.0]])
    m_cg = np.zeros((6, 6))
    m_cg[:3, :3], m_cg[3:, 3:] = 180.0 * np.eye(3), J
    a = rng.standard_normal((6, 6))
    k_cg = a @ a.T * 2e5 + np.eye(6) * 1e5
    theta = np.linalg.solve(J, e)
    theta /= np.linalg.norm(theta)
    q_cg = np.concatenate([np.zeros(3), theta])
    w2 = (2 * np.pi * 10.5) ** 2
    index_cg = np.linalg.norm((k_cg - w2 * m_cg) @ q_cg) / np.linalg.norm(w2 * m_cg @ q_cg)

    c = np.array([0.03, -0.02, 0.05])
    t_c = np.eye(6)
    t_c[:3, 3:] = -skew(c)
    np.testing.assert_array_equal(t_c[:3], point_map(c))
    m_p, k_p = t_c.T @ m_cg @ t_c, t_c.T @ k_cg @ t_c
    motion = tra_motion(m_p[None], e[None])[0]
    # a rotation θ about the CG at c moves the origin by θ × (0 − c) = c × θ
    np.testing.assert_allclose(motion, [*np.cross(c, theta), *theta], rtol=1e-12, atol=1e-15)
    assert decoupling_index(k_p[None], m_p[None], motion[None], 10.5)[0] == pytest.approx(index_cg, rel=1e-12)
    # The rotation [0, θ] about the origin, the formula read literally there, is another motion:
    literal = np.concatenate([np.zeros(3), theta])
    literal_index = np.linalg.norm((k_p - w2 * m_p) @ literal) / np.linalg.norm(w2 * m_p @ literal)
    assert abs(literal_index / index_cg - 1) > 0.05


def test_tra_index_is_zero_when_the_tra_is_a_mode_at_f_tra():
    # Symmetric layout: rotation about y is a mode at sqrt(β 4 kz a² / Jyy)/2π; with the crank
    # along y and diagonal J the TRA is that axis, so the index vanishes at that frequency.
    data = symmetric_system()
    data["powertrain"]["crank_axis"] = [0.0, 1.0, 0.0]
    spec = parse_system(data)
    layout = ParameterLayout.from_spec(spec)
    batch = layout.assemble(layout.matrix(1))
    f_pitch = math.sqrt(1.3 * 4 * 2.0e5 * 0.3**2 / 6.0) / (2 * math.pi)

    ev = evaluate(batch, EvaluationSettings(tra_frequency_hz=f_pitch))
    assert ev.tra_index[0] == pytest.approx(0.0, abs=1e-12)
    # At 2·f_pitch: K q = ω_p² J q and ω_t² M q = 4 ω_p² J q, so the index is |1 − 4|/4.
    ev = evaluate(batch, EvaluationSettings(tra_frequency_hz=2 * f_pitch))
    assert ev.tra_index[0] == pytest.approx(0.75, rel=1e-12)


def test_linear_law_static_deflection_is_mg_over_k():
    # Linear law (fmax = k0·lmax): 4 kz uz = −m g; braking at −0.8 g adds the d'Alembert
    # load +0.8 m g along x, so 4 kx ux = 0.8 m g (docs/physics.md, 2).
    m, (kx, ky, kz) = 150.0, (1.0e5, 1.4e5, 2.0e5)
    data = symmetric_system(m=m, k=(kx, ky, kz))
    data["load_cases"] = [
        {"name": "static", "torque": 0.0, "accel_g": [0, 0, 0]},
        {"name": "braking", "torque": 0.0, "accel_g": [-0.8, 0, 0]},
    ]
    _, ev = run(data)
    q = ev.load_cases.q[0]
    assert q[0, 2] == pytest.approx(-m * GRAVITY / (4 * kz), rel=1e-12)
    assert q[1, 0] == pytest.approx(0.8 * m * GRAVITY / (4 * kx), rel=1e-12)
    np.testing.assert_allclose(q[0, [0, 1, 3, 4, 5]], 0.0, atol=1e-15)
    assert ev.load_cases.converged.all()


def test_cubic_law_against_a_hand_solved_static_point():
    # Choose the answer l* = 5 mm, then the mass that makes it the equilibrium:
    # 4 (k0 l* + a l*³) = m g with a = (fmax − k0 lmax)/lmax³ (docs/physics.md, 1).
    k0, lmax, fmax, l_star = 1.0e5, 0.008, 2400.0, 0.005
    a = (fmax - k0 * lmax) / lmax**3
    m = 4 * (k0 * l_star + a * l_star**3) / GRAVITY
    data = symmetric_system(m=m)
    data["mounts"] = [
        rubber_mount(f"M{i}", (sx * 0.3, sy * 0.2, 0.0), (k0, k0, k0), lmax=lmax, linear=False, fmax=[fmax] * 3)
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]
    data["load_cases"] = [{"name": "static", "torque": 0.0, "accel_g": [0, 0, 0]}]
    _, ev = run(data)
    assert ev.load_cases.q[0, 0, 2] == pytest.approx(-l_star, abs=1e-12)
    # Tangent at the working point: k0 + 3 a l*² per mount (derivative of the law).
    np.testing.assert_allclose(ev.load_cases.tangent[0, 0, :, 2], k0 + 3 * a * l_star**2, rtol=1e-9)


def test_12dof_response_reduces_to_a_two_dof_closed_form():
    # Both CGs at the origin, mounts at (±a, ±b, 0), corners at (±c, ±d, 0), force along z
    # at the CG: vertical motion decouples into the 2-DOF system
    #   [K1 − ω²m1, −K1; −K1, K1 + K2 + iωC2 − ω²m2] [X1; X2] = [F; 0]
    # with K1 = 4βkz(1 + i tanφ), K2 = 4kz_s, C2 = 4cz_s, F = 4 m r λ Ω² (docs/physics.md, 6), solved
    # here by Cramer's rule.
    beta, loss, kz = 1.3, 6.0, 2.0e5
    data = symmetric_system(beta=beta, loss=loss)
    data["chassis"].update(cg=[0.0, 0.0, 0.0], inertia=[[400.0, 0, 0], [0, 1500.0, 0], [0, 0, 1700.0]])
    data["suspension"] = [
        {
            "name": f"S{i}",
            "position": [sx * 1.3, sy * 0.75, 0.0],
            "k": [2e5, 2e5, 25000.0],
            "c": [2000.0, 2000.0, 1500.0],
        }
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]
    data["engine"].update(cylinder_axis=[0.0, 0.0, 1.0], centre=[0.0, 0.0, 0.0])
    batch, ev = run(data)
    m1, m2 = data["powertrain"]["mass"], data["chassis"]["mass"]
    e = data["engine"]
    omega_crank = 2 * np.pi * ev.sweep_rpm / 60
    w = 2 * omega_crank
    force = 4 * e["reciprocating_mass"] * e["crank_radius"] * e["rod_ratio"] * omega_crank**2
    k1 = 4 * beta * kz * (1 + 1j * math.tan(math.radians(loss)))
    z22 = k1 + 4 * 25000.0 + 1j * w * 4 * 1500.0 - w**2 * m2
    z11 = k1 - w**2 * m1
    det = z11 * z22 - k1**2
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], z22 * force / det, rtol=1e-9)
    np.testing.assert_allclose(ev.sweep_x[0, :, 8], k1 * force / det, rtol=1e-9)
    # The seat point sits at the chassis CG: its z acceleration is ω² |X2| at idle.
    wi = 2 * 2 * np.pi * e["idle_rpm"] / 60
    fi = force[0] / omega_crank[0] ** 2 * (wi / 2) ** 2
    x2 = k1 * fi / ((k1 - wi**2 * m1) * (k1 + 1e5 + 1j * wi * 6000.0 - wi**2 * m2) - k1**2)
    assert ev.point_accel_db[0, 0, 2] == pytest.approx(20 * math.log10(wi**2 * abs(x2)), abs=1e-9)


def test_energy_columns_sum_to_one_also_with_coupled_mass():
    # Σ_k φ_kr (Mφ_r)_k = φ_rᵀ M φ_r by definition (docs/physics.md, 4), for any M.
    spec = parse_system(example_system())
    layout = ParameterLayout.from_spec(spec)
    batch = layout.assemble(layout.matrix(3))
    rng = np.random.default_rng(0)
    batch = batch.with_point_masses(
        rng.normal(0, 8, 3), rng.uniform(-0.25, 0.25, (3, 3)), rng.normal(0, 50, 3), rng.uniform(-0.25, 0.25, (3, 3))
    )
    ev = evaluate(batch)
    np.testing.assert_allclose(ev.modes.energy_fraction.sum(axis=1), 1.0, atol=1e-12)
    assert (ev.modes.energy_fraction < 0).any()  # the coupled M gives small negative entries


def _rotate_system(data: dict, rot: np.ndarray, shift: np.ndarray) -> dict:
    out = copy.deepcopy(data)
    move = lambda p: (rot @ np.asarray(p) + shift).tolist()
    turn = lambda v: (rot @ np.asarray(v)).tolist()
    for body in ("powertrain", "chassis"):
        out[body]["cg"] = move(out[body]["cg"])
        out[body]["inertia"] = (rot @ np.asarray(out[body]["inertia"]) @ rot.T).tolist()
    out["powertrain"]["crank_axis"] = turn(out["powertrain"]["crank_axis"])
    for mount in out["mounts"]:
        mount["position"] = move(mount["position"])
        if mount["kind"] == "rod":
            mount["axis"] = turn(mount["axis"])
        else:
            mount["axes"] = {k: turn(v) for k, v in mount["axes"].items()}
    return out


def test_frequencies_unchanged_by_a_rigid_translation():
    # Gravity and the crank torque are the same after a translation, so even the nonlinear
    # working point, and with it every on-ground frequency, is unchanged.
    data = example_system()
    _, ev = run(data)
    _, moved = run(_rotate_system(data, np.eye(3), np.array([1.7, -0.4, 0.9])))
    np.testing.assert_allclose(moved.modes.frequencies_hz, ev.modes.frequencies_hz, rtol=1e-9)


def test_frequencies_unchanged_by_a_rigid_rotation_with_linear_laws():
    # With linear laws the tangent is k0 at any preload, so a rigid rotation of powertrain
    # and mounts (K → QKQᵀ, M → QMQᵀ blockwise) leaves the eigenvalues unchanged.
    data = example_system()
    for mount in data["mounts"]:
        if mount["kind"] == "rod":
            mount["fmax"] = mount["k0"] * mount["lmax"]
        else:
            mount["fmax"] = [k * l for k, l in zip(mount["k0"], mount["lmax"])]
    _, ev = run(data)
    angle = 0.7
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx  # Rodrigues
    rotated = _rotate_system(data, rot, np.array([0.2, 0.1, -0.3]))
    _, turned = run(rotated)
    np.testing.assert_allclose(turned.modes.frequencies_hz, ev.modes.frequencies_hz, rtol=1e-9)


def test_a_batch_of_n_equals_n_single_evaluations():
    spec = parse_system(example_system())
    layout = ParameterLayout.from_spec(spec)
    rng = np.random.default_rng(42)
    values = layout.matrix(6)
    cols = layout.match("mounts.*.k0") + layout.match("mounts.*.position")
    values[:, cols] *= 1 + 0.1 * rng.standard_normal((6, len(cols)))
    batched = evaluate(layout.assemble(values))
    for i in range(6):
        single = evaluate(layout.assemble(values[i : i + 1]))
        for name in ("tra_index", "chassis_ke_rms", "max_mount_deflection", "max_rotation_deg"):
            np.testing.assert_allclose(getattr(batched, name)[i], getattr(single, name)[0], rtol=1e-12)
        np.testing.assert_allclose(batched.modes.frequencies_hz[i], single.modes.frequencies_hz[0], rtol=1e-12)
        np.testing.assert_allclose(batched.point_accel_db[i], single.point_accel_db[0], rtol=1e-12)
        np.testing.assert_allclose(batched.chassis_ke[i], single.chassis_ke[0], rtol=1e-12)
        np.testing.assert_allclose(batched.load_cases.q[i], single.load_cases.q[0], rtol=1e-12, atol=1e-18)


def test_load_cases_and_idle_in_one_solve_equal_the_separate_solves():
    """evaluate() solves the load cases and the idle point in one Newton call with the mount
    maps built once. The idle point is solved from q = 0 as idle_point solves it, so it is
    bit-identical; the load cases start from it instead of q = 0, which must save iterations
    and leave the working points within round-off of the separate solves: Newton's last step
    is below 1e-12 m, the error after it quadratically smaller, so the two differ by the
    rounding of a few millimetres (2.2e-16 relative per operation), here at most 1e-16 m."""
    from models.statics import idle_point, load_case_points, load_cases_and_idle

    spec = parse_system(example_system())
    layout = ParameterLayout.from_spec(spec)
    values = layout.matrix(5)
    cols = layout.match("mounts.*.k0")
    values[:, cols] *= 1 + 0.1 * np.random.default_rng(7).standard_normal((5, len(cols)))
    batch = layout.assemble(values)
    cases, idle = load_cases_and_idle(batch, batch.mount_maps()[0])
    alone_idle = idle_point(batch)
    for field in ("q", "deflection", "tangent", "iterations"):
        np.testing.assert_array_equal(getattr(idle, field), getattr(alone_idle, field))
    alone = load_case_points(batch)
    np.testing.assert_allclose(cases.q, alone.q, rtol=0, atol=1e-16)
    np.testing.assert_allclose(cases.deflection, alone.deflection, rtol=0, atol=1e-16)
    np.testing.assert_allclose(cases.tangent, alone.tangent, rtol=1e-12)
    assert np.all(cases.iterations > 0) and np.all(alone.iterations > 0)
    assert cases.iterations.sum() < alone.iterations.sum()
    assert cases.q.shape[1] == len(spec.load_cases) and idle.q.shape[1] == 1
