"""10-DOF ride model: exact steady states, road-driven spectra, scenario format, speed."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from models.ride import full_vehicle as fv
from models.ride import iso2631, road
from models.ride.mounts import hydraulic_dynamic_stiffness
from models.ride.scenario import ScenarioError, expand_cases

EX = Path(__file__).resolve().parents[1] / "examples"


def _case(name="ride-seed001-rem-vs-hem.json", i=0):
    return expand_cases(json.loads((EX / name).read_text()))[i]


def test_speed_from_rpm_and_gear_seed001_eq17():
    # Seed 001: 1400 rpm in 5th (0.775), r = 0.46 m, i0 = 5.2 -> "v ~ 60 km/h"; Table 3 rows
    # 960 -> 41, 2580 -> 111 km/h.
    assert fv.speed_kmh(1400, 0.46, 5.2, 0.775) == pytest.approx(60.2, abs=0.05)
    assert round(fv.speed_kmh(960, 0.46, 5.2, 0.775)) == 41
    assert round(fv.speed_kmh(2580, 0.46, 5.2, 0.775)) == 111


def test_engine_loads_closed_form():
    exc = _case()["engine_excitation"]
    t = np.array([0.0])
    fz, mx, my = fv.engine_loads(t, 1400.0, exc)[:, 0]
    w = 2 * math.pi * 1400 / 60
    assert fz == pytest.approx(4 * 0.702 * 0.044 * 0.29 * w * w)  # 770.3 N
    assert my == pytest.approx(fz * 0.135)
    assert mx == pytest.approx(-6.8e-6 * 1400**2 + 0.059 * 1400 + 112.5)  # 181.8 N m


def test_hydraulic_mount_limits_closed_form():
    # Seed 001 Table 2 HEM, blocked transfer stiffness F_body/(z_e - z_b): static
    # k_r + k_h1 k_h2/(k_h1+k_h2); far above the fluid resonance sqrt((k_h1+k_h2)/m)/2pi
    # = 7.3 Hz the fluid mass stands still and only the rubber path k_r + i w c_r transmits.
    k = hydraulic_dynamic_stiffness([1e-4, 1e3], 170e3, 215.0, 64988.0, 656.0, 386.0, 30.8)
    assert k[0].real == pytest.approx(170e3 + 64988 * 656 / (64988 + 656), rel=1e-6)
    assert k[1].real == pytest.approx(170e3, rel=1e-3)
    assert k[1].imag == pytest.approx(2 * math.pi * 1e3 * 215.0, rel=1e-2)


@pytest.mark.parametrize("mounts", ["REM", "HEM"])
def test_engine_only_response_equals_frequency_domain_steady_state(mounts):
    # No road: the weighted RMS must equal |a(W)| |W(f)| / sqrt(2) of the closed-form
    # harmonic solution (K - W^2 M + i W C)^-1 Bu P at the order-2 frequency.
    sc = _case(i=0 if mounts == "REM" else 1)
    sc["road"] = None
    sc["operating"] = {"rpm": 1400.0, "speed_kmh": 0.0}
    sc["simulation"].update(duration=4.0, fs=4000.0, warmup=2.0)
    res = fv.run_case(sc)
    model = fv.build_model(sc, res["hydraulic_mode"] or "inertia_track")
    om, _, ph = fv.engine_phasors(1400.0, sc["engine_excitation"])
    q = np.linalg.solve(model.K - om**2 * model.M + 1j * om * model.C, model.Bu @ np.concatenate([np.zeros(8), ph]))
    f = om / (2 * math.pi)
    for key, dof, w in (("awb", 3, "Wk"), ("awphi", 4, "We"), ("awteta", 5, "We")):
        expect = om**2 * abs(q[dof]) / math.sqrt(2) * float(iso2631.weighting_magnitude(w, f))
        assert res["rms"][key] == pytest.approx(expect, rel=0.01), key


@pytest.mark.parametrize("i", [0, 1])
def test_road_response_matches_spectral_integral(i):
    # Random-vibration closed form: S_a(f) = sum over tracks |w^2 (H_front + H_rear e^{-i w L/v})|^2
    # S_q(f) with S_q = Gd0 n0^2 / (n^2 + n_c^2) / v, n = f/v (the white-noise road's PSD),
    # a_w^2 = integral |W|^2 S_a df.  Three 200 s records; the mean must agree within 4 %
    # (the spread of single records was 1-3 %).
    sc = _case(i=i)
    sc["engine_excitation"]["enabled"] = False
    sc["simulation"].update(duration=200.0, fs=500.0, warmup=5.0)
    sc["outputs"] = {}
    rpm, dtr, ax = 1400.0, sc["drivetrain"], sc["vehicle"]["axles"]
    v = fv.speed_kmh(rpm, dtr["wheel_radius"], dtr["final_drive"], dtr["gears"][4]) / 3.6
    model = fv.build_model(sc, "inertia_track")
    f = np.linspace(0.05, 80, 16000)
    h = fv.frequency_response(model, f)
    w = 2 * math.pi * f
    n = f / v
    sq = road.class_gd0("B") * road.N0**2 / (n**2 + sc["road"]["n_cut"] ** 2) / v
    tau = (ax["a"] + ax["b"]) / v
    sims = []
    for seed in (1, 2, 3):
        sc["road"]["seed"] = seed
        sims.append(fv.run_case(sc)["rms"])
    for key, dof, wt in (("awb", 3, "Wk"), ("awphi", 4, "We"), ("awteta", 5, "We")):
        s = 0.0
        for fr, rr in ((0, 2), (1, 3)):
            hf = h[:, dof, fr] + 1j * w * h[:, dof, 4 + fr]
            hr = (h[:, dof, rr] + 1j * w * h[:, dof, 4 + rr]) * np.exp(-1j * w * tau)
            s = s + np.abs(w**2 * (hf + hr)) ** 2 * sq
        expect = math.sqrt(np.trapezoid(s * iso2631.weighting_magnitude(wt, f) ** 2, f))
        got = np.mean([r[key] for r in sims])
        assert got == pytest.approx(expect, rel=0.04), (key, got, expect)


def test_same_scenario_same_numbers():
    sc = json.loads((EX / "ride-seed001-rem-vs-hem.json").read_text())
    sc["simulation"]["duration"] = 5.0
    a = fv.run_scenario(copy.deepcopy(sc))
    b = fv.run_scenario(copy.deepcopy(sc))
    assert [c["rms"] for c in a["cases"]] == [c["rms"] for c in b["cases"]]


def test_20s_scenario_runs():
    # its wall time (target < 5 s) is bench/ride.py's
    sc = _case(i=1)  # HEM, 20 s at 2 kHz after a 5 s warm-up
    assert sc["simulation"]["duration"] == 20.0
    rms = fv.run_case(sc)["rms"]
    assert all(math.isfinite(v) and v > 0 for v in rms.values()), rms


def test_hem_below_rem_in_awb_at_every_table3_speed():
    # Seed 001 Table 3: HEM awb is below REM at all eight speeds.  Shorter 10 s runs here;
    # docs/seeds.md has the 20 s table.
    sc = json.loads((EX / "ride-seed001-speed-table.json").read_text())
    sc["simulation"]["duration"] = 10.0
    res = fv.run_scenario(sc)["cases"]
    for rem, hem in zip(res[0::2], res[1::2]):
        assert rem["rpm"] == hem["rpm"]
        assert hem["rms"]["awb"] < rem["rms"]["awb"], (rem["rpm"], rem["rms"], hem["rms"])


@pytest.mark.parametrize(
    "name", ["ride-seed001-rem-vs-hem.json", "ride-seed001-speed-table.json", "ride-seed002-damping.json"]
)
def test_examples_validate_and_document_choices(name):
    sc = json.loads((EX / name).read_text())
    assert sc["format"] == "mountopt.ride/1"
    assert isinstance(sc["notes"], list) and len(sc["notes"]) >= 5
    assert len(expand_cases(sc)) >= 2


def test_bad_fields_are_named():
    sc = json.loads((EX / "ride-seed001-rem-vs-hem.json").read_text())
    bad = copy.deepcopy(sc)
    bad["format"] = "mountopt.ride/0"
    bad["vehicle"]["body"]["mass"] = -1
    bad["mount_sets"]["HEM"][2]["inertia_track"]["m"] = 0
    bad["road"]["class"] = "Z"
    bad["simulation"]["fs"] = 100
    bad["operating"]["gear"] = 7
    with pytest.raises(ScenarioError) as e:
        expand_cases(bad)
    msg = "\n".join(e.value.errors)
    assert isinstance(e.value, ValueError)
    for path in (
        "format:",
        "vehicle.body.mass:",
        "mounts[2].inertia_track.m:",
        "road.class:",
        "simulation.fs:",
        "operating.gear:",
    ):
        assert path in msg, (path, msg)
    missing = copy.deepcopy(sc)
    del missing["vehicle"]["tyre"]
    del missing["cases"]
    with pytest.raises(ScenarioError, match=r"vehicle\.tyre: field required"):
        fv.run_scenario(missing)


@pytest.mark.parametrize(
    "change, path, reason",
    [
        # (warmup + duration) * fs: 5 s + 1e6 s at 2 kHz would be 2e9 steps (16 GB per state)
        ({"simulation": {"duration": 1e6}}, "simulation.duration", "must be <= 3600"),
        ({"simulation": {"duration": 3000.0, "fs": 2000.0}}, "simulation.duration", "more than 5e+06"),
        ({"simulation": {"fs": 1e9}}, "simulation.fs", "must be <= 50000"),
        # order 2 at 20000 rpm is 667 Hz: above fs/2 = 500 Hz it would alias into the band
        ({"simulation": {"fs": 1000.0}, "operating": {"rpm": 20000.0}}, "simulation.fs", "is not below fs/2 = 500 Hz"),
        ({"road": {"dx": 1e-7}}, "road.dx", "samples per track"),
        ({"operating": {"rpm": 1e9}}, "operating.rpm", "must be <= 20000"),
        # a mount of 1e20 N/m beside 2e5 N/m tyres: the state matrix's exponential is at round-off
        # and awb rose 66 % (0.345 -> 0.574 m/s²); 1e12 still agreed with 1e10 to 2e-6
        (
            {
                "mount_sets": {
                    "REM": [{"name": "M1", "position": [0.23, -0.08], "kind": "rubber", "k": 1e20, "c": 98.0}]
                }
            },
            "mounts[0].k",
            "must be at most 1e+12 in magnitude",
        ),
    ],
)
def test_hostile_sizes_are_refused_before_any_array(change, path, reason):
    sc = json.loads((EX / "ride-seed001-rem-vs-hem.json").read_text())
    for part, fields in change.items():
        sc[part].update(fields)
    with pytest.raises(ScenarioError) as e:
        expand_cases(sc)
    assert any(err.startswith(f"cases[0].{path}: ") and reason in err for err in e.value.errors), e.value.errors


def test_time_steps_count_every_case():
    from models.ride.scenario import time_steps

    sc = json.loads((EX / "ride-seed001-rem-vs-hem.json").read_text())
    sims = [c["simulation"] for c in expand_cases(sc)]
    # two cases, each (warmup + duration) * fs steps: the example's 5 s + 20 s at 2 kHz
    assert [(s["warmup"], s["duration"], s["fs"]) for s in sims] == [(5.0, 20.0, 2000.0)] * 2
    assert time_steps(sc) == 2 * 25 * 2000
    sc["cases"] = sc["cases"] * 40
    with pytest.raises(ScenarioError, match=r"^invalid ride scenario:\n  cases: at most 64 cases \(got 80\)$"):
        time_steps(sc)
