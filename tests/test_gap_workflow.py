"""The model-gap workflow on small synthetic cases: naming, in-situ stiffness, magnitude-only
channels, the report files, the synthetic generator and the speed on 12 channels × 61 rpm."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from models.channels import simulate_channels
from models.layout import batch_from_spec
from models.system import parse_system
from solver.gap.beam import beam_body_modes
from solver.gap.measurement import parse_measurement
from solver.gap.report import render_html, verdict_sentence, write_outputs
from solver.gap.synth import _spec_of, default_channels, simulate_hidden, synthesize
from solver.gap.workflow import WEAK_SIGMA, run_gap

from .artifacts import artifact_dir

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = json.loads((ROOT / "examples" / "fwd-diesel-i4.json").read_text())
TIMING = artifact_dir("tests/data/gap") / "timing.json"  # tracked copy: MOUNTOPT_REGENERATE=1


def measure(effect, **kw):
    return parse_measurement(synthesize(SYSTEM, effect, **kw))


def test_synth_solver_reproduces_the_library():
    spec = parse_system(SYSTEM)
    chs = default_channels(spec)
    rpm = np.linspace(600, 1200, 61)
    lib = simulate_channels(batch_from_spec(spec), [_spec_of(c) for c in chs], rpm)[0]
    np.testing.assert_allclose(simulate_hidden(SYSTEM, None, chs, rpm), lib, rtol=1e-10, atol=1e-12 * np.abs(lib).max())
    # the richer flexible body is a beam's modes, added as library body modes (solver/gap/beam.py)
    beam = {"type": "flexible_body", "shape": "torsion", "frequency_hz": 31.0, "damping_ratio": 0.03, "modes": 2}
    modes = beam_body_modes(spec, beam)
    lib = simulate_channels(
        batch_from_spec(parse_system(dict(SYSTEM, effects=modes))), [_spec_of(c) for c in chs], rpm
    )[0]
    np.testing.assert_allclose(simulate_hidden(SYSTEM, beam, chs, rpm), lib, rtol=1e-9, atol=1e-12 * np.abs(lib).max())
    one = simulate_channels(
        batch_from_spec(parse_system(dict(SYSTEM, effects=modes[:1]))), [_spec_of(c) for c in chs], rpm
    )[0]
    rel = np.max(np.abs(one - lib), axis=1) / np.max(np.abs(lib), axis=1)
    assert rel.max() > 1e-3  # the second mode matters: one fitted mode is a simpler model


def test_synth_noise_and_seed():
    a = synthesize(SYSTEM, None, noise=0.05, seed=3, compact=True)
    b = synthesize(SYSTEM, None, noise=0.05, seed=3, compact=True)
    c = synthesize(SYSTEM, None, noise=0.05, seed=4, compact=True)
    assert a == b and a["channels"][0]["re"] != c["channels"][0]["re"]
    assert len(a["channels"]) == 12 and len(a["sweep"]["rpm"]) == 61
    spec = parse_system(SYSTEM)
    clean = simulate_hidden(SYSTEM, None, default_channels(spec, compact=True), np.linspace(600, 1200, 61))
    for ch, y in zip(a["channels"], clean):
        assert ch["noise_std"] == pytest.approx(0.05 * np.sqrt(np.mean(np.abs(y) ** 2)))
    assert "effect" not in json.dumps(a).lower().replace("effects", "")  # the hidden effect is not in the file


def test_default_channel_set():
    chans = default_channels(parse_system(SYSTEM))
    assert len(chans) == 38
    kinds = {(c["quantity"], c.get("body")) for c in chans}
    assert kinds == {("acceleration", "powertrain"), ("acceleration", "chassis"), ("mount_force", None)}


def test_in_situ_stiffness_recovers_the_scaled_mount():
    m = measure({"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 1.3}, noise=1e-4, seed=1)
    rep = run_gap(m)
    ks = {(s["mount"], s["axis"]): s for s in rep["in_situ_stiffness"]}
    assert ks[("LHM", "w")]["magnitude_ratio"] == pytest.approx(1.3, rel=2e-3)
    assert abs(ks[("LHM", "w")]["loss_angle_difference_deg"]) < 0.05
    for key in (("RHM", "w"), ("LTR", "axial"), ("UTR", "axial")):
        assert ks[key]["magnitude_ratio"] == pytest.approx(1.0, rel=2e-3)
    assert rep["verdict"] == "effect" and rep["effect"]["label"] == "mount_stiffness_scale LHM w"
    assert rep["before"]["localisation"]["where"]["mount_in_situ"] == "LHM"


def test_in_situ_stiffness_skips_the_speeds_a_channel_reads_zero():
    # a force that reads exactly 0 at some speeds (a dropout) leaves k = F/d undefined there:
    # those speeds get no weight, and the others still give the hidden scale of 1.3
    import warnings

    from solver.gap.localise import in_situ_stiffness
    from solver.gap.residuals import Target

    data = synthesize(
        SYSTEM, {"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 1.3}, noise=1e-4, seed=1
    )
    (force,) = [c for c in data["channels"] if c.get("mount") == "LHM" and c.get("axis") == "w"]
    for f in ("re", "im"):
        force[f][:5] = [0.0] * 5
    m = parse_measurement(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division warnings either
        ks = {(s["mount"], s["axis"]): s for s in in_situ_stiffness(Target(m), m.system)}
    lhm = ks[("LHM", "w")]
    assert all(math.isnan(v) for v in lhm["k_measured_re"][:5]) and all(
        math.isfinite(v) for v in lhm["k_measured_re"][5:]
    )
    assert lhm["magnitude_ratio"] == pytest.approx(1.3, rel=2e-3) and lhm["reliable"]


def test_a_gap_of_a_few_noise_deviations_is_named_weak_not_claimed():
    # LHM 0.25 % stiffer along w, 3 % noise: the nominal model's excess χ² is a few standard
    # deviations √(2ν) of the noise's, yet the scale clears the ΔBIC threshold. The verdict
    # names it as the likeliest library effect without claiming it (docs/model-gap.md,
    # "Why `weak`"); at 1 % the same scale is 9 times the signal, and an effect.
    scale = {"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 1.0025}
    rep = run_gap(measure(scale, noise=0.03, seed=2))
    nu = rep["before"]["nu"]
    assert rep["before"]["gap_sigma"] == pytest.approx((rep["before"]["chi2"] - nu) / math.sqrt(2 * nu))
    assert 0 < rep["before"]["gap_sigma"] < WEAK_SIGMA
    assert rep["verdict"] == "weak" and rep["effect"]["label"] == "mount_stiffness_scale LHM w"
    assert rep["effect"]["dbic"] > rep["threshold_dbic"]
    sentence = verdict_sentence(rep)
    assert (
        sentence.startswith("The model is close to the measurement: its gap is ") and "standard deviations" in sentence
    )
    assert "LHM's stiffness along w" in sentence and "outside the library" in sentence
    assert rep["updated_system"]["effects"], "the likeliest effect is still offered to try"
    clear = run_gap(measure(scale, noise=0.01, seed=2))
    assert clear["before"]["gap_sigma"] > WEAK_SIGMA
    assert clear["verdict"] == "effect" and clear["effect"]["label"] == "mount_stiffness_scale LHM w"


def test_magnitude_only_channels_null_and_named():
    spec = parse_system(SYSTEM)
    forces = tuple(c["name"] for c in default_channels(spec) if c["quantity"] == "mount_force")
    compact = tuple(c["name"] for c in default_channels(spec, compact=True) if c["quantity"] == "mount_force")
    # nulls: the magnitude noise model keeps χ² consistent; false positives stay rare
    verdicts = []
    for seed in range(20, 30):
        null = run_gap(measure(None, noise=0.02, seed=seed, compact=True, magnitude_only=compact))
        lo, hi = (
            null["before"]["consistent_band"]
            if "consistent_band" in null["before"]
            else null["after"]["consistent_band"]
        )
        assert lo <= null["before"]["reduced_chi2"] <= hi
        verdicts.append(null["verdict"])
    assert verdicts.count("none") >= 9, verdicts
    named = run_gap(
        measure(
            {"type": "bracket_compliance", "mount": "RHM", "stiffness": 8e5}, noise=0.02, seed=6, magnitude_only=forces
        )
    )
    # a bracket at RHM, in whichever variant is the simplest within the variant margin of the
    # group's best (docs/model-gap.md, "The simplest variant")
    assert named["verdict"] == "effect" and named["effect"]["type"] == "bracket_compliance"
    assert named["effect"]["mount"] == "RHM"
    assert named["effect"]["main"]["value"] == pytest.approx(8e5, rel=0.1)


def test_report_files_and_updated_system(tmp_path):
    m = measure(
        {
            "type": "hydraulic_mount",
            "mount": "RHM",
            "axis": "w",
            "fluid_mass": 8.0,
            "track_damping": 250.0,
            "chamber_stiffness": 3e5,
        },
        noise=0.02,
        seed=2,
        compact=True,
    )
    stages, details = [], []
    rep = run_gap(m, progress=stages.append, detail=details.append)
    assert rep["verdict"] == "effect" and rep["effect"]["label"] == "hydraulic_mount RHM w"
    # progress: each stage, then each candidate of the step as it is screened and refined
    assert stages[:2] == ["localised", "fitting candidates (step 1)"]
    screened = [d for d in details if d.startswith("step 1: screening ")]
    n = len(screened)
    assert n > 20 and all(d.startswith(f"step 1: screening {i + 1}/{n}: ") for i, d in enumerate(screened))
    refined = [d.split(": ", 2)[2] for d in details if d.startswith("step 1: refining ")]
    assert (
        "hydraulic_mount RHM w" in refined and details.index(f"step 1: refining 1/{len(refined)}: {refined[0]}") > n - 1
    )
    paths = write_outputs(rep, tmp_path)
    report = json.loads(paths["report"].read_text())
    assert report["verdict"] == "effect" and report["after"]["reduced_chi2"] < report["before"]["reduced_chi2"]
    updated = parse_system(json.loads(paths["system"].read_text()))
    assert [e.type for e in updated.effects] == ["hydraulic_mount"]
    text = paths["html"].read_text()
    assert (
        text.count("<svg") == len(m.channels)
        and "<script src" not in text
        and "http://" not in text.replace("http://www.w3.org/2000/svg", "")
    )
    # the stored report (the API's) holds null for a non-finite figure: drawn as "–", marked bad
    report["after"]["table"]["channels"][0]["chi2_per_dof"] = None
    row = render_html(report).split(f"<tr><td>{report['after']['table']['channels'][0]['channel']}</td>", 1)[1]
    assert row.startswith("<td class='bad'>") and row.split("</td>", 1)[0].endswith(" → –")
    # re-running the updated system closes the gap
    from solver.gap.residuals import Target

    t = Target(m)
    after = t.chi2_map(t.simulate(batch_from_spec(updated)))[0].sum() / (t.n - rep["effect"]["n_parameters"])
    assert after == pytest.approx(rep["after"]["reduced_chi2"], rel=1e-9)
    lo, hi = rep["after"]["consistent_band"]
    assert lo <= after <= hi


def test_speed_twelve_channels():
    m = measure({"type": "frequency_stiffening", "mount": "LHM", "exponent": 0.1}, noise=0.02, seed=9, compact=True)
    assert len(m.channels) == 12 and len(m.rpm) == 61
    t0 = time.perf_counter()
    rep = run_gap(m)
    elapsed = time.perf_counter() - t0
    TIMING.parent.mkdir(parents=True, exist_ok=True)
    TIMING.write_text(
        json.dumps({"channels": 12, "rpm": 61, "elapsed_s": round(elapsed, 2), "verdict": rep["verdict"]})
    )
    assert rep["verdict"] == "effect" and rep["effect"]["type"] == "frequency_stiffening"
    # the time itself (target < 60 s) is bench/gap.py's speed case


def _rigid_basis(positions):
    r = np.asarray(positions, dtype=float)
    r = r - r.mean(axis=0)
    basis = np.zeros((3 * len(r), 6))
    for k, (x, y, z) in enumerate(r):  # u + θ × r = [I | −skew(r)] [u; θ]
        basis[3 * k : 3 * k + 3] = [[1, 0, 0, 0, z, -y], [0, 1, 0, -z, 0, x], [0, 0, 1, y, -x, 0]]
    return basis


def test_rigid_share_of_a_body_mode_shape():
    """Least-squares projection of x, y, z participations on the rigid chassis motions
    u + θ × r at the mounts and chassis points of the example (positions from
    examples/fwd-diesel-i4.json); the basis is written out here (docs/physics.md, Conventions)."""
    from solver.gap.deformation import measured_chassis_locations, rigid_fraction

    where = measured_chassis_locations(parse_system(SYSTEM))
    r = np.array(list(where.values()))
    assert len(r) > 3
    basis = _rigid_basis(r)
    rigid = basis @ np.array([0.004, -0.002, 0.01, 0.003, -0.006, 0.001])
    assert rigid_fraction(r, rigid.reshape(-1, 3)) == pytest.approx(1.0, abs=1e-12)
    # a shape orthogonal to every rigid motion at these points: nothing of it is rigid
    u = np.random.default_rng(3).normal(size=3 * len(r))
    flexible = u - basis @ np.linalg.lstsq(basis, u, rcond=None)[0]
    assert rigid_fraction(r, flexible.reshape(-1, 3)) == pytest.approx(0.0, abs=1e-12)
    # half and half (orthogonal parts of equal norm): share 0.5
    mixed = rigid / np.linalg.norm(rigid) + flexible / np.linalg.norm(flexible)
    assert rigid_fraction(r, mixed.reshape(-1, 3)) == pytest.approx(0.5, abs=1e-12)


def test_deformation_test_is_a_wald_test_of_the_non_rigid_part():
    """With independent participations of standard deviation σ, the test of the shape's
    direction ψ = φ/|φ| (covariance σ²(I − ψψᵀ)/|φ|²) has the statistic
    T = d²|φ|² / (σ² (|φ|² − d²)) on 3P − 6 degrees of freedom, with d the distance of φ from
    the rigid motions: with a = Nᵀψ, (I − aaᵀ)⁻¹ = I + aaᵀ/(1 − |a|²) gives
    aᵀ(I − aaᵀ)⁻¹a = |a|²/(1 − |a|²) and |a| = d/|φ|. The distance is computed here by least
    squares, not by the module's QR complement."""
    from scipy.stats import chi2

    from solver.gap.deformation import deformation_test, measured_chassis_locations

    spec = parse_system(SYSTEM)
    where = measured_chassis_locations(spec)
    names = [f"participation.{n}[{a}]" for n in where for a in range(3)]
    r = np.array(list(where.values()))
    basis = _rigid_basis(r)
    sigma = 1e-3
    cov = np.eye(len(names)) * sigma**2
    rng = np.random.default_rng(5)
    rigid = basis @ rng.normal(scale=0.01, size=6)
    bent = rigid + 2e-3 * rng.normal(size=len(names))
    for shape in (rigid, bent):
        out = deformation_test(spec, names, shape, cov)
        distance2 = np.sum((shape - basis @ np.linalg.lstsq(basis, shape, rcond=None)[0]) ** 2)
        norm2 = np.sum(shape**2)
        expected = distance2 * norm2 / (sigma**2 * (norm2 - distance2))
        assert out["dof"] == 3 * len(r) - 6
        assert out["statistic"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert out["p_value"] == pytest.approx(chi2.sf(expected, 3 * len(r) - 6), rel=1e-9)
    assert deformation_test(spec, names, rigid, cov)["p_value"] == pytest.approx(1.0)
    assert deformation_test(spec, names, bent, cov)["p_value"] < 1e-3
    # without a covariance the test is not made
    assert math.isnan(deformation_test(spec, names, bent, None)["p_value"])


def test_every_library_parameter_has_a_unit():
    from solver.gap.candidates import build_candidates
    from models.system import load_system_file

    spec = load_system_file(Path(__file__).resolve().parents[1] / "examples" / "fwd-diesel-i4.json")
    units = {q.name.split(".")[0].split("[")[0]: q.unit for c in build_candidates(spec, (20.0, 40.0)) for q in c.params}
    assert units["chamber_stiffness"] == "N/m" and units["participation"] == "m" and units["scale"] == ""
    assert units["track_damping"] == "N·s/m" and units["loss_angle_delta_deg"] == "°"


def test_a_parameter_whose_interval_takes_in_zero_is_not_identified():
    # e.g. lower_chamber_stiffness 85 ± 390 N/m on the hydraulic example: the data do not fix it
    from solver.gap.candidates import Candidate, Param
    from solver.gap.naming import FitResult

    cand = Candidate(
        "hydraulic_mount",
        "hydraulic_mount RHM w",
        {},
        [
            Param("fluid_mass", ["fluid_mass"], 0.1, 100.0, log=True),
            Param("lower_chamber_stiffness", ["lower_chamber_stiffness"], 0.0, 1e6),
        ],
        np.array([[1.0, 0.0]]),
        "fluid_mass",
    )
    fit = FitResult(cand, np.array([math.log(8.0), 85.0]), chi2=1.0, dbic=-50.0, cov=np.diag([0.05**2, 390.0**2]))
    params = fit.parameters()
    assert params["fluid_mass"] == {
        "value": pytest.approx(8.0),
        "std": pytest.approx(0.4),
        "unit": "kg",
        "identified": True,
    }
    assert params["lower_chamber_stiffness"] == {"value": 85.0, "std": 390.0, "unit": "N/m", "identified": False}


def _turned(data: dict, psi: float) -> dict:
    """The same measurement with every phase shifted by psi (a tachometer offset)."""
    out = json.loads(json.dumps(data))
    turn = complex(math.cos(psi), math.sin(psi))
    for ch in out["channels"]:
        z = (np.array(ch["re"]) + 1j * np.array(ch["im"])) * turn
        ch["re"], ch["im"] = z.real.tolist(), z.imag.tolist()
    out["phase_reference"] = "unknown"
    return out


def test_unknown_phase_reference_is_fitted_in_closed_form():
    # ψ = arg Σ conj(m)·y/σ² minimises Σ|y − e^{iψ}m|²/σ² (the least-squares rotation);
    # so the residuals of a turned file equal those of the original at the original's own
    # best phase, and a file turned by 2.1 rad still names its effect.
    from solver.gap.residuals import Target

    data = synthesize(
        SYSTEM,
        {"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 1.3},
        noise=0.02,
        seed=8,
        compact=True,
    )
    turned = parse_measurement(_turned(data, 2.1))
    target = Target(turned)
    model = target.simulate(batch_from_spec(turned.system))
    psi = np.angle(np.sum(np.conj(model[0]) * target.data / target.sigma**2))
    grid = np.linspace(-np.pi, np.pi, 3601)
    costs = [np.sum(np.abs(target.data - np.exp(1j * g) * model[0]) ** 2 / target.sigma**2) for g in grid]
    assert abs(np.angle(np.exp(1j * (grid[int(np.argmin(costs))] - psi)))) < 2e-3
    assert target.nuisance == 1 and target.residuals(model).shape[1] == target.n
    rep = run_gap(turned)
    assert rep["verdict"] == "effect" and rep["effect"]["label"] == "mount_stiffness_scale LHM w"
    assert rep["effect"]["main"]["value"] == pytest.approx(1.3, rel=0.02)
    assert rep["after"]["nu"] == target.n - 1 - rep["effect"]["n_parameters"]
    # the true model fits the turned file within the noise once ψ is fitted, and is far off
    # when the file is said to be referred to the excitation
    true = batch_from_spec(
        parse_system(
            dict(SYSTEM, effects=[{"type": "mount_stiffness_scale", "mount": "LHM", "axis": "w", "scale": 1.3}])
        )
    )
    told = Target(parse_measurement(dict(_turned(data, 2.1), phase_reference="excitation")))
    fitted_chi2 = float(np.sum(target.residuals(target.simulate(true)) ** 2)) / (target.n - 1)
    told_chi2 = float(np.sum(told.residuals(told.simulate(true)) ** 2)) / told.n
    assert fitted_chi2 < 1.1 and told_chi2 > 100


def test_sensor_points_by_coordinates_equal_named_points():
    # An accelerometer placed at a mount's elastic centre, given by its coordinates, reads
    # what the mount-named channel reads (a rigid body moves every point by T(r)q).
    data = synthesize(SYSTEM, None, noise=0.02, seed=9, compact=True)
    spec = parse_system(SYSTEM)
    where = {m.name: list(m.position) for m in spec.mounts}
    by_coords = json.loads(json.dumps(data))
    for ch in by_coords["channels"]:
        if ch["quantity"] == "acceleration":
            ch["point"] = where[ch["point"]]
    a, b = parse_measurement(data), parse_measurement(by_coords)
    ma = simulate_channels(batch_from_spec(a.system), [c.spec for c in a.channels], a.rpm)
    mb = simulate_channels(batch_from_spec(b.system), [c.spec for c in b.channels], b.rpm)
    np.testing.assert_allclose(mb, ma, rtol=1e-12, atol=1e-12 * np.abs(ma).max())
    added = [p.name for p in b.system.points if p.name.startswith("sensor")]
    assert len(added) == len(
        {(c["body"], tuple(c["point"])) for c in by_coords["channels"] if c["quantity"] == "acceleration"}
    )
