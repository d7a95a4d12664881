"""``mountopt study run --resume`` refuses a checkpoint it cannot continue: one of another
study, or one that does not unpickle, with exit 2 and one line (not exit 70).

Resuming a killed run with its own study is test_cli.py's kill -9 test."""

from __future__ import annotations

import json
import shutil

import pytest

from .service_helpers import mountopt
from .study_helpers import small_study

BUDGET = dict(population=16, samples=6)


def _study(tmp_path, name: str, **kwargs):
    path = tmp_path / name
    path.write_text(json.dumps(small_study(**{**BUDGET, **kwargs})))
    return path


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 2-generation run, copied by each test that resumes it."""
    tmp = tmp_path_factory.mktemp("finished")
    out = mountopt("study", "run", _study(tmp, "study.json", generations=2), "--out", tmp / "run", "--quiet")
    assert out.returncode == 0, out.stderr
    return tmp / "run"


@pytest.fixture
def run(finished, tmp_path):
    return shutil.copytree(finished, tmp_path / "run")


def test_a_run_records_its_study_with_the_system_inline(run):
    recorded = json.loads((run / "study-resolved.json").read_text())
    assert recorded["algorithm"]["generations"] == 2 and isinstance(recorded["system"], dict)


def test_resume_with_another_study_exits_2_naming_the_fields(run, tmp_path):
    data = small_study(**BUDGET, generations=1)
    data["uncertainty"]["samples"] = 4
    data["objectives"] = data["objectives"][:2]
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    before = (run / "pareto.csv").read_text()
    out = mountopt("study", "run", other, "--out", run, "--resume", "--quiet")
    assert out.returncode == 2, out.stderr
    assert out.stderr == (
        f"mountopt: --resume: the checkpoint in {run} is of a different study (uncertainty.samples "
        f"6 ≠ 4, objectives 3 ≠ 2 entries, algorithm.generations 2 ≠ 1): run it with its own study "
        f"file ({run / 'study-resolved.json'}; a field a file leaves out takes today's default, so write "
        "the recorded value) or choose another --out\n"
    )
    assert (run / "pareto.csv").read_text() == before  # nothing written


def test_a_run_recorded_before_the_default_search_resumes_as_it_ran(run, tmp_path):
    # a study recorded without algorithm.surrogate_generations ran plain NSGA-II: resuming it
    # with a file that names no search (today: the surrogate search) names the field to write
    path = run / "study-resolved.json"
    recorded = json.loads(path.read_text())
    for key in ("surrogate_generations", "surrogate_population", "surrogate_ridge"):
        recorded["algorithm"].pop(key, None)
    path.write_text(json.dumps(recorded))
    data = small_study(**BUDGET, generations=2)
    data.get("algorithm", {}).pop("surrogate_generations", None)
    study = tmp_path / "study.json"
    study.write_text(json.dumps(data))
    out = mountopt("study", "run", study, "--out", run, "--resume", "--quiet")
    assert out.returncode == 2, out.stderr
    assert "algorithm.surrogate_generations 0 ≠ 40" in out.stderr, out.stderr


def test_a_surrogate_run_recorded_before_the_ridge_resumes_with_1e_4(tmp_path):
    """A run recorded without algorithm.surrogate_ridge fitted its surfaces with 1e-4: a file
    that leaves the ridge out (today: 0.03) is another study, one that writes 1e-4 resumes to
    the front of an uninterrupted run."""
    search = dict(surrogate_generations=2, surrogate_ridge=1e-4)
    run = tmp_path / "run"
    out = mountopt("study", "run", _study(tmp_path, "old.json", generations=2, **search), "--out", run, "--quiet")
    assert out.returncode == 0, out.stderr
    path = run / "study-resolved.json"
    recorded = json.loads(path.read_text())
    del recorded["algorithm"]["surrogate_ridge"]
    path.write_text(json.dumps(recorded))
    unnamed = _study(tmp_path, "unnamed.json", generations=3, surrogate_generations=2)
    out = mountopt("study", "run", unnamed, "--out", run, "--resume", "--quiet")
    assert out.returncode == 2, out.stderr
    assert "algorithm.surrogate_ridge 0.0001 ≠ 0.03" in out.stderr, out.stderr
    longer = _study(tmp_path, "longer.json", generations=3, **search)
    resumed = mountopt("study", "run", longer, "--out", run, "--resume", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    reference = mountopt("study", "run", longer, "--out", tmp_path / "ref", "--quiet")
    assert reference.returncode == 0, reference.stderr
    a, b = (json.loads((d / "pareto.json").read_text()) for d in (tmp_path / "ref", run))
    assert a["pareto"] == b["pareto"]


def test_a_changed_system_is_another_study(run, tmp_path):
    data = small_study(**BUDGET, generations=2)
    data["system"]["powertrain"]["mass"] *= 1.01
    other = tmp_path / "heavier.json"
    other.write_text(json.dumps(data))
    out = mountopt("study", "run", other, "--out", run, "--resume", "--quiet")
    assert out.returncode == 2 and "different study (system.powertrain differs)" in out.stderr, out.stderr


def test_resume_for_more_generations_equals_an_uninterrupted_run(run, tmp_path):
    """Raising algorithm.generations is the one allowed difference: a finished run goes on."""
    longer = _study(tmp_path, "longer.json", generations=3)
    reference = mountopt("study", "run", longer, "--out", tmp_path / "ref", "--quiet")
    assert reference.returncode == 0, reference.stderr
    resumed = mountopt("study", "run", longer, "--out", run, "--resume", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    a, b = (json.loads((d / "pareto.json").read_text()) for d in (tmp_path / "ref", run))
    assert a["pareto"] == b["pareto"]
    history = json.loads((run / "history.json").read_text())
    reference_history = json.loads((tmp_path / "ref" / "history.json").read_text())
    assert [h["generation"] for h in history] == [1, 2, 3]
    assert [h["F"] for h in history] == [h["F"] for h in reference_history]
    assert "3 generations" in (run / "summary.txt").read_text()
    # the record follows: going back to 2 generations is now a difference
    shorter = mountopt("study", "run", _study(tmp_path, "shorter.json", generations=2), "--out", run, "--resume")
    assert shorter.returncode == 2 and "(algorithm.generations 3 ≠ 2)" in shorter.stderr, shorter.stderr


def test_a_run_directory_without_a_study_record_resumes_unchecked(run, tmp_path):
    """Run directories from before the record existed resume as they did."""
    (run / "study-resolved.json").unlink()
    out = mountopt("study", "run", _study(tmp_path, "study.json", generations=2), "--out", run, "--resume", "--quiet")
    assert out.returncode == 0, out.stderr
    assert not (run / "study-resolved.json").exists()


@pytest.mark.parametrize(
    "damage, reason",
    [
        (lambda blob: b"garbage\n", "ValueError: invalid literal for int() with base 10: 'arbage\\n'"),
        (lambda blob: blob[: len(blob) // 2], "UnpicklingError: pickle data was truncated"),
        (lambda blob: b"", "empty file"),
        (lambda blob: b"\x80\x04K\x07.", "a pickled int, not a study's checkpoint"),  # pickle.dumps(7)
    ],
    ids=["garbage", "truncated", "empty", "not-a-checkpoint"],
)
def test_an_unreadable_checkpoint_exits_2(run, tmp_path, damage, reason):
    checkpoint = run / "checkpoint.pkl"
    checkpoint.write_bytes(damage(checkpoint.read_bytes()))
    out = mountopt("study", "run", _study(tmp_path, "study.json", generations=2), "--out", run, "--resume", "--quiet")
    assert out.returncode == 2, out.stderr
    assert out.stderr == (
        f"mountopt: --resume: {checkpoint} is unreadable ({reason}): run without --resume into a new --out\n"
    )
