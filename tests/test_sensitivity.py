"""Sobol' sensitivity and what-if tolerances of one design (solver/sensitivity.py,
solver/what_if.py, ``mountopt sensitivity`` and ``mountopt what-if``; docs/sensitivity.md).

Each check is against a result derived independently of the code under test: the Ishigami
function's analytic indices, the indices of a model with a single active factor (1 and 0 by
definition), the linear (delta-method) variance shares from finite differences, and the
deterministic limit of a scatter scaled to 0. Small sample counts keep the module in seconds.
"""

from __future__ import annotations

import copy
import csv
import json
import math

import numpy as np
import pytest

from app.cli import main

from .study_helpers import example_system, small_study

pytestmark = pytest.mark.solver

OBJECTIVES = [
    {"metric": "tra_index", "stats": ["mean", "std"]},
    {"metric": "chassis_ke_rms", "stats": ["mean"]},
    {"metric": "point_accel_db", "point": "LHSF", "direction": "z", "stats": ["std"]},
]
CONSTRAINTS = [
    {"metric": "bounce_hz", "stat": "mean", "min": 8.0, "max": 10.0},
    {"metric": "max_mount_deflection", "stat": "mean", "max": 0.012},
    {"metric": "max_rotation_deg", "stat": "mean", "max": 3.0},
]


def study_doc(parameters, point_masses=()) -> dict:
    """A study of the shipped system with two design variables and the given scatter."""
    return {
        "format": "mountopt.study/1",
        "name": "sensitivity test",
        "system": example_system(),
        "design_variables": [
            {"path": "mounts.LHM.k0[2]", "lower": 92500.0, "upper": 370000.0},
            {"path": "mounts.RHM.k0[2]", "lower": 87500.0, "upper": 350000.0},
        ],
        "uncertainty": {"samples": 8, "parameters": list(parameters), "point_masses": list(point_masses)},
        "objectives": copy.deepcopy(OBJECTIVES),
        "constraints": copy.deepcopy(CONSTRAINTS),
        "algorithm": {"population": 8, "generations": 1, "seed": 3},
    }


def load(doc):
    from solver.study import load_study

    return load_study(copy.deepcopy(doc))


def nominal_metrics(study, x=None) -> np.ndarray:
    """The metrics of the design's own system, without any scatter: (n_metric,)."""
    from models.evaluate import evaluate
    from solver.robust import RobustEvaluator, metric_values

    ev = RobustEvaluator(study)
    values = study.layout.nominal[None, :].copy()
    values[0, study.variable_columns] = study.nominal_x if x is None else x
    result = evaluate(study.layout.assemble(values), ev.settings)
    return np.array([metric_values(study, result, m)[0] for m in ev.metrics])


# -- the estimator through the wrapper ---------------------------------------------------------
def ishigami_exact(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Analytic S1 and ST of f = sin x1 + a sin² x2 + b x3⁴ sin x1, x_i ~ U(−π, π)."""
    V1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    V2 = a**2 / 8
    V13 = 8 * b**2 * math.pi**8 / 225  # b²π⁸ (1/18 − 1/50)
    V = V1 + V2 + V13
    return np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


def test_ishigami_indices_match_the_analytic_values():
    """Ishigami & Homma (1990), "An importance quantification technique in uncertainty analysis
    for computer models", ISUMA '90; the values for a = 7, b = 0.1 as tabulated in Saltelli et
    al. (2008), "Global Sensitivity Analysis: The Primer", Wiley, §4.5: S1 = 0.314, 0.442, 0;
    ST = 0.558, 0.442, 0.244. The closed index of {x1, x3} is 1 − S1_2 = 0.558 (no term of f
    mixes x2 with the others), which the grouped level must give."""
    from solver.sensitivity import sobol_indices

    S1, ST = ishigami_exact()
    np.testing.assert_allclose(S1, [0.314, 0.442, 0.0], atol=6e-4)
    np.testing.assert_allclose(ST, [0.558, 0.442, 0.244], atol=6e-4)

    calls = []

    def model(u):
        calls.append(u.shape[0])
        x = -np.pi + 2 * np.pi * u
        return np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])

    run = sobol_indices(
        model, ["x1", "x2", "x3"], {"parameter": None, "pair": ["x13", "x2", "x13"]}, base_samples=4096, seed=11
    )
    assert len(calls) == 1  # every row of both levels in one evaluation
    assert run.rows == 4096 * (3 + 2) + 4096 * (2 + 2)
    assert run.evaluated < run.rows  # A and B (and x2's column swap) are shared by the levels
    p = run.levels["parameter"]
    assert p.names == ["x1", "x2", "x3"]
    np.testing.assert_allclose(p.S1[0], S1, atol=0.02)
    np.testing.assert_allclose(p.ST[0], ST, atol=0.02)
    # the analytic values lie within (about) the bootstrap intervals
    assert np.all(np.abs(p.S1[0] - S1) <= 2 * p.S1_conf[0] + 0.005)
    assert np.all(np.abs(p.ST[0] - ST) <= 2 * p.ST_conf[0] + 0.005)
    g = run.levels["pair"]
    assert g.names == ["x13", "x2"]
    np.testing.assert_allclose(g.S1[0], [1 - S1[1], S1[1]], atol=0.02)
    np.testing.assert_allclose(g.ST[0], [1 - S1[1], ST[1]], atol=0.02)
    assert run.used[0] == 4096 and not run.constant[0]


def test_failed_evaluations_drop_their_base_rows_and_constants_are_flagged():
    """A NaN in any row of a base sample removes that base sample (A, B and every A_B row)
    from the estimate; an output that never varies has no variance to share (indices 0)."""
    from solver.sensitivity import sobol_indices

    def model(u):
        y = np.stack([u[:, 0] + 0.1 * u[:, 1], np.full(u.shape[0], 2.0)], axis=1)
        y[u[:, 1] > 0.9, 0] = np.nan
        return y

    run = sobol_indices(model, ["a", "b"], {"parameter": None}, base_samples=256, seed=2)
    assert 150 < run.used[0] < 256 and run.used[1] == 256
    assert run.constant.tolist() == [False, True]
    assert np.isfinite(run.levels["parameter"].S1[0]).all()
    np.testing.assert_array_equal(run.levels["parameter"].ST[1], [0.0, 0.0])


# -- the physics ---------------------------------------------------------------------------------
def test_factors_follow_the_study_groups():
    """One factor per uncertain column, then four per point mass; groups per mount and entry."""
    from solver.sensitivity import scatter_factors

    doc = study_doc(
        [{"match": "mounts.*.k0", "relative_std": 0.05}, {"match": "mounts.LHM.k0[2]", "std": 1000.0}],
        [{"body": "chassis", "cube_side": 0.2, "relative_mass_std": 0.02}],
    )
    study = load(doc)
    factors = scatter_factors(study)
    assert [f.name for f in factors[: len(study.uncertain_columns)]] == [
        study.layout.paths[c] for c in study.uncertain_columns
    ]
    by_name = {f.name: f for f in factors}
    assert by_name["mounts.RHM.k0[1]"].group == "mounts.RHM.k0"
    assert by_name["mounts.RHM.k0[1]"].tolerance == "mounts.*.k0"
    # LHM's k0[2] belongs to the later entry: its own group; the rest of LHM's k0 is named by its parts
    assert by_name["mounts.LHM.k0[2]"].group == "mounts.LHM.k0[2]"
    assert by_name["mounts.LHM.k0[2]"].tolerance == "mounts.LHM.k0[2]"
    assert by_name["mounts.LHM.k0[0]"].group == "mounts.LHM.k0[0]+mounts.LHM.k0[1]"
    assert by_name["mounts.LTR.k0"].group == "mounts.LTR.k0"
    assert [f.name for f in factors[-4:]] == [
        "point_masses.chassis.position[0]",
        "point_masses.chassis.position[1]",
        "point_masses.chassis.position[2]",
        "point_masses.chassis.mass",
    ]
    assert {f.group for f in factors[-4:]} == {"point_masses.chassis"}


def test_one_scattered_stiffness_explains_all_variance():
    """With a single uncertain input, S1 = ST = 1 for every output that varies (Sobol' 1993:
    the decomposition of f(x1) has the one term f1(x1) and V1 = V), at every level."""
    from solver.sensitivity import design_sensitivity

    study = load(study_doc([{"match": "mounts.LHM.k0[2]", "relative_std": 0.05}]))
    result = design_sensitivity(study, base_samples=512, resamples=50)
    assert result.metrics == [
        "tra_index",
        "chassis_ke_rms",
        "point_accel_db[LHSF.z]",
        "bounce_hz",
        "max_mount_deflection",
        "max_rotation_deg",
    ]
    varies = ~result.run.constant
    assert varies.sum() >= 5
    for level in ("parameter", "group", "tolerance"):
        ind = result.run.levels[level]
        assert ind.names == ["mounts.LHM.k0[2]"]
        np.testing.assert_allclose(ind.S1[varies, 0], 1.0, atol=0.01)
        np.testing.assert_allclose(ind.ST[varies, 0], 1.0, atol=0.01)
    # A single factor: the level's rows are A, A_B = B and B, all shared.
    assert result.run.evaluated == 2 * 512 and result.run.rows == 3 * 3 * 512


def test_one_tolerance_of_several_factors_explains_all_variance():
    """One scattered tolerance on three axes: at the group and tolerance levels it is a single
    group of every input, whose closed index is 1 by definition (Saltelli et al. 2008, 1.2.5:
    V of the expectation given every input is V), so S1 and ST estimate 1. SALib reads such
    a group as none at all; the level is analysed as one factor instead of failing."""
    from solver.sensitivity import design_sensitivity

    study = load(study_doc([{"match": "mounts.LHM.k0", "relative_std": 0.05}]))
    result = design_sensitivity(study, base_samples=512, resamples=50)
    varies = ~result.run.constant
    assert varies.sum() >= 5
    assert result.run.levels["parameter"].names == [f"mounts.LHM.k0[{i}]" for i in range(3)]
    for level in ("group", "tolerance"):
        ind = result.run.levels[level]
        assert ind.names == ["mounts.LHM.k0"]
        for key, conf in (("S1", "S1_conf"), ("ST", "ST_conf")):
            estimate, half_width = getattr(ind, key)[varies, 0], getattr(ind, conf)[varies, 0]
            assert np.all(np.abs(estimate - 1.0) <= half_width + 1e-12), (level, key, estimate, half_width)


def test_a_switched_off_group_gets_no_share():
    """Two groups, one with relative_std 0: its samples are the nominal values whatever the
    draw, so f(A_B^(i)) = f(A) row by row and both estimators are exactly 0 (Saltelli et al.
    2010, eqs. (b) and (f) of Table 2); the other group then carries all the variance."""
    from solver.sensitivity import design_sensitivity

    study = load(
        study_doc([{"match": "mounts.LHM.k0", "relative_std": 0.05}, {"match": "mounts.RHM.k0", "relative_std": 0.0}])
    )
    result = design_sensitivity(study, base_samples=512, resamples=50, metrics=["bounce_hz", "chassis_ke_rms"])
    g = result.run.levels["group"]
    assert g.names == ["mounts.LHM.k0", "mounts.RHM.k0"]
    np.testing.assert_allclose(g.S1[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(g.ST[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(g.ST[:, 0], 1.0, atol=0.03)
    np.testing.assert_allclose(g.S1[:, 0], 1.0, atol=0.03)
    p = result.run.levels["parameter"]
    rhm = [i for i, n in enumerate(p.names) if n.startswith("mounts.RHM.")]
    np.testing.assert_allclose(p.ST[:, rhm], 0.0, atol=1e-9)


def test_small_scatter_gives_the_linear_variance_shares():
    """For a small scatter f ≈ f0 + Σ g_i z_i with independent z_i ~ N(0, 1), so
    V_i = g_i², S1_i = ST_i = g_i² / Σ_j g_j² (the linear model of Saltelli et al. 2008, the
    Primer, §1.2: the squared standardised regression coefficients). The g_i come from central
    differences of the nominal design at z = ±1 (1 % of each stiffness), independently of the
    Saltelli design."""
    from solver.robust import RobustEvaluator
    from solver.sensitivity import design_sensitivity
    from solver.uncertainty import SampleSet

    doc = study_doc(
        [{"match": "mounts.LHM.k0[2]", "relative_std": 0.01}, {"match": "mounts.RHM.k0[2]", "relative_std": 0.01}]
    )
    study = load(doc)
    result = design_sensitivity(study, base_samples=256, resamples=50)
    ev = RobustEvaluator(study)
    z = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    f = ev.design_metrics(study.nominal_x[None, :], SampleSet(z, np.zeros((4, 0, 3)), np.zeros((4, 0)), 0))[0]
    g = np.stack([(f[0] - f[1]) / 2, (f[2] - f[3]) / 2], axis=1)  # (metric, factor), per unit z
    share = g**2 / (g**2).sum(axis=1, keepdims=True)
    p = result.run.levels["parameter"]
    assert p.names == [study.layout.paths[c] for c in study.uncertain_columns]
    np.testing.assert_allclose(p.S1, share, atol=0.02)
    np.testing.assert_allclose(p.ST, share, atol=0.02)
    assert share.min() > 0.01 and (share > 0.2).sum() >= 6  # the shares are not trivially 1 and 0


def test_point_masses_and_a_pareto_design_from_a_run(tmp_path):
    """A design of a real run's pareto.json is picked by k; the point mass is one group."""
    from solver.sensitivity import design_sensitivity, pareto_design

    doc = study_doc(
        [{"match": "mounts.*.k0", "relative_std": 0.05}],
        [{"body": "powertrain", "cube_side": 0.3, "relative_mass_std": 0.03}],
    )
    doc["settings"] = {"reevaluation_samples": 8}
    path = tmp_path / "study.json"
    path.write_text(json.dumps(doc))
    assert main(["study", "run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    study = load(doc)
    pareto = json.loads((tmp_path / "run" / "pareto.json").read_text())
    x = pareto_design(study, pareto, 0)
    np.testing.assert_array_equal(x, [pareto["pareto"][0]["x"][p] for p in study.variable_paths])
    result = design_sensitivity(study, x, base_samples=32, resamples=20, metrics=["tra_index"])
    assert "point_masses.powertrain" in result.run.levels["group"].names
    assert result.design == pareto["pareto"][0]["x"]


# -- what-if -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def shipped_scatter_study():
    """The shipped study's scatter (parameters and point masses) on a small design set."""
    data = small_study()
    return load(data)


def test_what_if_scale_one_reproduces_the_before_column(shipped_scatter_study):
    """Common random numbers: scale 1 maps every draw onto the same system, so the after
    column is the before column bit for bit."""
    from solver.what_if import what_if

    r = what_if(shipped_scatter_study, [("mounts.*.k0", 1.0), ("point_masses.chassis", 1.0)], samples=64)
    np.testing.assert_array_equal(r.before, r.after)
    for m, s in zip(r.mean, r.std):
        assert m.before == m.after and s.before == s.after
        assert m.change == (0.0, 0.0, 0.0) and s.change == (0.0, 0.0, 0.0)


def test_what_if_scale_zero_gives_the_deterministic_design(shipped_scatter_study):
    """Every tolerance at 0: each sample is the design itself, so MEAN is the nominal value
    (an evaluation of the one system, no scatter) and STDV is 0."""
    from solver.what_if import what_if

    study = shipped_scatter_study
    r = what_if(study, [("**", 0.0)], samples=64)
    assert len(r.scaled_parameters) == len(study.uncertain_columns) + 4 * len(study.spec.uncertainty.point_masses)
    nominal = nominal_metrics(study)
    after_mean = np.array([m.after[0] for m in r.mean])
    np.testing.assert_allclose(after_mean, nominal, rtol=1e-9, atol=1e-15)
    for s in r.std:
        assert abs(s.after[0]) <= 1e-12 * max(1.0, abs(s.before[0]))
        assert s.before[0] > 0
    # the interval of the change in STDV excludes 0: switching everything off is no noise
    assert all(s.change[2] < 0 for s in r.std)


def test_what_if_halving_a_lone_small_tolerance_halves_the_stdv():
    """Delta method: for a small scatter y ≈ y0 + g·σ·z, so STDV = |g|·σ and halving σ halves
    it (on the same z, exactly in the linear limit); MEAN moves only by second-order terms."""
    from solver.what_if import what_if

    study = load(study_doc([{"match": "mounts.LHM.k0[2]", "relative_std": 0.01}]))
    r = what_if(study, [("mounts.LHM.k0", 0.5)], samples=64, metrics=["bounce_hz", "chassis_ke_rms"])
    assert r.scaled_parameters == {"mounts.LHM.k0[2]": 0.5}
    for m, s in zip(r.mean, r.std):
        assert s.after[0] / s.before[0] == pytest.approx(0.5, rel=0.02)
        assert abs(m.change[0]) < 0.1 * s.before[0]


def test_scale_patterns_and_their_errors(shipped_scatter_study):
    from solver.sensitivity import DesignError, scatter_factors
    from solver.what_if import scale_vector

    factors = scatter_factors(shipped_scatter_study)
    names = [f.name for f in factors]
    scale, touched = scale_vector(factors, [("mounts.LHM.k0", 0.5), ("mounts.LHM.k0[2]", 0.25)])
    assert scale[names.index("mounts.LHM.k0[0]")] == 0.5 and scale[names.index("mounts.LHM.k0[2]")] == 0.25
    assert sorted(touched) == ["mounts.LHM.k0[0]", "mounts.LHM.k0[1]", "mounts.LHM.k0[2]"]
    scale, _ = scale_vector(factors, [("point_masses.powertrain.mass", 0.0)])
    assert scale[names.index("point_masses.powertrain.mass")] == 0 and scale.sum() == len(names) - 1
    scale, touched = scale_vector(factors, [("mounts.*.position[2]", 2.0)])
    assert len(touched) == 4 and all(n.endswith("position[2]") for n in touched)
    with pytest.raises(DesignError, match=r"^mounts\.XYZ\.k0: names no scattered parameter"):
        scale_vector(factors, [("mounts.XYZ.k0", 0.5)])
    with pytest.raises(DesignError, match="from 0 to"):
        scale_vector(factors, [("mounts.LHM.k0", -1.0)])


# -- the command line ----------------------------------------------------------------------------
def run_cli(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse refuses a flag before any command runs
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture()
def study_file(tmp_path):
    doc = study_doc(
        [{"match": "mounts.*.k0", "relative_std": 0.05}, {"match": "mounts.*.position[2]", "std": 0.003}],
        [{"body": "powertrain", "cube_side": 0.3, "relative_mass_std": 0.03}],
    )
    path = tmp_path / "study.json"
    path.write_text(json.dumps(doc))
    return path


def test_sensitivity_command_writes_its_files_and_a_ranked_table(study_file, tmp_path, capsys):
    out = tmp_path / "sens"
    code, stdout, err = run_cli(
        ["sensitivity", study_file, "--samples", "32", "--resamples", "20", "--seed", "4", "--out", out], capsys
    )
    assert code == 0, err
    doc = json.loads((out / "sensitivity.json").read_text())
    assert doc["format"] == "mountopt.sensitivity/1"
    assert doc["design"]["source"] == "nominal"
    assert doc["samples"]["base"] == 32 and doc["samples"]["systems"] <= doc["samples"]["rows"]
    assert doc["method"]["seed"] == 4 and doc["elapsed_s"] > 0
    assert len(doc["metrics"]) == 6
    for entry in doc["metrics"]:
        assert {"metric", "parameters", "S1", "S1_conf", "ST", "ST_conf", "groups", "tolerances"} <= set(entry)
        assert len(entry["parameters"]) == len(entry["S1"]) == len(entry["ST_conf"])
    assert doc["metrics"][0]["used_as"] == ["tra_index.mean", "tra_index.std"]
    with open(out / "sensitivity.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["metric", "level", "name", "S1", "S1_conf", "ST", "ST_conf"]
    n_factors = len(doc["metrics"][0]["parameters"]) + len(doc["groups"]) + len(doc["tolerances"])
    assert len(rows) == 1 + 6 * n_factors
    # the printed table: one block per metric, ranked by ST, largest first
    head, *blocks, wrote = stdout.split("\n\n")
    assert head.startswith("Sensitivity of the nominal design") and wrote.startswith("wrote ")
    assert len(blocks) == 6
    for block, entry in zip(blocks, doc["metrics"]):
        assert block.startswith(entry["metric"])
        table = [line.split() for line in block.splitlines()[2:] if line.split()[0].isdigit()]
        st = [float(r[2]) for r in table]
        assert st == sorted(st, reverse=True) and len(st) == min(10, len(doc["groups"]))
        best = max(zip(entry["groups"]["ST"], entry["groups"]["names"]))[1]
        assert table[0][1] == best


def test_what_if_command_prints_before_and_after(study_file, tmp_path, capsys):
    out = tmp_path / "wif"
    argv = ["what-if", study_file, "--scale", "mounts.LHM.k0=0.5", "--scale", "point_masses.powertrain=0"]
    code, stdout, err = run_cli(argv + ["--samples", "48", "--out", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "what-if.json").read_text())
    assert doc["format"] == "mountopt.what-if/1"
    assert doc["scales"] == [
        {"match": "mounts.LHM.k0", "scale": 0.5},
        {"match": "point_masses.powertrain", "scale": 0.0},
    ]
    assert len(doc["scaled_parameters"]) == 3 + 4
    entry = doc["metrics"][0]
    assert set(entry["mean"]) == {"before", "after", "change"}
    assert set(entry["std"]["after"]) == {"value", "low", "high"}
    assert entry["std"]["change"]["value"] == pytest.approx(
        entry["std"]["after"]["value"] - entry["std"]["before"]["value"]
    )
    assert "before" in stdout and "after" in stdout and "STDV" in stdout and "tra_index [-]" in stdout
    # without --out nothing is written, the table is printed
    code, stdout, _ = run_cli(argv + ["--samples", "16"], capsys)
    assert code == 0 and "MEAN" in stdout


def test_design_values_pick_the_design(study_file, tmp_path, capsys):
    values = tmp_path / "x.json"
    values.write_text(json.dumps({"x": {"mounts.LHM.k0[2]": 200000.0}}))
    out = tmp_path / "s"
    argv = ["sensitivity", study_file, "--design-values", f"@{values}", "--samples", "8", "--resamples", "10"]
    code, _, err = run_cli(argv + ["--metric", "bounce_hz", "--out", out, "--quiet"], capsys)
    assert code == 0, err
    doc = json.loads((out / "sensitivity.json").read_text())
    assert doc["design"]["source"] == "values" and doc["design"]["x"]["mounts.LHM.k0[2]"] == 200000.0
    assert doc["design"]["x"]["mounts.RHM.k0[2]"] == 175000.0  # left out: nominal
    assert [m["metric"] for m in doc["metrics"]] == ["bounce_hz"]


def _trap(*_args, **_kwargs):
    raise AssertionError("the computation ran although a flag was bad")


@pytest.mark.parametrize(
    "argv, line",
    [
        (["what-if", "{study}", "--scale", "mounts.NOPE.k0=0.5"], "--scale: mounts.NOPE.k0: names no scattered"),
        (["what-if", "{study}", "--scale", "mounts.LHM.k0=abc"], "--scale: 'mounts.LHM.k0=abc': the scale 'abc' is"),
        (["what-if", "{study}", "--scale", "mounts.LHM.k0=-1"], "--scale: 'mounts.LHM.k0=-1': the scale must be"),
        (["what-if", "{study}", "--scale", "mounts.LHM.k0"], "--scale: 'mounts.LHM.k0' is not PATTERN=SCALE"),
        (["what-if", "{study}"], "the following arguments are required: --scale"),
        (["what-if", "{study}", "--scale", "mounts.LHM.k0=1", "--samples", "1"], "--samples: 1 must be at least 2"),
        (["sensitivity", "{study}", "--samples", "1000", "--out", "{tmp}"], "--samples: 1000 is not a power of 2"),
        (["sensitivity", "{study}", "--samples", "x", "--out", "{tmp}"], "--samples: 'x' is not an integer"),
        (["sensitivity", "{study}", "--metric", "nope", "--out", "{tmp}"], "--metric: no metric 'nope' in the study"),
        (["sensitivity", "{study}", "--design", "2", "--out", "{tmp}"], "--design: design 2 needs --run DIR"),
        (["sensitivity", "{study}", "--design", "best", "--out", "{tmp}"], "--design: 'best' is neither 'nominal'"),
        (["sensitivity", "{study}", "--design", "0", "--run", "{tmp}", "--out", "{tmp}"], "--run: no pareto.json in"),
        (
            ["sensitivity", "{study}", "--design-values", '{"mounts.LHM.k0[2]": 1e9}', "--out", "{tmp}"],
            "--design-values: mounts.LHM.k0[2]: 1e+09 is outside the study's bounds",
        ),
        (
            ["sensitivity", "{study}", "--design-values", '{"mounts.LHM.k9": 1}', "--out", "{tmp}"],
            "--design-values: mounts.LHM.k9: not a design variable of the study",
        ),
        (["sensitivity", "{tmp}/missing.json", "--out", "{tmp}"], "{tmp}/missing.json: could not read"),
        (["sensitivity", "{study}", "--out", "{study}"], "--out: {study} exists and is not a directory"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, line, study_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("solver.sensitivity.design_sensitivity", _trap)
    monkeypatch.setattr("solver.what_if.what_if", _trap)
    fill = lambda s: s.replace("{study}", str(study_file)).replace("{tmp}", str(tmp_path))  # noqa: E731
    code, _, err = run_cli([fill(a) for a in argv], capsys)
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"mountopt: {fill(line)}"), err
    assert code == 2


def test_the_cli_defaults_are_the_solvers():
    from app import cli_sensitivity as cli
    from solver import sensitivity, study, what_if

    assert cli.SENSITIVITY_SAMPLES == sensitivity.DEFAULT_BASE_SAMPLES
    assert cli.SENSITIVITY_RESAMPLES == sensitivity.DEFAULT_RESAMPLES
    assert cli.WHAT_IF_SAMPLES == what_if.DEFAULT_SAMPLES
    assert cli.WHAT_IF_RESAMPLES == what_if.DEFAULT_RESAMPLES
    assert cli.WHAT_IF_MAX_SAMPLES == study.MAX_SAMPLES
