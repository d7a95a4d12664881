"""Robust solver: reproducibility, resume, common random numbers, sampling, fronts.

References: the MORDO method of Courteille et al. (docs/physics.md, "Robust
evaluation (studies)"); Kolmogorov-Smirnov marginals of Latin hypercube samples (McKay, Beckman and
Conover 1979: each LHS marginal is exactly stratified, hence uniform).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from solver.robust import RobustEvaluator
from solver.runner import final_front, run_study
from solver.study import StudyFileError, load_study
from solver.uncertainty import Scatter, generation_rng

from .study_helpers import EXAMPLES, small_study


def _front(result):
    return np.array([list(p.x.values()) for p in result.pareto]), np.array(
        [list(p.objectives.values()) for p in result.pareto]
    )


@pytest.fixture(scope="module")
def study():
    return load_study(small_study())


@pytest.fixture(scope="module")
def baseline(study):
    records, checkpoints = [], []
    result = run_study(study, on_generation=lambda r, blob: (records.append(r), checkpoints.append(blob)))
    return result, records, checkpoints


def test_same_seed_gives_same_front(study, baseline):
    again = run_study(study)
    x0, f0 = _front(baseline[0])
    x1, f1 = _front(again)
    assert x0.shape[0] > 0
    np.testing.assert_array_equal(x0, x1)
    np.testing.assert_array_equal(f0, f1)


def test_other_seed_gives_other_front():
    other = run_study(load_study(small_study(seed=7)))
    first = run_study(load_study(small_study()))
    assert not np.array_equal(_front(other)[0][:1], _front(first)[0][:1])


@pytest.mark.parametrize("resume_after", [1, 2, 3])
def test_resume_from_any_checkpoint_gives_identical_front(study, baseline, resume_after):
    result, _, checkpoints = baseline
    resumed = run_study(study, checkpoint=checkpoints[resume_after - 1])
    np.testing.assert_array_equal(_front(result)[0], _front(resumed)[0])
    np.testing.assert_array_equal(_front(result)[1], _front(resumed)[1])
    assert [h.generation for h in resumed.history] == list(range(resume_after + 1, study.generations + 1))


def test_stop_between_generations_returns_none(study):
    seen = []
    out = run_study(study, on_generation=lambda r, b: seen.append(r.generation), should_stop=lambda: len(seen) >= 2)
    assert out is None and seen == [1, 2]


def test_common_random_numbers_give_identical_statistics(study):
    evaluator = RobustEvaluator(study)
    rng = np.random.default_rng(3)
    others = study.lower + rng.random((5, len(study.lower))) * (study.upper - study.lower)
    design = study.nominal_x
    samples = evaluator.scatter.draw(generation_rng(1, 4), study.samples, design[None])
    alone = evaluator.evaluate(design[None, :], samples)
    mixed = evaluator.evaluate(np.vstack([others[:2], design, others[2:], design]), samples)
    np.testing.assert_array_equal(mixed.F[2], mixed.F[6])  # two copies in one generation
    np.testing.assert_array_equal(alone.F[0], mixed.F[2])  # independent of the other designs
    assert np.all(alone.stats[0, :, 1] > 0)  # the scatter is really applied


def test_a_statistic_its_valid_samples_cannot_give_is_the_penalty(study, monkeypatch):
    # ddof = 1: no valid sample gives no MEAN and no STDV (0/(0 - 1) was -0, the best STDV
    # there is); one valid sample gives a MEAN but no STDV (docs/physics.md, Robust evaluation).
    from solver.robust import FAILED_OBJECTIVE

    evaluator = RobustEvaluator(study)
    samples = evaluator.scatter.draw(generation_rng(1, 4), study.samples, study.nominal_x[None])
    real = evaluator.sample_metrics
    is_std = np.array([k == 1 for _, k in evaluator.objective_index])

    def evaluate_with_valid_samples(n_valid):
        def failing(designs, sample_set):
            metrics = real(designs, sample_set)  # (P, S, metrics)
            metrics[:, n_valid:] = np.nan
            return metrics

        monkeypatch.setattr(evaluator, "sample_metrics", failing)
        return evaluator.evaluate(study.nominal_x[None], samples)

    none, one, two = (evaluate_with_valid_samples(n) for n in (0, 1, 2))
    assert np.all(none.F[0] == FAILED_OBJECTIVE) and none.G[0, -1] == 1.0
    assert np.all(one.F[0, is_std] == FAILED_OBJECTIVE) and np.all(np.abs(one.F[0, ~is_std]) < 1e3)
    assert one.G[0, -1] == pytest.approx(1 - 1 / study.samples)
    assert np.all(np.abs(two.F[0]) < 1e3) and np.all(two.F[0, is_std] > 0)


def test_sample_sets_change_between_generations_and_repeat_from_the_seed(study):
    scatter = Scatter(study)
    x = study.nominal_x[None]
    a = scatter.draw(generation_rng(1, 1), 8, x)
    b = scatter.draw(generation_rng(1, 2), 8, x)
    again = scatter.draw(generation_rng(1, 1), 8, x)
    assert not np.array_equal(a.z, b.z)
    np.testing.assert_array_equal(a.z, again.z)


@pytest.mark.parametrize("method", ["lhs", "sobol", "mc"])
def test_sampling_marginals_pass_kolmogorov_smirnov(method):
    data = small_study(samples=256)
    data["uncertainty"]["sampling"] = method
    st = load_study(data)
    s = Scatter(st).draw(generation_rng(5, 1), 256, st.nominal_x[None])
    for column in s.z.T:
        assert stats.kstest(column, "norm").pvalue > 0.001
    side = st.spec.uncertainty.point_masses[0].cube_side
    for column in s.mass_pos[:, 0, :].T:
        assert stats.kstest(column, "uniform", args=(-side / 2, side)).pvalue > 0.001
    if method == "lhs":  # exact stratification: one point per 1/n slice of every marginal
        u = stats.norm.cdf(s.z)
        for column in u.T:
            assert np.array_equal(np.sort(np.floor(column * 256)), np.arange(256))


def test_scatter_maps_relative_and_absolute_std(study):
    scatter = Scatter(study)
    s = scatter.draw(generation_rng(2, 1), 8, study.nominal_x[None])
    values = scatter.parameters(study.nominal_x[None], s)
    layout = study.layout
    k0, x0 = layout.index("mounts.LHM.k0[2]"), layout.index("mounts.LHM.position[2]")
    zk = s.z[:, list(study.uncertain_columns).index(k0)]
    zx = s.z[:, list(study.uncertain_columns).index(x0)]
    np.testing.assert_allclose(values[:, k0], layout.nominal[k0] * (1 + 0.05 * zk))  # Table 1: 5 % on k0
    np.testing.assert_allclose(values[:, x0], layout.nominal[x0] + 0.005 * zx)  # Table 1: 5 mm on z


def test_redraws_counted_when_point_masses_break_positive_definiteness():
    data = small_study(samples=64)
    # A point mass of std 0.9 m at up to 2 m from the CG: often negative enough that
    # M + δm TᵀT loses positive definiteness (δm|r|² > principal inertia).
    data["uncertainty"]["point_masses"] = [{"body": "powertrain", "cube_side": 4.0, "relative_mass_std": 0.9}]
    st = load_study(data)
    scatter = Scatter(st)
    s = scatter.draw(generation_rng(1, 1), 64, st.nominal_x[None])
    assert s.redraws > 0
    assert scatter.mass_ok(s, st.nominal_x[None]).all()


def test_final_front_never_contains_infeasible_designs_when_feasible_exist():
    F = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 2.0], [2.0, 0.5]])
    G = np.array([[0.1], [-1.0], [-1.0], [-1.0]])  # the dominating design is infeasible
    X = np.arange(8.0).reshape(4, 2)
    idx, any_feasible = final_front(X, F, G)
    assert any_feasible and sorted(idx.tolist()) == [1, 2, 3]


def test_run_reports_only_feasible_pareto_designs(baseline):
    result = baseline[0]
    assert all(p.feasible for p in result.pareto)
    f = np.array([list(p.objectives.values()) for p in result.pareto])
    for i in range(len(f)):  # mutually non-dominated
        dominated = np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1)
        assert not dominated.any()


def test_small_study_raises_hypervolume(baseline):
    _, records, _ = baseline
    assert [r.generation for r in records] == [1, 2, 3, 4]
    assert records[-1].hypervolume > records[0].hypervolume
    assert all(b.hypervolume >= a.hypervolume - 1e-12 for a, b in zip(records, records[1:]))


def test_reevaluation_reports_both_estimates(baseline):
    p = baseline[0].pareto[0]
    assert set(p.objectives) <= set(p.reevaluated)
    assert p.objectives != {k: p.reevaluated[k] for k in p.objectives}


@pytest.mark.parametrize("algorithm", ["nsga3", "agemoea", "smsemoa"])
def test_other_algorithms_run_by_name(algorithm):
    data = small_study(population=12, generations=2, samples=4, name=algorithm)
    result = run_study(load_study(data))
    assert result.pareto and len(result.history) == 2


# -- validation --------------------------------------------------------------------------


def _errors(data) -> list[str]:
    with pytest.raises(StudyFileError) as exc:
        load_study(data)
    return exc.value.errors


def test_unknown_path_lists_valid_paths_near_it():
    data = small_study()
    data["design_variables"][0]["path"] = "mounts.LHM.positon[0]"
    (line,) = _errors(data)
    assert line.startswith("design_variables[0].path: unknown path") and "mounts.LHM.position[0]" in line


def test_inverted_bounds_nominal_outside_and_empty_glob_are_all_reported():
    data = small_study()
    data["design_variables"][1].update(lower=0.5, upper=0.42)
    data["design_variables"][3].update(lower=200000.0, upper=300000.0)  # nominal k0 = 150000
    data["uncertainty"]["parameters"].append({"match": "mounts.*.stiffness", "std": 1.0})
    errors = _errors(data)
    assert any(e.startswith("design_variables[1]: ") and "lower" in e for e in errors)
    assert any(e.startswith("design_variables[3]: ") and "outside" in e for e in errors)
    assert any(e.startswith("uncertainty.parameters[5].match: ") and "matches no parameter" in e for e in errors)


def test_hostile_sizes_are_refused_with_the_limit_named():
    data = small_study(population=100_000)
    data["uncertainty"]["samples"] = 1000
    (line,) = _errors(data)
    assert line.startswith("algorithm.population:") and "exceeds the limit" in line
    data = small_study(population=20_000)
    data["uncertainty"]["samples"] = 100
    data["settings"]["sweep_rpm"] = [600, 1200, 2000]
    (line,) = _errors(data)
    assert line.startswith("settings.sweep_rpm:") and "GiB" in line


def test_the_systems_limit_names_the_sample_count_that_breaks_it():
    # the Pareto re-estimate runs population × reevaluation_samples systems at once
    data = small_study(population=1000, samples=2)
    data["settings"]["reevaluation_samples"] = 100_000
    assert _errors(data) == [
        "settings.reevaluation_samples: population × reevaluation_samples = 1,000 × 100,000 = "
        "100,000,000 systems per generation exceeds the limit of 5,000,000"
    ]
    data = small_study(population=1000, samples=10_000)
    assert _errors(data) == [
        "algorithm.population: population × samples = 1,000 × 10,000 = 10,000,000 systems per "
        "generation exceeds the limit of 5,000,000"
    ]


def test_study_errors_name_fields():
    data = small_study()
    data["objectives"][2]["point"] = "NOPE"
    data["algorithm"]["name"] = "simplex"
    data["uncertainty"]["sampling"] = "grid"
    data["bogus"] = 1
    errors = _errors(data)
    for prefix in ("algorithm.name:", "uncertainty.sampling:", "bogus: unknown field"):
        assert any(e.startswith(prefix) for e in errors), (prefix, errors)


def test_bounds_and_scatter_outside_the_physical_domain_are_refused():
    """Each of these passed validation and then failed the whole study at generation 0
    (a negative mass or a non-positive-definite inertia leaves no mass matrix to draw
    samples for; 1e200 m positions overflow the eigen-solver), so they are refused at
    submission with the field (docs/operations.md, "When a study fails")."""

    def refused(edit) -> list[str]:
        data = small_study()
        edit(data)
        return _errors(data)

    n = len(small_study()["design_variables"])
    assert refused(
        lambda d: d["design_variables"].append({"path": "powertrain.mass", "lower": -100, "upper": 300})
    ) == [f"design_variables[{n}].lower: powertrain.mass must stay > 0 over the bounds (got -100)"]
    # the example's powertrain inertia has I_xx = 6.1, I_yy = 3.05 kg·m²: an off-diagonal entry
    # of ±5 makes the leading 2×2 minor 6.1·3.05 − 25 < 0 at a corner of the box ...
    (line,) = refused(
        lambda d: d["design_variables"].append({"path": "powertrain.inertia[0][1]", "lower": -5, "upper": 5})
    )
    assert line.startswith(f"design_variables[{n}]: powertrain.inertia is not positive definite at a corner")
    # ... while ±4 keeps it positive (18.6 − 16 > 0, and the 3×3 determinant stays positive)
    load_study(_with(small_study(), {"path": "powertrain.inertia[0][1]", "lower": -4, "upper": 4}))
    (line,) = refused(lambda d: d["design_variables"][0].update(lower=-1e200, upper=1e200))
    assert line == "design_variables[0]: mounts.LHM.position[0] must stay within ±1000 m (got [-1e+200, 1e+200])"
    lines = refused(lambda d: d["uncertainty"]["parameters"].append({"match": "powertrain.mass", "relative_std": 0.5}))
    assert lines == [
        f"uncertainty.parameters[{len(small_study()['uncertainty']['parameters'])}].relative_std: a scatter "
        "of 86 on powertrain.mass is more than a third of its value 172 (the samples would have negative masses)"
    ]


def test_bounds_that_make_a_design_no_valid_system_are_refused():
    """A mount or engine parameter searched beyond its file rule (k0 > 0, loss angle < 90°,
    idle_rpm > 0: docs/system-file.md) ran, and such designs came out as feasible Pareto
    designs whose system file export then failed; each bound is read as a system file."""
    data = small_study()
    n = len(data["design_variables"])
    k0 = next(i for i, v in enumerate(data["design_variables"]) if v["path"] == "mounts.LHM.k0[0]")
    data["design_variables"][k0].update(lower=-1e5)
    data["design_variables"] += [
        {"path": "mounts.LHM.loss_angle_deg", "lower": 2, "upper": 120},
        {"path": "engine.idle_rpm", "lower": -800, "upper": 900},
    ]
    assert _errors(data) == [
        f"design_variables[{k0}].lower: a design with mounts.LHM.k0[0] = -100000 would not be a valid system "
        "(mounts[0].k0[0]: must be > 0 (got -100000.0))",
        f"design_variables[{n}].upper: a design with mounts.LHM.loss_angle_deg = 120 would not be a valid system "
        "(mounts[0].loss_angle_deg: must be < 90 (got 120.0))",
        f"design_variables[{n + 1}].lower: a design with engine.idle_rpm = -800 would not be a valid system "
        "(engine.idle_rpm: must be > 0 (got -800.0))",
    ]
    # the same parameters inside their rules, and a k0 range that makes the law soften
    # (fmax 2400 N < k0·lmax = 3e5 · 0.01 = 3000 N at the upper bound): a study may search it
    data = small_study()
    data["design_variables"][k0].update(lower=1e5, upper=3e5)
    data["design_variables"].append({"path": "mounts.LHM.loss_angle_deg", "lower": 2, "upper": 12})
    load_study(data)


def test_study_numbers_are_read_as_strictly_as_a_system_files():
    # "20" and true were coerced to 20 and 1; 20.0 is the integer 20 in JSON's one number type
    data = small_study()
    data["uncertainty"]["samples"] = "20"
    data["algorithm"]["population"] = True
    data["design_variables"][0]["lower"] = "0.05"
    assert sorted(_errors(data)) == [
        "algorithm.population: must be an integer (got True)",
        "design_variables[0].lower: must be a number (got '0.05')",
        "uncertainty.samples: must be an integer (got '20')",
    ]
    data = small_study()
    data["uncertainty"]["samples"] = 8.0
    assert load_study(data).samples == 8


def test_a_stored_study_loads_under_the_rules_it_was_accepted_by():
    # a spec accepted under older, looser submission rules (bounds past a file rule, a
    # constraint nobody meets) must still load from the store: its page, its designs, a resume
    data = small_study()
    data["design_variables"].append({"path": "mounts.LHM.loss_angle_deg", "lower": 2, "upper": 120})
    data["constraints"].append({"metric": "max_rotation_deg", "stat": "mean", "max": -1.0})
    errors = _errors(data)
    assert [e.split(":")[0] for e in errors] == [
        f"design_variables[{len(data['design_variables']) - 1}].upper",
        f"constraints[{len(data['constraints']) - 1}].max",
    ]
    study = load_study(data, stored=True)
    assert (
        study.variable_paths[-1] == "mounts.LHM.loss_angle_deg"
        and study.constraint_names[-1] == "max_rotation_deg.mean<=-1"
    )


def test_bound_errors_name_the_variable_by_its_own_number():
    # an unknown path earlier in the list must not shift every later number by one
    data = small_study()
    data["design_variables"][0]["path"] = "mounts.LHM.positon[0]"
    data["design_variables"].append({"path": "mounts.LHM.loss_angle_deg", "lower": 2, "upper": 120})
    last = len(data["design_variables"]) - 1
    assert [e.split(":")[0] for e in _errors(data)] == ["design_variables[0].path", f"design_variables[{last}].upper"]


def test_a_constraint_no_design_can_meet_is_refused():
    # max_mount_deflection is a largest |deflection| and a STDV is never negative: a
    # negative max made every design infeasible; point_accel_db (dB) may well be negative
    data = small_study()
    k = len(data["constraints"])
    data["constraints"] += [
        {"metric": "max_mount_deflection", "stat": "mean", "max": -0.001},
        {"metric": "point_accel_db", "point": "LHSF", "direction": "z", "stat": "std", "max": -1.0},
        {"metric": "point_accel_db", "point": "LHSF", "direction": "z", "stat": "mean", "max": -5.0},
    ]
    assert _errors(data) == [
        f"constraints[{k}].max: max_mount_deflection MEAN is never negative, so a max of -0.001 leaves no design feasible",
        f"constraints[{k + 1}].max: point_accel_db[LHSF.z] STDV is never negative, so a max of -1 leaves no design feasible",
    ]


def test_a_missing_system_file_lists_the_shipped_systems_only():
    # the examples folder also holds studies, measurements and rides, which are no systems
    systems = sorted(
        p.name for p in EXAMPLES.glob("*.json") if json.loads(p.read_text())["format"] == "mountopt.system/1"
    )
    assert "fwd-diesel-i4.json" in systems and "robust-study.json" not in systems
    assert _errors({**small_study(), "system": "nope.json"}) == [
        f"system: no system file 'nope.json' (shipped systems: {', '.join(systems)})"
    ]


def _with(data: dict, variable: dict) -> dict:
    data["design_variables"].append(variable)
    return data


def test_selected_metrics_equal_the_full_evaluations_columns(study):
    """design_metrics of a subset of the metrics, with and without a response metric, equals
    those columns of the full evaluation bit for bit (the subset without one skips the sweep)."""
    evaluator = RobustEvaluator(study)
    rng = np.random.default_rng(5)
    lower = np.array([v.lower for v in study.spec.design_variables])
    upper = np.array([v.upper for v in study.spec.design_variables])
    designs = lower + rng.random((6, len(lower))) * (upper - lower)
    samples = evaluator.scatter.draw(generation_rng(3, 1, 0), 4, designs)
    full = evaluator.design_metrics(designs, samples)
    names = [m.metric for m in evaluator.metrics]
    statics_only = [names.index(n) for n in ("max_rotation_deg", "bounce_hz")]
    with_response = [names.index("chassis_ke_rms"), names.index("max_mount_deflection")]
    for columns in (statics_only, with_response):
        np.testing.assert_array_equal(evaluator.sample_metrics(designs, samples, columns), full[:, :, columns])


def test_a_run_that_keeps_no_checkpoint_pickles_none(study, baseline, monkeypatch):
    """Pickling the algorithm costs tens of ms a generation: a run without on_generation
    (the library call, the benchmarks) skips it, and its front is the same."""
    import solver.recorder

    def no_pickling(obj):
        raise AssertionError("a checkpoint was pickled that no one takes")

    monkeypatch.setattr(solver.recorder.cloudpickle, "dumps", no_pickling)
    result = run_study(study)
    for ours, theirs in zip(_front(result), _front(baseline[0])):
        np.testing.assert_array_equal(ours, theirs)
