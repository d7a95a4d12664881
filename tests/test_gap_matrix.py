"""The acceptance matrix of the model-gap workflow over synthetic data.

The workflow is never told the hidden effect. The cases and the figures are those of
``python -m solver.gap.matrix`` (docs/gap-validation.md): every library effect at two magnitudes
and two noise levels, 60 null seeds, two out-of-library effects at two magnitudes and two
noise levels, and a confusable pair. About 6.5 minutes on 2 cores.
"""

from __future__ import annotations

import os

import pytest

from solver.gap import matrix

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rows():
    return matrix._run_all(matrix.cases(), workers=min(2, os.cpu_count() or 1))


@pytest.fixture(scope="module")
def fig(rows):
    return matrix.figures(rows)


def test_matrix_covers_what_the_issue_asks(rows):
    lib = [r for r in rows if r["kind"] == "library"]
    assert {r["truth"] for r in lib} == set(matrix.LIBRARY)
    for name in matrix.LIBRARY:
        mine = [r for r in lib if r["truth"] == name]
        assert {(r["magnitude"], r["noise"]) for r in mine} == {
            (m, n) for m in ("small", "large") for n in matrix.NOISES
        }
    assert sum(r["kind"] == "null" for r in rows) >= 50
    assert len({r["truth"] for r in rows if r["kind"] == "out_of_library"}) >= 2
    assert any(r["kind"] == "confusable" for r in rows)


def test_named_effects_correct_at_least_90_percent(fig):
    assert fig["library_correct_share"] >= 0.90, fig


def test_null_false_positives_at_most_2_percent(fig):
    assert fig["null_fp_share"] <= 0.02, fig


def test_out_of_library_never_given_a_plain_effect(rows):
    # a partial verdict (structure left) or ambiguous rivals are allowed; a plain effect is not.
    # The small constant force at 3 % noise fits within the noise through the per-axis inertia
    # correction; the force fitted in its place (solver/gap/force.py) turns that name away.
    named = [
        (r["truth"], r["magnitude"], r["noise"], r["named_label"])
        for r in rows
        if r["kind"] == "out_of_library" and r["verdict"] == "effect"
    ]
    assert not named, named


def test_confusable_pair_correct_or_ambiguous(fig):
    assert fig["confusable_ok"] == fig["confusable_cases"], fig


def test_absorbers_are_never_a_plain_effect_and_body_modes_deform_the_chassis(rows):
    # The absorbers come out unexplained (misfit, or a fitted body mode that does not deform
    # the chassis significantly) or partial (the 25 kg absorber at 1 %: its fitted mode
    # deforms the chassis, and structure remains); every true body mode is fitted first as a
    # body mode whose deformation is significant.
    from solver.gap.deformation import DEFORMATION_ALPHA

    absorbers = [r for r in rows if r["truth"] == "tuned_absorber"]
    assert absorbers and all(r["verdict"] in ("unexplained", "partial") for r in absorbers)
    assert sum(r["verdict"] == "unexplained" for r in absorbers) >= 3
    bodies = [r for r in rows if r["truth"] == "body_mode"]
    assert bodies and all(r["named"] == "body_mode" and r["deformation"]["p_value"] < DEFORMATION_ALPHA for r in bodies)


def test_main_parameter_within_10_percent_or_3_sigma(rows, fig):
    # max(10 %, 3σ): where the Fisher information of the data cannot reach 10 %, the fit's
    # own 3σ is the bound any unbiased estimator meets (Cramér–Rao)
    off = [
        (r["truth"], r["magnitude"], r["noise"], r["main_true"], r["main_fitted"], r["main_std"])
        for r in rows
        if r.get("main_error") is not None and matrix.correct(r) and not matrix.main_recovered(r)
    ]
    assert fig["main_recovered"] >= 0.9 * fig["main_checked"] and fig["main_checked"] >= 30, off


def test_reduced_chi2_after_the_fix_in_the_noise_band(fig):
    assert fig["after_chi2_in_band"] == fig["after_checked"], fig
