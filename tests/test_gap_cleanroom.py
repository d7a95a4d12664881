"""The clean-room set (tests/data/gap/cleanroom): its generator, its prior, and the scorer
of ``python -m solver.gap.cleanroom`` on a few development cases.

The workflow was tuned on the development half only; its test half is run once and reported
in docs/gap-validation.md, not here. These tests check that the set is what the report says
(two vehicles, three classes, 1–5 % noise, unknown phases and coordinate points, one fixed
split) and that the scorer counts right, so that a later run of the test half means what
the page says.
"""

from __future__ import annotations

import json
from collections import Counter

import pytest

from solver.gap import cleanroom

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    out = tmp_path_factory.mktemp("cleanroom")
    return out, cleanroom.generate(out)


def test_the_prior_is_broad_and_the_split_fixed(manifest):
    _, cases = manifest
    assert len(cases) >= 240
    assert {c["vehicle"] for c in cases} == {"fwd-diesel-i4", "rwd-petrol-i4"}
    classes = Counter(c["class"] for c in cases)
    assert classes["null"] >= 20 and classes["out_of_library"] >= 20 and classes["library"] >= 180
    assert all(0.01 <= c["noise_rel"] <= 0.05 for c in cases)
    assert sum(c["phase_reference"] == "unknown" for c in cases) >= 50
    assert sum(c["coordinate_points"] for c in cases) >= 50
    targets = Counter((c["expected"][0]["target"] == "compound") for c in cases if c["class"] == "library")
    assert targets[True] >= 20
    split = Counter(c["split"] for c in cases)
    assert abs(split["dev"] - split["test"]) <= 12
    for fam in {c["family"] for c in cases}:
        mine = Counter(c["split"] for c in cases if c["family"] == fam)
        assert mine["dev"] >= 3 and mine["test"] >= 3, fam


def test_the_scorer_matches_type_and_target():
    named = {"type": "frequency_stiffening", "mount": None, "mounts": ["LHM", "RHM"], "target": "LHM+RHM"}
    assert cleanroom.matches(
        named, {"type": "frequency_stiffening", "target": "compound", "mounts": ["RHM", "LHM"]}
    ) == (True, True)
    assert cleanroom.matches(named, {"type": "frequency_stiffening", "target": "LHM", "mounts": ["LHM"]}) == (
        True,
        False,
    )
    assert cleanroom.matches(named, {"type": "damping", "target": "compound", "mounts": ["LHM", "RHM"]}) == (
        False,
        False,
    )
    one = {"type": "bracket_compliance", "mount": "LHM", "mounts": None, "target": "LHM"}
    assert cleanroom.matches(one, {"type": "bracket_compliance", "target": "LHM", "mounts": ["LHM"]}) == (True, True)
    body = {"type": "powertrain_inertia", "mount": None, "mounts": None, "target": None}
    assert cleanroom.matches(body, {"type": "powertrain_inertia", "target": None, "mounts": []}) == (True, True)


def test_a_few_development_cases_end_to_end(manifest):
    # a null and the first development case of three library families (the workflow was
    # tuned on this half, so this is a check of the pipeline, not of generalisation)
    data, cases = manifest
    dev = [c for c in cases if c["split"] == "dev"]
    pick = [next(c for c in dev if c["class"] == "null")]
    for fam in ("hydraulic_mount", "bracket_compliance", "mount_stiffness_scale"):
        pick.append(next(c for c in dev if c["family"] == fam and c["signal_chi2"] > 50 * c["n_data"]))
    rows = [cleanroom.run_case(c, str(data)) for c in pick]
    assert rows[0]["verdict"] == "none"
    for r in rows[1:]:
        assert r["named_right"], (r["id"], r["verdict"], [n["label"] for n in r["named"]], r["expected"])
        assert r["main_ok"], (r["id"], r["main"], r["main_fitted"], r["main_std"])
    fig = cleanroom.figures(rows)
    assert fig["named_right"] == 3 and fig["null_false_positives"] == 0
    assert json.loads(cleanroom._json(fig))["cases"] == 4


def test_the_scorer_counts_a_weak_verdict_as_named_but_not_as_an_effect():
    # docs/gap-validation.md, "Scoring": `weak` names the likeliest library effect without
    # claiming it, so a right one counts for a library truth (apart), and for an
    # out-of-library truth it is not a plain `effect`; for a null it is a false positive
    bracket = {"type": "bracket_compliance", "mount": "UTR", "mounts": None, "target": "UTR"}
    expected = [{"type": "bracket_compliance", "target": "UTR", "mounts": ["UTR"]}]

    def row(cls, verdict, named, exp):
        return {"class": cls, "family": "f", "verdict": verdict, "named": named, "expected": exp, "main": None}

    right = cleanroom.classify(row("library", "weak", [bracket], expected))
    assert right["outcome"] == "weak right" and right["named_right"]
    wrong = cleanroom.classify(row("library", "weak", [dict(bracket, type="damping")], expected))
    assert wrong["outcome"] == "weak wrong" and not wrong["named_right"]
    rows = [
        right,
        wrong,
        cleanroom.classify(row("out_of_library", "weak", [bracket], [])),
        cleanroom.classify(row("null", "weak", [bracket], [])),
    ]
    for r in rows:
        r.update(elapsed_s=1.0, after_reduced_chi2=1.0, after_band=[0.9, 1.1], signal_chi2=500.0)
    fig = cleanroom.figures(rows)
    assert fig["weak_right"] == 1 and fig["named_right"] == 1
    assert fig["ool_plain_effect"] == 0 and fig["ool_weak"] == 1
    assert fig["null_false_positives"] == 1
