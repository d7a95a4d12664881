"""The model-gap run: localise, name, add, re-run (docs/model-gap.md).

Verdicts
--------
- ``none``: no candidate improves on the model by more than the ΔBIC threshold and the
  residuals are consistent with the noise.
- ``effect``: the best candidate (and, greedily, up to ``MAX_EFFECTS`` in all, each clearing
  the threshold on top of the ones before) clears the threshold, no other explanation (type +
  target) comes within ``AMBIGUITY_MARGIN`` of the first, and the residuals after adding them
  are consistent with the noise: reduced χ² not above ``1 + 3·sqrt(2/ν)``, a runs test z not
  below ``RUNS_Z_LIMIT`` and no channel with a smooth trend in frequency
  (:func:`.residuals.smooth_structure`, family-wise p < 1e-4); and together they remove at
  least ``EFFECT_FRACTION`` of the nominal model's excess χ² (χ² − ν).
- ``ambiguous``: two or more explanations of different type or target within the margin, the
  first explaining enough of the gap for ``effect`` or ``partial``; the report gives the rivals and the measurements that would tell them apart
  (:mod:`.discriminate`).
- ``partial``: the effects are named but structure remains, and the first effect alone
  removes at least ``PARTIAL_FRACTION`` of the nominal model's excess χ² (χ² − ν); the report
  says where the rest lives (channels, bands, side, mount).
- ``weak``: effects clear the threshold, but the nominal model's excess χ² (χ² − ν) is below
  ``WEAK_SIGMA`` standard deviations of the noise's, ``WEAK_SIGMA·sqrt(2ν)``. The gap is then
  too small for its shape to tell a library effect from one outside the library, so the
  effects are given as the likeliest library explanation, not as the finding.
- ``unexplained``: structure remains and no library effect removes that share; or the named
  effects fit within the noise but remove less than ``EFFECT_FRACTION`` of the gap; or a named body
  mode does not deform the chassis significantly (its shape's non-rigid part at the measured
  points, p > ``DEFORMATION_ALPHA``; :mod:`.deformation`): the data are then as well explained
  by a resonator on the rigid chassis, which the library does not have; or such a resonator,
  or an order-2 force on the powertrain with a free amplitude law, fitted in place of the
  named effects (:mod:`.resonator`, :mod:`.force`), fits within the noise and is not worse
  than them by the ambiguity margin in BIC.

The greedy loop stops as soon as the reduced χ² is within ``1 ± 3·sqrt(2/ν)`` and the runs
test passes.
"""

from __future__ import annotations

import time

import numpy as np

from models.layout import batch_from_spec
from models.system import parse_system

from .deformation import DEFORMATION_ALPHA, deformation_test
from .discriminate import discriminating_measurements
from .localise import gap_table, in_situ_stiffness, localise
from .measurement import Measurement
from .naming import (
    AMBIGUITY_MARGIN,
    DBIC_THRESHOLD,
    FitResult,
    add_jointly,
    drop_redundant,
    exchange_first,
    search,
)
from .residuals import SMOOTH_ALPHA, Target, reduced_chi2_bounds, single_thread
from .force import fit_powertrain_force
from .linearised import Linearised
from .resonator import fit_chassis_resonator
from .verdict import Verdict

MAX_EFFECTS = 3
# The share of the nominal model's excess χ² the first effect must remove for a "partial"
# verdict when structure remains (docs/model-gap.md, "Verdicts").
PARTIAL_FRACTION = 0.9
# The share of that excess the named effects together must remove for an "effect" verdict:
# an effect that brings the residuals into the noise band but removes less than half of the
# gap leaves most of it unexplained (a weak gap, most of it from something else).
EFFECT_FRACTION = 0.5
# A nominal gap below this many standard deviations of the noise's χ² is evidence that
# something is missing, not enough to say what (docs/model-gap.md, "Why `weak`").
WEAK_SIGMA = 5.0
# Effects a later step may add once more: a chassis has more than one body mode.
REPEATABLE = {"body_mode"}
RUNS_Z_LIMIT = -4.0


def consistent(chi2: float, nu: int, runs: float, smooth_p: float = 1.0) -> bool:
    """Residuals consistent with the noise: reduced χ² not above ``1 + 3·sqrt(2/ν)``, runs
    test z >= RUNS_Z_LIMIT and no channel with smooth structure (family-wise p >= SMOOTH_ALPHA = 1e-4)."""
    lo, hi = reduced_chi2_bounds(nu)
    return bool(chi2 / nu <= hi and runs >= RUNS_Z_LIMIT and smooth_p >= SMOOTH_ALPHA)


def _with_effects(spec, effects: list[dict]):
    data = spec.model_dump(mode="json")
    data["effects"] = list(data["effects"]) + list(effects)
    return parse_system(data)


def run_gap(
    measurement: Measurement,
    *,
    threshold: float = DBIC_THRESHOLD,
    margin: float = AMBIGUITY_MARGIN,
    progress=None,
    detail=None,
) -> dict:
    """Run the workflow; returns the report dict (``report["updated_system"]`` is the
    nominal system plus the named effects, as a system-file object). ``progress(message)``
    hears of each stage (a few calls), ``detail(message)`` of each candidate screened or
    refined (about 50 per step: "step 1: screening 12/45: bracket_compliance LHM")."""
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    with single_thread():
        target = Target(measurement)
        base = measurement.system
        model0 = target.simulate(batch_from_spec(base))[0]
        before = localise(target, model0)
        say("localised")
        chi2 = before["chi2"]
        added: list = []
        first_results: list = []  # the first step's fits, each alone on the nominal model
        steps = []
        spec = base
        groups: set[str] = set()
        for step in range(MAX_EFFECTS):
            nu = target.n - target.nuisance - sum(r.candidate.p for r in added)
            cur = localise(target, target.simulate(batch_from_spec(spec))[0], sum(r.candidate.p for r in added))
            if step > 0 and consistent(cur["chi2"], nu, cur["runs_z"], cur["smooth_p"]):
                break
            say(f"fitting candidates (step {step + 1})")
            step_detail = None if detail is None else (lambda message, k=step + 1: detail(f"step {k}: {message}"))
            results = search(target, spec, chi2, exclude_groups=groups, detail=step_detail)
            best = results[0]
            significant = [r for r in results if r.refined and r.dbic > threshold]
            close_results: list[FitResult] = []
            for r in results:
                if (
                    r.refined
                    and r.dbic > threshold
                    and r.candidate.group != best.candidate.group
                    and best.dbic - r.dbic < margin
                    and r.candidate.group not in {x.candidate.group for x in close_results}
                ):
                    close_results.append(r)
            steps.append(
                {
                    "step": step + 1,
                    "chi2_before": chi2,
                    "best": best.summary(),
                    "runner_ups": [r.summary() for r in results[1:6]],
                    "rivals": [r.summary() for r in close_results],
                    "candidates": [
                        {"label": r.label, "dbic": r.dbic, "chi2": r.chi2, "refined": r.refined} for r in results
                    ],
                    "accepted": bool(significant) and best.dbic > threshold,
                }
            )
            if best.dbic <= threshold:
                break
            if added:
                steps[-1]["joint"] = add_jointly(target, base, added, results, threshold)
                best = added[-1]
            else:
                added.append(best)
            if (
                best.candidate.type not in REPEATABLE
                or sum(r.candidate.group == best.candidate.group for r in added) >= 2
            ):
                # a later step explains what is left by another effect, not the same one again
                groups.add(best.candidate.group)
            if len(added) == 1:
                first_results, chi2 = results, best.chi2
            else:
                steps[-1]["exchange"] = exchange_first(target, base, added, first_results)
                steps[-1]["dropped"] = drop_redundant(target, base, added, before["chi2"])
                chi2 = added[-1].chi2
                groups.add(added[0].candidate.group)
            spec = _with_effects(base, [r.effect for r in added])
        p_total = sum(r.candidate.p for r in added)
        model1 = target.simulate(batch_from_spec(spec))[0]
        after = localise(target, model1, p_total)
        ok = consistent(after["chi2"], after["nu"], after["runs_z"], after["smooth_p"])
        report_effects = [r.summary() for r in added]
        for r, summary in zip(added, report_effects):
            if r.candidate.type == "body_mode":
                summary["deformation"] = deformation_test(base, [q.name for q in r.candidate.params], r.theta, r.cov)
        # A named body mode whose deformation of the chassis is not significant may be a
        # resonator. The rule guards the name the verdict gives (the first effect); a second,
        # weaker body mode (one above the band, say) only closes the fit and keeps its test.
        first = report_effects[0] if report_effects else {}
        rigid_body_mode = "deformation" in first and first["deformation"]["p_value"] > DEFORMATION_ALPHA
        foil = _outside_library_fit(target, base, added, after["chi2"], margin)
        outside_library = rigid_body_mode or bool(foil and foil["as_good"])
        rivals: list[dict] = steps[0]["rivals"] if added and steps[0]["rivals"] else []
        first_alone: dict | None = steps[0]["best"] if added else None
        if added and added[0].candidate is not first_results[0].candidate:
            first_alone, rivals = _first_after_selection(added, first_results, steps, np.log(target.n), margin)
        removed = (
            _removed_fraction(before, first_alone["chi2"], target, first_alone["n_parameters"]) if first_alone else 0.0
        )
        removed_all = _removed_fraction(before, after["chi2"], target, p_total) if added else 0.0
        gap_sigma = float((before["chi2"] - before["nu"]) / np.sqrt(2.0 * before["nu"]))
        weak = gap_sigma < WEAK_SIGMA
        verdict = _verdict(bool(added), ok, outside_library, bool(rivals), removed, removed_all, weak)
        # ambiguous and weak verdicts give their rivals, and what would tell them apart
        names_rivals = verdict in (Verdict.AMBIGUOUS, Verdict.WEAK) and bool(rivals) and first_alone is not None
        discriminate = None
        if names_rivals and first_alone is not None:
            named = _with_effects(base, [first_alone["effect"]])
            discriminate = [
                {
                    "rival": rv["label"],
                    **discriminating_measurements(target, named, _with_effects(base, [rv["effect"]])),
                }
                for rv in rivals[:2]
            ]
        insitu = in_situ_stiffness(target, base)
        for loc in (before, after):
            loc["where"]["mount_in_situ"] = _in_situ_suspect(insitu)
        lo, hi = reduced_chi2_bounds(after["nu"])
        report = {
            "format": "mountopt.gap-report/1",
            "measurement": measurement.name,
            "system": base.name,
            "system_source": measurement.system_source,
            "n_channels": len(target.names),
            "n_rpm": int(len(measurement.rpm)),
            "n_residuals": target.n,
            "threshold_dbic": threshold,
            "ambiguity_margin": margin,
            "verdict": verdict.value,
            "effects": report_effects,
            "effect": report_effects[0] if added else None,
            "runner_ups": steps[0]["runner_ups"] if steps else [],
            "first_effect_removed": removed,
            "effects_removed": removed_all,
            "ambiguous_with": [first_alone, *rivals] if names_rivals else [],
            "discriminating_measurements": discriminate,
            "remaining": (
                {
                    "where": after["where"],
                    "reduced_chi2": after["reduced_chi2"],
                    "runs_z": after["runs_z"],
                    "structured_channels": after["structured_channels"],
                }
                if verdict == Verdict.PARTIAL or (verdict == Verdict.WEAK and not ok)
                else None
            ),
            "unexplained": (
                {
                    "reason": _unexplained_reason(bool(added), rigid_body_mode, ok, removed, removed_all, foil),
                    "where": after["where"],
                    "reduced_chi2": after["reduced_chi2"],
                    "runs_z": after["runs_z"],
                    "structured_channels": after["structured_channels"],
                    "partial_effects": report_effects,
                }
                if verdict == Verdict.UNEXPLAINED
                else None
            ),
            "outside_library_fit": foil,
            "steps": steps,
            "before": {
                "chi2": before["chi2"],
                "nu": before["nu"],
                "reduced_chi2": before["reduced_chi2"],
                "gap_sigma": gap_sigma,
                "runs_z": before["runs_z"],
                "localisation": before,
                "table": gap_table(target, model0),
            },
            "after": {
                "chi2": after["chi2"],
                "nu": after["nu"],
                "reduced_chi2": after["reduced_chi2"],
                "runs_z": after["runs_z"],
                "consistent_band": [lo, hi],
                "consistent": ok,
                "localisation": after,
                "table": gap_table(target, model1),
            },
            "in_situ_stiffness": insitu,
            "overlays": _overlays(target, model0, model1),
            "updated_system": spec.model_dump(mode="json"),
            "elapsed_s": time.perf_counter() - t0,
        }
        return report


def _outside_library_fit(target: Target, base, added: list[FitResult], chi2_named: float, margin: float) -> dict | None:
    """The best of two effects outside the library, each fitted in place of the named effects:
    a resonator on the rigid chassis (:mod:`.resonator`) and an order-2 force on the
    powertrain with a free amplitude law (:mod:`.force`). Each is tried in place of all the
    named effects, and, when body modes are named beside other effects, in place of the body
    modes alone, the other effects kept as fitted; the trial of lowest BIC is kept.

    It gives its ``kind``, the labels it ``replaces``, its BIC less the named effects'
    (``dbic``: positive when they fit better), whether its residuals are ``consistent`` with
    the noise (:func:`consistent`), and ``as_good``: consistent, and the named effects not
    better by the ambiguity margin. None when no effect is named."""
    if not added:
        return None
    trials: list[list[FitResult]] = [[]]
    kept = [r for r in added if r.candidate.type != "body_mode"]
    if kept and len(kept) < len(added):
        trials.append(kept)
    ln_n = np.log(target.n)
    bic_named = chi2_named + sum(r.candidate.p for r in added) * ln_n
    best: dict | None = None
    for others in trials:
        spec = _with_effects(base, [r.effect for r in others])
        lin = Linearised(target, spec)
        for fitter in (fit_chassis_resonator, fit_powertrain_force):
            fit, model = fitter(target, spec, lin)
            p_fit = fit["n_parameters"] + sum(r.candidate.p for r in others)
            fit["dbic"] = float(fit["chi2"] + p_fit * ln_n - bic_named)
            if best is None or fit["dbic"] < best["dbic"]:
                loc = localise(target, model, p_fit)
                fit["consistent"] = consistent(loc["chi2"], loc["nu"], loc["runs_z"], loc["smooth_p"])
                fit["replaces"] = [r.label for r in added if r not in others]
                best = fit
    assert best is not None
    best["as_good"] = bool(best["consistent"] and best["dbic"] < margin)
    return best


def _first_after_selection(
    added: list[FitResult], first_results: list[FitResult], steps: list[dict], ln_n: float, margin: float
) -> tuple[dict, list[dict]]:
    """The first effect's fit alone and its rivals, when the exchange or the removal step put
    another first effect than the first step's best.

    A lone survivor of the removal step is itself a fit alone: its rivals are the first step's
    explanations of other groups whose BIC alone (χ² + p·ln n) comes within ``margin`` of its
    own. After an exchange, the first effect's fit alone is its group's best first-step fit,
    and its rivals the other first effects whose joint fit came within the margin of its own.
    """
    best_alone: dict[str, FitResult] = {}
    for r in first_results:  # sorted best first
        if r.refined and r.candidate.group not in best_alone:
            best_alone[r.candidate.group] = r
    lead = added[0]
    if len(added) == 1:
        own = lead.chi2 + lead.candidate.p * ln_n
        scores = {g: r.chi2 + r.candidate.p * ln_n for g, r in best_alone.items() if g != lead.candidate.group}
        lowest = min([own, *scores.values()])
        close = [g for g, b in sorted(scores.items(), key=lambda t: t[1]) if b - lowest < margin]
        return lead.summary(), [best_alone[g].summary() for g in close]
    first = best_alone.get(lead.candidate.group, lead)
    joint = [row for s in steps for row in s.get("exchange", [])]
    lowest = min(row["bic"] for row in joint)
    close_groups = {row["group"] for row in joint if row["bic"] - lowest < margin}
    rivals = [best_alone[g].summary() for g in close_groups - {lead.candidate.group} if g in best_alone]
    return first.summary(), rivals


def _removed_fraction(before: dict, chi2_first: float, target: Target, p_first: int) -> float:
    """The share of the excess χ² (χ² − ν) of the nominal model that the first effect removes."""
    excess0 = before["chi2"] - before["nu"]
    if excess0 <= 0:
        return 0.0
    excess1 = chi2_first - (target.n - target.nuisance - p_first)
    return float(np.clip(1.0 - max(excess1, 0.0) / excess0, 0.0, 1.0))


def _verdict(
    named: bool, ok: bool, outside_library: bool, rivals: bool, removed: float, removed_all: float, weak: bool
) -> Verdict:
    """The verdict (see the module docstring) from the named effects, the size of the nominal
    gap (``weak``), the residuals after (``ok``) and whether an effect outside the library
    explains the data as well (``outside_library``: a rigid body mode, or a foil)."""
    if not named:
        return Verdict.NONE if ok else Verdict.UNEXPLAINED
    if weak:
        return Verdict.WEAK  # too small a gap for its shape to single out a library effect
    if outside_library:
        return Verdict.UNEXPLAINED
    fits = ok and removed_all >= EFFECT_FRACTION
    if not fits and removed < PARTIAL_FRACTION:
        return Verdict.UNEXPLAINED  # rivals that explain too little are no choice to make
    if rivals:
        return Verdict.AMBIGUOUS
    return Verdict.EFFECT if fits else Verdict.PARTIAL


def _unexplained_reason(
    named: bool, rigid_body_mode: bool, ok: bool, removed: float, removed_all: float, foil: dict | None = None
) -> str:
    if foil is not None and foil["as_good"]:
        e = ", ".join(f"{v:.2f}" for v in foil["direction"])
        d = foil["dbic"]
        bic = f"its BIC lower by {-d:.0f}" if d < 0 else f"its BIC higher by only {d:.0f}, within the margin"
        what = (
            f"{foil['mass_kg']:.3g} kg at {foil['frequency_hz']:.3g} Hz"
            if "mass_kg" in foil
            else f"{foil['amplitude_n']:.3g} N times (f/{foil['reference_hz']:.3g} Hz)^{foil['exponent']:.2f}"
        )
        return (
            f"a {foil['kind']}, outside the library, fits the data as well as "
            f"{', '.join(foil['replaces'])} ({bic}): {what}, acting along [{e}]"
        )
    if rigid_body_mode:
        return (
            "a body mode that does not deform the chassis (its shape is a rigid motion at the measured points): "
            "a resonator on the body, outside the library"
        )
    if not named:
        return "no library effect improves on the model by the ΔBIC threshold, and the residuals are structured"
    if ok:
        return (
            f"the named effects bring the residuals within the noise but remove only {100 * removed_all:.0f} % "
            f"of the excess χ² (an effect verdict needs {100 * EFFECT_FRACTION:.0f} %): most of the gap is "
            "something else, too weak to name"
        )
    return (
        f"the best library effect removes {100 * removed:.0f} % of the excess χ² "
        f"(a partial verdict needs {100 * PARTIAL_FRACTION:.0f} %)"
    )


def _in_situ_suspect(insitu: list[dict]) -> str | None:
    """The mount whose in-situ stiffness departs most (in standard deviations) from the model."""
    best, score = None, 3.0
    for s in insitu:
        if not s["reliable"]:
            continue
        z = abs(np.log(s["magnitude_ratio"])) / max(s["magnitude_ratio_std"], 1e-12)
        z = max(z, abs(s["loss_angle_difference_deg"]) / max(s["loss_angle_difference_std_deg"], 1e-12))
        if z > score:
            best, score = s["mount"], z
    return best


def _overlays(target: Target, model0: np.ndarray, model1: np.ndarray) -> list[dict]:
    out = []
    m0 = target.magnitude_model(model0[None])[0]
    m1 = target.magnitude_model(model1[None])[0]
    for c, name in enumerate(target.names):
        out.append(
            {
                "channel": name,
                "unit": "N" if target.specs[c].quantity == "mount_force" else "m/s^2",
                "rpm": target.rpm.tolist(),
                "measured": np.abs(target.data[c]).tolist(),
                "noise": target.sigma[c].tolist(),
                "before": m0[c].tolist(),
                "after": m1[c].tolist(),
                "magnitude_only": bool(target.mag[c]),
            }
        )
    return out
