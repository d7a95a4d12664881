"""The effects outside the library that the workflow fits in place of the named ones: a
resonator on the rigid chassis and an order-2 force on the powertrain (solver/gap/resonator.py,
solver/gap/force.py; docs/model-gap.md "Effects outside the library, fitted as foils")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from models.system import parse_system
from solver.gap.measurement import parse_measurement
from solver.gap.residuals import Target
from solver.gap.force import PowertrainForceFoil, fit_powertrain_force
from solver.gap.resonator import ChassisResonatorFoil, fit_chassis_resonator
from solver.gap.synth import default_channels, simulate_hidden, synthesize
from solver.gap.workflow import run_gap

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = json.loads((ROOT / "examples" / "fwd-diesel-i4.json").read_text())


@pytest.mark.parametrize(
    "at, direction, mass, f_hz, zeta",
    [("LHSF", [0, 0, 1], 10.0, 30.0, 0.05), ("RHM", [1, 1, 0], 25.0, 22.0, 0.02), ("RHSF", [0, 1, 0], 3.0, 41.0, 0.1)],
)
def test_sherman_morrison_response_equals_the_augmented_solve(at, direction, mass, f_hz, zeta):
    # Two derivations of the same absorber: synth.py adds its coordinate to the equations and
    # solves the enlarged system; the foil eliminates it by the Sherman–Morrison formula.
    spec = parse_system(SYSTEM)
    channels = default_channels(spec)
    absorber = {
        "type": "tuned_absorber",
        "at": at,
        "direction": direction,
        "mass": mass,
        "frequency_hz": f_hz,
        "damping_ratio": zeta,
    }
    measurement = parse_measurement(synthesize(SYSTEM, None, noise=0.01, seed=1))
    foil = ChassisResonatorFoil(Target(measurement), spec)
    where = {p.name: p.position for p in spec.points} | {m.name: m.position for m in spec.mounts}
    e = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    moment = np.cross(np.asarray(where[at], dtype=float) - foil.cg, e)
    model = foil.response([mass], [f_hz], [zeta], e[None], moment[None])[0]
    expected = simulate_hidden(SYSTEM, absorber, channels, measurement.rpm)
    nominal = simulate_hidden(SYSTEM, None, channels, measurement.rpm)
    change = np.abs(expected - nominal).max(axis=1) / np.abs(nominal).max(axis=1)
    assert change.max() > 1e-2  # the absorber matters
    np.testing.assert_allclose(model, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def _lateral_absorber(mass: float) -> dict:
    """A tuned absorber on the chassis at LHSF, lateral, 27 Hz, ζ 0.04 (synth.py's effect)."""
    return {
        "type": "tuned_absorber",
        "at": "LHSF",
        "direction": [0, 1, 0],
        "mass": mass,
        "frequency_hz": 27.0,
        "damping_ratio": 0.04,
    }


def test_the_fit_finds_an_absorber_and_fits_it_within_the_noise():
    absorber = _lateral_absorber(8.0)
    measurement = parse_measurement(synthesize(SYSTEM, absorber, noise=0.01, seed=5))
    target = Target(measurement)
    fit, _ = fit_chassis_resonator(target, measurement.system)
    nu = target.n - fit["n_parameters"]
    assert fit["chi2"] / nu < 1 + 3 * np.sqrt(2 / nu)
    assert fit["frequency_hz"] == pytest.approx(27.0, rel=0.01)
    assert abs(fit["direction"][1]) > 0.999
    assert fit["damping_ratio"] == pytest.approx(0.04, rel=0.1)


def test_a_flexible_chassis_beats_the_rigid_body_resonator():
    # A chassis in torsion (a free-free beam's first modes): its shape deforms the body, which
    # no resonator on the rigid chassis can follow, so the body mode is named.
    beam = {"type": "flexible_body", "shape": "torsion", "frequency_hz": 31.0, "damping_ratio": 0.03, "modes": 1}
    rep = run_gap(parse_measurement(synthesize(SYSTEM, beam, noise=0.02, seed=3)))
    assert rep["effect"]["type"] == "body_mode" and rep["verdict"] in ("effect", "partial")
    assert rep["outside_library_fit"]["dbic"] > rep["ambiguity_margin"] and not rep["outside_library_fit"]["as_good"]


def test_an_absorber_is_not_named_a_body_mode():
    # 20 kg at 0.5 % noise: the fitted body mode deforms the chassis (p ≈ 1e-13) to make up
    # for the absorber's added mass (docs/model-gap.md), so the deformation test alone would
    # name it; the resonator fitted in its place wins by far.
    from solver.gap.deformation import DEFORMATION_ALPHA

    absorber = _lateral_absorber(20.0)
    rep = run_gap(parse_measurement(synthesize(SYSTEM, absorber, noise=0.005, seed=5)))
    assert rep["effect"]["type"] == "body_mode" and rep["effect"]["deformation"]["p_value"] < DEFORMATION_ALPHA
    assert rep["verdict"] == "unexplained"
    assert rep["outside_library_fit"]["as_good"] and rep["outside_library_fit"]["dbic"] < -rep["ambiguity_margin"]
    assert rep["outside_library_fit"]["frequency_hz"] == pytest.approx(27.0, rel=0.01)
    assert "resonator on the rigid chassis" in rep["unexplained"]["reason"]


def test_force_response_equals_the_augmented_solve():
    # synth.py adds the force to the right-hand side of the library's equations and solves
    # them; the foil adds Z⁻¹g·A(f/f_ref)^p to the unperturbed response.
    spec = parse_system(SYSTEM)
    force = {
        "type": "force_component",
        "position": [0.0, 0.3, 0.6],
        "direction": [1, 0, 0.5],
        "amplitude": 30.0,
        "exponent": 1.0,
        "reference_hz": 30.0,
        "phase_deg": -60.0,
    }
    measurement = parse_measurement(synthesize(SYSTEM, None, noise=0.01, seed=1))
    foil = PowertrainForceFoil(Target(measurement), spec)
    e = np.array([1.0, 0.0, 0.5]) / np.linalg.norm([1.0, 0.0, 0.5])
    moment = np.cross(np.array([0.0, 0.3, 0.6]) - foil.cg, e)
    amplitude = 30.0 * np.exp(-1j * np.pi / 3) * (foil.f_ref / 30.0)  # the same force at the foil's reference
    model = foil.lin.channels(foil.lin.x0[None]) + amplitude * foil.unit_channels(
        np.array([1.0]), e[None], moment[None]
    )
    expected = simulate_hidden(SYSTEM, force, default_channels(spec), measurement.rpm)
    np.testing.assert_allclose(model[0], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def test_the_force_fit_finds_a_constant_force_within_the_noise():
    force = {
        "type": "force_component",
        "position": [0.3, -0.2, 0.5],
        "direction": [0.3, 1.0, 0.2],
        "amplitude": 20.0,
        "phase_deg": 40.0,
    }
    measurement = parse_measurement(synthesize(SYSTEM, force, noise=0.03, seed=7))
    target = Target(measurement)
    fit, _ = fit_powertrain_force(target, measurement.system)
    nu = target.n - fit["n_parameters"]
    assert fit["chi2"] / nu < 1 + 3 * np.sqrt(2 / nu)
    assert abs(fit["exponent"]) < 0.3  # a constant amplitude, where the library's grow as Ω²
    e = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    assert abs(np.dot(fit["direction"], e)) > 0.98
