"""The synthetic flexible body (solver/gap/beam.py) against free-free beam theory.

Reference values: Blevins, *Formulas for natural frequency and mode shape* (1979), Table 8-1,
free-free beam: β₁ = 4.73004, β₂ = 7.85320, nodes of mode 1 at ξ = 0.2242 and 0.7758, and with
``W = cosh βξ + cos βξ − σ(sinh βξ + sin βξ)`` the end value W(0) = 2 and ∫₀¹ W² dξ = 1.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from models.system import parse_system
from solver.gap.beam import _bending_shape, beam_body_modes

SYSTEM = json.loads((Path(__file__).resolve().parent.parent / "examples" / "fwd-diesel-i4.json").read_text())


def test_free_free_bending_shapes_match_the_tables():
    xi = np.linspace(0.0, 1.0, 20001)
    w1, _ = _bending_shape(1, xi)
    w2, _ = _bending_shape(2, xi)
    assert w1[0] == pytest.approx(2.0, rel=1e-6) and w1[-1] == pytest.approx(2.0, rel=1e-6)
    nodes = xi[1:][np.diff(np.sign(w1)) != 0]
    np.testing.assert_allclose(nodes, [0.2242, 0.7758], atol=2e-4)
    assert np.trapezoid(w1 * w2, xi) == pytest.approx(0.0, abs=1e-6)  # orthogonal modes
    # W'' vanishes at the free ends: the derivative's slope there is zero
    _, d1 = _bending_shape(1, np.array([0.0, 1e-6]))
    assert abs(d1[1] - d1[0]) / 1e-6 < 1e-3 * 4.73**2 * 2


def test_beam_modes_are_unit_modal_mass_fields_at_every_chassis_location():
    spec = parse_system(SYSTEM)
    modes = beam_body_modes(
        spec,
        {
            "type": "flexible_body",
            "frequency_hz": 30.0,
            "damping_ratio": 0.02,
            "mass": 1000.0,
            "x_front": 1.0,
            "x_rear": -3.0,
            "z_neutral": 0.5,
        },
    )
    assert [m["frequency_hz"] for m in modes] == pytest.approx([30.0, 30.0 * (7.853204624 / 4.730040745) ** 2])
    names = (
        {m.name for m in spec.mounts}
        | {c.name for c in spec.suspension}
        | {p.name for p in spec.points if p.body == "chassis"}
    )
    assert set(modes[0]["participation"]) == names
    # a location at the front end: φ_z = W(0)/√m = 2/√1000; plane sections: φ_x = (z − z_n) W'(0)/(L√m)
    data = dict(SYSTEM, points=SYSTEM["points"] + [{"name": "NOSE", "body": "chassis", "position": [1.0, 0.0, 0.7]}])
    nose = beam_body_modes(
        parse_system(data),
        {
            "type": "flexible_body",
            "frequency_hz": 30.0,
            "damping_ratio": 0.02,
            "mass": 1000.0,
            "x_front": 1.0,
            "x_rear": -3.0,
            "z_neutral": 0.5,
        },
    )[0]
    _, d0 = _bending_shape(1, np.array(0.0))
    phi = nose["participation"]["NOSE"]
    assert phi[2] == pytest.approx(2.0 / math.sqrt(1000.0), rel=1e-6)
    assert phi[0] == pytest.approx(0.2 * float(d0) / 4.0 / math.sqrt(1000.0), rel=1e-9)


def test_torsion_modes():
    spec = parse_system(SYSTEM)
    ixx, z_n = spec.chassis.inertia[0][0], spec.chassis.cg[2]
    front = max(spec.suspension, key=lambda c: c.position[0])
    modes = beam_body_modes(
        spec,
        {
            "type": "flexible_body",
            "shape": "torsion",
            "frequency_hz": 25.0,
            "damping_ratio": 0.03,
            "modes": 3,
            "x_front": front.position[0],
            "x_rear": -3.5,
        },
    )
    assert [m["frequency_hz"] for m in modes] == pytest.approx([25.0, 50.0, 75.0])
    # at the front end (ξ = 0): θ_k = √2/√I_xx for every k, φ_y = −(z − z_n)θ, φ_z = yθ
    theta = math.sqrt(2.0) / math.sqrt(ixx)
    x, y, z = front.position
    for m in modes:
        assert m["participation"][front.name] == pytest.approx([0.0, -(z - z_n) * theta, y * theta], rel=1e-12)
    # a point at mid-length sits on the first mode's node, cos(π/2) = 0
    data = dict(
        SYSTEM, points=SYSTEM["points"] + [{"name": "MID", "body": "chassis", "position": [(x - 3.5) / 2, 0.5, 0.9]}]
    )
    mid = beam_body_modes(
        parse_system(data),
        {
            "type": "flexible_body",
            "shape": "torsion",
            "frequency_hz": 25.0,
            "damping_ratio": 0.03,
            "x_front": x,
            "x_rear": -3.5,
        },
    )
    assert mid[0]["participation"]["MID"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-15)


def test_bad_beam_is_a_named_error():
    spec = parse_system(SYSTEM)
    with pytest.raises(ValueError, match="x_front"):
        beam_body_modes(
            spec, {"type": "flexible_body", "frequency_hz": 30.0, "damping_ratio": 0.02, "x_front": -4.0, "x_rear": 1.0}
        )
    with pytest.raises(ValueError, match="shape"):
        beam_body_modes(spec, {"type": "flexible_body", "frequency_hz": 30.0, "damping_ratio": 0.02, "shape": "twist"})
