"""The model-gap workflow on measurement files made outside this project:
tests/data/gap/external, written by an outside party with its own forward
model (from the written definitions only: docs/physics.md, docs/measurement-file.md), its own hidden effects, magnitudes, a second vehicle, other rpm
grids, channel subsets, per-rpm noise and magnitude-only forces. Its truth.json gives the
expected verdicts; nothing in the workflow was tuned on these files (docs/gap-validation.md,
"External set"). About 2 min on 2 cores.
"""

from __future__ import annotations

import os

import pytest

from solver.gap import matrix

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rows():
    return matrix._run_all(matrix.external_cases(), workers=min(2, os.cpu_count() or 1))


@pytest.fixture(scope="module")
def fig(rows):
    return matrix.figures(rows)


def _stem(row):
    return row["file"].rsplit("/", 1)[-1].removesuffix(".json")


def test_the_set_covers_nulls_library_and_out_of_library_effects(rows):
    assert sum(r["kind"] == "null" for r in rows) >= 10
    assert len({r["truth"] for r in rows if r["kind"] == "library"}) == 9
    assert sum(r["kind"] == "out_of_library" for r in rows) >= 5
    assert len({r["n_channels"] for r in rows}) >= 4 and len({r["n_rpm"] for r in rows}) >= 3


def test_no_false_positive_on_null_files(fig):
    assert fig["null_false_positives"] == 0, fig


def test_out_of_library_files_never_misnamed(rows, fig):
    assert fig["ool_misnamed"] == 0, [
        (_stem(r), r["verdict"], r["named_label"]) for r in rows if r["kind"] == "out_of_library"
    ]


def test_no_library_effect_is_misnamed_or_missed(rows):
    # Every library case is either named correctly or `unexplained`: never a wrong name, never `none`.
    wrong = [
        (_stem(r), r["verdict"], r["named_label"])
        for r in rows
        if r["kind"] == "library" and not matrix.correct(r) and r["verdict"] != "unexplained"
    ]
    assert not wrong


def test_named_main_parameters_within_10_percent(rows, fig):
    off = [
        (_stem(r), r["main_true"], r["main_fitted"])
        for r in rows
        if r.get("main_error") is not None and matrix.correct(r) and r["main_error"] > 0.10
    ]
    assert fig["main_checked"] >= 10 and not off


def test_reduced_chi2_after_the_fix_in_the_noise_band(fig):
    assert fig["after_chi2_in_band"] == fig["after_checked"], fig


def test_named_effects_correct_at_least_90_percent(fig):
    assert fig["library_correct_share"] >= 0.90, fig
