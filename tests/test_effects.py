"""Added physical effects (effects[]) against closed forms and equivalent plain systems.

The 2-DOF vertical references extend the one of tests/test_physics.py (both CGs at the
origin, symmetric mounts and corners, force along z): the mount stiffness K1 becomes the
effect's frequency-dependent stiffness; the body-mode case adds the modal coordinate to a
3-DOF closed form written out here.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from models.evaluate import evaluate
from models.layout import ParameterLayout
from models.system import parse_system

from .study_helpers import rubber_mount, symmetric_system

BETA, LOSS, KZ = 1.3, 6.0, 2.0e5


def vertical_system(effects=()):
    data = symmetric_system(beta=BETA, loss=LOSS)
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
    data["effects"] = list(effects)
    return data


def run(data):
    layout = ParameterLayout.from_spec(parse_system(data))
    batch = layout.assemble(layout.matrix(1))
    return batch, evaluate(batch)


def masses_and_shaking_force(data, ev):
    """Powertrain and chassis mass (kg), ω = 2Ω (rad/s) and the order-2 shaking force
    ``4 m_rec r λ Ω²`` (N) over the sweep (docs/physics.md, 6)."""
    e = data["engine"]
    crank = 2 * np.pi * ev.sweep_rpm / 60
    force = 4 * e["reciprocating_mass"] * e["crank_radius"] * e["rod_ratio"] * crank**2
    return data["powertrain"]["mass"], data["chassis"]["mass"], 2 * crank, force


def two_dof(data, ev, k1_of_omega):
    """Closed-form X1, X2 of the vertical 2-DOF system for a mount stiffness K1(ω) (total)."""
    m1, m2, w, force = masses_and_shaking_force(data, ev)
    k1 = k1_of_omega(w)
    z22 = k1 + 4 * 25000.0 + 1j * w * 4 * 1500.0 - w**2 * m2
    det = (k1 - w**2 * m1) * z22 - k1**2
    return z22 * force / det, k1 * force / det


def hysteretic(w):
    return 4 * BETA * KZ * (1 + 1j * math.tan(math.radians(LOSS))) * np.ones_like(w)


def check_vertical(effects, k1_of_omega):
    data = vertical_system(effects)
    _, ev = run(data)
    x1, x2 = two_dof(data, ev, k1_of_omega)
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], x1, rtol=1e-9)
    np.testing.assert_allclose(ev.sweep_x[0, :, 8], x2, rtol=1e-9)
    return ev


def each_mount(effect):
    return [dict(effect, mount=f"M{i}") for i in range(4)]


def test_no_effect_reduces_to_the_plain_model():
    check_vertical([], hysteretic)


def test_frequency_stiffening_power_law():
    # k(f) = k (f/f_ref)^α on the rubber (models.mounts.dynamic_stiffness docstring).
    alpha, ref = 0.12, 10.0
    check_vertical(
        each_mount({"type": "frequency_stiffening", "exponent": alpha, "reference_hz": ref}),
        lambda w: hysteretic(w) * (w / (2 * np.pi) / ref) ** alpha,
    )


def test_fractional_zener_stiffening_keeps_the_mount_magnitude_at_the_reference():
    # The four-parameter fractional-derivative solid (Pritz 1996, J. Sound Vib. 195; α = 1 the
    # standard linear solid): E(f) ∝ (1 + Δ (i f/f_r)^α)/(1 + (i f/f_r)^α), here scaled to the
    # mount's stiffness magnitude at 10 Hz (its phase adds to the loss) and computed directly.
    delta, fr, order, ref = 1.8, 80.0, 0.4, 10.0
    z = lambda f: (1 + delta * (1j * f / fr) ** order) / (1 + (1j * f / fr) ** order)
    check_vertical(
        each_mount(
            {
                "type": "frequency_stiffening",
                "model": "fractional_zener",
                "strength": delta,
                "relaxation_hz": fr,
                "order": order,
                "reference_hz": ref,
            }
        ),
        lambda w: hysteretic(w) * z(w / (2 * np.pi)) / abs(z(ref)),
    )


def test_fractional_zener_with_a_complex_anchor_keeps_stiffness_and_loss_at_the_reference():
    # Z(f)/Z(f_ref): at f_ref the mount's complex stiffness (magnitude and loss angle) is the
    # lab's, as after a lab test at that frequency (Pritz 1996 law, as above).
    delta, fr, order, ref = 2.2, 35.0, 0.6, 30.0
    z = lambda f: (1 + delta * (1j * f / fr) ** order) / (1 + (1j * f / fr) ** order)
    check_vertical(
        each_mount(
            {
                "type": "frequency_stiffening",
                "model": "fractional_zener",
                "strength": delta,
                "relaxation_hz": fr,
                "order": order,
                "reference_hz": ref,
                "anchor": "complex",
            }
        ),
        lambda w: hysteretic(w) * z(w / (2 * np.pi)) / z(ref),
    )


def test_mount_stiffness_scale_on_one_axis():
    check_vertical(
        each_mount({"type": "mount_stiffness_scale", "axis": "w", "scale": 1.25}), lambda w: 1.25 * hysteretic(w)
    )


def test_static_stiffness_scale_of_linear_mounts_moves_the_working_point_only():
    # A linear law scaled by s: the tangent is s·k0 at any deflection, so the dynamics equal
    # those of the dynamic scale, and the static deflection under the same load is 1/s of
    # the nominal (Hooke: K' = sK, l' = K'⁻¹F = l/s).
    s = 1.6
    check_vertical(
        each_mount({"type": "mount_stiffness_scale", "scale": s, "static": True}), lambda w: s * hysteretic(w)
    )
    _, nominal = run(vertical_system())
    _, scaled = run(vertical_system(each_mount({"type": "mount_stiffness_scale", "scale": s, "static": True})))
    np.testing.assert_allclose(scaled.load_cases.deflection, nominal.load_cases.deflection / s, rtol=1e-9, atol=1e-15)


def test_static_stiffness_scale_of_a_progressive_law_follows_the_law():
    # Progressive law f(l) = k0 l + a l^n: with k0 and fmax scaled by s, the equilibrium of a
    # symmetric vertical stack is s·f(l') = W/4, and the tangent there is s·(k0 + n a l'^(n-1)).
    data = symmetric_system()
    for m in data["mounts"]:
        m["fmax"] = [3.0 * k * m["lmax"][0] for k in m["k0"]]
    s = 0.7
    scaled = copy.deepcopy(data)
    scaled["effects"] = each_mount({"type": "mount_stiffness_scale", "scale": s, "static": True})
    _, ev = run(scaled)
    _, plain = run(data)
    m = data["mounts"][0]
    k0, lmax, fmax, n = m["k0"][2], m["lmax"][2], m["fmax"][2], m["n"]
    a = (fmax - k0 * lmax) / lmax**n
    static = 0  # the first load case: static, gravity only
    lz = abs(ev.load_cases.deflection[0, static, 0, 2])
    load = abs(plain.load_cases.deflection[0, static, 0, 2])
    f_nominal = k0 * load + a * load**n
    assert s * (k0 * lz + a * lz**n) == pytest.approx(f_nominal, rel=1e-9)
    assert ev.load_cases.tangent[0, static, 0, 2] == pytest.approx(s * (k0 + n * a * lz ** (n - 1)), rel=1e-9)


def test_loss_angle_error_and_viscous_damping():
    delta = 4.0
    check_vertical(
        each_mount({"type": "damping", "loss_angle_delta_deg": delta}),
        lambda w: 4 * BETA * KZ * (1 + 1j * math.tan(math.radians(LOSS + delta))) * np.ones_like(w),
    )
    ref = 30.0  # viscous: η·(f/f_ref), equal to the hysteretic loss at f_ref
    check_vertical(
        each_mount({"type": "damping", "model": "viscous", "reference_hz": ref}),
        lambda w: 4 * BETA * KZ * (1 + 1j * math.tan(math.radians(LOSS)) * w / (2 * np.pi * ref)),
    )


def test_hydraulic_mount_lumped_fluid_path():
    # Lumped inertia-track model: k_f = k_c (iωc − ω²m)/(k_c + iωc − ω²m) in parallel.
    m, c, kc = 25.0, 600.0, 1.5e5
    fluid = lambda w: kc * (1j * w * c - w**2 * m) / (kc + 1j * w * c - w**2 * m)
    check_vertical(
        each_mount(
            {"type": "hydraulic_mount", "axis": "w", "fluid_mass": m, "track_damping": c, "chamber_stiffness": kc}
        ),
        lambda w: hysteretic(w) + 4 * fluid(w),
    )


def test_hydraulic_mount_two_chambers_from_the_fluid_equations():
    # Seed 001 (hydraulic mount paper), eqs. 1-3, decoupler closed, solved here as the
    # linear fluid network rather than the closed form: piston area A, upper-chamber
    # compliance C1 (with bulge loss η1: 1/C1 -> (1 + iη1)/C1), lower chamber C2, track
    # inertance I and resistance R. Unknowns per ω: track volume V and pressure p1;
    #   p1 = (A x − V)/C1,   p1 − V/C2 = (iωR − ω²I) V,   fluid force = A p1.
    area, c1, c2, inertance, resistance, eta1 = 0.004, 7.0e-11, 2.0e-9, 5.0e5, 1.5e7, 0.04
    s1 = (1 + 1j * eta1) / c1  # complex upper-chamber stiffness, Pa/m³

    def fluid(w):
        out = []
        for wi in w:
            a = np.array([[1.0, s1], [1.0, -(1 / c2 + 1j * wi * resistance - wi**2 * inertance)]], dtype=complex)
            p1, v = np.linalg.solve(a, np.array([s1 * area, 0.0], dtype=complex))  # x = 1 m
            out.append(area * p1)
        return np.array(out)

    effect = {
        "type": "hydraulic_mount",
        "axis": "w",
        "fluid_mass": area**2 * inertance,
        "track_damping": area**2 * resistance,
        "chamber_stiffness": area**2 / c1,
        "lower_chamber_stiffness": area**2 / c2,
        "chamber_loss_angle_deg": math.degrees(math.atan(eta1)),
    }
    check_vertical(each_mount(effect), lambda w: hysteretic(w) + 4 * fluid(w))


def test_bracket_compliance_in_series():
    kb = 6.0e5

    def series(w):
        k = hysteretic(w) / 4
        return 4 * k * kb / (k + kb)

    check_vertical(each_mount({"type": "bracket_compliance", "stiffness": kb}), series)


def test_body_mode_three_dof_closed_form():
    # Unit-modal-mass chassis mode η with shape p (z) at every mount's chassis side and q at
    # the seat point: the mount stretch is z1 − z2 − pη, so with K1 the total mount stiffness
    #   Z = [[K1 − ω²m1, −K1, −pK1], [−K1, K1 + K2 + iωC2 − ω²m2, pK1],
    #        [−pK1, pK1, p²K1 + ω_b² + 2iζω_bω − ω²]]
    # and the seat's vertical motion is z2 + qη.
    p, q, fb, zeta = 0.02, 0.05, 31.0, 0.04
    participation = {f"M{i}": [0.0, 0.0, p] for i in range(4)} | {"P": [0.0, 0.0, q]}
    data = vertical_system(
        [{"type": "body_mode", "frequency_hz": fb, "damping_ratio": zeta, "participation": participation}]
    )
    _, ev = run(data)
    m1, m2, w, force = masses_and_shaking_force(data, ev)
    k1 = hysteretic(w)
    wb = 2 * np.pi * fb
    for k, wk in enumerate(w):
        z = np.array(
            [
                [k1[k] - wk**2 * m1, -k1[k], -p * k1[k]],
                [-k1[k], k1[k] + 1e5 + 6000j * wk - wk**2 * m2, p * k1[k]],
                [-p * k1[k], p * k1[k], p**2 * k1[k] + wb**2 + 2j * zeta * wb * wk - wk**2],
            ]
        )
        x = np.linalg.solve(z, [force[k], 0, 0])
        np.testing.assert_allclose(ev.sweep_x[0, k, [2, 8, 12]], x, rtol=1e-9)
    batch, _ = run(data)
    # Seat acceleration at idle includes the mode: ω² |z2 + q η|.
    wi = 2 * 2 * np.pi * data["engine"]["idle_rpm"] / 60
    fi = force[0] * (wi / w[0]) ** 2  # the shaking force grows as ω²
    ki = hysteretic(np.array([wi]))[0]
    z = np.array(
        [
            [ki - wi**2 * m1, -ki, -p * ki],
            [-ki, ki + 1e5 + 6000j * wi - wi**2 * m2, p * ki],
            [-p * ki, p * ki, p**2 * ki + wb**2 + 2j * zeta * wb * wi - wi**2],
        ]
    )
    x = np.linalg.solve(z, [fi, 0, 0])
    assert ev.point_accel_db[0, 0, 2] == pytest.approx(20 * math.log10(wi**2 * abs(x[1] + q * x[2])), abs=1e-9)


def test_body_mode_at_the_suspension_corners_closed_form():
    # The same 3-DOF chain with the mode also moving the chassis end of every corner by sη:
    # the corner stretch is z2 + sη, so with Kc = Σ (k_z + iωc_z) = 4 (25000 + 1500iω)
    #   Z[1,1] += Kc,  Z[1,2] = Z[2,1] = pK1 + sKc,  Z[2,2] += s²Kc
    # (coordinates z1, z2, η), and the corner springs and dampers act on the mode.
    p, s, fb, zeta = 0.02, -0.03, 31.0, 0.04
    participation = {f"M{i}": [0.0, 0.0, p] for i in range(4)} | {f"S{i}": [0.0, 0.0, s] for i in range(4)}
    data = vertical_system(
        [{"type": "body_mode", "frequency_hz": fb, "damping_ratio": zeta, "participation": participation}]
    )
    _, ev = run(data)
    m1, m2, w, force = masses_and_shaking_force(data, ev)
    k1 = hysteretic(w)
    kc = 4 * (25000.0 + 1500j * w)
    wb = 2 * np.pi * fb
    for k, wk in enumerate(w):
        z = np.array(
            [
                [k1[k] - wk**2 * m1, -k1[k], -p * k1[k]],
                [-k1[k], k1[k] + kc[k] - wk**2 * m2, p * k1[k] + s * kc[k]],
                [-p * k1[k], p * k1[k] + s * kc[k], p**2 * k1[k] + s**2 * kc[k] + wb**2 + 2j * zeta * wb * wk - wk**2],
            ]
        )
        x = np.linalg.solve(z, [force[k], 0, 0])
        np.testing.assert_allclose(ev.sweep_x[0, k, [2, 8, 12]], x, rtol=1e-9)


def test_powertrain_inertia_scales_frequencies_and_cg_offset_tilts_statically():
    # Symmetric layout: translational f ∝ 1/√m, rotational ∝ 1/√J. A CG offset dx under
    # gravity gives the pitch moment m g dx (r × F), so ry = m g dx / (4 kz a²).
    base = symmetric_system()
    _, ev0 = run(base)
    data = copy.deepcopy(base)
    data["effects"] = [{"type": "powertrain_inertia", "mass_scale": 1.21, "inertia_scale": 0.81}]
    _, ev = run(data)
    f0, f = ev0.modes.frequencies_hz[0], ev.modes.frequencies_hz[0]
    dofs0 = np.argmax(ev0.modes.energy_fraction[0], axis=0)
    dofs = np.argmax(ev.modes.energy_fraction[0], axis=0)
    for k in range(6):
        expected = f0[list(dofs0).index(k)] / math.sqrt(1.21 if k < 3 else 0.81)
        assert f[list(dofs).index(k)] == pytest.approx(expected, rel=1e-10)
    dx = 0.03
    data["effects"] = [{"type": "powertrain_inertia", "cg_offset": [dx, 0.0, 0.0]}]
    data["load_cases"] = [{"name": "static", "torque": 0.0, "accel_g": [0, 0, 0]}]
    _, ev = run(data)
    m = base["powertrain"]["mass"]
    assert ev.load_cases.q[0, 0, 4] == pytest.approx(m * 9.80665 * dx / (4 * 2.0e5 * 0.3**2), rel=1e-9)


def test_excitation_errors_scale_the_force():
    data = vertical_system([{"type": "excitation", "extra_force_ratio": [0.0, 0.0, 0.5]}])
    _, ev = run(data)
    _, ev0 = run(vertical_system())
    # A vertical extra force of half the shaking force: the vertical response is 1.5×.
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], 1.5 * ev0.sweep_x[0, :, 2], rtol=1e-12)
    data = vertical_system([{"type": "excitation", "gas_torque_scale": 0.0}])
    data["engine"]["crank_radius"] = 0.0  # no inertia torque or force: nothing moves
    _, ev = run(data)
    np.testing.assert_allclose(np.abs(ev.sweep_x[0]), 0.0, atol=1e-30)


def test_extra_path_is_a_linear_mount_in_the_dynamics_and_carries_no_static_load():
    base = symmetric_system()
    path = {
        "type": "extra_path",
        "name": "EXH",
        "position": [-0.5, 0.1, -0.1],
        "k": [3e4, 2e4, 1e4],
        "loss_angle_deg": 8.0,
    }
    with_path = copy.deepcopy(base)
    with_path["effects"] = [path]
    explicit = copy.deepcopy(base)
    explicit["mounts"].append(rubber_mount("EXH", path["position"], path["k"], lmax=1.0, n=1, beta=1.0, loss=8.0))
    _, a = run(with_path)
    _, b = run(explicit)
    _, plain = run(base)
    # With linear mounts the working point does not change the tangents, so the dynamics are
    # those of the system with the path as a fifth (linear) mount.
    np.testing.assert_allclose(a.modes.frequencies_hz, b.modes.frequencies_hz, rtol=1e-12)
    np.testing.assert_allclose(a.chassis_ke, b.chassis_ke, rtol=1e-10)
    # The path is connected to the settled powertrain: the working points are those without it.
    np.testing.assert_array_equal(a.load_cases.q, plain.load_cases.q)
    assert not np.allclose(b.load_cases.q, plain.load_cases.q, rtol=1e-3)
    # The path is not a mount: it does not count for max_mount_deflection.
    assert a.max_mount_deflection[0] == pytest.approx(np.abs(a.load_cases.deflection[0, :, :4]).max(), rel=1e-12)


def test_extra_path_leaves_the_tangents_of_nonlinear_mounts_as_they_were():
    base = symmetric_system()
    for m in base["mounts"]:
        m["fmax"] = [3.0 * k * m["lmax"][0] for k in m["k0"]]  # progressive: tangent depends on the working point
    with_path = copy.deepcopy(base)
    with_path["effects"] = [{"type": "extra_path", "name": "EXH", "position": [-0.5, 0.1, -0.1], "k": [3e4, 2e4, 5e5]}]
    _, a = run(with_path)
    _, plain = run(base)
    np.testing.assert_array_equal(a.load_cases.tangent[..., :4, :], plain.load_cases.tangent)
    # and the path's own tangent is its stiffness, on global axes
    np.testing.assert_array_equal(
        a.load_cases.tangent[0, :, 4, :], np.broadcast_to([3e4, 2e4, 5e5], (a.load_cases.tangent.shape[1], 3))
    )


def test_bracket_with_a_node_mass_equals_an_explicit_node():
    # A 3-DOF chain written out by hand (powertrain z, the four bracket nodes lumped, chassis
    # z): rubber K_r between powertrain and node, bracket K_b between node and chassis, node
    # mass 4 m_b. The library eliminates the node instead (models.mounts.mount_gains).
    from models.channels import ChannelSpec, simulate_channels

    kb, loss_b, mb = 8.0e5, 2.0, 1.5
    data = vertical_system(
        each_mount({"type": "bracket_compliance", "stiffness": kb, "loss_angle_deg": loss_b, "mass": mb})
    )
    batch, ev = run(data)
    m1, m2, w, force = masses_and_shaking_force(data, ev)
    k_r = hysteretic(w)
    k_b = 4 * kb * (1 + 1j * math.tan(math.radians(loss_b)))
    x = np.empty((len(w), 3), dtype=complex)
    for i in range(len(w)):
        z = np.array(
            [
                [k_r[i] - w[i] ** 2 * m1, -k_r[i], 0.0],
                [-k_r[i], k_r[i] + k_b - w[i] ** 2 * 4 * mb, -k_b],
                [0.0, -k_b, k_b + 4 * 25000.0 + 1j * w[i] * 4 * 1500.0 - w[i] ** 2 * m2],
            ]
        )
        x[i] = np.linalg.solve(z, np.array([force[i], 0.0, 0.0]))
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], x[:, 0], rtol=1e-9)
    np.testing.assert_allclose(ev.sweep_x[0, :, 8], x[:, 2], rtol=1e-9)
    # the forces between the rubbers and the brackets; summed over the four mounts, the roll
    # the crank torque causes cancels and the heave chain's rubber force remains
    forces = simulate_channels(
        batch, [ChannelSpec("mount_force", mount=f"M{i}", axis="w") for i in range(4)], ev.sweep_rpm
    )[0]
    np.testing.assert_allclose(forces.sum(axis=0), k_r * (x[:, 0] - x[:, 1]), rtol=1e-9)
    # vertical accelerometers at the mounts' chassis side: on the body, the chassis heave;
    # on the brackets (body_side_sensors), the node's
    at = [ChannelSpec("acceleration", body="chassis", location=f"M{i}", direction="z") for i in range(4)]
    on_body = simulate_channels(batch, at, ev.sweep_rpm)[0]
    np.testing.assert_allclose(on_body.sum(axis=0) / 4, -(w**2) * x[:, 2], rtol=1e-9)
    for effect in data["effects"]:
        effect["body_side_sensors"] = "bracket"
    batch, _ = run(data)
    on_bracket = simulate_channels(batch, at, ev.sweep_rpm)[0]
    np.testing.assert_allclose(on_bracket.sum(axis=0) / 4, -(w**2) * x[:, 1], rtol=1e-9)


def test_bracket_node_mass_in_the_on_ground_modes():
    # Chassis held: the node between rubber k_r and bracket k_b (mass m_b) leaves the
    # powertrain the stiffness k_r (k_b − ω² m_b)/(k_r + k_b − ω² m_b) per mount (eliminate the
    # node's equation (k_r + k_b − ω² m_b) x_n = k_r x_p), its real part at f_TRA; the symmetric
    # system's heave is its own mode (tests/test_physics.py).
    kb, mb, f_tra = 8.0e5, 1.5, 10.5
    data = vertical_system(each_mount({"type": "bracket_compliance", "stiffness": kb, "mass": mb}))
    _, ev = run(data)
    w = 2 * np.pi * f_tra
    kr = BETA * KZ * (1 + 1j * math.tan(math.radians(LOSS)))  # the rubber, complex
    k_heave = 4 * (kr * (kb - w**2 * mb) / (kr + kb - w**2 * mb)).real  # the modes take the real part
    expected = math.sqrt(k_heave / data["powertrain"]["mass"]) / (2 * np.pi)
    assert np.min(np.abs(ev.modes.frequencies_hz[0] - expected)) < 1e-9 * expected


def test_effect_parameters_are_layout_columns():
    data = vertical_system(each_mount({"type": "mount_stiffness_scale", "axis": "w", "scale": 1.0}))
    layout = ParameterLayout.from_spec(parse_system(data))
    assert "effects[2].scale" in layout.paths
    values = layout.matrix(2)
    values[1, layout.index("effects[2].scale")] = 2.0
    batch = layout.assemble(values)
    assert batch.beta[1, 2, 2] == pytest.approx(2 * BETA) and batch.beta[0, 2, 2] == pytest.approx(BETA)


def _fitted(data, stiffness, damping):
    for mount in data["mounts"]:
        mount["kind"] = "fitted"
        mount["fits"] = [{"axis": "w", "stiffness": stiffness, "damping": damping}]
    return data


def test_fitted_mount_power_law_and_logarithmic_curves():
    # Seed 000 eqs. 2-3: K = b1 ω^b2, C = s1 ln ω + s2; the axis stiffness is K + iωC.
    b1, b2, s1, s2 = 9.0e4, 0.1, 40.0, 60.0
    data = _fitted(
        vertical_system(), {"form": "power_law", "b1": b1, "b2": b2}, {"form": "logarithmic", "s1": s1, "s2": s2}
    )
    _, ev = run(data)
    x1, x2 = two_dof(data, ev, lambda w: 4 * (b1 * w**b2 + 1j * w * (s1 * np.log(w) + s2)))
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], x1, rtol=1e-9)
    np.testing.assert_allclose(ev.sweep_x[0, :, 8], x2, rtol=1e-9)


def test_fitted_mount_sigmoid_network_curve():
    # Seed 000 eqs. 4-8: K = Σ d1/(1 + exp(d2 ω + d3)) + d4 (two units here).
    net = {"form": "sigmoid_net", "d1": [5.0e4, -2.0e4], "d2": [-0.02, 0.05], "d3": [1.0, -8.0], "d4": 2.0e5}
    damping = {"form": "logarithmic", "s1": 0.0, "s2": 150.0}
    data = _fitted(vertical_system(), net, damping)
    _, ev = run(data)
    k = lambda w: sum(d1 / (1 + np.exp(d2 * w + d3)) for d1, d2, d3 in zip(net["d1"], net["d2"], net["d3"])) + net["d4"]
    x1, _ = two_dof(data, ev, lambda w: 4 * (k(w) + 1j * w * 150.0))
    np.testing.assert_allclose(ev.sweep_x[0, :, 2], x1, rtol=1e-9)


def test_fitted_curve_parameters_are_design_variable_paths():
    data = _fitted(
        vertical_system(),
        {"form": "power_law", "b1": 9.0e4, "b2": 0.1},
        {"form": "logarithmic", "s1": 40.0, "s2": 60.0},
    )
    layout = ParameterLayout.from_spec(parse_system(data))
    assert "mounts.M0.fits[0].stiffness.b1" in layout.paths


def test_fitted_mount_validation_names_the_field():
    from models.system import SystemFileError

    data = _fitted(
        vertical_system(), {"form": "power_law", "b1": 9.0e4}, {"form": "logarithmic", "s1": 1.0, "s2": 2.0, "b1": 3.0}
    )
    with pytest.raises(SystemFileError) as exc:
        parse_system(data)
    assert "mounts[0].fits[0].stiffness.b2: field required for form 'power_law'" in exc.value.errors
    assert "mounts[0].fits[0].damping.b1: not a parameter of form 'logarithmic'" in exc.value.errors


def test_fitted_example_runs_in_a_study_with_its_curve_as_a_design_variable():
    import json

    from solver.runner import run_study
    from solver.study import load_study

    from .study_helpers import EXAMPLES, small_study

    data = small_study(population=8, generations=2, samples=4)
    data["system"] = json.loads((EXAMPLES / "fwd-diesel-i4-fitted.json").read_text())
    b1 = data["system"]["mounts"][0]["fits"][0]["stiffness"]["b1"]
    data["design_variables"].append({"path": "mounts.LHM.fits[0].stiffness.b1", "lower": 0.5 * b1, "upper": 1.5 * b1})
    result = run_study(load_study(data))
    assert result.pareto and "mounts.LHM.fits[0].stiffness.b1" in result.pareto[0].x


def test_principal_second_moment_scales_keep_a_physical_body():
    # λ_i = S_j + S_k with S_i = (λ_j + λ_k − λ_i)/2, the second moments of mass about the
    # principal axes (Goldstein, Classical Mechanics, §5.3): scaling S by s gives the closed form
    # below, and any positive s keeps J positive definite with λ_i ≤ λ_j + λ_k.
    from models.effects import principal_corrected

    lam = np.array([4.0, 6.0, 8.0])
    second = np.array([(lam[1] + lam[2] - lam[0]) / 2, (lam[0] + lam[2] - lam[1]) / 2, (lam[0] + lam[1] - lam[2]) / 2])
    s = np.array([0.3, 2.5, 1.7])
    scaled = second * s
    expected = np.array([scaled[1] + scaled[2], scaled[0] + scaled[2], scaled[0] + scaled[1]])
    out = principal_corrected(np.diag(lam)[None], s[None])[0]
    np.testing.assert_allclose(out, np.diag(expected), rtol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        moments = rng.uniform(0.2, 2.0, 3)  # a real body's second moments, so a physical tensor
        tensor = q @ np.diag(moments.sum() - moments) @ q.T
        got = np.linalg.eigvalsh(principal_corrected(tensor[None], np.exp(rng.normal(0, 1.0, (1, 3))))[0])
        assert got.min() > 0 and got[2] <= got[0] + got[1] + 1e-9
    np.testing.assert_array_equal(principal_corrected(np.diag(lam)[None], np.ones((1, 3))), np.diag(lam)[None])


def test_principal_axes_rotation_turns_the_tensor():
    # a quarter turn about z swaps the x and y principal moments: R diag(4, 6, 8) Rᵀ = diag(6, 4, 8)
    from models.effects import corrected_inertia

    out = corrected_inertia(np.diag([4.0, 6.0, 8.0])[None], np.ones((1, 3)), np.array([[0.0, 0.0, 90.0]]), np.ones(1))[
        0
    ]
    np.testing.assert_allclose(out, np.diag([6.0, 4.0, 8.0]), atol=1e-12)
    data = vertical_system([{"type": "powertrain_inertia", "principal_axes_rotation_deg": [0.0, 0.0, 90.0]}])
    batch, _ = run(data)
    np.testing.assert_allclose(batch.mp[0, 3:, 3:], np.diag([6.0, 4.0, 8.0]), atol=1e-12)
