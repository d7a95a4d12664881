"""Seed 000 quarter car with engine (models/ride/quarter_car.py)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from models.ride import quarter_car as qc
from models.ride.scenario import run_scenario

EX = Path(__file__).resolve().parents[1] / "examples" / "ride-seed000-quarter-car.json"
W = np.arange(10.0, 50.1, 2.5)  # around the first mode of all three cases


def test_time_integration_matches_linear_steady_state():
    # With the nonlinear terms of seed 000 Table 1 switched off, the integrated maximum
    # chassis displacement must equal the closed-form harmonic amplitude.
    p = {**qc.TABLE1, "b_sy": 0.0, "b_snl": 0.0, "k_snl": 0.0}
    km, bm = qc.mount_coefficients({"seed000": "case2"}, W)
    r = qc.max_chassis_displacement(p, W, km, bm, 2e-4)
    np.testing.assert_allclose(r["x_s_max"], r["x_s_max_linear"], rtol=0.01)


def _first_mode_peaks(alpha):
    out = {}
    for case in ("case1", "case2", "case3"):
        km, bm = qc.mount_coefficients({"seed000": case}, W)
        x = qc.max_chassis_displacement(qc.TABLE1, W, km, bm, alpha)["x_s_max"]
        out[case] = qc.mode_peaks(W, x)[0]["x_s_max_m"]
    return out


@pytest.mark.xfail(
    strict=True,
    reason=(
        "Seed 000 (Section 4, Fig. 8 text) reports 48.6-66.5 % lower first-mode chassis displacement "
        "for the hydraulic mounts; with its own printed curves (eqs. 2-8, signs restored as in "
        "docs/seeds.md) and Table 1 the case 2 peak is about 70 % HIGHER: the eq. 6 stiffness "
        "(about 730 kN/m below 12 Hz) is 10-60 x the eq. 2 one. Not reproduced; see docs/seeds.md."
    ),
)
def test_hydraulic_mounts_reduce_first_mode_as_seed000_reports():
    peaks = _first_mode_peaks(2e-4)
    assert peaks["case2"] < peaks["case1"] and peaks["case3"] < peaks["case1"]


def test_seed000_curves_give_higher_case2_first_mode_peak():
    # The finding documented in docs/seeds.md (regression guard, not a paper value).
    peaks = _first_mode_peaks(2e-4)
    assert peaks["case2"] > 1.5 * peaks["case1"]


def test_quarter_car_scenario_runs_through_dispatch():
    sc = json.loads(EX.read_text())
    sc["excitation"] = {"amplitudes_m": [1e-4], "omega_rad_s": {"start": 20, "stop": 40, "step": 5}}
    res = run_scenario(sc)
    assert res["model"] == "quarter_car" and len(res["cases"]) == 3
    assert res["cases"][0]["by_amplitude"][0]["first_mode_reduction_pct"] == 0.0
    assert len(res["cases"][1]["by_amplitude"][0]["x_s_max_m"]) == 5


def test_quarter_car_validation_paths():
    from models.ride.scenario import ScenarioError

    sc = json.loads(EX.read_text())
    sc["vehicle"]["m_s"] = 0
    sc["mounts"][1] = {"name": "x", "seed000": "case9"}
    with pytest.raises(ScenarioError) as e:
        run_scenario(sc)
    assert e.value.errors == [
        "vehicle.m_s: must be > 0 (got 0)",
        "mounts[1].seed000: must be one of ['case1', 'case2', 'case3'] (got 'case9')",
    ]


def test_a_stiff_car_costs_the_steps_its_fastest_eigenvalue_forces():
    """A tyre of 1e9 N/m makes RK45 step at the wheel-hop rate, not at the output rate (it
    took 8 s for 3 frequencies against 0.4 s); the cost counts it, so the API refuses it."""
    sc = json.loads(EX.read_text())
    sc["vehicle"]["k_t"] = 1e9
    checked = qc.validate(sc)
    # The wheel on k_sl + k_t is lightly damped (zeta = 7e-3), so |lambda| is its undamped
    # natural frequency (a damped oscillator's poles have |lambda|^2 = k/m); the chassis is slower.
    wheel_hop = math.sqrt((qc.TABLE1["k_sl"] + 1e9) / qc.TABLE1["m_u"])
    assert qc.fastest_rate(checked) == pytest.approx(wheel_hop, rel=1e-3)
    t_end = 3.0 + 2 * math.pi / 2.5
    assert qc.time_steps(checked) == 3 * 3 * 100 * int(qc.STEPS_PER_RATE * t_end * qc.fastest_rate(checked))
    # the shipped car: the outputs set the cost (the mount's damping rate, 327 1/s, is slower)
    n_times = int(t_end / (2 * math.pi / 250 / 40)) + 1
    assert qc.time_steps(qc.validate(json.loads(EX.read_text()))) == 3 * 3 * 100 * n_times


def test_unphysical_numbers_and_implicit_methods_are_refused():
    from models.ride.scenario import ScenarioError

    sc = json.loads(EX.read_text())
    sc["vehicle"]["k_t"] = 1e13
    sc["vehicle"]["m_s"] = -1e30  # one reason a field: the sign, not also the magnitude
    sc["simulation"]["method"] = "Radau"
    sc["mounts"][0] = {
        "name": "negative",
        "fit": {"K": {"form": "power_law", "b1": -1e5, "b2": 0.1}, "C": {"form": "power_law", "b1": 100.0, "b2": 0.0}},
    }
    with pytest.raises(ScenarioError) as e:
        qc.validate(sc)
    assert e.value.errors == [
        "vehicle.m_s: must be > 0 (got -1e+30)",
        "vehicle.k_t: must be at most 1e+12 in magnitude, in SI units (got 1e+13)",
        "simulation.method: must be RK45 or DOP853, the explicit methods (got 'Radau')",
    ]
    sc["vehicle"]["m_s"] = 375.0
    del sc["vehicle"]["k_t"], sc["simulation"]["method"]
    sc["vehicle"]["k_t"] = 1.9e5
    with pytest.raises(ScenarioError) as e:
        qc.validate(sc)
    assert e.value.errors == [
        "mounts[0]: K(w) must be in (0, 1e+12] N/m and C(w) in [0, 1e+12] N s/m at every "
        "frequency of excitation.omega_rad_s"
    ]


def test_quarter_car_hostile_sizes_are_refused():
    from models.ride.scenario import ScenarioError

    sc = json.loads(EX.read_text())
    # the shipped grid: 100 frequencies 2.5..250 rad/s; one integration outputs settle 3 s
    # plus the longest period 2π/2.5 s at 40 points per shortest period 2π/250 s
    n_times = int((3.0 + 2 * math.pi / 2.5) / (2 * math.pi / 250 / 40)) + 1
    assert qc.time_steps(qc.validate(sc)) == 3 * 3 * 100 * n_times
    slow = json.loads(EX.read_text())
    slow["excitation"]["omega_rad_s"]["start"] = 1e-4  # a period of 17 hours, sampled at 1 ms
    with pytest.raises(ScenarioError, match=r"excitation\.omega_rad_s: .* state samples per integration"):
        qc.validate(slow)
    many = json.loads(EX.read_text())
    many["excitation"]["amplitudes_m"] = [1e-4] * 6
    with pytest.raises(ScenarioError, match=r"mounts: 3 mounts × 6 amplitudes = 18 integrations, more than 16"):
        qc.validate(many)


def test_progress_hears_of_each_integration():
    sc = json.loads(EX.read_text())
    sc["mounts"] = sc["mounts"][:2]
    sc["excitation"] = {"amplitudes_m": [1e-4, 2e-4], "omega_rad_s": {"start": 20.0, "stop": 30.0, "step": 5.0}}
    heard = []
    run_scenario(sc, progress=heard.append)
    assert heard == [
        "integration 1/4: case1 elastomer, amplitude 0.0001 m",
        "integration 2/4: case1 elastomer, amplitude 0.0002 m",
        "integration 3/4: case2 hydraulic, standard decoupler, amplitude 0.0001 m",
        "integration 4/4: case2 hydraulic, standard decoupler, amplitude 0.0002 m",
    ]
